r"""The linearised FE chain of a run plan: K, C and G about the static state (Eqs. (D7), (D9)).

The analytic Brownian references (`fenics_filament.analysis.references`) are
exact statistics of the chain the stepper solves, linearised about the static
equilibrium of the end loads: the stiffness K (Eq. (D7), elastic − external
virtual work differentiated at the state), the lumped drag C = Δt ∂F_drag/∂w
and the Hessian G of ΔL (Eq. (D9)), all on the free dofs of one filament.
This module assembles them (dolfinx: a system, a static solve, the plan's
stepper) and hands numpy/scipy matrices to the numpy evaluation.
"""

import dataclasses

from fenics_filament.fe.linearisation import excess_length_hessian
from fenics_filament.fe.system import FilamentSystem
from fenics_filament.physics.overdamped import OverdampedStepper
from fenics_filament.physics.static import solve_static
from fenics_filament.plan import RunPlan, as_plan
from fenics_filament.theory import thermal


@dataclasses.dataclass(frozen=True)
class LinearisedChain:
    """One filament of a plan linearised about its static state (scipy CSR matrices).

    ``static``: the ΔL of the static state (its axial stretch); ``size``: the
    dofs of the filament; ``K``, ``C``, ``G`` on its free dofs, None when
    ``size`` exceeds ``theory.thermal.MAX_CHAIN_DOFS`` (not assembled).
    """

    static: float
    size: int
    K: object = None
    C: object = None
    G: object = None


def linearised_chain(plan: RunPlan) -> LinearisedChain:
    """The chain of one filament of ``plan`` (or a scene, resolved here), linearised.

    The filament of ``plan.scene`` (``count = 1``) is solved to its static
    equilibrium with the scene's Newton settings; K and C are the plan's
    scheme's linearised step (`OverdampedStepper.linearisation`, its drag, k_BT
    and Δt), G is `fenics_filament.fe.linearisation.excess_length_hessian`.
    """
    plan = as_plan(plan)
    scene = plan.scene
    single = dataclasses.replace(scene.filament, count=1)
    system = FilamentSystem(single, scene.supports)
    solve_static(system, scene.solver)
    static = float(system.excess_length()[0])
    stepper = OverdampedStepper(
        system, plan.scheme, plan.drag, plan.kT, scene.solver, name="reference"
    )
    if stepper.size > thermal.MAX_CHAIN_DOFS:
        return LinearisedChain(static, stepper.size)
    K, C, free = stepper.linearisation(sparse=True)
    G = excess_length_hessian(system, free, sparse=True)
    return LinearisedChain(static, stepper.size, K, C, G)
