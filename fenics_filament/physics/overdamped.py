r"""Time stepping of the overdamped Brownian Reissner beam.

One `OverdampedStepper` per filament system. Its Newton problem (the
residual of docs/dynamics.md Eq. (D1), the tangent and the SNES hooks) comes
from the problem builder, `fenics_filament.fe.problem.overdamped_problem`,
with every parameter a `dolfinx.fem.Constant` (Δt, the drag
coefficients) or a `dolfinx.fem.Function` (the start-of-step state
``w_n``, the nodal thermal load), so that one compiled form and one
PETSc SNES serve every step, substep and system of the same shape. The
stepper owns its thermal noise (`ThermalNoise`:
seed, system index, Δt) and draws each step's increment itself.

A step whose Newton solve fails, or converges to a root that turns a section
by more than half a revolution (`MAX_SECTION_TURN`), is first solved again
with its thermal loads ramped in, then retried on two half steps whose thermal
impulses refine the same Wiener increment by a Brownian bridge
(`fenics_filament.physics.noise.bridge_split`, Eq. (D8)), recursively up to
``max_depth`` levels; then `StepFailure` names the system, step and
residual.
"""

import warnings
from dataclasses import asdict, dataclass

import numpy as np
import ufl
from dolfinx import fem

from fenics_filament.fe.compiled import CompiledBackendWarning, compiled_newton
from fenics_filament.fe.coupling import PotentialCoupling
from fenics_filament.fe.linearisation import assembled
from fenics_filament.fe.newton import NewtonFailure, solve_checked
from fenics_filament.fe.problem import fixed_dofs, free_dofs, overdamped_problem
from fenics_filament.fe.system import FilamentSystem
from fenics_filament.physics import step_noise
from fenics_filament.physics.fixman import FixmanChain
from fenics_filament.physics.noise import ThermalNoise
from fenics_filament.physics.step_failures import NoiseCovarianceRefused, StepFailure  # noqa: F401
from fenics_filament.physics.step_noise import COMPRESSION_SHEAR  # noqa: F401  (its home before)
from fenics_filament.scene import Solver
from fenics_filament.schemes import TimeScheme

#: Thermal-load increments of the continuation retry of a failed solve.
CONTINUATION_STAGES = 4

#: The largest rotation change [rad] of any section in one (sub)step solve that is
#: accepted. Newton, walking in rotation-limited steps, can converge to a far root of
#: the step's equation in which part of the filament has turned by 2π (a loop: +18 %
#: in ⟨ΔL⟩ over 20 000 steps of the main job's filament, seed 1, step 12385: a turn
#: of 5.93 rad; docs/notes/2026-12-frozen-constraint-study.md). The steps of that run
#: turn a section by at most 0.66 rad (12 385 steps, 400 elements, 293 K). A solve
#: that turns one by more than half a revolution is treated as failed.
MAX_SECTION_TURN = np.pi


class TurnedRoot(NewtonFailure):
    """A converged solve whose root turns a section by more than `MAX_SECTION_TURN`."""

    def __init__(self, prefix: str, iterations: int, turn: float):
        self.reason, self.iterations, self.residual = 0, iterations, float("inf")
        RuntimeError.__init__(
            self,
            f"Newton solve {prefix!r} converged after {iterations} iterations to a root "
            f"that turns a section by {turn:.3g} rad (> {MAX_SECTION_TURN:.3g}) in one step: "
            "not the continuation of the start state",
        )


@dataclass
class StepStatistics:
    """Newton statistics of a trajectory (JSON-ready through `to_dict`)."""

    steps: int = 0  # completed time steps
    newton_iterations: int = 0  # over all converged (sub)step solves
    solves: int = 0  # converged (sub)step solves
    failed_solves: int = 0  # Newton failures that were refined (substep retries)
    refined_steps: int = 0  # time steps whose first solve failed (continued or substepped)
    continued_solves: int = 0  # failed solves recovered by ramping the thermal loads
    max_depth: int = 0  # deepest bisection level reached
    max_iterations: int = 0  # most Newton iterations in one solve
    limited_newton_steps: int = 0  # Newton steps shortened by solver.max_rotation_step
    compiled_fallbacks: int = 0  # failed compiled solves solved again by SNES

    def to_dict(self) -> dict:
        d = asdict(self)
        d["iterations_per_step"] = self.newton_iterations / self.steps if self.steps else 0.0
        return d

    @classmethod
    def from_dict(cls, d: dict) -> "StepStatistics":
        return cls(**{k: int(d.get(k, 0)) for k in cls.counters()})

    @classmethod
    def counters(cls) -> tuple[str, ...]:
        """The stored counters (``to_dict`` adds the derived ``iterations_per_step``)."""
        return tuple(sorted(asdict(cls()).keys()))

    def add(self, other: "StepStatistics") -> None:
        """Fold in another trajectory's statistics: counts add, ``max_*`` take the maximum."""
        for name in self.counters():
            mine, theirs = getattr(self, name), getattr(other, name)
            setattr(self, name, max(mine, theirs) if name.startswith("max_") else mine + theirs)


class OverdampedStepper:
    """Time steps of ``system`` (docs/dynamics.md, Eqs. (D1)–(D13)).

    Build it with `fenics_filament.ensemble.tasks.brownian_stepper`, which takes
    every parameter from the run's plan (`fenics_filament.plan.RunPlan`).

    Parameters
    ----------
    system: the filament system; ``system.w`` is the state advanced in place.
    scheme: the time scheme (`fenics_filament.schemes`, ``time_scheme``; its name
        is ``scheme``); it owns the time step ``scheme.dt`` [s], the one Δt of the
        stepper (`step_size`), of its noise and of its linearisation. ``dt`` is
        the length of the (sub)step being solved, data of the problem (a Constant
        set before every solve).
    zeta: (ζ_∥, ζ_⊥, ζ_r) per unit length (``plan.drag``).
    kT: k_B T [pN·µm] (``plan.kT``; 0: no noise).
    params: Newton settings (``plan.newton``).
    coupling: optional potential coupling.
    seed, system_index: the key of the thermal noise (``ensemble.seed`` and
        the system); `set_system` changes the system.
    max_depth: how many times a failed step may be bisected.
    noise_sign: −1 negates every thermal random number (``ensemble.noise_sign``).
    fixman: add the Fixman moments of `fenics_filament.physics.fixman` (Eq. D18),
        evaluated at the start of each step, to the thermal loads (T > 0; a
        measurement of docs/dynamics.md, "The frozen constraints", not a default).
    """

    def __init__(
        self,
        system: FilamentSystem,
        scheme: TimeScheme,
        zeta: tuple[float, float, float],
        kT: float,
        params: Solver,
        coupling: PotentialCoupling | None = None,
        seed: int = 0,
        system_index: int = 0,
        max_depth: int = 6,
        name: str = "overdamped",
        noise_sign: int = 1,
        fixman: bool = False,
    ):
        self.system = system
        self.time_scheme, self.scheme = scheme, scheme.name
        self.max_depth = max_depth
        self.zeta = tuple(zeta)
        self.kT = float(kT)
        self.coupling = coupling
        built = overdamped_problem(
            system, self.zeta, scheme, params, self.kT > 0, coupling=coupling, name=name
        )
        self.problem, self.w_n, self.dt, self.thermal = (
            built.problem,
            built.w_n,
            built.dt,
            built.thermal,
        )
        self._forms = built
        self.backend, self.backend_note, self.compiled = "snes", None, None
        if params.backend == "compiled":
            self._use_compiled(params)
        self.stiffness_noise = built.stiffness_noise

        # Nodal maps (the system's) and trapezoidal node weights w_i = ∫ φ_i ds (Eq. (D3)).
        self.ux, self.uy, self.th = system.node_dofs.T
        q = ufl.TestFunction(system.W)
        weights = fem.assemble_vector(fem.form((q[0] + q[1] + q[2]) * system.dx_nodal)).array
        self.node_weight = weights[self.th].copy()
        # The node weights in dof-block order where the dofs are node blocks (u_x, u_y, θ).
        blocked = np.array_equal(self.th % 3, np.full_like(self.th, 2)) and np.array_equal(
            np.stack([self.ux, self.uy]), np.stack([self.th - 2, self.th - 1])
        )
        self._block_weight = weights[2::3].copy() if blocked else None
        self.size = system.dof_count
        self.compressed_elements, self.banded_noise, self._balance = 0, False, None
        if self.stiffness_noise is not None:
            self.set_reference_tension()
        self.noise = (
            ThermalNoise(seed, system_index, scheme.dt, self.size, noise_sign)
            if self.kT > 0
            else None
        )
        self.statistics = StepStatistics()
        # The Fixman moments (Eq. D18) of the frozen inextensibility constraints, at
        # the start of each step; a measurement, off by default: at Δt ≤ 0.01 s they
        # remove about 40 % of the frozen-constraint bias (docs/dynamics.md).
        self.fixman = None
        if fixman and self.kT > 0:
            fixed = fixed_dofs(system.bcs)
            self.fixman = FixmanChain.from_nodes(
                system.node_coordinates,
                np.isin(self.ux, fixed),
                np.isin(self.uy, fixed),
                self.node_weight,
                self.zeta[:2],
            )

    @property
    def step_size(self) -> float:
        """The time step Δt [s]: the scheme's (``scheme.dt``)."""
        return self.time_scheme.dt

    def _use_compiled(self, params: Solver) -> None:
        """Solve with the compiled backend if it applies and passes its self-check.

        Otherwise `backend_note` says why in one line (also a warning) and
        SNES solves.
        """
        compiled, why = compiled_newton(self.system, self._forms, params, self.coupling)
        if compiled is not None:
            disagreement = compiled.self_check()
            if disagreement is not None:
                compiled, why = None, f"its start-up self-check failed: {disagreement}"
        if compiled is None:
            self.backend_note = f'solver.backend = "compiled" not used ({why}): SNES solves'
            warnings.warn(self.backend_note, CompiledBackendWarning, stacklevel=3)
            return
        self.compiled, self.backend = compiled, "compiled"

    def set_reference_tension(self) -> None:
        """`fenics_filament.physics.step_noise.set_reference_tension`."""
        return step_noise.set_reference_tension(self)

    def _set_up_noise(self) -> None:
        """`fenics_filament.physics.step_noise._set_up_noise`."""
        return step_noise._set_up_noise(self)

    def _set_up_soft_form(self) -> None:
        """`fenics_filament.physics.step_noise._set_up_soft_form`."""
        return step_noise._set_up_soft_form(self)

    def noise_stiffness(self, sparse: bool = False):
        """`fenics_filament.physics.step_noise.noise_stiffness`."""
        return step_noise.noise_stiffness(self, sparse=sparse)

    def set_stiffness_noise(self, step: int, path: tuple[int, ...]) -> None:
        """`fenics_filament.physics.step_noise.set_stiffness_noise`."""
        return step_noise.set_stiffness_noise(self, step, path)

    def _banded_impulse(self, z: np.ndarray, step: int, h: float) -> np.ndarray:
        """`fenics_filament.physics.step_noise._banded_impulse`."""
        return step_noise._banded_impulse(self, z, step, h)

    def _banded_covariance(self, h: float, start: bool = False) -> np.ndarray:
        """`fenics_filament.physics.step_noise._banded_covariance`."""
        return step_noise._banded_covariance(self, h, start=start)

    def _largest_stable_step(self) -> float:
        """`fenics_filament.physics.step_noise._largest_stable_step`."""
        return step_noise._largest_stable_step(self)

    @property
    def system_index(self) -> int:
        return self.noise.system if self.noise is not None else 0

    def set_system(self, index: int) -> None:
        """Draw the noise of system ``index`` from now on (the stepper serves many systems)."""
        if self.noise is not None:
            self.noise.system = int(index)

    # -- thermal load --------------------------------------------------------

    def set_thermal_load(self, dW: np.ndarray, h: float) -> None:
        """`fenics_filament.physics.step_noise.set_thermal_load`."""
        return step_noise.set_thermal_load(self, dW, h)

    # -- stepping ------------------------------------------------------------

    def _solve(self, dW, h, step, path) -> int:
        """One (sub)step from the current state; the state is advanced."""
        self.w_n.x.array[:] = self.system.w.x.array
        self.dt.value = h
        self.set_thermal_load(dW, h)
        self.set_stiffness_noise(step, path)
        iterations = self._newton()
        self._check_root(iterations)
        return iterations

    def _check_root(self, iterations: int) -> None:
        """NewtonFailure unless the solution is finite and turns no section by more than
        `MAX_SECTION_TURN` against the start of the (sub)step (``w_n``)."""
        w = self.system.w.x.array
        prefix = self.problem.solver.getOptionsPrefix()
        if not np.all(np.isfinite(w)):
            raise NewtonFailure(prefix, 0, iterations, np.inf)
        turn = float(np.max(np.abs(w[self.th] - self.w_n.x.array[self.th]), initial=0.0))
        if turn > MAX_SECTION_TURN:
            raise TurnedRoot(prefix, iterations, turn)

    def _newton(self) -> int:
        """One checked Newton solve; its shortened Newton steps are counted, failed or not.

        The compiled backend's if it is in use; a failed compiled solve is solved
        again by SNES from the same start (``statistics.compiled_fallbacks``), so
        what fails is SNES's solve, and the refinement of `_advance` follows.
        """
        limit = self.problem.rotation_limit
        before = limit.count
        try:
            if self.compiled is not None:  # it assembles the step's constant part itself
                start = self.system.w.x.array.copy()
                try:
                    return self.compiled.solve()
                except NewtonFailure:  # SNES solves it again from the same start
                    self.statistics.compiled_fallbacks += 1
                    limit.count = before
                    self.system.w.x.array[:] = start
            if self._forms.step is not None:
                self._forms.step.refresh()  # the step's data are set: its constant part
            return solve_checked(self.problem)
        finally:
            self.statistics.limited_newton_steps += limit.count - before

    def step(self, step: int) -> None:
        """Advance ``system.w`` by time step ``step``, with that step's own Wiener increment.

        A `StepFailure` leaves ``system.w`` at the start of the step.
        """
        dW = self.noise.increment(step) if self.noise is not None else np.zeros(self.size)
        stats = self.statistics
        before = stats.failed_solves
        start = self.system.w.x.array.copy()
        try:
            self._advance(step, dW, self.step_size, (), start)
        except StepFailure:
            self.system.w.x.array[:] = start
            self.system.w.x.scatter_forward()
            raise
        stats.steps += 1
        if stats.failed_solves > before:
            stats.refined_steps += 1

    def _continued(self, start, stages: int) -> int:
        """Solve the current (sub)step again, its thermal loads ramped in ``stages`` increments.

        The loads are data of the step (drawn already); every stage starts from
        the last one's solution and the last stage solves the step's own
        equation, so a success gives the step's solution (Newton's path to it
        is all that changes).
        """
        scale = self._forms.noise_scale
        w = self.system.w
        w.x.array[:] = start
        w.x.scatter_forward()
        iterations = 0
        try:
            for k in range(1, stages + 1):
                scale.value = k / stages
                iterations += self._newton()
                self._check_root(iterations)
        finally:
            scale.value = 1.0
        return iterations

    def _advance(self, step, dW, h, path, start=None) -> None:
        """Solve (sub)step ``path`` of ``step``; ``start``: a copy of the state it starts from."""
        if start is None:
            start = self.system.w.x.array.copy()
        stats = self.statistics
        try:
            iterations = self._solve(dW, h, step, path)
        except NewtonFailure as failure:
            stats.failed_solves += 1
            # First: the same step, its thermal loads ramped in (a homotopy: the
            # same equation at the end, so the same noise and the same result).
            if self.thermal is not None:
                try:
                    iterations = self._continued(start, CONTINUATION_STAGES)
                except NewtonFailure:
                    pass
                else:
                    stats.continued_solves += 1
                    stats.solves += 1
                    stats.newton_iterations += iterations
                    stats.max_iterations = max(stats.max_iterations, iterations)
                    return
            # Then: Brownian-bridge substeps of the same Wiener increment.
            self.system.w.x.array[:] = start
            self.system.w.x.scatter_forward()
            if len(path) >= self.max_depth:
                raise StepFailure(
                    self.system_index, step, len(path), failure, self.time_scheme.failure_hint()
                ) from failure
            stats.max_depth = max(stats.max_depth, len(path) + 1)
            if self.noise is None:  # T = 0: the halves of a zero increment
                first = second = dW
            else:
                first, second = self.noise.split(dW, h, step, path)
            self._advance(step, first, h / 2, (*path, 0))
            self._advance(step, second, h / 2, (*path, 1))
            return
        stats.solves += 1
        stats.newton_iterations += iterations
        stats.max_iterations = max(stats.max_iterations, iterations)

    # -- linearisation (for tests and docs) ----------------------------------

    def linearisation(self, sparse: bool = False):
        r"""Dense (K, C) of the chain linearised about the current state, Eq. (D7).

        ``K`` the Jacobian of elastic − external virtual work (with respect to
        the state, counting both its end-of-step and its midpoint
        dependence), ``C = Δt ∂F_drag/∂w`` the lumped drag matrix, both
        restricted to the free dofs; returns ``(K, C, free)`` with ``free``
        the free dof indices of ``system.w``. ``sparse``: scipy CSR matrices
        instead of dense arrays (large chains).
        """
        K_end, K_mid, C, free = self.linearisation_split(sparse)
        K = K_end + K_mid
        return 0.5 * (K + K.T), C, free

    def linearisation_split(self, sparse: bool = False):
        r"""(K_end, K_mid, C, free): the stiffness taken at the end of the step and at its midpoint.

        The linearised step is `(C + \Delta t K_{end} + \tfrac12\Delta t K_{mid})\,
        y_{n+1} = (C - \tfrac12\Delta t K_{mid})\,y_n + \xi` (Eq. (D12));
        implicit Euler has `K_{mid} = 0`. From the residual's derivatives at
        `w = w_n`, split by the scheme (`TimeScheme.stiffness_split`: the
        midpoint's `K_{mid} = 2\,\partial F/\partial w_n`, `K_{end} = \partial
        F/\partial w - \tfrac12 K_{mid}`); with a potential coupling its Hessian
        joins where the scheme takes the field.
        """
        w = self.system.w
        self.w_n.x.array[:] = w.x.array
        elastic = self._forms.elastic_form
        trial = ufl.TrialFunction(self.system.W)
        d_w = assembled(ufl.derivative(elastic, w, trial), sparse)
        # The drag form carries 1/dt of the (sub)step Constant: C is independent of it.
        C = assembled(ufl.derivative(self._forms.drag_form, w), sparse) * float(self.dt.value)
        hessian = None
        if self.coupling is not None:  # the potential's Hessian, where the step takes it
            self.coupling.update(w.x.array)
            factor = float(self.coupling.jacobian_factor.value)
            hessian = assembled(self.coupling.jacobian(), sparse) / factor
        K_end, K_mid = self.time_scheme.stiffness_split(
            d_w, lambda: assembled(ufl.derivative(elastic, self.w_n, trial), sparse), hessian
        )
        free = free_dofs(self.system)

        def cut(M):
            return M[free][:, free] if sparse else M[np.ix_(free, free)]

        return cut(K_end), cut(K_mid), cut(C), free
