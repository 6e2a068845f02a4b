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

A new scheme is one class here (listed in `SCHEME_CLASSES`, which is the
vocabulary of ``time.scheme``), its exact reference, and one Lyapunov test
(tests/test_schemes.py). The module imports no dolfinx: a scene is resolved
(`fenics_filament.plan`) before dolfinx is loaded; the form methods take the
`FilamentSystem` and the UFL objects they combine.
"""

from dataclasses import dataclass
from typing import ClassVar

import ufl

from fenics_filament.errors import SceneError
from fenics_filament.forms import overdamped
from fenics_filament.theory import thermal


def beam_tangent(system, tangent: str):
    """Newton tangent of the beam's internal virtual work: ``"mip"`` or ``"consistent"``.

    The MIP tangent (independent section forces, forms/reissner.py) or UFL's
    consistent derivative; the static problem's and the end-of-step schemes'.
    """
    if tangent == "mip":
        return system.elastic_jacobian()
    return ufl.derivative(system.elastic_residual(), system.w, ufl.TrialFunction(system.W))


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
    #: What the linearised chain cannot show of the scheme on the nonlinear beam, in
    #: words (a thermal reference's ``known_bias``), or None.
    known_bias: ClassVar[str | None] = None

    def failure_hint(self) -> str:
        """The advice of a `StepFailure` of this scheme."""
        return "lower time.dt, or raise solver.max_substep_depth or solver.max_iterations"

    # -- the residual and its tangent (UFL; ``state`` = (u, θ, u_n, θ_n, v, η)) --

    def internal_work(self, system, state):
        r"""`\delta\Pi_{int}` of the step: at the end of the step, `w_{n+1}` (Eq. (D1))."""
        return system.elastic_residual()

    def internal_tangent(self, system, state, internal, tangent: str):
        """The Newton tangent of `internal_work` (``solver.tangent``: "mip" or "consistent")."""
        return beam_tangent(system, tangent)

    def stiffness_noise_work(self, system, state, moment, transverse):
        """The virtual work of the soft-stiffness loads (DG0 ``moment``, ``transverse``),
        for a scheme with ``stiffness_noise_loads``."""
        raise NotImplementedError(f"{self.name} has no soft-stiffness loads")

    # -- the linearised step (Eq. (D12)) ------------------------------------

    def stiffness_split(self, d_w, d_w_n, hessian=None):
        r"""(K_end, K_mid) of the linearised step from `\partial F/\partial w` (``d_w``),
        a callable that assembles `\partial F/\partial w_n` (``d_w_n``) and the
        potential's Hessian (or None), all on every dof.

        The step is `(C + \Delta t K_{end} + \tfrac12\Delta t K_{mid})\,y_{n+1} =
        (C - \tfrac12\Delta t K_{mid})\,y_n + \xi`: here everything at the end
        of the step, `K_{mid} = 0`, the Hessian in `K_{end}`.
        """
        K_mid = 0.0 * d_w
        K_end = d_w - 0.5 * K_mid
        if hessian is not None:
            K_end = K_end + hessian
        return K_end, K_mid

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
    #: Measured per band of sine modes (docs/dynamics.md, "Where it is not exact");
    #: printed beside the deviation so that it is not read as a failed run.
    known_bias: ClassVar[str | None] = (
        "implicit_euler_gibbs on the nonlinear beam samples <dL> high by a frozen-mode metric "
        "effect (the modes a step freezes or answers statically act as constraints on the "
        "modes it resolves): at 400 elements and dt = 0.01 s, against the exact law, sine "
        "modes n = 8-20 +2.9 %, n = 21-60 +1.2 %, n > 60 none; +1.3 % in all (the main job: "
        "about +4 stderr_thermal); within about 0.5 % at dt >= 0.1 s, about +2.3 % at "
        "dt = 0.001 s (docs/dynamics.md, 'Where it is not exact')"
    )

    def failure_hint(self) -> str:
        # Its soft-stiffness loads kick every fast mode by a full thermal amplitude
        # at any Δt (docs/dynamics.md): substeps do not make them smaller.
        return super().failure_hint() + (
            '; with thermal rotations of order 1 per element, time.scheme = "implicit_euler"'
            " at a small time.dt"
        )

    def stiffness_noise_work(self, system, state, moment, transverse):
        # The transverse force follows the end-of-step tangent t2(θ): with the
        # start-of-step t2(θ_n) the stationary ⟨ΔL⟩ falls ~1 % short at Δt ≥ 1 s
        # (docs/dynamics.md, "Where it is not exact"); its tangent term joins J.
        _, theta, _, _, v, eta = state
        return overdamped.stiffness_noise_work(
            moment, transverse, theta, v, eta, system.t0, system.dx_reduced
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

    def internal_work(self, system, state):
        u, theta, u_n, theta_n, v, eta = state
        return overdamped.split_midpoint_internal_work(
            u, theta, u_n, theta_n, v, eta, system.t0, system.EA, system.GAs, system.EI,
            system.dx_reduced,
        )  # fmt: skip

    def internal_tangent(self, system, state, internal, tangent: str):
        if tangent != "mip":
            return ufl.derivative(internal, system.w, ufl.TrialFunction(system.W))
        u, theta, u_n, theta_n, v, eta = state
        return overdamped.split_midpoint_jacobian_mip(
            u, theta, u_n, theta_n, v, eta, system.w, ufl.TrialFunction(system.W), system.t0,
            system.EA, system.GAs, system.EI, system.section_forces, system.dx_reduced,
        )  # fmt: skip

    def stiffness_split(self, d_w, d_w_n, hessian=None):
        r"""`K_{mid} = 2\,\partial F/\partial w_n` (the stiffness taken at `w_{n+1/2}`,
        the potential's Hessian with it), `K_{end} = \partial F/\partial w - \tfrac12 K_{mid}`."""
        K_mid = 2.0 * d_w_n()
        K_end = d_w - 0.5 * K_mid
        if hessian is not None:
            K_mid = K_mid + hessian
        return K_end, K_mid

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
