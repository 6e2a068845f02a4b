"""Throughput of the Brownian stepper: cost per filament-step against a LAPACK floor.

    OPENBLAS_NUM_THREADS=1 .venv/bin/python benchmarks/bench_throughput.py [--quick]

The paper's filament (L0 = 20 µm, 293 K, pinned–roller, τ = 1 pN, Δt = 0.01 s),
default scheme (implicit_euler_gibbs) and MIP tangent, solver rtol = 1e-6, from
the static equilibrium of the end loads (as ``fenics-filament run`` starts).
Measured, all in one run so the ratios hold on a shared machine:

- the **floor**: LAPACK banded LU (dgbtrf + dgbtrs) of one Newton system of one
  filament, 3·(elements + 1) unknowns, half-bandwidth 5 (the natural interleaved
  (u_x, u_y, θ) ordering), minimum over repeats;
- the **marginal time per step**: (T(n2) − T(n1)) / (n2 − n1) for two runs of n1
  and n2 steps from the same warmed-up state (the same steps, the same noise),
  the minimum of each T over repeats; per filament-step, filament-steps/s and the
  ratio to the floor; Newton iterations per step;
- a **breakdown** of one step on a throw-away stepper of the same configuration
  whose SNES callbacks (residual, Jacobian, update hook) and Python hooks (noise
  draw, thermal loads, potential refresh) are wrapped with timers, and whose
  factorisation (PETSc event PCSetUp: ordering + numeric LU) and triangular
  solves (event MatSolve) are read from the PETSc log;
- scaling of the time per step with the elements (1 filament) and with the
  filaments per system (40 elements), log–log slopes;
- the 2-rank MPI speed-up of ``fenics-filament run`` on a small ensemble;
- peak memory (``resource.getrusage``) against the number of steps.

Prints Markdown; writes docs/throughput.md and docs/figures/throughput.png
(``--quick``: docs/figures/throughput_quick.png and no docs/throughput.md unless
``--doc`` is given). ``--quick`` takes about 2 minutes, the full run about 10–15.
"""

import argparse
import dataclasses
import json
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import dolfinx_solver  # noqa: F401  (MPI before dolfinx)
from petsc4py import PETSc

import numpy as np
from scipy.linalg import lapack

from fenics_filament.analysis.statistics import mean_and_error
from fenics_filament.ensemble.tasks import brownian_stepper
from fenics_filament.physics.trajectory import Trajectory
from fenics_filament.plan import brownian_solver
from fenics_filament.potentials import brownian_evaluation
from fenics_filament.scene import scene_from_mapping

ROOT = Path(__file__).resolve().parents[1]
DT = 0.01
L0 = 20.0
SPACING = 10.0

#: The potentials: none, the paper's force-controlled set (demos/scenes/
#: force_controlled_tension.toml: V0 = 1/256² pN, ξ = 1 µm, 40 × 160 modes) and the
#: paper's exponential one (V0 = 0.175 pN, ξ = 1.6 µm, 43 × 72 = 3096 modes), with the
#: default evaluation (``auto``: what ``fenics-filament run`` resolves it to, recorded
#: per row), the exponential one also with the exact ``direct`` series, in a sine box
#: covering the filaments (see `box`).
POTENTIALS = {
    "none": None,
    "force_controlled": {
        "kind": "force_controlled",
        "amplitude": 1.52587890625e-05,
        "correlation_length": 1.0,
        "modes": [40, 160],
    },
    "exponential": {
        "kind": "exponential",
        "amplitude": 0.175,
        "correlation_length": 1.6,
        "modes": [43, 72],
    },
    "exponential_direct": {
        "kind": "exponential",
        "amplitude": 0.175,
        "correlation_length": 1.6,
        "modes": [43, 72],
        "evaluation": "direct",
    },
}


def box(count: int) -> dict:
    """A sine box 2 µm beyond the filament ends and 5 µm beyond the outer filaments."""
    return {"origin": [-2.0, -5.0], "box": [L0 + 4.0, count * SPACING]}


def scene_for(
    elements: int, count: int, potential: str = "none", steps: int = 100, systems=1, backend="snes"
):
    """The benchmark scene; ``backend`` the Newton backend (``snes``: the instrumented sections
    wrap SNES callbacks; `backends` compares both)."""
    table = {
        "filament": {"length": L0, "elements": elements, "count": count, "spacing": SPACING},
        "supports": {"left": {"type": "pinned"}, "right": {"type": "roller", "force": [1.0, 0.0]}},
        "environment": {"temperature": 293.0},
        "time": {"dt": DT, "steps": steps},
        "solver": {"rtol": 1e-6, "backend": backend},
        "ensemble": {"systems": systems, "seed": 1},
    }
    if POTENTIALS[potential] is not None:
        table["potential"] = {**POTENTIALS[potential], **box(count), "seed": 7}
    return scene_from_mapping(table)


def build(
    elements: int, count: int, potential: str = "none", solver=None, ordering=None, backend="snes"
):
    """(stepper, start state) as the Brownian task builds them (static start, realisation 0).

    The Newton settings are the run's (``plan.brownian_solver``: the thermal step
    test) unless ``solver`` (a `Solver`) is given; the potential's ``auto``
    evaluation is resolved as the run resolves it (``stepper.evaluation``).
    ``ordering``: the LU ordering instead of the default (``natural``), e.g. ``nd``.
    """
    scene = scene_for(elements, count, potential, backend=backend)
    resolved = None if scene.potential is None else brownian_evaluation(scene.potential)
    stepper = brownian_stepper(scene, resolved, solver=solver)
    start = stepper.system.w.x.array.copy()
    stepper.evaluation = None if resolved is None else resolved.evaluation
    if ordering is not None:
        stepper.problem.solver.getKSP().getPC().setFactorOrdering(ordering)
    return stepper, start


def set_state(stepper, state) -> None:
    w = stepper.system.w
    w.x.array[:] = state
    w.x.scatter_forward()


#: The clock of the floor and the marginal step times: wall time, or the process's CPU time
#: for ``--backends`` (other jobs on a shared machine inflate it far less).
CLOCK = time.perf_counter

# -- the floor -----------------------------------------------------------------


def banded_floor(elements: int, repeats: int = 200) -> float:
    """Seconds of one LAPACK banded LU factor + solve, 3·(elements+1) unknowns, kl = ku = 5."""
    n, k = 3 * (elements + 1), 5
    rng = np.random.default_rng(0)
    ab = rng.uniform(-1.0, 1.0, (3 * k + 1, n))  # dgbtrf storage: kl + ku + 1 bands
    ab[:k] = 0.0  # + kl rows of fill-in workspace on top
    ab[2 * k] = 4.0 * k + rng.uniform(0.0, 1.0, n)  # the diagonal (row kl + ku), dominant
    b = rng.standard_normal(n)
    best = np.inf
    inner = max(1, 20000 // n)
    for _ in range(max(5, repeats // inner)):
        t0 = CLOCK()
        for _ in range(inner):
            lu, piv, info = lapack.dgbtrf(ab, k, k)
            x, info2 = lapack.dgbtrs(lu, k, k, b, piv)
        best = min(best, (CLOCK() - t0) / inner)
    assert info == 0 and info2 == 0
    return best


# -- marginal time per step ------------------------------------------------------


def timed_run(stepper, warm_state, first, n):
    set_state(stepper, warm_state)
    its0 = stepper.statistics.newton_iterations
    failed0 = stepper.statistics.failed_solves
    t0 = CLOCK()
    for k in range(first, first + n):
        stepper.step(k)
    wall = CLOCK() - t0
    return (
        wall,
        stepper.statistics.newton_iterations - its0,
        stepper.statistics.failed_solves - failed0,
    )


def marginal(stepper, start, target: float, repeats: int, warm: int = 20, n_max: int = 250):
    """Marginal seconds per step and Newton its/step after ``warm`` steps.

    n2 is chosen so that one run of n2 steps takes about ``target`` seconds
    (25 ≤ n2 ≤ n_max), n1 = n2 / 5.
    """
    set_state(stepper, start)
    t0 = CLOCK()
    for k in range(warm):
        stepper.step(k)
    pilot = (CLOCK() - t0) / warm
    warm_state = stepper.system.w.x.array.copy()
    n2 = int(np.clip(target / pilot, 25, n_max))
    n1 = max(5, n2 // 5)
    best = {n1: np.inf, n2: np.inf}
    its = failed = 0
    for _ in range(repeats):
        for n in (n1, n2):
            wall, it, fl = timed_run(stepper, warm_state, warm, n)
            best[n] = min(best[n], wall)
            if n == n2:
                its, failed = it, fl
    per_step = (best[n2] - best[n1]) / (n2 - n1)
    return {
        "s_per_step": per_step,
        "its_per_step": its / n2,
        "n1": n1,
        "n2": n2,
        "failed": failed,
        "pilot": pilot,
    }


# -- what the Newton step test and the LU ordering cost -------------------------------

#: (label, Solver changes) of the tolerance comparison; the first is the reference.
TOLERANCES = (
    ("tight: rtol 1e-10, no step test", {"rtol": 1e-10, "xtol_thermal": 0.0}),
    ("rtol 1e-6 (the previous main job)", {"xtol_thermal": 0.0}),
    ("rtol 1e-6 + xtol_thermal 0.01 (default)", {}),
    ("rtol 1e-6 + xtol_thermal 0.03", {"xtol_thermal": 0.03}),
    ("rtol 1e-6 + xtol_thermal 0.1", {"xtol_thermal": 0.1}),
)


def newton_tolerance_error(elements: int, count: int, steps: int) -> list[dict]:
    """Paired runs (same start, same noise) under each of `TOLERANCES`.

    Per setting: Newton its/step, wall per step, the effective ``xtol``, and the
    error against the tight reference: mean of ΔL − ΔL_tight over all filament-steps
    (the bias the setting puts into ⟨ΔL⟩), in units of the reference's own standard
    error of ⟨ΔL⟩ (block averaging per filament, combined), and max |ΔL − ΔL_tight|
    over the trajectory in units of std ΔL.
    """
    scene = scene_for(elements, count)
    rows, reference = [], None
    for label, changes in TOLERANCES:
        changed = dataclasses.replace(scene, solver=dataclasses.replace(scene.solver, **changes))
        params = brownian_solver(changed)
        stepper, start = build(elements, count, solver=params)
        set_state(stepper, start)
        series = np.empty((steps, count))
        t0 = time.perf_counter()
        for k in range(steps):
            stepper.step(k)
            series[k] = stepper.system.excess_length()
        wall = time.perf_counter() - t0
        row = {
            "label": label,
            "count": count,
            "steps": steps,
            "xtol": params.xtol,
            "its_per_step": stepper.statistics.newton_iterations / steps,
            "s_per_step": wall / steps,
        }
        if reference is None:
            reference = series
            errors = [mean_and_error(series[:, i])["stderr"] for i in range(count)]
            row["stderr_mean"] = float(np.sqrt(np.sum(np.square(errors)))) / count
            row["std"] = float(series.std())
            row["mean"] = float(series.mean())
        diff = series - reference
        row["bias"] = float(diff.mean())
        row["bias_in_stderr"] = row["bias"] / rows[0]["stderr_mean"] if rows else 0.0
        row["max_in_std"] = float(np.abs(diff).max() / (rows[0]["std"] if rows else row["std"]))
        rows.append(row)
        print(f"  tolerance {label}: {row['its_per_step']:.2f} its", file=sys.stderr, flush=True)
        del stepper
    return rows


def lu_ordering(configs, target, repeats) -> list[dict]:
    """Fill-in and marginal time per step of the natural (default) and PETSc's nd LU ordering."""
    rows = []
    for elements, count in configs:
        for ordering in ("natural", "nd"):
            stepper, start = build(elements, count, ordering=ordering)
            m = marginal(stepper, start, target, repeats)
            A = stepper.problem.solver.getJacobian()[0]
            factor = stepper.problem.solver.getKSP().getPC().getFactorMatrix()
            rows.append(
                {
                    "elements": elements,
                    "count": count,
                    "ordering": ordering,
                    "matrix_nonzeros": int(A.getInfo()["nz_used"]),
                    "factor_nonzeros": int(factor.getInfo()["nz_used"]),
                    **m,
                }
            )
            del stepper
    return rows


# -- breakdown ---------------------------------------------------------------------

PIECES = (
    "noise draw",
    "thermal loads",
    "residual assembly",
    "Jacobian assembly",
    "factorisation",
    "triangular solve",
    "SNES hook (MIP)",
    "field evaluation",
    "Python/other",
)

_EVENTS = ("PCSetUp", "MatSolve", "KSPSolve", "SNESSolve", "SNESFunctionEval", "SNESJacobianEval")


def _events():
    return {name: PETSc.Log.Event(name).getPerfInfo() for name in _EVENTS}


def instrument(stepper):
    """Wrap the SNES callbacks and the stepper's hooks with timers; return the accumulator."""
    acc = {p: 0.0 for p in PIECES}
    acc.update({"calls_F": 0, "calls_J": 0, "calls_U": 0, "evaluations": 0})
    where = {"inside": None}
    clock = time.perf_counter
    snes = stepper.problem.solver

    b, (function, f_args, f_kwargs) = snes.getFunction()

    def residual(snes_, x, b_, *a, **kw):
        where["inside"] = "F"
        t0 = clock()
        function(snes_, x, b_, *a, **kw)
        acc["residual assembly"] += clock() - t0
        acc["calls_F"] += 1
        where["inside"] = None

    snes.setFunction(residual, b, args=f_args, kargs=f_kwargs)

    A, P, (jacobian, j_args, j_kwargs) = snes.getJacobian()

    def jac(snes_, x, A_, P_, *a, **kw):
        where["inside"] = "J"
        t0 = clock()
        jacobian(snes_, x, A_, P_, *a, **kw)
        acc["Jacobian assembly"] += clock() - t0
        acc["calls_J"] += 1
        where["inside"] = None

    snes.setJacobian(jac, A, P, args=j_args, kargs=j_kwargs)

    update, u_args, u_kwargs = snes.getUpdate()

    def upd(snes_, iteration, *a, **kw):
        t0 = clock()
        update(snes_, iteration, *a, **kw)
        acc["SNES hook (MIP)"] += clock() - t0
        acc["calls_U"] += 1

    snes.setUpdate(upd, args=u_args, kargs=u_kwargs)

    coupling = stepper.coupling
    if coupling is not None:
        refresh = coupling.update

        def timed_refresh(x):
            before = coupling.evaluations
            t0 = clock()
            refresh(x)
            dt = clock() - t0
            acc["field evaluation"] += dt
            acc["evaluations"] += coupling.evaluations - before
            # the refresh runs inside the residual/Jacobian callbacks: not assembly
            if where["inside"] == "F":
                acc["residual assembly"] -= dt
            elif where["inside"] == "J":
                acc["Jacobian assembly"] -= dt

        coupling.update = timed_refresh

    noise = stepper.noise
    draw = noise.increment

    def timed_draw(step):
        t0 = clock()
        out = draw(step)
        acc["noise draw"] += clock() - t0
        return out

    noise.increment = timed_draw
    for name in ("set_thermal_load", "set_stiffness_noise"):
        method = getattr(stepper, name)

        def timed(*a, _method=method):
            t0 = clock()
            _method(*a)
            acc["thermal loads"] += clock() - t0

        setattr(stepper, name, timed)
    return acc


def breakdown(elements, count, potential, steps, warm=20, blocks=2):
    """Per-step seconds of each piece on an instrumented throw-away stepper.

    ``blocks`` runs of the same ``steps`` steps from the same warmed-up state;
    the one with the least total wall time is kept (a shared machine).
    """
    stepper, start = build(elements, count, potential)
    set_state(stepper, start)
    for k in range(warm):
        stepper.step(k)
    warm_state = stepper.system.w.x.array.copy()
    acc = instrument(stepper)
    best = None
    for _ in range(blocks):
        set_state(stepper, warm_state)
        for key in acc:
            acc[key] = 0.0 if isinstance(acc[key], float) else 0
        its0 = stepper.statistics.newton_iterations
        e0 = _events()
        t0 = time.perf_counter()
        for k in range(warm, warm + steps):
            stepper.step(k)
        total = time.perf_counter() - t0
        e1 = _events()
        if best is not None and total >= best["total"] * steps:
            continue
        its = (stepper.statistics.newton_iterations - its0) / steps
        ev = {k: e1[k]["time"] - e0[k]["time"] for k in _EVENTS}
        counts = {k: e1[k]["count"] - e0[k]["count"] for k in _EVENTS}
        out = {p: acc[p] / steps for p in PIECES if p != "Python/other"}
        out["factorisation"] = ev["PCSetUp"] / steps
        out["triangular solve"] = ev["MatSolve"] / steps
        out["Python/other"] = total / steps - sum(out.values())
        best = {
            "pieces": out,
            "total": total / steps,
            "its": its,
            "residuals_per_step": acc["calls_F"] / steps,
            "jacobians_per_step": acc["calls_J"] / steps,
            "updates_per_step": acc["calls_U"] / steps,
            "evaluations_per_step": acc["evaluations"] / steps,
            "factorisations_per_step": counts["PCSetUp"] / steps,
            "ksp_solve_event": ev["KSPSolve"] / steps,
            "snes_function_event": ev["SNESFunctionEval"] / steps,
            "snes_jacobian_event": ev["SNESJacobianEval"] / steps,
        }
    return best


def stack_floor(elements: int, count: int, repeats: int = 5, calls: int = 200) -> dict:
    """Seconds per call of the C++ work one Newton iteration cannot avoid on this stack.

    On a warmed-up stepper: the residual and the Jacobian assembled by dolfinx's C++
    assembler with their constants and coefficients packed once (``kernels``), the
    packing itself (``packing``: it must be redone whenever the iterate changes),
    and the linear solve as SNES runs it (the KSP: numeric LU of the BAIJ matrix,
    two triangular solves and a refinement residual). Minimum over ``repeats`` of
    the mean over ``calls``. No Python callback, hook or convergence test: a lower
    bound of the cost of one iteration as long as the forms are UFL assembled by
    dolfinx and the solve is PETSc's.
    """
    from dolfinx import cpp as _cpp

    stepper, start = build(elements, count)
    set_state(stepper, start)
    for k in range(20):
        stepper.step(k)
    problem = stepper.problem
    F, J = problem.F._cpp_object, problem.J._cpp_object
    bcs = [bc._cpp_object for bc in stepper.system.bcs]
    space = problem.J.function_spaces[0]
    snes = problem.solver
    A = snes.getJacobian()[0]
    b, x = A.createVecRight(), A.createVecRight()
    array = np.zeros(stepper.system.dof_count)
    packed_F = (_cpp.fem.pack_constants(F), _cpp.fem.pack_coefficients(F))
    packed_J = (_cpp.fem.pack_constants(J), _cpp.fem.pack_coefficients(J))
    flush = PETSc.Mat.AssemblyType.FLUSH
    ksp = snes.getKSP()

    def residual():
        array[:] = 0.0
        _cpp.fem.assemble_vector(array, F, *packed_F)

    def jacobian():
        A.zeroEntries()
        _cpp.fem.petsc.assemble_matrix(A, J, *packed_J, bcs)
        A.assemblyBegin(flush)
        A.assemblyEnd(flush)
        _cpp.fem.petsc.insert_diagonal(A, space, bcs, 1.0)
        A.assemble()

    def packing():
        _cpp.fem.pack_coefficients(F)
        _cpp.fem.pack_coefficients(J)

    jacobian()
    b.setRandom()

    def solve():
        A.assemble()  # a new matrix state: the KSP refactors, as after each Jacobian
        ksp.solve(b, x)

    def best(f):
        times = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            for _ in range(calls):
                f()
            times.append((time.perf_counter() - t0) / calls)
        return min(times)

    out = {
        "elements": elements,
        "count": count,
        "residual": best(residual),
        "jacobian": best(jacobian),
        "packing": best(packing),
        "linear_solve": best(solve),
    }
    out["its_per_step"] = stepper.statistics.newton_iterations / max(stepper.statistics.steps, 1)
    del stepper
    return out


def fixed_costs(rows):
    """Per piece: (fixed, per element) seconds per Newton iteration; 1 filament, V = 0."""
    rows = [r for r in rows if r["potential"] == "none" and r["count"] == 1]
    N = [r["elements"] for r in rows]
    out = {}
    for piece in PIECES:
        if piece == "field evaluation":
            continue
        y = [max(r["pieces"][piece] / r["its"], 1e-9) for r in rows]
        out[piece] = affine(N, y)
    y = [r["total"] / r["its"] for r in rows]
    out["total"] = affine(N, y)
    return out


# -- MPI and memory (subprocesses) ----------------------------------------------------


def mpi_speedup(steps: int, systems: int, elements: int, repeats: int):
    """Wall seconds of ``fenics-filament run`` under mpirun -n 1 and -n 2."""
    mpirun = ROOT / ".venv" / "bin" / "mpirun"
    cli = ROOT / ".venv" / "bin" / "fenics-filament"
    tmp = Path(tempfile.mkdtemp(prefix="ff_throughput_"))
    scene = tmp / "scene.toml"
    scene.write_text(
        f"""[filament]
length = {L0}
elements = {elements}
count = 1
[supports]
left = {{ type = "pinned" }}
right = {{ type = "roller", force = [1.0, 0.0] }}
[time]
dt = {DT}
steps = {steps}
[solver]
rtol = 1e-6
[ensemble]
systems = {systems}
seed = 1
[output]
xdmf = false
"""
    )
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"}
    walls = {1: [], 2: []}
    inner = {1: [], 2: []}
    try:
        for _ in range(repeats):
            for n in (1, 2):
                out = tmp / f"run{n}"
                cmd = [str(mpirun), "-n", str(n), str(cli), "run", str(scene), "--out", str(out)]
                cmd += ["--overwrite", "--no-progress"]
                t0 = time.perf_counter()
                subprocess.run(cmd, check=True, env=env, capture_output=True)
                walls[n].append(time.perf_counter() - t0)
                inner[n].append(json.loads((out / "summary.json").read_text())["wall_time"])
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return {
        "wall": {n: min(v) for n, v in walls.items()},
        "run": {n: min(v) for n, v in inner.items()},
        "steps": steps,
        "systems": systems,
        "elements": elements,
    }


def _rss_kib() -> int:
    """Current resident set size (VmRSS) in KiB (Linux)."""
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1])
    return -1


def memory_child(steps: int, elements: int) -> None:
    """(In a fresh process) peak RSS after building and after a trajectory of ``steps``."""
    stepper, start = build(elements, 1, "none")
    before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    rss_before = _rss_kib()
    trajectory = Trajectory(stepper, 0, steps, start)
    trajectory.advance(steps)
    after = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    rss_after = _rss_kib()
    series = np.array(trajectory.series)
    print(
        json.dumps(
            {
                "steps": steps,
                "built_kib": before,
                "peak_kib": after,
                "rss_before_kib": rss_before,
                "rss_after_kib": rss_after,
                "series_bytes": steps * (sys.getsizeof(trajectory.series[0]) + 8),
                "series_array_bytes": series.nbytes,
            }
        )
    )


def memory(step_counts, elements: int):
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1"}
    rows = []
    for steps in step_counts:
        cmd = [sys.executable, __file__, "--memory-child", str(steps), "--elements", str(elements)]
        t0 = time.perf_counter()
        res = subprocess.run(cmd, check=True, env=env, capture_output=True, text=True)
        row = json.loads(res.stdout.strip().splitlines()[-1])
        row["wall"] = time.perf_counter() - t0
        rows.append(row)
    return rows


# -- report ------------------------------------------------------------------------------


def slope(x, y, tail: int | None = None):
    x, y = np.log(np.asarray(x, float)), np.log(np.asarray(y, float))
    if tail:
        x, y = x[-tail:], y[-tail:]
    return float(np.polyfit(x, y, 1)[0])


def affine(x, y):
    """(a, b) of y ≈ a + b x, least squares relative to y."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    w = 1.0 / y
    M = np.column_stack([np.ones_like(x), x]) * w[:, None]
    a, b = np.linalg.lstsq(M, y * w, rcond=None)[0]
    return float(a), float(b)


def figure(results, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 2, figsize=(11, 8.5))
    ax = axes[0, 0]
    el = results["scaling_elements"]
    N = [r["elements"] for r in el]
    ax.loglog(N, [1e3 * r["s_per_step"] for r in el], "o-", label="time per step")
    ax.loglog(
        N,
        [1e3 * r["s_per_step"] / r["its_per_step"] for r in el],
        "s--",
        label="per Newton iteration",
    )
    ax.loglog(N, [1e3 * r["floor"] for r in el], "^:", label="LAPACK banded LU floor")
    ax.set_xlabel("elements (1 filament)")
    ax.set_ylabel("ms")
    ax.set_title(f"slope {results['slopes']['elements_tail']:.2f} (last 3 points)")
    ax.legend()
    ax.grid(True, which="both", alpha=0.3)

    ax = axes[0, 1]
    fl = results["scaling_filaments"]
    c = [r["count"] for r in fl]
    ax.loglog(c, [1e3 * r["s_per_step"] for r in fl], "o-", label="time per step")
    ax.loglog(c, [1e3 * r["s_per_step"] / r["count"] for r in fl], "s--", label="per filament-step")
    ax.set_xlabel("filaments per system (40 elements)")
    ax.set_ylabel("ms")
    ax.set_title(f"slope {results['slopes']['filaments_tail']:.2f} (last 3 points)")
    ax.legend()
    ax.grid(True, which="both", alpha=0.3)

    ax = axes[1, 0]
    rows = results["breakdown"]
    labels = [f"{r['potential'][:5]}\n{r['elements']}×{r['count']}" for r in rows]
    bottom = np.zeros(len(rows))
    for piece in PIECES:
        vals = np.array([100 * r["pieces"][piece] / r["total"] for r in rows])
        ax.bar(labels, vals, bottom=bottom, label=piece)
        bottom += vals
    for i, r in enumerate(rows):
        ax.text(i, 101, f"{1e3 * r['total']:.1f}", ha="center", fontsize=6)
    ax.set_ylim(0, 112)
    ax.set_ylabel("% of one step (ms per step on top)")
    ax.set_title("one step, split")
    ax.tick_params(axis="x", labelsize=7)
    ax.legend(fontsize=6, ncol=3, loc="lower center")

    ax = axes[1, 1]
    mem = results["memory"]
    s = [m["steps"] for m in mem]
    ax.semilogx(s, [m["peak_kib"] / 1024 for m in mem], "o-", label="peak RSS after run")
    ax.semilogx(s, [m["built_kib"] / 1024 for m in mem], "s--", label="peak RSS before stepping")
    ax.semilogx(s, [m["rss_after_kib"] / 1024 for m in mem], "^-", label="current RSS after run")
    ax.semilogx(
        s, [m["rss_before_kib"] / 1024 for m in mem], "v:", label="current RSS before stepping"
    )
    ax.set_xlabel("steps (40 elements, 1 filament)")
    ax.set_ylabel("MiB")
    ax.set_title("peak memory")
    ax.legend()
    ax.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def markdown(results, command: str) -> str:
    L = []
    add = L.append
    add(f"Command: `{command}` ({results['wall']:.0f} s, {results['date']}).\n")
    add("### Floor: LAPACK banded LU of one Newton system of one filament\n")
    add("| elements | unknowns | dgbtrf + dgbtrs [µs] |")
    add("|---:|---:|---:|")
    for n, f in sorted(results["floors"].items(), key=lambda kv: int(kv[0])):
        add(f"| {n} | {3 * (int(n) + 1)} | {1e6 * f:.1f} |")
    add("")
    add("### Throughput (marginal cost, after 20 warm-up steps)\n")
    add(
        "| potential | evaluation | elements | filaments | Newton its/step | ms/step "
        "| ms/filament-step | filament-steps/s | ÷ floor | ÷ (its × floor) | n1, n2 |"
    )
    add("|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---|")
    for r in results["configs"]:
        per = r["s_per_step"] / r["count"]
        add(
            f"| {r['potential']} | {r.get('evaluation', 'direct')} | {r['elements']} "
            f"| {r['count']} | {r['its_per_step']:.2f} "
            f"| {1e3 * r['s_per_step']:.2f} | {1e3 * per:.3f} | {1 / per:.0f} "
            f"| {per / r['floor']:.0f} | {per / (r['floor'] * r['its_per_step']):.0f} "
            f"| {r['n1']}, {r['n2']} |"
        )
    add("")
    if "stack_floor" in results:
        L.extend(stack_floor_table(results))
    add("### The Newton step test: iterations saved and the error they cost\n")
    tol = results["tolerance"]
    ref = tol[0]
    add(
        "Paired runs from the same static start with the same noise (400 elements × "
        f"{ref['count']} filaments, {ref['steps']} steps, τ = 1 pN, Δt = 0.01 s); "
        "bias = mean of ΔL − ΔL_tight over every filament-step, "
        f"in units of the tight run's own standard error of ⟨ΔL⟩ "
        f"({ref['stderr_mean']:.2e} µm; ⟨ΔL⟩ = {ref['mean']:.5f} µm); the effective "
        "xtol = max(solver.xtol, solver.xtol_thermal × rms thermal tangent turn per step).\n"
    )
    add(
        "| Newton settings | xtol | its/step | ms/step | bias [µm] | bias / SE "
        "| max \\|dΔL\\| / σ(ΔL) |"
    )
    add("|---|---:|---:|---:|---:|---:|---:|")
    for r in tol:
        add(
            f"| {r['label']} | {r['xtol']:.1e} | {r['its_per_step']:.2f} "
            f"| {1e3 * r['s_per_step']:.2f} | {r['bias']:.1e} | {r['bias_in_stderr']:.1e} "
            f"| {r['max_in_std']:.1e} |"
        )
    add("")
    add("### LU ordering: fill-in and time per step\n")
    add(
        "| elements | filaments | ordering | nonzeros of J | of its LU factor | its/step "
        "| ms/step |"
    )
    add("|---:|---:|---|---:|---:|---:|---:|")
    for r in results["ordering"]:
        add(
            f"| {r['elements']} | {r['count']} | {r['ordering']} | {r['matrix_nonzeros']} "
            f"| {r['factor_nonzeros']} | {r['its_per_step']:.2f} | {1e3 * r['s_per_step']:.3f} |"
        )
    add("")
    add("### One step, split (instrumented throw-away stepper; ms per step)\n")
    head = " | ".join(PIECES)
    add(f"| potential | el. | fil. | its | {head} | total | un-instr. |")
    add("|---|---:|---:|---:|" + "---:|" * (len(PIECES) + 2))
    for r in results["breakdown"]:
        vals = " | ".join(f"{1e3 * r['pieces'][p]:.3f}" for p in PIECES)
        add(
            f"| {r['potential']} | {r['elements']} | {r['count']} | {r['its']:.2f} | {vals} "
            f"| {1e3 * r['total']:.3f} | {1e3 * r['uninstrumented']:.3f} |"
        )
    add("")
    add("Per Newton iteration (µs; pieces ÷ its/step; noise and thermal loads are per step):\n")
    add(f"| potential | el. | fil. | {head} |")
    add("|---|---:|---:|" + "---:|" * len(PIECES))
    for r in results["breakdown"]:
        vals = " | ".join(f"{1e6 * r['pieces'][p] / r['its']:.1f}" for p in PIECES)
        add(f"| {r['potential']} | {r['elements']} | {r['count']} | {vals} |")
    add("")
    fc = results["fixed_costs"]
    add(
        "Fixed cost per Newton iteration (V = 0, 1 filament; affine fit over the "
        "breakdown rows at "
        + ", ".join(str(n) for n in results["fixed_cost_elements"])
        + " elements):\n"
    )
    add("| piece | µs per iteration, fixed | ns per iteration per element |")
    add("|---|---:|---:|")
    for piece, (a, b) in fc.items():
        add(f"| {piece} | {1e6 * a:.1f} | {1e9 * b:.1f} |")
    add("")
    add("Callbacks per step (first breakdown row of each potential):\n")
    seen = set()
    for r in results["breakdown"]:
        if r["potential"] in seen:
            continue
        seen.add(r["potential"])
        add(
            f"- {r['potential']}: {r['residuals_per_step']:.2f} residuals, "
            f"{r['jacobians_per_step']:.2f} Jacobians, {r['updates_per_step']:.2f} update hooks, "
            f"{r['factorisations_per_step']:.2f} factorisations, "
            f"{r['evaluations_per_step']:.2f} field evaluations; PETSc events per step: "
            f"KSPSolve {1e3 * r['ksp_solve_event']:.3f} ms, SNESFunctionEval "
            f"{1e3 * r['snes_function_event']:.3f} ms, SNESJacobianEval "
            f"{1e3 * r['snes_jacobian_event']:.3f} ms"
        )
    add("")
    sl = results["slopes"]
    add("### Scaling (no potential)\n")
    add("| elements (1 filament) | its/step | ms/step | µs/iteration | floor [µs] |")
    add("|---:|---:|---:|---:|---:|")
    for r in results["scaling_elements"]:
        add(
            f"| {r['elements']} | {r['its_per_step']:.2f} | {1e3 * r['s_per_step']:.3f} "
            f"| {1e6 * r['s_per_step'] / r['its_per_step']:.1f} | {1e6 * r['floor']:.1f} |"
        )
    add("")
    add(
        f"Log–log slope of time per step against elements: {sl['elements_all']:.2f} over "
        f"the whole range, {sl['elements_tail']:.2f} over the last three points; "
        f"per Newton iteration ≈ {1e6 * sl['iteration_fixed']:.0f} µs "
        f"+ {1e9 * sl['iteration_per_element']:.0f} ns × elements (affine fit), "
        f"per step ≈ {1e6 * sl['step_fixed']:.0f} µs + "
        f"{1e9 * sl['step_per_element']:.0f} ns × elements.\n"
    )
    add("| filaments (40 elements) | its/step | ms/step | ms/filament-step |")
    add("|---:|---:|---:|---:|")
    for r in results["scaling_filaments"]:
        add(
            f"| {r['count']} | {r['its_per_step']:.2f} | {1e3 * r['s_per_step']:.3f} "
            f"| {1e3 * r['s_per_step'] / r['count']:.3f} |"
        )
    add("")
    add(
        f"Log–log slope against filaments per system: {sl['filaments_all']:.2f} over the "
        f"whole range, {sl['filaments_tail']:.2f} over the last three points.\n"
    )
    m = results["mpi"]
    add("### MPI: `fenics-filament run` under mpirun -n 1 and -n 2\n")
    add(
        f"{m['systems']} systems × {m['steps']} steps, {m['elements']} elements, 1 filament, "
        "no output files; minimum of the repeats.\n"
    )
    add("| ranks | process wall [s] | summary wall_time [s] |")
    add("|---:|---:|---:|")
    for n in (1, 2):
        add(f"| {n} | {m['wall'][n]:.2f} | {m['run'][n]:.2f} |")
    add("")
    add(
        f"Speed-up: {m['wall'][1] / m['wall'][2]:.2f} (process wall), "
        f"{m['run'][1] / m['run'][2]:.2f} (the run itself, start-up excluded).\n"
    )
    add("### Peak memory (40 elements, 1 filament, `Trajectory` recording ΔL)\n")
    add(
        "| steps | peak RSS before stepping [MiB] | peak after [MiB] | peak growth [KiB] "
        "| current RSS growth [KiB] | ΔL series [KiB] | wall [s] |"
    )
    add("|---:|---:|---:|---:|---:|---:|---:|")
    for r in results["memory"]:
        add(
            f"| {r['steps']} | {r['built_kib'] / 1024:.1f} | {r['peak_kib'] / 1024:.1f} "
            f"| {r['peak_kib'] - r['built_kib']} | {r['rss_after_kib'] - r['rss_before_kib']} "
            f"| {r['series_bytes'] / 1024:.0f} | {r['wall']:.1f} |"
        )
    add("")
    return "\n".join(L)


def stack_floor_table(results) -> list[str]:
    """Markdown lines: the C++ work of a step on this stack against the LAPACK floor."""
    L = ["### The floor of this stack: the C++ work a step cannot avoid\n"]
    L.append(
        "Per call, on a warmed-up stepper (benchmark `stack_floor`): residual and Jacobian "
        "from dolfinx's C++ assembler with their data packed once, the packing of both "
        "forms' coefficients (redone whenever the iterate changes), and the KSP solve as "
        "SNES runs it (numeric block LU, two triangular solves and one refinement "
        "residual). A step needs (its/step) × (residual + Jacobian + packing + solve) "
        "plus one last residual and its packing (taken as half of both forms' "
        "packing); its/step from the throughput table. No Python at all in this "
        "bound.\n"
    )
    L.append(
        "| elements | filaments | residual [µs] | Jacobian [µs] | packing [µs] | solve [µs] "
        "| its/step | stack floor per filament-step [µs] | ÷ LAPACK floor | measured [µs] "
        "| measured ÷ stack floor |"
    )
    L.append("|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for r in results["stack_floor"]:
        match = [
            c
            for c in results["configs"]
            if (c["potential"], c["elements"], c["count"]) == ("none", r["elements"], r["count"])
        ]
        its = match[0]["its_per_step"] if match else r["its_per_step"]
        measured = match[0]["s_per_step"] / r["count"] if match else float("nan")
        iteration = r["residual"] + r["jacobian"] + r["packing"] + r["linear_solve"]
        step = its * iteration + r["residual"] + r["packing"] / 2
        per = step / r["count"]
        floor = results["floors"][str(r["elements"])]
        L.append(
            f"| {r['elements']} | {r['count']} | {1e6 * r['residual']:.1f} "
            f"| {1e6 * r['jacobian']:.1f} | {1e6 * r['packing']:.1f} "
            f"| {1e6 * r['linear_solve']:.1f} | {its:.2f} | {1e6 * per:.1f} "
            f"| {per / floor:.1f} | {1e6 * measured:.1f} | {measured / per:.2f} |"
        )
    L.append("")
    return L


def where_the_time_goes(results) -> str:
    """The prose paragraph, from the numbers of this run."""
    rows = results["breakdown"]
    lines = []
    for r in rows:
        if r["count"] != 1:
            continue
        its = r["its"]
        per_it = {
            p: r["pieces"][p] / its
            for p in PIECES
            if p not in ("noise draw", "thermal loads", "Python/other")
        }
        top = sorted(per_it.items(), key=lambda kv: -kv[1])[:3]
        step_top = sorted(r["pieces"].items(), key=lambda kv: -kv[1])[:3]
        lines.append(
            f"- **{r['potential']}, {r['elements']} elements**: {1e3 * r['total']:.2f} ms/step, "
            f"{its:.2f} its; per iteration "
            + ", ".join(f"{p} {1e6 * v:.0f} µs" for p, v in top)
            + "; per step "
            + ", ".join(f"{p} {100 * v / r['total']:.0f} %" for p, v in step_top)
            + "."
        )
    sl = results["slopes"]
    fc = results["fixed_costs"]
    parts = sorted(((p, ab[0]) for p, ab in fc.items() if p != "total"), key=lambda kv: -kv[1])
    lines.append(
        f"- **Fixed cost** (does not scale with the mesh): the affine fit of the element "
        f"scan gives ≈ {1e6 * sl['iteration_fixed']:.0f} µs per Newton iteration "
        f"+ {1e9 * sl['iteration_per_element']:.0f} ns per element (the breakdown rows: "
        f"{1e6 * fc['total'][0]:.0f} µs + {1e9 * fc['total'][1]:.0f} ns per element), "
        f"against a LAPACK floor of {1e6 * results['floors']['100']:.0f} µs for a whole "
        f"factor + solve at 100 elements. Of the fixed part: "
        + ", ".join(f"{p} {1e6 * a:.0f} µs" for p, a in parts[:4] if a > 0)
        + " per iteration (what each Python callback costs around its C++ call: "
        "the copy of the iterate, the rotation limit, the Python convergence test, "
        "SNES's bookkeeping; the C++ assembly and the packing of the coefficients "
        "are the table 'The floor of this stack')."
    )
    return "\n".join(lines)


#: The levers of issue 10, before → after (docs/throughput.md, "The levers taken").
LEVERS = (
    ("change", "measured on", "before", "after", "error it costs"),
    (
        "LU in the natural ordering (`fe/newton.snes_options`)",
        "LU factor nonzeros, 400 el.",
        "17 721",
        "10 809 (= J: no fill-in)",
        "none (same factorisation, round-off)",
    ),
    (
        "thermal Newton step test, `solver.xtol_thermal = 0.01`",
        "its/step, 400 el. × 5",
        "5.74",
        "4.96",
        "⟨ΔL⟩ bias 1.3·10⁻⁴ SE (table above)",
    ),
    (
        "block AIJ Newton matrix + one refinement step",
        "Jacobian assembly, 400 el. (one call)",
        "143 µs",
        "79 µs",
        "none (refined LU as accurate as AIJ's, 2·10⁻⁷)",
    ),
    (
        '`evaluation = "auto"` → `hermite_table` (Brownian runs)',
        "field per iteration, 400 el.",
        "776 µs",
        "108 µs",
        "≤ 1e-6 relative in ∇V (docs/field_evaluation.md)",
    ),
    (
        "lean Jacobian callback (C++ assembler called directly) + the MIP update through"
        " the C++ interpolation (`fe/problem.py`, `fe/system.py`)",
        "ms/step, 40 / 100 / 400 el. × 1, 400 el. × 5; paired runs of the two"
        " commits, alternated, the least of two",
        "0.72 / 0.90 / 1.73 / 7.18",
        "0.50 / 0.63 / 1.46 / 6.83",
        "none (the same states, bit for bit)",
    ),
    (
        "all together, no potential",
        "ms/filament-step, 400 el. × 1 / × 5 / 40 el. × 50",
        "2.52 / 2.41 / 0.219",
        "1.65 / 1.39 / 0.130",
        "as above",
    ),
    (
        "all together, exponential field",
        "ms/filament-step, 400 el. × 1 / × 5",
        "10.6 / 7.06",
        "2.21 / 1.90",
        "as above",
    ),
)


def _table(rows) -> str:
    lines = ["| " + " | ".join(rows[0]) + " |", "|---|---|---:|---:|---|"]
    lines += ["| " + " | ".join(r) + " |" for r in rows[1:]]
    return "\n".join(lines)


STATIC_NOTES = """\
## How the pieces are measured

- **Marginal cost**: one stepper per configuration (built as `fenics-filament run`
  builds it: static start, realisation 0 of the potential). After 20 warm-up steps
  the state is saved; runs of n1 and n2 = 5·n1 steps (n2 chosen so that a run takes
  a few seconds) start from it with the same step indices (same noise, same work).
  Time per step = (min T(n2) − min T(n1)) / (n2 − n1); ΔL recording and output are
  not included (`stepper.step` only).
- **Breakdown**: a second, throw-away stepper of the same configuration. The SNES
  residual, Jacobian and update callbacks are read back (`snes.getFunction()`,
  `getJacobian()`, `getUpdate()`), wrapped with `time.perf_counter` timers and set
  again; `ThermalNoise.increment`, `set_thermal_load`, `set_stiffness_noise` and
  `PotentialCoupling.update` are wrapped as instance attributes. The potential's
  refresh (field evaluation and the nodal copies) runs inside the residual and
  Jacobian callbacks and is subtracted from them. Factorisation and triangular
  solve run inside PETSc's KSPSolve (C, called by SNES) and cannot be wrapped from
  Python: they are the PETSc log events `PCSetUp` (ordering + numeric LU; the
  symbolic factorisation is reused) and `MatSolve`. "Python/other" = wall time
  of the step loop − all of the above: SNES bookkeeping (norms, line search
  `basic`, the Python convergence test `fe/newton.py`, vector copies), the
  stepper's own Python (`w_n` copy, `isfinite`, statistics), KSP overhead outside
  factor/solve, and the timers themselves. Residual and Jacobian assembly are the
  whole callbacks (`fe/problem.py`'s lean ones: the copy of the iterate, the
  packing of the coefficients, the C++ assembly, the Dirichlet rows).
- **Floor**: `scipy.linalg.lapack.dgbtrf` + `dgbtrs` on a diagonally dominant
  random band matrix of 3·(elements+1) unknowns, kl = ku = 5 (the bandwidth of
  the natural (u_x, u_y, θ)-interleaved numbering of one filament), min over
  repeats, including the f2py call overhead (≈ 2–3 µs).
- **Potentials**: the default evaluation `auto`, resolved as a run resolves it
  (column "evaluation": `hermite_table` where the table of realisation 0 meets 1e-6
  in ∇V below the cap, else `direct`), and `exponential_direct`, the same
  field with the exact series; force-controlled V0 = 1/256² pN, ξ = 1 µm,
  40 × 160 = 6400 modes (demos/scenes/force_controlled_tension.toml); exponential
  V0 = 0.175 pN, ξ = 1.6 µm, 43 × 72 = 3096 modes; sine box from (−2, −5) µm of
  size (L0 + 4) × (10·filaments) µm, so that it covers every filament (at 50
  filaments the box is 500 µm tall: `direct` in this part's run, under the 128 MiB
  cap of then; a 295 MB table within today's 320 MiB cap of a table that meets its
  target).
- What cannot be separated: the cost inside SNESSolve that is neither a callback
  nor a KSP event (SNES's own vector norms and copies against the Python
  convergence test) is one number, "Python/other"; splitting it would need a PETSc
  log stage around the convergence test inside `fe/newton.py`.

## The levers taken, before → after

Each row's "before" is the run of this page that preceded the lever (2026-12-14
16:00 for the first four), its "after" the run that followed it; the lean callbacks
were timed in paired runs of the commit before and after them, alternated on the
same machine (`benchmarks/step_time.py`, its docstring gives the loop; the least of
two runs each), because the page's runs are hours apart on a shared
machine and the gain is a fixed cost per Newton iteration (30 % at 40 and 100
elements, 5 % at 400 × 5, within the noise at 40 × 50). The last two rows compare
the first run with this one, and carry that machine's drift.

{levers}

In floors (LAPACK banded factor + solve of the same size), from the first run to
this one: no potential 29 → 19 (400 el. × 1), 27 → 16 (× 5), 21 → 13 (40 el. × 50),
and 100 el. × 1, since the 19:49 run, 49 → 31; exponential field 120 → 25 and
80 → 22.

**Issue 10's targets (≤ 4, ≤ 6, ≤ 3 floors) are below this stack's own floor.**
The table "The floor of this stack" above times the C++ work a Newton iteration
cannot skip while the forms are UFL assembled by dolfinx and the solve is PETSc's:
the residual and the Jacobian from the C++ assembler with their data packed once,
the packing of the coefficients (redone at every iterate) and the KSP solve. At
≈ 4.4 iterations per step that alone is 8–11 LAPACK floors per filament-step (9.6
at 400 elements × 1, 10.3 × 5, 8.4 at 40 elements × 50), with no Python at all: at
400 elements the assemblies and the packing cost 124 µs per iteration against
60 µs for the block LU, which is itself at the LAPACK floor (295 µs for 50
filaments of 40 elements against 50 × 10 µs). The measured steps are 1.5–2.9 ×
that bound (the Python callbacks, SNES's bookkeeping, the noise). So the targets
need either fewer than about two Newton iterations per step or an assembly several
times cheaper than dolfinx's C++ assembler at these sizes, and neither is in
reach: reusing the factorisation across Newton iterations (`snes_lag_jacobian` 2
or 3) fails on the first step (the thermal kick turns element directions by up
to ~0.3 rad, and the chord tangent then misplaces the axial stiffness EA);
stopping Newton one iteration earlier on a predicted step accepts errors of
0.1–1 × the step test's xtol, the regime of `xtol_thermal` 0.1–0.3 whose bias
(1.4·10⁻² and 0.27 SE, table above) exceeds the 10⁻² SE bound; a geometric
correction of each Newton step (shortening the elements by the ½δφ² stretch its
rotations make) diverges, because the MIP section-force update reads the corrected
step as strain. The MPI speed-up at 2 ranks is 1.80–1.88 (two runs of this page,
5000-step runs; 1.94–2.04 for the run itself, start-up excluded).
"""


def run(args):
    quick = args.quick
    t_start = time.perf_counter()
    target = 1.0 if quick else 2.5
    repeats = 2 if quick else 3
    PETSc.Log.begin()  # event timers for factor/solve (negligible overhead)
    results = {"quick": quick, "date": time.strftime("%Y-%m-%d %H:%M")}

    if quick:
        configs = [(p, e, c) for p in POTENTIALS for e, c in ((100, 1), (400, 1), (100, 5))]
        configs += [("none", 40, 50)]
        el_scan = [50, 200, 800, 3200]
        fil_scan = [1, 5, 20, 100]
        mem_steps = [200, 2000]
        mpi = dict(steps=150, systems=2, elements=100, repeats=1)
    else:
        configs = [
            (p, e, c)
            for p in POTENTIALS
            for e, c in ((100, 1), (100, 5), (100, 50), (400, 1), (400, 5), (40, 50))
        ]
        el_scan = [50, 100, 200, 400, 800, 1600, 3200, 6400]
        fil_scan = [1, 2, 5, 10, 20, 50, 100]
        mem_steps = [200, 2000, 20000]
        mpi = dict(steps=5000, systems=4, elements=100, repeats=2)

    floors = results["floors"] = {}

    def floor(n):
        if str(n) not in floors:
            floors[str(n)] = banded_floor(n)
        return floors[str(n)]

    for n in sorted({c[1] for c in configs} | set(el_scan) | {40, 100}):
        floor(n)

    rows = []
    for potential, elements, count in configs:
        stepper, start = build(elements, count, potential)
        m = marginal(stepper, start, target * (1 if count < 50 else 1.5), repeats)
        rows.append(
            {
                "potential": potential,
                "evaluation": stepper.evaluation or "—",
                "elements": elements,
                "count": count,
                **m,
            }
        )
        rows[-1]["floor"] = floor(elements)
        print(
            f"  {potential:16s} {elements:5d} el × {count:3d}: {1e3 * m['s_per_step']:.3f} ms/step,"
            f" {m['its_per_step']:.2f} its",
            file=sys.stderr,
            flush=True,
        )
        del stepper
    results["configs"] = rows

    results["stack_floor"] = [
        stack_floor(e, c, repeats=repeats) for e, c in ((100, 1), (400, 1), (400, 5), (40, 50))
    ]
    results["tolerance"] = newton_tolerance_error(400, 1 if quick else 5, 100 if quick else 400)
    results["ordering"] = lu_ordering(
        [(400, 1)] if quick else [(400, 1), (400, 5), (40, 50)], target, repeats
    )

    scan = []
    for elements in el_scan:
        stepper, start = build(elements, 1)
        m = marginal(stepper, start, target, repeats)
        scan.append({"elements": elements, **m, "floor": floor(elements)})
        print(f"  scan {elements} el: {1e3 * m['s_per_step']:.3f} ms", file=sys.stderr, flush=True)
    results["scaling_elements"] = scan
    fscan = []
    for count in fil_scan:
        stepper, start = build(40, count)
        m = marginal(stepper, start, target, repeats)
        fscan.append({"count": count, **m})
        print(f"  scan {count} fil: {1e3 * m['s_per_step']:.3f} ms", file=sys.stderr, flush=True)
    results["scaling_filaments"] = fscan
    N = [r["elements"] for r in scan]
    t_step = [r["s_per_step"] for r in scan]
    t_it = [r["s_per_step"] / r["its_per_step"] for r in scan]
    a_it, b_it = affine(N, t_it)
    a_st, b_st = affine(N, t_step)
    results["slopes"] = {
        "elements_all": slope(N, t_step),
        "elements_tail": slope(N, t_step, 3),
        "filaments_all": slope(fil_scan, [r["s_per_step"] for r in fscan]),
        "filaments_tail": slope(fil_scan, [r["s_per_step"] for r in fscan], 3),
        "iteration_fixed": a_it,
        "iteration_per_element": b_it,
        "step_fixed": a_st,
        "step_per_element": b_st,
    }

    bd = []
    fixed_elements = [40, 100, 400, 1600]
    b_configs = [("none", e, 1) for e in fixed_elements]
    b_configs += [(p, e, 1) for p in POTENTIALS if p != "none" for e in (100, 400)]
    b_configs += [(p, 100, 5) for p in POTENTIALS]
    for potential, elements, count in b_configs:
        r = breakdown(elements, count, potential, steps=30 if quick else 100)
        match = [
            c
            for c in rows
            if (c["potential"], c["elements"], c["count"]) == (potential, elements, count)
        ]
        r.update(potential=potential, elements=elements, count=count)
        r["uninstrumented"] = match[0]["s_per_step"] if match else float("nan")
        bd.append(r)
        print(f"  breakdown {potential} {elements}×{count}", file=sys.stderr, flush=True)
    results["breakdown"] = bd
    results["fixed_costs"] = fixed_costs(bd)
    results["fixed_cost_elements"] = fixed_elements

    results["mpi"] = mpi_speedup(**mpi)
    print("  mpi done", file=sys.stderr, flush=True)
    results["memory"] = memory(mem_steps, 40)
    print("  memory done", file=sys.stderr, flush=True)
    results["wall"] = time.perf_counter() - t_start
    return results


# -- the two Newton backends ------------------------------------------------------

#: (potential, elements, filaments) of the backend comparison: the main job's shape
#: (400 × 5), many short filaments (40 × 50), the paper's exponential potential.
BACKEND_CONFIGS = (
    ("none", 400, 5),
    ("none", 40, 50),
    ("exponential", 400, 5),
    ("exponential", 40, 50),
    ("none", 400, 1),
)
BACKENDS = ("snes", "compiled")
#: Markers of the generated line of docs/peers.md that ``--backends`` rewrites.
PEERS_BEGIN = "<!-- generated by bench_throughput.py --backends (cost) -->"
PEERS_END = "<!-- end generated (cost) -->"
#: Markers of the generated block of docs/throughput.md that ``--backends`` rewrites.
BEGIN, END = "<!-- generated by bench_throughput.py --backends -->", "<!-- end generated -->"
#: The head of docs/throughput.md, before the generated block of ``--backends``.
BACKENDS_INTRO = """## The two Newton backends

`solver.backend = "compiled"` (the default where it applies, fenics_filament/fe/compiled.py)
runs each time step's Newton solve in C from the FFCx kernels of the same forms SNES
assembles; `"snes"` is PETSc SNES with dolfinx's assemblers, the reference path and
the fallback. Both take the same Newton iterations and agree to round-off
(tests/test_compiled.py). The C library is built at first use with the system
compiler (`-O3 -fno-math-errno`, no `-march=native`) into `$FENICS_FILAMENT_CACHE`
(default `~/.cache/fenics-filament`), keyed by source, flags and platform; a start-up
self-check compares one residual, Jacobian and section-force evaluation with
dolfinx's. Where the backend does not apply (a distributed mesh, forms with
integrals other than one over all cells, no compiler) or the self-check disagrees,
the run warns once (`CompiledBackendWarning`), records `newton.backend_note` in
summary.json and solves with SNES; a failed compiled solve is solved again by SNES
(`newton.compiled_fallbacks`) before the usual continuation and substeps. A
potential with `hermite_table` evaluation is evaluated by its C kernel inside the
loop; any other evaluation by the coupling's own Python update, called back once per
residual. The step-constant part of the residual (drag, thermal and end loads, affine
in the iterate) is assembled in C too, once per solve, from its own forms' kernels
(the end loads' facet integral by dolfinx, again only when its data change). Per step,
outside the C solve: the noise draws are numpy's Philox (unchanged streams); the nodal
thermal loads (Eq. (D5)) are a C loop of the same library; in a potential (or with
compressed elements) the banded thermal impulse of Eq. (D19) (K_soft from its own
form's kernel in band storage, its banded Cholesky factors, the recolouring) and the
quasi-static balance it is taken about are C too (fenics_filament/physics/step_noise.py),
whichever backend solves. The block below is generated; do not edit it by hand.

"""
#: After the generated block of docs/throughput.md: the compiled step's levers (measured by
#: paired ``benchmarks/step_time.py --cpu`` runs, not by this script); the table rows
#: are joined without line breaks.
COMPILED_LEVERS = (
    "\n"
    "### The compiled step's levers, paired\n"
    "\n"
    "Each lever timed against the commit before it in alternated runs on the shared\n"
    "2-core machine (`OPENBLAS_NUM_THREADS=1 .venv/bin/python benchmarks/step_time.py\n"
    "<elements> <filaments> --cpu`, with `--potential exponential` for the cells marked\n"
    "so: the process's CPU time per step, the least of 3 blocks; three rounds of\n"
    "before/after, the best of each; the loop is in step_time.py's docstring), with its\n"
    "error against SNES or the path it replaces:\n"
    "\n"
    "| lever | 400 × 5 [ms/step] | 40 × 50 [ms/step] | error |\n"
    "|---|---:|---:|---|\n"
    "| the step-constant vector assembled in C (no dolfinx packing per step), the thermal "
    "loads on node-block views, the Jacobian started from the step blocks | 4.17 → 3.75 | "
    "3.95 → 3.60 | identical iterations, max \\|Δw\\| < 1e-10 (tests/test_compiled.py); thermal"
    " loads bit-identical |\n"
    "| the 3 × 3 pivot blocks of the block LU inverted from their cofactors (one division) "
    "instead of by Gauss–Jordan | 4.25 → 3.96 | 4.11 → 3.72 | 100 steps against SNES: "
    "identical iterations, max \\|Δw\\| 2.4e-12 (400 × 5; 2.8e-12 before), 1.1e-13 (40 × 50; "
    "6.7e-14 before) |\n"
    "| the banded thermal impulse of a potential (Eq. (D19)) in C: K_soft from its form's "
    "kernel in band storage, a banded Cholesky without per-column BLAS calls, the "
    "quasi-static balance from the table's kernel (physics/step_noise.py) | exponential: "
    "10.98 → 6.88 | — (without a potential: per-element loads) | the thermal load 7e-16 "
    "relative to scipy's; 50 steps: identical iterations, max \\|Δw\\| < 1e-10 "
    "(tests/test_step_noise.py) |\n"
    "| a second memory cap, 320 MiB, for a table that meets its 1e-6 target (the 40 × 50 "
    "box: a 295 MB table instead of the exact series) | — | exponential: 107.7 → 8.98 (one "
    "round) | ≤ 1e-6 relative in ∇V, the table's target (docs/field_evaluation.md) |\n"
    "| the nodal thermal loads (Eq. (D5)) in C | 4.55 → 4.38 | 4.30 → 4.06 | none "
    "(bit-identical) |\n"
    "\n"
    '(The first row\'s "after" ran with the FFCx kernels at `-O3 -fno-math-errno`, which\n'
    "measured no gain of their own, below.) Measured and not taken:\n"
    "\n"
    "- **FFCx JIT options.** The step's kernels at `-O3 -fno-math-errno` instead of\n"
    "  dolfinx's `-O2 -g0` (the same doubles: 100 steps bit-identical): 400 × 5\n"
    "  3.93 / 4.32 / 4.48 ms (O2) against 4.15 / 4.25 / 4.15 ms (O3), 40 × 50 4.33 / 4.15\n"
    "  against 4.26 / 4.21 ms, CPU time, alternated: within the noise. The kernels are\n"
    "  ~15 % of a step (perf), so the prototype's −20 % on the Jacobian kernel is ~1.5 %\n"
    "  of it. `-march=native` (kernels and the Newton library) was no faster either\n"
    "  (wall time, best of three, 5.70 against 5.69 ms at 400 × 5), and would need a\n"
    "  cache keyed by machine.\n"
    "- **A counter-based generator in C.** The numpy streams cost 26 µs of set-up per\n"
    "  draw (SeedSequence + Philox), two draws per step, and 16 ns per normal (loaded\n"
    "  machine, CPU time): ~4 % of a 40 × 50 step in all, of which the set-up is 1 %; a\n"
    "  C generator's normals would cost about as much. The random streams stay as\n"
    '  docs/dynamics.md, "Random streams", states.\n'
    "\n"
    "Where a compiled step's time goes now (CPU time of its pieces, each timed alone,\n"
    "loaded machine): at 40 × 50 without a potential 4.13 ms per step, of which the C\n"
    "solve with the copy into its store 3.63 ms (88 %), the two noise draws 0.19 ms (5 %),\n"
    "the thermal loads 0.05 ms (1 %); at 400 × 5 in the exponential potential 7.42 ms, of\n"
    "which the step noise of Eq. (D19) (the C balance and banded impulse, the normals)\n"
    "1.93 ms (26 %). Inside the solve (perf, 40 × 50): the FFCx kernels ~20 % and their\n"
    "sin/cos ~12 % (three kernel passes per iteration: residual, tangent, MIP section\n"
    "forces, each with a sincos per cell), the block assembly ~15 %, the block LU with its\n"
    "refinement step ~20 %.\n"
    "\n"
)
#: The paper's Fig. arclength run (``--full``): tensions × systems × filaments × steps.
ARCLENGTH_FILAMENT_STEPS = 10 * 70 * 5 * 50_000


def backends(target: float, repeats: int, configs=BACKEND_CONFIGS) -> list[dict]:
    """Marginal time per step of both backends and the floor, in interleaved rounds (the best
    of each over the rounds)."""
    rows = []
    for potential, elements, count in configs:
        built = {b: build(elements, count, potential, backend=b) for b in BACKENDS}
        stepper = built["compiled"][0]
        if stepper.backend != "compiled":
            raise RuntimeError(stepper.backend_note)
        best, floor = {}, np.inf
        for _ in range(repeats):  # each round: the floor, then both backends
            floor = min(floor, banded_floor(elements))
            for b, (stepper, start) in built.items():
                m = marginal(stepper, start, target, 1)
                if b not in best or m["s_per_step"] < best[b]["s_per_step"]:
                    best[b] = m
        row = {"potential": potential, "elements": elements, "count": count, **best}
        row["evaluation"] = built["compiled"][0].evaluation or "—"
        row["floor"] = floor
        rows.append(row)
        print(
            f"  backends {potential} {elements}×{count}: "
            + ", ".join(f"{b} {1e3 * best[b]['s_per_step']:.3f} ms" for b in BACKENDS),
            file=sys.stderr,
            flush=True,
        )
        del built, stepper
    return rows


def _cli(args, env, cwd):
    return _cli_timed(args, env, cwd)[0]


def _cli_timed(args, env, cwd) -> tuple[float, float]:
    """Wall and CPU seconds (user + system, from the children's rusage) of one CLI call."""
    cli = ROOT / ".venv" / "bin" / "fenics-filament"
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    subprocess.run([str(cli), *args], check=True, env=env, capture_output=True, cwd=cwd)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return wall, (after.ru_utime + after.ru_stime) - (before.ru_utime + before.ru_stime)


def main_job(repeats: int) -> dict:
    """``fenics-filament run`` on the built-in scene, one core: run and wall seconds per backend."""
    from fenics_filament.scene import MAIN_SCENE

    tmp = Path(tempfile.mkdtemp(prefix="ff_main_job_"))
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"}
    out = {b: {"wall": np.inf, "run": np.inf, "cpu": np.inf} for b in BACKENDS}
    try:
        for _ in range(repeats):
            for b in BACKENDS:
                scene = tmp / f"{b}.toml"
                scene.write_text(
                    _toml({**MAIN_SCENE, "solver": {**MAIN_SCENE["solver"], "backend": b}})
                )
                wall, cpu = _cli_timed(
                    ["run", str(scene), "--out", str(tmp / b), "--overwrite", "--no-progress"],
                    env,
                    tmp,
                )
                summary = json.loads((tmp / b / "summary.json").read_text())
                out[b]["wall"] = min(out[b]["wall"], wall)
                out[b]["cpu"] = min(out[b]["cpu"], cpu)
                out[b]["run"] = min(out[b]["run"], summary["wall_time"])
                out[b]["used"] = summary["newton"].get("backend", "snes")
                out[b]["its_per_step"] = summary["newton"]["iterations_per_step"]
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return out


def start_up() -> dict:
    """Wall seconds of a one-step ``fenics-filament run`` (40 elements) from empty caches
    (the forms' JIT and the compiled Newton library: a fresh ``XDG_CACHE_HOME`` and
    ``FENICS_FILAMENT_CACHE``) and again with them filled, per backend."""
    tmp = Path(tempfile.mkdtemp(prefix="ff_start_up_"))
    result = {}
    try:
        for b in BACKENDS:
            cache = tmp / f"cache_{b}"
            env = {**os.environ, "OPENBLAS_NUM_THREADS": "1", "XDG_CACHE_HOME": str(cache)}
            env["FENICS_FILAMENT_CACHE"] = str(cache / "fenics-filament")
            scene = tmp / f"{b}.toml"
            table = {
                "filament": {"elements": 40},
                "supports": {
                    "left": {"type": "pinned"},
                    "right": {"type": "roller", "force": [1.0, 0.0]},
                },
                "time": {"dt": DT, "steps": 1},
                "solver": {"rtol": 1e-6, "backend": b},
                "output": {"xdmf": False},
            }
            scene.write_text(_toml(table))
            args = ["run", str(scene), "--out", str(tmp / b), "--overwrite", "--no-progress"]
            cold = _cli(args, env, tmp)
            warm = min(_cli(args, env, tmp) for _ in range(2))
            result[b] = {"cold": cold, "warm": warm}
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return result


def _toml(table: dict) -> str:
    """A scene table as TOML (two levels: sections of scalars, lists and inline tables)."""

    def value(v):
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, str):
            return f'"{v}"'
        if isinstance(v, dict):
            return "{ " + ", ".join(f"{k} = {value(x)}" for k, x in v.items()) + " }"
        if isinstance(v, (list, tuple)):
            return "[" + ", ".join(value(x) for x in v) + "]"
        return repr(v)

    lines = []
    for section, entries in table.items():
        lines.append(f"[{section}]")
        lines += [f"{k} = {value(v)}" for k, v in entries.items()]
    return "\n".join(lines) + "\n"


def backends_markdown(results: dict, command: str) -> str:
    """The generated block of docs/throughput.md: both backends, the main job, start-up."""
    rows = results["backends"]
    lines = [
        BEGIN,
        "",
        f"Command: `{command}` ({results['wall']:.0f} s, {results['date']}"
        + (
            f", load average {results['load'][0]:.1f} at the start, {results['load'][1]:.1f} "
            "at the end"
            if "load" in results
            else ""
        )
        + "; one core per "
        "process on a shared 2-core machine: compare the numbers of this block, which come "
        "from one run; the floor and the steppers are timed in CPU seconds of the process "
        "(time.process_time), which load from other jobs inflates far less than wall time; "
        "the speed-up column is what carries over to another machine).",
        "",
        "Per filament-step, marginal (after 20 warm-up steps), ÷ the LAPACK banded floor of "
        f"one filament's Newton system; each the best of {results['repeats']} rounds that "
        "measure the floor and both backends in turn:",
        "",
        "| potential | evaluation | elements | filaments | its/step snes | its/step compiled "
        "| floor [µs] | snes [µs] | compiled [µs] | snes ÷ floor | compiled ÷ floor | speed-up |",
        "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for r in rows:
        per = {b: 1e6 * r[b]["s_per_step"] / r["count"] for b in BACKENDS}
        floor = 1e6 * r["floor"]
        lines.append(
            f"| {r['potential']} | {r['evaluation']} | {r['elements']} | {r['count']} "
            f"| {r['snes']['its_per_step']:.2f} | {r['compiled']['its_per_step']:.2f} "
            f"| {floor:.1f} | {per['snes']:.1f} | {per['compiled']:.1f} "
            f"| {per['snes'] / floor:.1f} | {per['compiled'] / floor:.1f} "
            f"| {per['snes'] / per['compiled']:.2f} |"
        )
    job = results["main_job"]
    lines += [
        "",
        "The main job (`fenics-filament run` on the built-in scene: 400 elements × 5 "
        "filaments, 4500 steps, one core), seconds, the best of two interleaved runs each; "
        "the CPU seconds of the whole process (start-up included) are what other jobs on a "
        "shared machine do not inflate:",
        "",
        "| backend | run (summary.json wall_time) | wall (with start-up) | CPU (with start-up) "
        "| its/step |",
        "|---|---:|---:|---:|---:|",
    ]
    for b in BACKENDS:
        lines.append(
            f"| {job[b]['used']} | {job[b]['run']:.1f} | {job[b]['wall']:.1f} "
            f"| {job[b].get('cpu', float('nan')):.1f} | {job[b]['its_per_step']:.2f} |"
        )
    up = results["start_up"]
    lines += [
        "",
        "Start-up: wall seconds of a one-step run (40 elements) from empty caches (forms' JIT, "
        "compiled Newton library) and with them filled:",
        "",
        "| backend | cold | warm | cold − warm |",
        "|---|---:|---:|---:|",
    ]
    for b in BACKENDS:
        lines.append(
            f"| {b} | {up[b]['cold']:.1f} | {up[b]['warm']:.1f} "
            f"| {up[b]['cold'] - up[b]['warm']:.1f} |"
        )
    exp = [
        r for r in rows if (r["potential"], r["elements"], r["count"]) == ("exponential", 400, 5)
    ]
    if exp:
        lines += [
            "",
            "The paper's Fig. arclength run (`--full`: 10 tensions × 70 systems × 5 "
            "filaments × 5·10⁴ steps = 1.75·10⁸ filament-steps, 400 elements, the "
            "exponential potential), at the per-filament-step cost of the row above:",
            "",
        ]
        for b in BACKENDS:
            hours = ARCLENGTH_FILAMENT_STEPS * exp[0][b]["s_per_step"] / exp[0]["count"] / 3600
            lines.append(f"- {b}: {hours:.0f} CPU-hours")
    mpi = results.get("mpi")
    if mpi is not None:
        wall, run = mpi["wall"], mpi["run"]
        lines += [
            "",
            f"Two ranks (`mpirun -n 1` and `-n 2 fenics-filament run`, the default backend): "
            f"{mpi['systems']} systems × {mpi['steps']} steps, {mpi['elements']} elements, "
            "1 filament, no output files, wall seconds, the least of "
            f"{mpi['repeats']} interleaved runs each (a shared 2-core machine: the second "
            "rank competes with the other jobs):",
            "",
            "| ranks | process wall [s] | summary wall_time [s] |",
            "|---:|---:|---:|",
            f"| 1 | {wall[1]:.2f} | {run[1]:.2f} |",
            f"| 2 | {wall[2]:.2f} | {run[2]:.2f} |",
            "",
            f"Speed-up: {wall[1] / wall[2]:.2f} (process wall), {run[1] / run[2]:.2f} "
            "(the run itself, start-up excluded).",
        ]
    lines += ["", END]
    return "\n".join(lines)


def peers_markdown(results: dict) -> str:
    """The generated line of docs/peers.md: our cost per filament-step beside Cytosim's."""
    rows = {(r["potential"], r["elements"], r["count"]): r for r in results["backends"]}
    parts = []
    for elements, count in ((400, 5), (40, 50)):
        row = rows.get(("none", elements, count))
        if row is not None:
            cost = 1e6 * row["compiled"]["s_per_step"] / count
            parts.append(f"{elements} elements ({count} filaments per system): {cost:.0f} µs")
    return (
        f"{PEERS_BEGIN}\nfenics-filament per filament-step (compiled backend, CPU time, no "
        f"potential, Δt = 0.01 s; the run of docs/throughput.md's generated block, "
        f"{results['date']}): " + "; ".join(parts) + f".\n{PEERS_END}"
    )


def run_backends(args) -> None:
    """``--backends``: measure both backends and rewrite the generated block of the doc."""
    t_start = time.perf_counter()
    global CLOCK
    CLOCK = time.process_time
    repeats = 2 if args.quick else 3
    results = {"date": time.strftime("%Y-%m-%d %H:%M"), "repeats": repeats}
    load = os.getloadavg()[0]
    results["backends"] = backends(1.0 if args.quick else 2.0, repeats)
    results["main_job"] = main_job(2)
    results["start_up"] = start_up()
    results["mpi"] = {**mpi_speedup(5000, 4, 100, 2), "repeats": 2}
    results["wall"] = time.perf_counter() - t_start
    results["load"] = (load, os.getloadavg()[0])
    command = "OPENBLAS_NUM_THREADS=1 .venv/bin/python benchmarks/bench_throughput.py --backends"
    block = backends_markdown(results, command + (" --quick" if args.quick else ""))
    print(block)
    if args.json is not None:
        args.json.write_text(json.dumps(results, indent=1, default=float))
    doc = args.doc or ROOT / "docs" / "throughput.md"
    text = doc.read_text()
    if BEGIN in text and END in text:
        head, rest = text.split(BEGIN, 1)
        text = head + block + rest.split(END, 1)[1]
        doc.write_text(text)
    else:
        print(f"{doc}: no generated block ({BEGIN}); not written", file=sys.stderr)
    peers = ROOT / "docs" / "peers.md"
    if args.doc is None and PEERS_BEGIN in peers.read_text():
        head, rest = peers.read_text().split(PEERS_BEGIN, 1)
        peers.write_text(head + peers_markdown(results) + rest.split(PEERS_END, 1)[1])


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="about 2 minutes")
    parser.add_argument("--doc", type=Path, default=None, help="Markdown file to write")
    parser.add_argument("--json", type=Path, default=None, help="also dump the raw results")
    parser.add_argument(
        "--replot", type=Path, default=None, help="write the report from a --json dump"
    )
    parser.add_argument(
        "--backends",
        action="store_true",
        help="only the two Newton backends, the main job and start-up (the doc's generated block)",
    )
    parser.add_argument("--memory-child", type=int, default=None, help=argparse.SUPPRESS)
    parser.add_argument("--elements", type=int, default=40, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.memory_child is not None:
        memory_child(args.memory_child, args.elements)
        return
    if args.backends:
        run_backends(args)
        return
    if args.replot is not None:
        results = json.loads(args.replot.read_text())
        args.quick = results["quick"]
        for key in ("wall", "run"):  # JSON keys are strings
            results["mpi"][key] = {int(k): v for k, v in results["mpi"][key].items()}
    else:
        results = run(args)
    command = "OPENBLAS_NUM_THREADS=1 .venv/bin/python benchmarks/bench_throughput.py" + (
        " --quick" if args.quick else ""
    )
    body = markdown(results, command)
    prose = where_the_time_goes(results)
    print(body)
    print("### Where the time goes\n")
    print(prose)
    png = ROOT / "docs" / "figures" / ("throughput_quick.png" if args.quick else "throughput.png")
    figure(results, png)
    if args.json is not None:
        args.json.write_text(json.dumps(results, indent=1, default=str))
    doc = args.doc
    if doc is None and not args.quick:
        doc = ROOT / "docs" / "throughput.md"
    if doc is not None:
        rel = os.path.relpath(png, doc.parent)
        old = doc.read_text() if doc.exists() else ""
        kept = BEGIN + old.split(BEGIN, 1)[1].split(END, 1)[0] + END if BEGIN in old else ""
        text = (
            "# Throughput of the Brownian stepper\n\n"
            + BACKENDS_INTRO
            + kept
            + "\n"
            + COMPILED_LEVERS
            + "## The SNES backend in detail\n\n"
            "Written by `benchmarks/bench_throughput.py`. The paper's filament (L0 = 20 µm, "
            "293 K, pinned–roller, τ = 1 pN, Δt = 0.01 s), default scheme "
            "(implicit_euler_gibbs), MIP tangent, solver rtol = 1e-6, "
            '`solver.backend = "snes"` (the sections below time and instrument the SNES '
            "path); one core per process (OPENBLAS_NUM_THREADS=1) on a 2-core machine shared "
            "with other jobs: compare numbers within this part, which come from one run.\n\n"
            + body
            + "\n## Where the time goes\n\n"
            + prose
            + f"\n\n![throughput]({rel})\n\n"
            + STATIC_NOTES.format(levers=_table(LEVERS))
        )
        doc.write_text(text)


if __name__ == "__main__":
    main()
