r"""Athermal ensembles: static equilibria of filaments in quenched random potentials.

A scene with a ``[potential]`` and no ``[time]`` section. System ``k`` of
``ensemble.systems`` lives in realisation ``k`` of the potential,
``sample_field(scene.potential, k)``, drawn from
``SeedSequence([potential.seed, k])``. **Seed rule**: the fields depend only on
``potential.seed`` and the system index; ``ensemble.seed`` is the seed of the
thermal noise of Brownian runs and does not enter a static run (it is recorded
in the summary). Temperature does not enter a static equilibrium either: the
result is the T = 0 (athermal, "thermal part absent") shape of SPEC.md.

Each system's filaments are solved together (one mesh, one Newton solve): first
the end loads alone, then the potential ramped in (:class:`CoupledStaticSolver`,
the two stages of :func:`fenics_filament.static.solve_static` with the coupling
attached to the SNES).

Excess length. The summary gives, per filament, SPEC.md's ΔL = −u_x(L0) + u_x(0)
(``excess_length``), which for a Reissner beam includes the axial stretch
(−τL0/EA at tension τ), and the **geometric** excess length
``excess_length_geometric`` = contour length − end-to-end projection on x of the
deformed centreline (the nodal polygon), the ΔL of the inextensible theory
(Eq. contour-length). Ensemble statistics and the theory comparison use the
geometric one; at the paper's parameters the stretch (1.2e-7 µm at τ = 0.006 pN)
is comparable with ΔL itself.

MPI: system k runs on rank ``k % size`` of ``comm`` (each system on
``COMM_SELF``); rank 0 gathers. A system's result does not depend on which rank
solved it nor on what that rank solved before (the state is reset to straight),
so the summary does not depend on the number of ranks.
"""

import time
from dataclasses import replace
from pathlib import Path

from mpi4py import MPI

import numpy as np
import ufl

from fenics_filament.beam import FilamentSystem
from fenics_filament.newton import NewtonFailure, nonlinear_problem, solve_checked
from fenics_filament.potential_coupling import PotentialCoupling, attach_coupling
from fenics_filament.potentials import RandomField, sample_field
from fenics_filament.scene import Scene, Solver
from fenics_filament.static import StaticResult, static_residual
from fenics_filament.theory import ensemble as theory_ensemble
from fenics_filament.theory import strong_tension

#: Filament modes used in the theory's mode sums (f_n for n > 256 do not matter:
#: the response falls like z_n^-2 [f_n²]).
THEORY_MODES = 256


class CoupledStaticSolver:
    """Newton solver for the static equilibrium of ``system`` in a potential.

    Two stages, as in :func:`fenics_filament.static.solve_static`: (1) the end
    loads alone (elastic + end loads, UFL's exact Jacobian) ramped by
    ``system.load_factor``, so that the tension is in the tangent stiffness
    before any transverse load acts; (2) the potential, ramped by
    ``coupling.scale`` from 0 to 1, with the Hessian term in the Jacobian and
    the coupling attached to the SNES (:func:`attach_coupling`).

    Built once per rank and reused for every realisation: the forms are compiled
    once, and stage 1 (the same straight, tensioned state for every realisation)
    is solved once; :meth:`solve` restarts stage 2 from it. ``history`` holds the
    SNES residual norms of the last stage-2 solve, one list per increment.
    """

    def __init__(self, system: FilamentSystem, field: RandomField, params: Solver, name="athermal"):
        self.system = system
        self.params = params
        self.coupling = PotentialCoupling(system, field)
        F = static_residual(system, self.coupling.residual())
        J = ufl.derivative(F, system.w, ufl.TrialFunction(system.W)) + self.coupling.jacobian()
        self.problem = nonlinear_problem(F, system.w, system.bcs, params, name, J=J)
        attach_coupling(self.problem, self.coupling)
        self.history: list[list[float]] = []
        self.problem.solver.setMonitor(self._monitor)
        self._prestate = None
        self.prestate_result = StaticResult()

    def _monitor(self, snes, iteration, norm):
        if iteration == 0:
            self.history.append([])
        self.history[-1].append(float(norm))

    def prestate(self) -> np.ndarray:
        """Stage 1: the equilibrium under the end loads alone (computed once)."""
        if self._prestate is None:
            system = self.system
            system.w.x.array[:] = 0.0
            if system.end_load_work() is not None:
                stage1 = nonlinear_problem(
                    static_residual(system), system.w, system.bcs, self.params, "athermal_ends"
                )
                ramp(stage1, [system.load_factor], system, self.params, self.prestate_result)
            self._prestate = system.w.x.array.copy()
        return self._prestate

    def solve(self, field: RandomField | None = None) -> StaticResult:
        """Equilibrium in ``field`` (default: the current one), from the stage-1 state."""
        start = self.prestate()
        self.system.load_factor.value = 1.0
        self.system.w.x.array[:] = start
        if field is not None:
            self.coupling.set_field(field)
        self.history = []
        result = StaticResult()
        ramp(self.problem, [self.coupling.scale], self.system, self.params, result)
        return result


def ramp(problem, factors, system, params: Solver, result: StaticResult) -> None:
    """Raise the Constants ``factors`` together from 0 to 1 in adaptive increments.

    ``params.load_increments`` steps; a failed increment is undone and halved,
    up to ``params.max_bisections`` times in a row (the loop of
    :mod:`fenics_filament.static`, here for a problem with the coupling attached).
    """
    saved = system.w.x.array.copy()
    reached, step = 0.0, 1.0 / params.load_increments
    failures_in_a_row = 0
    while reached < 1.0:
        target = min(1.0, reached + step)
        for factor in factors:
            factor.value = target
        try:
            result.newton_iterations += solve_checked(problem)
        except NewtonFailure:
            system.w.x.array[:] = saved
            failures_in_a_row += 1
            result.bisections += 1
            if failures_in_a_row > params.max_bisections:
                for factor in factors:
                    factor.value = reached
                raise
            step /= 2
            continue
        failures_in_a_row = 0
        reached = target
        result.increments += 1
        saved[:] = system.w.x.array
        if not np.all(np.isfinite(saved)):
            raise FloatingPointError("static solve produced a non-finite state")


# ----------------------------------------------------------------- results


def filament_nodes(coupling: PotentialCoupling) -> list[np.ndarray]:
    """Node indices of each filament (ordered by y), each sorted along x."""
    f = coupling.system.filament
    ref = coupling.positions(np.zeros_like(coupling.system.w.x.array))
    index = np.rint((ref[:, 1] - f.origin[1]) / f.spacing).astype(int) if f.count > 1 else None
    out = []
    for i in range(f.count):
        nodes = np.flatnonzero(index == i) if index is not None else np.arange(ref.shape[0])
        out.append(nodes[np.argsort(ref[nodes, 0])])
    return out


def centrelines(coupling: PotentialCoupling) -> list[np.ndarray]:
    """Deformed centreline (nodal polygon, (n+1, 2)) of each filament."""
    r = coupling.positions(coupling.system.w.x.array)
    return [r[nodes] for nodes in filament_nodes(coupling)]


def geometric_excess_length(line: np.ndarray) -> float:
    """Contour length minus end-to-end projection on x of a polygon, without cancellation.

    Per segment |d| − d_x = d_y² / (|d| + d_x).
    """
    d = np.diff(line, axis=0)
    length = np.hypot(d[:, 0], d[:, 1])
    return float(np.sum(d[:, 1] ** 2 / (length + d[:, 0])))


def convention(params, line_y: float) -> str:
    """``edge`` (sine box edge, Eq. force-variance), ``bulk`` (sine interior), ``periodic``."""
    if params.boundary == "periodic":
        return "periodic"
    y0, ly = params.origin[1], params.box[1]
    return "edge" if np.isclose(line_y, y0) or np.isclose(line_y, y0 + ly) else "bulk"


def filament_lines(scene: Scene) -> list[float]:
    f = scene.filament
    return [f.origin[1] + i * f.spacing for i in range(f.count)]


def tension(scene: Scene) -> float | None:
    """The end tension τ: the x force on a right roller (None for other supports)."""
    right = scene.supports.right
    return right.force[0] if right.type == "roller" else None


def theory_summary(scene: Scene) -> dict:
    """Exact mean ΔL of the sampled ensemble per filament line, beside the paper's limits."""
    f, p = scene.filament, scene.potential
    tau = tension(scene)
    kappa = f.bending_stiffness
    out = {
        "bending_stiffness": kappa,
        "tension": tau,
        "modes": THEORY_MODES,
        "method": "theory.ensemble.mean_excess_length: exact finite-mode sum for the "
        "sampled ensemble (box, cut-off), linear response, thermal part absent",
    }
    if tau is None or tau < 0:
        out["note"] = "theory needs a right roller with tension τ >= 0"
        return out
    lines = []
    for y in filament_lines(scene):
        lines.append(
            {
                "line_y": y,
                "convention": convention(p, y),
                "mean_excess_length": theory_ensemble.mean_excess_length(
                    p, f.length, kappa, tau, THEORY_MODES, line_y=y, x_start=f.origin[0]
                ),
            }
        )
    out["lines"] = lines
    out["mean_excess_length"] = float(np.mean([line["mean_excess_length"] for line in lines]))
    if p.kind == "force_controlled":
        V0, xi, L0 = p.amplitude, p.correlation_length, f.length
        paper = {"convention": "edge (sine box edge, continuum Ly → ∞, no cut-off)"}
        paper["exact_sum_continuum"] = strong_tension.excess_length_strong_tension(
            L0, kappa, tau, V0, xi, convention="box-edge"
        )
        if tau > 0:
            paper["equation"] = "Delta-L-large-tension"
            paper["limit"] = strong_tension.excess_length_large_tension(L0, tau, V0, xi)
        else:
            paper["equation"] = "Delta-L-large-bending"
            paper["limit"] = strong_tension.excess_length_large_bending(L0, kappa, V0, xi)
        out["paper"] = paper
    return out


def statistics(values) -> dict:
    values = np.asarray(values, dtype=float)
    n = values.size
    std = float(np.std(values, ddof=1)) if n > 1 else float("nan")
    return {
        "count": n,
        "mean": float(np.mean(values)),
        "std": std,
        "standard_error": std / np.sqrt(n) if n > 1 else float("nan"),
    }


def system_result(k: int, solver: CoupledStaticSolver, scene: Scene, stats, wall) -> dict:
    from fenics_filament.run import filament_results  # run.py imports us lazily

    system, coupling = solver.system, solver.coupling
    filaments = filament_results(system)
    tau = tension(scene)
    lines = filament_lines(scene)
    for fil, line, y in zip(filaments, centrelines(coupling), lines, strict=True):
        fil["line_y"] = y
        fil["excess_length_geometric"] = geometric_excess_length(line)
        if tau is not None and tau >= 0:
            fn = theory_ensemble.force_modes(
                coupling.field, scene.filament.length, THEORY_MODES, y, scene.filament.origin[0]
            )
            fil["excess_length_linear_response"] = theory_ensemble.linear_response_excess_length(
                fn**2, scene.filament.length, scene.filament.bending_stiffness, tau
            )
    return {
        "system": k,
        "realisation": k,
        "filaments": filaments,
        "solver": stats.to_dict(),
        "residual_history": solver.history,
        "wall_time": wall,
        "rank": MPI.COMM_WORLD.rank,
    }


def run_athermal(scene: Scene, out: Path, comm=MPI.COMM_WORLD) -> dict | None:
    """Static equilibria of ``scene.ensemble.systems`` systems; the summary on rank 0."""
    start = time.perf_counter()
    out = Path(out)
    n_systems = scene.ensemble.systems
    mine = range(comm.rank, n_systems, comm.size)
    results = []
    solver = None
    for k in mine:
        t0 = time.perf_counter()
        field = sample_field(scene.potential, k)
        if solver is None:
            system = FilamentSystem(scene.filament, scene.supports)
            solver = CoupledStaticSolver(system, field, scene.solver)
        stats = solver.solve(field)
        results.append(system_result(k, solver, scene, stats, time.perf_counter() - t0))
        if k == 0 and scene.output.xdmf:
            from fenics_filament.potential_output import write_field_outputs

            write_field_outputs(solver.coupling, out)
    gathered = comm.gather(results, root=0)
    if comm.rank != 0:
        return None
    systems = sorted((r for part in gathered for r in part), key=lambda r: r["system"])
    geometric = [f["excess_length_geometric"] for s in systems for f in s["filaments"]]
    end = [f["excess_length"] for s in systems for f in s["filaments"]]
    summary = {
        "mode": "athermal",
        "note": "static equilibrium in each realisation (T = 0): environment.temperature "
        "is not used; fields from SeedSequence([potential.seed, system]); "
        "ensemble.seed (thermal noise) is not used",
        "potential_seed": scene.potential.seed,
        "ensemble_seed_unused": scene.ensemble.seed,
        "excess_length_definition": {
            "excess_length": "-u_x(L0) + u_x(0) (SPEC.md), includes axial stretch",
            "excess_length_geometric": "contour length - end-to-end x projection "
            "(inextensible theory's ΔL); used for the statistics",
        },
        "ensemble": statistics(geometric),
        "ensemble_end_displacement": statistics(end),
        "theory": theory_summary(scene),
        "solver": {
            "newton_iterations": int(sum(s["solver"]["newton_iterations"] for s in systems)),
            "increments": int(sum(s["solver"]["increments"] for s in systems)),
            "bisections": int(sum(s["solver"]["bisections"] for s in systems)),
            "max_newton_iterations_per_system": int(
                max(s["solver"]["newton_iterations"] for s in systems)
            ),
        },
        "prestate_solver": solver.prestate_result.to_dict() if solver else None,
        "systems": systems,
        "wall_time": time.perf_counter() - start,
    }
    t = summary["theory"].get("mean_excess_length")
    if t is not None and n_systems > 1:
        e = summary["ensemble"]
        summary["ensemble"]["deviation_from_theory_in_se"] = (e["mean"] - t) / e["standard_error"]
    return summary


def scene_with(scene: Scene, **sections) -> Scene:
    """A copy of ``scene`` with some sections replaced (helper for demos and tests)."""
    return replace(scene, **sections)
