r"""The time schemes of the overdamped beam: one class each (docs/dynamics.md).

A scheme is an object that owns the time step ``dt`` and says how one step of
Eq. (D1) is discretised in time (the model: dolfiny's ``ODEInt``), everything
the rest of the code used to branch on by name:

- where the internal virtual work and its tangent are taken (`internal_work`,
  `internal_tangent`): at the end of the step, or the split midpoint;
- its thermal loads beyond the nodal FDT load of Eq. (D5)
  (`stiffness_noise`: the soft-stiffness loads of Eq. (D14));
- where the potential is taken (``potential_at_midpoint``);
- the split of the linearised stiffness into `K_{end}` and `K_{mid}`
  (`stiffness_split`, Eq. (D12));
- the exact stationary ⟨ΔL⟩ of the linearised FE chain the scheme must
  reproduce (`chain_reference`) and the stationary covariance of its
  linearised step by a discrete Lyapunov solve (`lyapunov_covariance`), both
  from `fenics_filament.theory.thermal`;
- whether the step-size guard applies (``step_guard``) and the advice of a
  failed step (`failure_hint`).

A new scheme is one class here (with its name in the scene's vocabulary,
``io.scene.SCHEMES``), its exact reference, and one Lyapunov test
(tests/test_schemes.py). The module imports no dolfinx: a scene is resolved
(`fenics_filament.plan`) before dolfinx is loaded; the form methods take the
`FilamentSystem` and the UFL objects they combine.
"""

from dataclasses import dataclass
from typing import ClassVar

from fenics_filament.errors import SceneError
from fenics_filament.theory import thermal


@dataclass(frozen=True)
class TimeScheme:
    """One time scheme at the step ``dt`` [s] (subclasses: the schemes).

    ``name`` its ``time.scheme`` value; ``step_guard``: the step-size guard
    (`fenics_filament.plan.check_step_size`) applies; ``potential_at_midpoint``:
    the potential is taken at `w_{n+1/2}`; ``stiffness_noise_loads``: it adds the
    soft-stiffness loads of Eq. (D14); ``reference_name``: the key in a thermal
    reference (``chain_gibbs`` or ``chain_implicit_euler``) of the value it must match.
    """

    dt: float
    name: ClassVar[str] = ""
    step_guard: ClassVar[bool] = True
    potential_at_midpoint: ClassVar[bool] = False
    stiffness_noise_loads: ClassVar[bool] = False
    reference_name: ClassVar[str] = "chain_gibbs"

    def failure_hint(self) -> str:
        """The advice of a `StepFailure` of this scheme."""
        return "lower time.dt, or raise solver.max_substep_depth or solver.max_iterations"

    # -- the exact reference on the linearised chain ---------------------------

    def chain_reference(self, K, C, G, kT) -> float:
        r"""The exact stationary mean of `\tfrac12 y^T G y` of this scheme on the
        linearised chain (sparse K, C, G on the free dofs): what a run must match."""
        raise NotImplementedError

    def lyapunov_covariance(self, K_end, K_mid, C, kT, K_noise=None):
        """The stationary covariance of the linearised step (dense, discrete Lyapunov)."""
        raise NotImplementedError


@dataclass(frozen=True)
class ImplicitEuler(TimeScheme):
    r"""The paper's implicit Euler, Eq. (D1): internal work and potential at the end of
    the step, the nodal FDT load only. Its stationary law is not Gibbs at finite Δt
    (it damps the fast modes): `T/(\lambda(1 + \lambda\Delta t/2))` per mode; no
    step-size guard (it runs at any Δt, biased)."""

    name: ClassVar[str] = "implicit_euler"
    step_guard: ClassVar[bool] = False
    reference_name: ClassVar[str] = "chain_implicit_euler"

    def chain_reference(self, K, C, G, kT) -> float:
        return thermal.implicit_euler_mean_quadratic_sparse(K, C, G, kT, self.dt)

    def lyapunov_covariance(self, K_end, K_mid, C, kT, K_noise=None):
        return thermal.implicit_euler_lyapunov_covariance(K_end + K_mid, C, kT, self.dt)


@dataclass(frozen=True)
class ImplicitEulerGibbs(TimeScheme):
    r"""Implicit Euler with the soft-stiffness thermal loads of Eq. (D14) (the default):
    impulses of covariance `2k_BT\,\Delta t\,C + k_BT\,\Delta t^2 K_{soft}`, whose
    stationary law is the linearised chain's Gibbs law `k_BT K^{-1}` at any Δt."""

    name: ClassVar[str] = "implicit_euler_gibbs"
    stiffness_noise_loads: ClassVar[bool] = True

    def failure_hint(self) -> str:
        # Its soft-stiffness loads kick every fast mode by a full thermal amplitude
        # at any Δt (docs/dynamics.md): substeps do not make them smaller.
        return super().failure_hint() + (
            '; with thermal rotations of order 1 per element, time.scheme = "implicit_euler"'
            " at a small time.dt"
        )

    def chain_reference(self, K, C, G, kT) -> float:
        return thermal.chain_gibbs_mean_quadratic_sparse(K, G, kT)

    def lyapunov_covariance(self, K_end, K_mid, C, kT, K_noise=None):
        K = K_end + K_mid
        return thermal.implicit_euler_lyapunov_covariance(
            K, C, kT, self.dt, K_noise=K if K_noise is None else K_noise
        )


@dataclass(frozen=True)
class SplitMidpoint(TimeScheme):
    r"""The split midpoint, Eq. (D11): stiff section forces at the end of the step,
    kinematics and bending at `w_{n+1/2}`, the potential at `w_{n+1/2}`. Exact in law
    for the linearised chain (Eq. (D13): Gibbs at any Δt), but its fast modes ring."""

    name: ClassVar[str] = "midpoint"
    potential_at_midpoint: ClassVar[bool] = True

    def chain_reference(self, K, C, G, kT) -> float:
        return thermal.chain_gibbs_mean_quadratic_sparse(K, G, kT)

    def lyapunov_covariance(self, K_end, K_mid, C, kT, K_noise=None):
        return thermal.split_midpoint_lyapunov_covariance(K_end, K_mid, C, kT, self.dt)


#: Every scheme by its ``time.scheme`` name.
SCHEME_CLASSES = {cls.name: cls for cls in (ImplicitEulerGibbs, SplitMidpoint, ImplicitEuler)}


def time_scheme(name: str, dt: float) -> TimeScheme:
    """The scheme ``name`` (a ``time.scheme`` value) at the step ``dt``."""
    try:
        return SCHEME_CLASSES[name](dt)
    except KeyError:
        raise SceneError(
            "time.scheme", f"must be one of {', '.join(SCHEME_CLASSES)} (got {name!r})"
        ) from None
