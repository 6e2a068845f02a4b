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
from pathlib import Path

from mpi4py import MPI

import numpy as np

from fenics_filament.beam import FilamentSystem
from fenics_filament.newton import NewtonFailure
from fenics_filament.output import gather_systems, write_json
from fenics_filament.potential_coupling import PotentialCoupling, attach_coupling
from fenics_filament.potentials import RandomField, sample_field
from fenics_filament.scene import Scene, Solver
from fenics_filament.static import StaticResult, StaticSolver
from fenics_filament.theory import ensemble as theory_ensemble
from fenics_filament.theory import strong_tension

#: Filament modes used in the theory's mode sums (f_n for n > 256 do not matter:
#: the response falls like z_n^-2 [f_n²]).
THEORY_MODES = 256


class CoupledStaticSolver:
    """Newton solver for the static equilibrium of ``system`` in a potential.

    A :class:`fenics_filament.static.StaticSolver` with the potential as its
    extra term: (1) the end loads alone, so that the tension is in the
    tangent before any transverse load acts (solved once: the same straight,
    tensioned state for every realisation); (2) the potential, ramped by
    ``coupling.scale`` from 0 to 1, with the Hessian term in the Jacobian and
    the coupling attached to the SNES (:func:`attach_coupling`).

    Built once per rank and reused for every realisation (the forms compile
    once). ``history`` holds the SNES residual norms of the last solve, one
    list per increment.
    """

    def __init__(self, system: FilamentSystem, field: RandomField, params: Solver, name="athermal"):
        self.system = system
        self.coupling = PotentialCoupling(system, field)
        self.history: list[list[float]] = []

        def configure(problem):
            attach_coupling(problem, self.coupling)
            problem.solver.setMonitor(self._monitor)

        self.static = StaticSolver(
            system,
            params,
            extra=self.coupling.residual(),
            extra_jacobian=self.coupling.jacobian(),
            extra_scale=self.coupling.scale,
            configure=configure,
            name=name,
        )
        system.w.x.array[:] = 0.0

    @property
    def prestate_result(self) -> StaticResult:
        return self.static.prestate_result

    def _monitor(self, snes, iteration, norm):
        if iteration == 0:
            self.history.append([])
        self.history[-1].append(float(norm))

    def solve(self, field: RandomField | None = None) -> StaticResult:
        """Equilibrium in ``field`` (default: the current one), from the stage-1 state."""
        if field is not None:
            self.coupling.set_field(field)
        self.history = []
        return self.static.solve()


# ----------------------------------------------------------------- results


def convention(params, line_y: float) -> str:
    """``edge`` (sine box edge, Eq. force-variance), ``bulk`` (sine interior), ``periodic``."""
    if params.boundary == "periodic":
        return "periodic"
    y0, ly = params.origin[1], params.box[1]
    return "edge" if np.isclose(line_y, y0) or np.isclose(line_y, y0 + ly) else "bulk"


def filament_lines(scene: Scene) -> list[float]:
    return [scene.filament.line_y(i) for i in range(scene.filament.count)]


def theory_summary(scene: Scene) -> dict:
    """Exact mean ΔL of the sampled ensemble per filament line, beside the paper's limits."""
    f, p = scene.filament, scene.potential
    tau = scene.end_tension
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


def statistics(values_by_system) -> dict:
    """Mean, spread and standard error of per-filament values, grouped by system.

    Filaments of one system share a realisation of the potential, so they
    are not independent samples of the disorder: the standard error is that
    of the per-system means (``systems`` samples); ``std`` is the spread of
    all filaments.
    """
    values = np.asarray(values_by_system, dtype=float)  # (systems, filaments)
    n_systems = values.shape[0]
    system_means = values.mean(axis=1)
    nan = float("nan")
    return {
        "count": int(values.size),
        "systems": int(n_systems),
        "mean": float(values.mean()),
        "std": float(np.std(values, ddof=1)) if values.size > 1 else nan,
        "standard_error": float(np.std(system_means, ddof=1) / np.sqrt(n_systems))
        if n_systems > 1
        else nan,
    }


def system_result(k: int, solver: CoupledStaticSolver, scene: Scene, stats, wall) -> dict:
    from fenics_filament.run import filament_results  # run.py imports us lazily

    system, coupling = solver.system, solver.coupling
    filaments = filament_results(system)
    tau = scene.end_tension
    lines = filament_lines(scene)
    for fil, y in zip(filaments, lines, strict=True):
        fil["line_y"] = y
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
    failure = ""
    try:
        for k in mine:
            t0 = time.perf_counter()
            field = sample_field(scene.potential, k)
            if solver is None:
                system = FilamentSystem(scene.filament, scene.supports)
                solver = CoupledStaticSolver(system, field, scene.solver)
            try:
                stats = solver.solve(field)
            except NewtonFailure as exc:
                raise RuntimeError(f"system {k} (realisation {k}): {exc}") from exc
            results.append(system_result(k, solver, scene, stats, time.perf_counter() - t0))
            if k == 0 and scene.output.xdmf:
                from fenics_filament.potential_output import write_field_outputs

                write_field_outputs(solver.coupling, out)
    except (Exception, KeyboardInterrupt) as exc:  # every rank reaches the collectives below
        failure = f"rank {comm.rank}: {exc}"
    failures = [f for f in comm.allgather(failure) if f]
    systems = gather_systems(comm, results)
    if failures:
        # Keep what is done: the finished systems go to incomplete.json.
        if comm.rank == 0:
            write_json(out / "incomplete.json", {"messages": failures, "finished_systems": systems})
        comm.barrier()
        raise SystemExit(
            f"fenics-filament: athermal ensemble stopped ({'; '.join(failures)}); "
            f"finished systems kept in {out}/incomplete.json"
        )
    if comm.rank != 0:
        return None
    (out / "incomplete.json").unlink(missing_ok=True)
    geometric = [[f["excess_length_geometric"] for f in s["filaments"]] for s in systems]
    end = [[f["excess_length"] for f in s["filaments"]] for s in systems]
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
