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
import scipy.linalg
import ufl
from dolfinx import fem

from fenics_filament.fe.compiled import CompiledBackendWarning, compiled_newton
from fenics_filament.fe.coupling import PotentialCoupling
from fenics_filament.fe.linearisation import QuasiStaticBalance, assembled
from fenics_filament.fe.newton import NewtonFailure, solve_checked
from fenics_filament.fe.problem import fixed_dofs, free_dofs, overdamped_problem
from fenics_filament.fe.system import FilamentSystem
from fenics_filament.forms import overdamped as forms_overdamped
from fenics_filament.io.scene import Drag, Environment, Solver, drag_coefficients
from fenics_filament.physics.fixman import FixmanChain, fixman_moments
from fenics_filament.physics.noise import ThermalNoise
from fenics_filament.units import thermal_energy

#: The shear stiffness a compressed element's K_soft borrows, in units of its |N_e|
#: (Eq. (D19)): it keeps the element's negative string stiffness off its zig-zag.
COMPRESSION_SHEAR = 2.0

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


class StepFailure(RuntimeError):
    """A time step that no substep refinement could make converge."""

    def __init__(self, system: int, step: int, depth: int, cause: NewtonFailure, scheme=""):
        self.system, self.step, self.depth, self.residual = system, step, depth, cause.residual
        hint = "lower time.dt, or raise solver.max_substep_depth or solver.max_iterations"
        if scheme == "implicit_euler_gibbs":
            # Its soft-stiffness loads kick every fast mode by a full thermal amplitude
            # at any Δt (docs/dynamics.md): substeps do not make them smaller.
            hint += (
                '; with thermal rotations of order 1 per element, time.scheme = "implicit_euler"'
                " at a small time.dt"
            )
        super().__init__(
            f"system {system}, step {step}: Newton failed even on substeps of 1/2^{depth} "
            f"of the step; last residual norm {cause.residual:.3e} ({hint})"
        )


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


class NoiseCovarianceRefused(StepFailure):
    """A step whose noise covariance 2kTΔt(C + ½ΔtK_soft) is not positive (Eq. (D19))."""

    def __init__(self, system: int, step: int, dt: float, stable: float):
        self.system, self.step, self.depth, self.residual = system, step, 0, float("nan")
        self.largest_step = stable
        RuntimeError.__init__(
            self,
            f"system {system}, step {step}: the thermal impulse covariance "
            f"2kT dt (C + dt K_soft/2) of implicit_euler_gibbs is not positive at "
            f"dt = {dt:g} s (compressed elements or a concave potential make K_soft "
            f"negative); lower time.dt below {stable:.3g} s",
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

    Parameters
    ----------
    system: the filament system; ``system.w`` is the state advanced in place.
    environment, drag: temperature, viscosity and drag coefficients (scene sections).
    dt: the time step [s].
    params: Newton settings.
    coupling: optional potential coupling.
    seed, system_index: the key of the thermal noise (``ensemble.seed`` and
        the system); `set_system` changes the system.
    max_depth: how many times a failed step may be bisected.
    noise_sign: −1 negates every thermal random number (``ensemble.noise_sign``).
    fixman: add the Fixman moments of `fenics_filament.physics.fixman` (Eq. D18),
        evaluated at the start of each step, to the thermal loads (T > 0; a
        measurement of docs/dynamics.md, "The frozen constraints", not a default).
    scheme: ``"implicit_euler_gibbs"`` (Eq. (D14)), ``"midpoint"`` (the split midpoint,
        Eq. (D11)) or ``"implicit_euler"`` (Eq. (D1)).
    """

    def __init__(
        self,
        system: FilamentSystem,
        environment: Environment,
        drag: Drag,
        dt: float,
        params: Solver,
        coupling: PotentialCoupling | None = None,
        seed: int = 0,
        system_index: int = 0,
        max_depth: int = 6,
        scheme: str = "implicit_euler_gibbs",
        name: str = "overdamped",
        noise_sign: int = 1,
        fixman: bool = False,
    ):
        self.system = system
        self.scheme = scheme
        self.max_depth = max_depth
        self.step_size = dt
        self.zeta = drag_coefficients(drag, environment, system.filament)
        self.kT = thermal_energy(environment.temperature)
        self.coupling = coupling
        built = overdamped_problem(
            system, self.zeta, dt, params, self.kT > 0, coupling=coupling, scheme=scheme, name=name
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
            ThermalNoise(seed, system_index, dt, self.size, noise_sign) if self.kT > 0 else None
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
        r"""`K_{soft}` of the soft-stiffness loads about the current state, Eq. (D19).

        Bending, the string stiffness of the axial force `N_e` of every element
        and, in a potential, the transverse curvature `k_{\perp,i} = \mathbf t_2
        \cdot\nabla\nabla V\,\mathbf t_2` at the nodes. `N_e` is the
        quasi-static axial force of the current shape
        (`fenics_filament.fe.linearisation.QuasiStaticBalance`) where the
        supports make the balance determinate (a free right end; pinned–roller),
        else `EA\,\Gamma_1` of the current state — never the axial force of a
        time step's solution. A run calls this at its start (the static equilibrium
        of the end loads: `N_e = \tau` pinned–roller); in a potential
        `set_stiffness_noise` calls it again at the start of every (sub)step,
        since the potential's forces move with the shape.

        Without a potential and with every `N_e \ge 0` the loads are drawn per
        element (Eq. (D14)); otherwise (`banded_noise`) the step's whole
        thermal impulse is drawn from a banded Cholesky factor of
        `2k_BT\,h\,(C + \tfrac12 h K_{soft})`, in which a compressed element's
        `K_{soft}` also carries the shear stiffness ``COMPRESSION_SHEAR`` ×
        `|N_e|`. `compressed_elements` counts the elements with
        `N_e < 0`.
        """
        if self._balance is None:
            self._set_up_noise()
        system = self.system
        w = system.w.x.array
        grad = None
        if self.coupling is not None:
            scale = float(self.coupling.scale.value)
            _, grad, hess = self.coupling.field.evaluate(system.nodal_positions(w))
            grad, hess = scale * grad, scale * hess
            theta = w[self.th]
            t2 = np.stack([-np.sin(theta), np.cos(theta)], axis=1)
            curvature = np.einsum("ni,nij,nj->n", t2, hess, t2)
            self.transverse_curvature.x.array[:] = curvature[self._curvature_nodes]
        if self._balance.determinate:
            tension = self._balance.axial_force(w, grad)
        else:
            system.mip_base.x.array[:] = w
            system.mip_step.x.array[:] = 0.0
            system.update_section_forces()
            tension = system.section_forces.x.array.reshape(-1, 2)[:, 0].copy()
        if self._start_tension is None:  # what a run without the potential would sample
            own = self._balance.axial_force(w) if self._balance.determinate else tension
            self._start_tension = np.maximum(own, 0.0)
            self._start_scale = np.sqrt(self.kT * self._start_tension / self._element_length)
        self.compressed_elements = int(np.sum(tension < 0))
        self.reference_tension.x.array[:] = tension
        self._shear_weight.x.array[:] = COMPRESSION_SHEAR * np.maximum(-tension, 0.0)
        self.banded_noise = self.coupling is not None or self.compressed_elements > 0
        self._transverse_scale = np.sqrt(self.kT * np.maximum(tension, 0.0) / self._element_length)
        if self._soft_form is None or self._soft_banded != self.banded_noise:
            self._set_up_soft_form()

    def _set_up_noise(self) -> None:
        """The fixed pieces of the soft-stiffness noise: spaces, the balance (once)."""
        system = self.system
        moment, _ = self.stiffness_noise
        S = moment.function_space
        cell = ufl.TestFunction(S)
        h = fem.assemble_vector(fem.form(cell * ufl.dx(domain=system.mesh))).array
        self._element_length = h
        self._moment_scale = np.sqrt(self.kT * system.filament.bending_stiffness / h)
        self._balance = QuasiStaticBalance(system, S, self.node_weight)
        self.reference_tension = fem.Function(S, name="reference_tension")
        self._start_tension = None
        self._shear_weight = fem.Function(S, name="compression_shear")
        self.transverse_curvature, self._soft_form = None, None
        if self.coupling is not None:
            P1 = fem.functionspace(system.mesh, ("Lagrange", 1))
            self.transverse_curvature = fem.Function(P1, name="transverse_curvature")
            self._curvature_nodes = system.nodes_of(P1)

    def _set_up_soft_form(self) -> None:
        """K_soft's compiled form for `banded_noise` and, if banded, its band slots."""
        system = self.system
        self._soft_banded = self.banded_noise
        v, eta = system.test_functions()
        trial = ufl.TrialFunction(system.W)
        dv, deta = ufl.as_vector((trial[0], trial[1])), trial[2]
        _, theta_n = system.split(self.w_n)
        soft = forms_overdamped.soft_stiffness(
            v, eta, dv, deta, theta_n, system.t0, system.EI, self.reference_tension,
            system.dx_reduced,
        )  # fmt: skip
        if self.banded_noise:
            soft = soft + forms_overdamped.shear_soft_stiffness(
                v, eta, dv, deta, theta_n, system.t0, self._shear_weight, system.dx_reduced
            )
        if self.coupling is not None:
            soft = soft + forms_overdamped.transverse_curvature_stiffness(
                v, dv, theta_n, self.transverse_curvature, system.dx_nodal
            )
        self._soft_form = fem.form(soft)
        if not self.banded_noise:
            return
        self._start_load_form = fem.form(
            forms_overdamped.stiffness_noise_work(
                *self.stiffness_noise, theta_n, v, eta, system.t0, system.dx_reduced
            )
        )
        # Free dofs node by node along each filament: K_soft and C are banded there.
        free = set(free_dofs(system).tolist())
        order = np.concatenate([system.node_dofs[n].ravel() for n in self._balance.filaments])
        self._band_dofs = np.array([d for d in order if d in free], dtype=np.int64)
        self._band_index = np.full(self.size, -1, dtype=np.int64)
        self._band_index[self._band_dofs] = np.arange(len(self._band_dofs))
        self._dof_weight = np.zeros(self.size)
        for k in range(3):
            self._dof_weight[system.node_dofs[:, k]] = self.node_weight
        # K_soft is assembled in place; each stored entry's slot in the lower band.
        self._soft_matrix = fem.create_matrix(self._soft_form)
        A = self._soft_matrix
        rb, cb = A.block_size
        block_rows = np.repeat(np.arange(len(A.indptr) - 1), np.diff(A.indptr))
        a, b = np.divmod(np.arange(rb * cb), cb)
        rows = self._band_index[(block_rows[:, None] * rb + a).ravel()]
        cols = self._band_index[(np.asarray(A.indices)[:, None] * cb + b).ravel()]
        keep = (rows >= 0) & (cols >= 0) & (rows >= cols)
        m = len(self._band_dofs)
        self._bandwidth = max(int(np.max(rows[keep] - cols[keep])), 1)
        self._band_source = np.flatnonzero(keep)
        self._band_slot = (rows[keep] - cols[keep]) * m + cols[keep]
        # The slots of the lumped drag's node blocks (u_x u_x, u_y u_y, u_y u_x, θ θ).
        self._drag_slots = []
        for p, q in (
            (self.ux, self.ux),
            (self.uy, self.uy),
            (self.uy, self.ux),
            (self.th, self.th),
        ):
            i, j = self._band_index[p], self._band_index[q]
            both = (i >= 0) & (j >= 0)
            slot = np.abs(i - j)[both] * m + np.minimum(i, j)[both]
            self._drag_slots.append((both, slot))

    def noise_stiffness(self, sparse: bool = False):
        r"""`K_{soft}` on the free dofs: the soft-stiffness loads have covariance
        `k_BT\,K_{soft}` (Eq. (D19); for tests and the linear analysis), about
        the state of the last `set_reference_tension`."""
        self.w_n.x.array[:] = self.system.w.x.array
        free = free_dofs(self.system)
        M = fem.assemble_matrix(self._soft_form)  # a new matrix: the caller may keep it
        if sparse:
            return M.to_scipy().tocsr()[free][:, free]
        return M.to_dense()[np.ix_(free, free)]

    def set_stiffness_noise(self, step: int, path: tuple[int, ...]) -> None:
        """Draw the soft-stiffness loads of (sub)step ``path`` of ``step`` (Eqs. (D14), (D19)).

        Per element; or, with `banded_noise`, the whole thermal impulse of the
        (sub)step, FDT part included, of covariance ``2 kT h (C + h K_soft / 2)``: the
        impulse that the per-element loads with the start state's tension and the
        FDT loads of `set_thermal_load` would give, recoloured by banded
        Cholesky factors (`_banded_impulse`), so that it is drawn from the same
        random numbers (common random numbers with a run without the potential; the
        Brownian bridge of a refined step). It replaces the nodal thermal load of
        `set_thermal_load`: call it after that, at the start of the step.
        """
        if self.stiffness_noise is None:
            return
        moment, transverse = self.stiffness_noise
        if self.coupling is not None:
            self.set_reference_tension()
        n = moment.x.array.size
        z = self.noise.stiffness_normals(step, path, 2 * n)
        if not self.banded_noise:
            moment.x.array[:] = self._moment_scale * z[:n]
            transverse.x.array[:] = self._transverse_scale * z[n:]
            return
        h = float(self.dt.value)
        f = self.thermal.x.array
        fixman = None
        if self.fixman is not None:  # set_thermal_load added it: not part of the impulse
            theta = self.w_n.x.array[self.th]
            fixman = fixman_moments(self.fixman, theta, self.kT) / self.node_weight
            f[self.th] -= fixman
        impulse = self._banded_impulse(z, step, h)
        moment.x.array[:] = 0.0
        transverse.x.array[:] = 0.0
        f[:] = 0.0
        f[self._band_dofs] = impulse / (h * self._dof_weight[self._band_dofs])
        if fixman is not None:
            f[self.th] += fixman
        self.thermal.x.scatter_forward()

    def _banded_impulse(self, z: np.ndarray, step: int, h: float) -> np.ndarray:
        r"""The (sub)step's impulse of covariance `2k_BT\,h\,A`,
        `A = C + \tfrac12 hK_{soft}`, on the free dofs (band order), Eq. (D19).

        From the impulse `b_0 = h(W f_{th} + F(z))` of the FDT loads (the nodal
        thermal load, ``W`` the node weights) and of the per-element loads of the
        normals ``z`` with the start state's tension, of covariance
        `2k_BT\,h\,A_0 = 2k_BT\,h\,L_0L_0^T`: `L\,L_0^{-1} b_0`, with
        `A = LL^T`. `NoiseCovarianceRefused` where `A` is not
        positive definite.
        """
        try:
            factor = scipy.linalg.cholesky_banded(self._banded_covariance(h), lower=True)
        except np.linalg.LinAlgError:
            raise NoiseCovarianceRefused(
                self.system_index, step, h, self._largest_stable_step()
            ) from None
        n = z.size // 2
        moment, transverse = self.stiffness_noise
        moment.x.array[:] = self._moment_scale * z[:n]
        transverse.x.array[:] = self._start_scale * z[n:]
        load = fem.assemble_vector(self._start_load_form).array
        b0 = (h * (self._dof_weight * self.thermal.x.array + load))[self._band_dofs]
        start = scipy.linalg.cholesky_banded(self._banded_covariance(h, start=True), lower=True)
        white = scipy.linalg.solve_banded((start.shape[0] - 1, 0), start, b0)
        y = factor[0] * white
        for k in range(1, factor.shape[0]):
            y[k:] += factor[k, :-k] * white[:-k]
        return y

    def _banded_covariance(self, h: float, start: bool = False) -> np.ndarray:
        """``C + h K_soft / 2`` on the free dofs in lower banded storage (band order).

        ``start``: K_soft of the per-element loads with the start state's tension
        (bending and string stiffness only), whose impulse `_banded_impulse`
        recolours.
        """
        self.w_n.x.array[:] = self.system.w.x.array
        A = self._soft_matrix
        A.data[:] = 0.0
        if start:
            coefficients = [self.reference_tension, self._shear_weight]
            if self.transverse_curvature is not None:
                coefficients.append(self.transverse_curvature)
            saved = [c.x.array.copy() for c in coefficients]
            for c in coefficients[1:]:
                c.x.array[:] = 0.0
            self.reference_tension.x.array[:] = self._start_tension
            fem.assemble_matrix(A, self._soft_form)
            for c, values in zip(coefficients, saved, strict=True):
                c.x.array[:] = values
        else:
            fem.assemble_matrix(A, self._soft_form)
        ab = np.zeros((self._bandwidth + 1, len(self._band_dofs)))
        flat = ab.reshape(-1)
        flat[self._band_slot] = 0.5 * h * A.data[self._band_source]
        # The lumped drag C (Eq. (D3)) of the start of the step, node by node.
        theta = self.w_n.x.array[self.th]
        c, s = np.cos(theta), np.sin(theta)
        zp, zn, zr = self.zeta
        w = self.node_weight
        values = (
            w * (zp * c * c + zn * s * s),
            w * (zp * s * s + zn * c * c),
            w * (zp - zn) * c * s,
            w * zr,
        )
        for (both, slot), value in zip(self._drag_slots, values, strict=True):
            flat[slot] += np.broadcast_to(value, both.shape)[both]
        return ab

    def _largest_stable_step(self) -> float:
        """2/|λ_min| of K_soft φ = λ C φ: the largest h with C + h K_soft / 2 positive."""
        K = self.noise_stiffness()
        ab = self._banded_covariance(0.0)
        m = ab.shape[1]
        C = np.zeros((m, m))
        for k in range(ab.shape[0]):
            idx = np.arange(m - k)
            C[idx + k, idx] = C[idx, idx + k] = ab[k, : m - k]
        band = self._band_index[free_dofs(self.system)]
        Kb = np.zeros((m, m))
        Kb[np.ix_(band, band)] = K
        lowest = float(scipy.linalg.eigh(Kb, C, eigvals_only=True, subset_by_index=[0, 0])[0])
        return 2.0 / abs(lowest) if lowest < 0 else np.inf

    @property
    def system_index(self) -> int:
        return self.noise.system if self.noise is not None else 0

    def set_system(self, index: int) -> None:
        """Draw the noise of system ``index`` from now on (the stepper serves many systems)."""
        if self.noise is not None:
            self.noise.system = int(index)

    # -- thermal load --------------------------------------------------------

    def set_thermal_load(self, dW: np.ndarray, h: float) -> None:
        r"""Nodal thermal load for the Wiener increment ``dW`` over a (sub)step ``h``, Eq. (D5).

        `\mathbf f_i = C_i^{1/2}\,\Delta W_i\,\sqrt{2k_BT/w_i}\,/\,h`, with the
        nodal drag `C_i` of Eq. (D2) at the start-of-step rotation
        `\theta_{n,i}`, so that the nodal impulse `h\,w_i\,\mathbf f_i`
        has covariance `2k_BT\,h\,w_i C_i` (Eq. (D6)).
        """
        if self.thermal is None:
            return
        f = self.thermal.x.array
        if self._block_weight is not None:  # node blocks (u_x, u_y, θ): strided views
            theta, (ax, ay, ar) = self.w_n.x.array[2::3], dW.reshape(-1, 3).T
            fx, fy, fr = f.reshape(-1, 3).T
            weight = self._block_weight
        else:
            theta, ax, ay, ar = self.w_n.x.array[self.th], dW[self.ux], dW[self.uy], dW[self.th]
            fx, fy, fr = np.empty_like(ax), np.empty_like(ax), np.empty_like(ax)
            weight = self.node_weight
        c, s = np.cos(theta), np.sin(theta)
        along = c * ax + s * ay  # t·a
        sp, sq = np.sqrt(self.zeta[0]), np.sqrt(self.zeta[1])
        scale = np.sqrt(2.0 * self.kT / weight) / h
        fx[:] = scale * (sp * c * along + sq * (ax - c * along))
        fy[:] = scale * (sp * s * along + sq * (ay - s * along))
        fr[:] = scale * np.sqrt(self.zeta[2]) * ar
        if self._block_weight is None:
            f[self.ux], f[self.uy], f[self.th] = fx, fy, fr
        if self.fixman is not None:  # nodal moment m_k, as the load density m_k / w_k
            theta = self.w_n.x.array[self.th]
            f[self.th] += fixman_moments(self.fixman, theta, self.kT) / self.node_weight
        self.thermal.x.scatter_forward()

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
                    self.system_index, step, len(path), failure, self.scheme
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
        implicit Euler has `K_{mid} = 0`. From the residual's
        derivatives at `w = w_n`: `K_{mid} = 2\,\partial F/\partial w_n`,
        `K_{end} = \partial F/\partial w - \tfrac12 K_{mid}`. With a potential
        coupling its Hessian joins `K_{end}` (`K_{mid}` for the midpoint,
        which takes the field at `w_{n+1/2}`).
        """
        w = self.system.w
        self.w_n.x.array[:] = w.x.array
        elastic = self._forms.elastic_form
        trial = ufl.TrialFunction(self.system.W)
        d_w = assembled(ufl.derivative(elastic, w, trial), sparse)
        if self.scheme == "midpoint":
            K_mid = 2.0 * assembled(ufl.derivative(elastic, self.w_n, trial), sparse)
        else:
            K_mid = 0.0 * d_w
        K_end = d_w - 0.5 * K_mid
        C = assembled(ufl.derivative(self._forms.drag_form, w), sparse) * float(self.dt.value)
        if self.coupling is not None:  # the potential's Hessian, where the step takes it
            self.coupling.update(w.x.array)
            factor = float(self.coupling.jacobian_factor.value)
            hessian = assembled(self.coupling.jacobian(), sparse) / factor
            if self.scheme == "midpoint":
                K_mid = K_mid + hessian
            else:
                K_end = K_end + hessian
        free = free_dofs(self.system)

        def cut(M):
            return M[free][:, free] if sparse else M[np.ix_(free, free)]

        return cut(K_end), cut(K_mid), cut(C), free
