r"""Implicit Euler time stepping of the overdamped Brownian Reissner beam.

One :class:`BrownianStepper` per filament system. It builds the residual of
docs/dynamics.md Eq. (D1) once,

.. math::
    F(w; w_n, \mathbf f_{th}) = \text{drag}(w - w_n)/\Delta t + \delta\Pi_{int}
    - \delta\Pi_{ext} + \delta\Pi_V - \text{thermal},

with every parameter a :class:`dolfinx.fem.Constant` (Δt, the drag
coefficients) or a :class:`dolfinx.fem.Function` (the start-of-step state
``w_n``, the nodal thermal load), so that one compiled form and one
PETSc SNES serve every step, substep and system of the same shape.

A step whose Newton solve fails is retried on two half steps whose thermal
impulses refine the same Wiener increment by a Brownian bridge
(:func:`fenics_filament.noise.bridge_split`, Eq. (D8)), recursively up to
``max_depth`` levels; then :class:`StepFailure` names the system, step and
residual.
"""

from dataclasses import asdict, dataclass

import numpy as np
import ufl
from dolfinx import default_scalar_type, fem

from fenics_filament.beam import FilamentSystem
from fenics_filament.chain import dense
from fenics_filament.forms import brownian
from fenics_filament.newton import NewtonFailure, nonlinear_problem, solve_checked
from fenics_filament.noise import bridge_split
from fenics_filament.scene import Drag, Environment, Filament, Solver
from fenics_filament.units import thermal_energy


def drag_coefficients(drag: Drag, environment: Environment, filament: Filament):
    r"""(ζ_∥, ζ_⊥, ζ_r) per unit length; SPEC.md defaults 2πη, 4πη, 4πη r² with r = √(A/π)."""
    eta = environment.viscosity
    radius_squared = filament.area / np.pi
    parallel = drag.parallel if drag.parallel is not None else 2 * np.pi * eta
    perpendicular = drag.perpendicular if drag.perpendicular is not None else 4 * np.pi * eta
    rotational = (
        drag.rotational if drag.rotational is not None else 4 * np.pi * eta * radius_squared
    )
    return parallel, perpendicular, rotational


class StepFailure(RuntimeError):
    """A time step that no substep refinement could make converge."""

    def __init__(self, system: int, step: int, depth: int, cause: NewtonFailure):
        self.system, self.step, self.depth, self.residual = system, step, depth, cause.residual
        super().__init__(
            f"system {system}, step {step}: Newton failed even on substeps of 1/2^{depth} "
            f"of the step; last residual norm {cause.residual:.3e} ({cause})"
        )


@dataclass
class StepStatistics:
    """Newton statistics of a trajectory (JSON-ready through :meth:`to_dict`)."""

    steps: int = 0  # completed time steps
    newton_iterations: int = 0  # over all converged (sub)step solves
    solves: int = 0  # converged (sub)step solves
    failed_solves: int = 0  # Newton failures that were refined (substep retries)
    refined_steps: int = 0  # time steps that needed substeps
    max_depth: int = 0  # deepest bisection level reached
    max_iterations: int = 0  # most Newton iterations in one solve

    def to_dict(self) -> dict:
        d = asdict(self)
        d["iterations_per_step"] = self.newton_iterations / self.steps if self.steps else 0.0
        return d

    @classmethod
    def from_dict(cls, d: dict) -> "StepStatistics":
        return cls(**{k: int(d[k]) for k in asdict(cls()).keys()})


class BrownianStepper:
    """Implicit Euler steps of ``system`` (docs/dynamics.md, Eqs. (D1)–(D8)).

    Parameters
    ----------
    system: the filament system; ``system.w`` is the state advanced in place.
    environment, drag: temperature, viscosity and drag coefficients (scene sections).
    dt: the time step [s].
    params: Newton settings.
    coupling: optional potential coupling (``residual()``, ``jacobian()``,
        ``update(x)``; see :mod:`fenics_filament.potential_coupling`).
    seed, system_index: key of the random streams (only for substep bridges).
    max_depth: how many times a failed step may be bisected.
    """

    def __init__(
        self,
        system: FilamentSystem,
        environment: Environment,
        drag: Drag,
        dt: float,
        params: Solver,
        coupling=None,
        seed: int = 0,
        system_index: int = 0,
        max_depth: int = 6,
        name: str = "brownian",
    ):
        self.system = system
        self.seed, self.system_index, self.max_depth = seed, system_index, max_depth
        self.step_size = dt
        msh, W = system.mesh, system.W

        def constant(value):
            return fem.Constant(msh, default_scalar_type(value))

        zeta = drag_coefficients(drag, environment, system.filament)
        self.zeta = zeta
        self.zeta_parallel, self.zeta_perpendicular, self.zeta_rotational = map(constant, zeta)
        self.dt = constant(dt)
        self.kT = thermal_energy(environment.temperature)
        self.w_n = fem.Function(W, name="previous_state")
        self.w_n.x.array[:] = system.w.x.array

        # Residual, Eq. (D1).
        u, theta = system.split()
        u_n, theta_n = system.split(self.w_n)
        v, eta = system.test_functions()
        dx = system.dx_nodal
        self.drag_form = brownian.drag_residual(
            u, theta, u_n, theta_n, v, eta, self.dt, self.zeta_parallel,
            self.zeta_perpendicular, self.zeta_rotational, dx,
        )  # fmt: skip
        F = self.drag_form + system.elastic_residual()
        external = system.external_work()
        if external is not None:
            F = F - external
        self.elastic_form = F - self.drag_form  # elastic − external (for linearisation)
        self.thermal = None
        if self.kT > 0:
            self.thermal = fem.Function(W, name="thermal_load")
            F = F - brownian.thermal_work(self.thermal, v, eta, dx)
        # Tangent: the drag's (exact; θ_n is data) plus the beam's, either the MIP
        # tangent of the foundation (section forces updated per iteration, far
        # fewer iterations after large rotation increments) or UFL's derivative.
        self.tangent = params.tangent
        if self.tangent == "mip":
            J = system.elastic_jacobian() + ufl.derivative(self.drag_form, system.w)
        else:
            J = ufl.derivative(F, system.w)
        self.coupling = coupling
        if coupling is not None:
            F = F + coupling.residual()
            J = J + coupling.jacobian()
        self.F = F
        self.problem = nonlinear_problem(F, system.w, system.bcs, params, name, J=J)
        if self.tangent == "mip":
            system.attach_section_force_update(self.problem)
        if coupling is not None:
            from fenics_filament.potential_coupling import attach_coupling

            attach_coupling(self.problem, coupling)

        # Nodal maps (the system's) and trapezoidal node weights w_i = ∫ φ_i ds (Eq. (D3)).
        self.ux, self.uy, self.th = system.node_dofs.T
        q = ufl.TestFunction(W)
        weights = fem.assemble_vector(fem.form((q[0] + q[1] + q[2]) * dx)).array
        self.node_weight = weights[self.th].copy()
        self.size = W.dofmap.index_map.size_local * W.dofmap.index_map_bs
        self.statistics = StepStatistics()

    # -- thermal load --------------------------------------------------------

    def set_thermal_load(self, dW: np.ndarray, h: float) -> None:
        r"""Nodal thermal load for the Wiener increment ``dW`` over a (sub)step ``h``, Eq. (D5).

        :math:`\mathbf f_i = C_i^{1/2}\,\Delta W_i\,\sqrt{2k_BT/w_i}\,/\,h`, with the
        nodal drag :math:`C_i` of Eq. (D2) at the start-of-step rotation
        :math:`\theta_{n,i}`, so that the nodal impulse :math:`h\,w_i\,\mathbf f_i`
        has covariance :math:`2k_BT\,h\,w_i C_i` (Eq. (D6)).
        """
        if self.thermal is None:
            return
        theta = self.w_n.x.array[self.th]
        c, s = np.cos(theta), np.sin(theta)
        ax, ay, ar = dW[self.ux], dW[self.uy], dW[self.th]
        along = c * ax + s * ay  # t·a
        sp, sq = np.sqrt(self.zeta[0]), np.sqrt(self.zeta[1])
        scale = np.sqrt(2.0 * self.kT / self.node_weight) / h
        f = self.thermal.x.array
        f[self.ux] = scale * (sp * c * along + sq * (ax - c * along))
        f[self.uy] = scale * (sp * s * along + sq * (ay - s * along))
        f[self.th] = scale * np.sqrt(self.zeta[2]) * ar
        self.thermal.x.scatter_forward()

    # -- stepping ------------------------------------------------------------

    def _solve(self, dW, h) -> int:
        """One implicit Euler (sub)step from the current state; the state is advanced."""
        self.w_n.x.array[:] = self.system.w.x.array
        self.dt.value = h
        self.set_thermal_load(dW, h)
        iterations = solve_checked(self.problem)
        if not np.all(np.isfinite(self.system.w.x.array)):
            raise NewtonFailure(self.problem.solver.getOptionsPrefix(), 0, iterations, np.inf)
        return iterations

    def step(self, step: int, dW: np.ndarray | None) -> None:
        """Advance ``system.w`` by one time step with Wiener increment ``dW`` (None at T = 0)."""
        if dW is None:
            dW = np.zeros(self.size)
        stats = self.statistics
        before = stats.failed_solves
        self._advance(step, dW, self.step_size, ())
        stats.steps += 1
        if stats.failed_solves > before:
            stats.refined_steps += 1

    def _advance(self, step, dW, h, path) -> None:
        start = self.system.w.x.array.copy()
        stats = self.statistics
        try:
            iterations = self._solve(dW, h)
        except NewtonFailure as failure:
            self.system.w.x.array[:] = start
            self.system.w.x.scatter_forward()
            stats.failed_solves += 1
            if len(path) >= self.max_depth:
                raise StepFailure(self.system_index, step, len(path), failure) from failure
            stats.max_depth = max(stats.max_depth, len(path) + 1)
            first, second = bridge_split(dW, h, self.seed, self.system_index, step, path)
            self._advance(step, first, h / 2, (*path, 0))
            self._advance(step, second, h / 2, (*path, 1))
            return
        stats.solves += 1
        stats.newton_iterations += iterations
        stats.max_iterations = max(stats.max_iterations, iterations)

    # -- linearisation (for tests and docs) ----------------------------------

    def linearisation(self):
        r"""Dense (K, C) of the chain linearised about the current state, Eq. (D7).

        ``K`` the Jacobian of elastic − external virtual work, ``C = Δt ∂F_drag/∂w``
        the lumped drag matrix, both restricted to the free dofs; returns
        ``(K, C, free)`` with ``free`` the free dof indices of ``system.w``.
        """
        w = self.system.w
        self.w_n.x.array[:] = w.x.array
        K = dense(ufl.derivative(self.elastic_form, w))
        C = dense(ufl.derivative(self.drag_form, w)) * float(self.dt.value)
        bcs = self.system.bcs
        fixed = (
            np.concatenate([bc.dof_indices()[0] for bc in bcs]).astype(int)
            if bcs
            else np.zeros(0, dtype=int)  # free–free: every dof is free
        )
        free = np.setdiff1d(np.arange(self.size), fixed)
        K = K[np.ix_(free, free)]
        return 0.5 * (K + K.T), C[np.ix_(free, free)], free
