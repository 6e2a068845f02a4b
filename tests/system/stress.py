"""Numerical stability under stress: where the solver breaks, and what a user then sees.

Every case is a scene run the way a user runs it (``fenics-filament run`` in a
subprocess, its exit code and its last line of stderr kept), or, where the
check needs the solver's internals (the energy balance of a relaxation, a
release from a rolled-up state), the library driven directly. Each row of the
table in docs/stress.md records: finished or not, Newton iterations per step
(mean, max), refined steps and their deepest substep level, Newton steps the
rotation limit shortened, the invariants it kept, the wall time and, if it
stopped, the message the user saw.

Invariants, wherever they apply:

- **bc**: the Dirichlet constraints hold exactly in the final state (pinned
  ends at their support, the roller at y = 0, a clamp's rotation 0);
- **finite**: no NaN or inf in any HDF5 dataset the run wrote (time series,
  XDMF data), nor in the summary's ⟨ΔL⟩;
- **ΔL**: ⟨ΔL⟩ within 4 of its error bars of the exact statistics of the
  scheme on the linearised FE chain (``theory.deviation_in_stderr``), where
  the summary has one (no potential, a plateaued error bar);
- **energy** (T = 0): the stored energy released against the energy the drag
  dissipated, Σ Δwᵀ C Δw / Δt: implicit Euler's excess (its numerical
  dissipation) falls with Δt, the split midpoint's balance is within 1 %.

Run (from the repository root)::

    .venv/bin/python tests/system/stress.py                    # the whole table, ~15 min
    .venv/bin/mpirun -n 2 .venv/bin/python tests/system/stress.py   # dealt to 2 ranks: ~10 min
    .venv/bin/python tests/system/stress.py --quick      # 5 cases, < 1 min (the default suite)
    .venv/bin/python tests/system/stress.py --only temperature # one group
    .venv/bin/python tests/system/stress.py --markdown docs/stress.md   # rewrite the table there

``--out DIR`` keeps every run's folder (default: a temporary folder, removed);
``--json FILE`` writes the rows. Exit code 1 if a row marked as expected to
finish did not, or broke an invariant.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
CLI = [sys.executable, "-m", "fenics_filament.cli"]
ROOM = 293.0
SCHEMES = ("implicit_euler_gibbs", "implicit_euler")
BEGIN, END = "<!-- stress-table:begin -->", "<!-- stress-table:end -->"


# -- scenes ---------------------------------------------------------------------------


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(float(v)) if isinstance(v, float) else str(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{k} = {_toml_value(x)}" for k, x in v.items()) + " }"
    raise TypeError(f"no TOML for {v!r}")


def toml_dumps(scene: dict) -> str:
    """A scene mapping (sections of scalars, lists and inline tables) as TOML."""
    lines = []
    for section, table in scene.items():
        lines.append(f"[{section}]")
        lines += [f"{k} = {_toml_value(v)}" for k, v in table.items()]
        lines.append("")
    return "\n".join(lines)


def relaxation_steps(dt, tension=1.0, length=5.0, kappa=0.0559, zeta=4e-3 * math.pi):
    """(steps, burn_in): 40 and 5 slowest relaxation times 1/λ1 of the pinned filament,
    λ1 = (κ z1⁴ + τ z1²)/ζ⊥, at least 2000 and 100 steps, at most 20 000."""
    z = math.pi / length
    rate = (kappa * z**4 + max(tension, 0.0) * z**2) / zeta
    steps = min(max(2000, math.ceil(40 / (rate * dt))), 20_000)
    return steps, min(max(100, math.ceil(5 / (rate * dt))), steps // 4)


def stress_scene(
    *,
    scheme="implicit_euler_gibbs",
    dt=0.01,
    steps=None,
    burn_in=None,
    temperature=ROOM,
    tension=1.0,
    length=5.0,
    elements=50,
    count=1,
    systems=1,
    potential=None,
    left=None,
    right=None,
):
    """The stress filament: the paper's section (E, I), 5 µm, 50 elements, pinned–roller,
    τ = 1 pN, 293 K, Δt = 0.01 s; steps and burn-in from `relaxation_steps`."""
    if steps is None:
        steps, burn_in = relaxation_steps(dt, tension, length)
    scene = {
        "filament": {"length": length, "elements": elements, "count": count, "spacing": 10.0},
        "supports": {
            "left": left or {"type": "pinned"},
            "right": right or {"type": "roller", "force": [tension, 0.0]},
        },
        "environment": {"temperature": temperature},
        "time": {"dt": dt, "steps": steps, "burn_in": burn_in, "scheme": scheme},
        "solver": {"rtol": 1e-6},
        "ensemble": {"systems": systems, "seed": 1},
        "output": {"xdmf": True},
    }
    if potential is not None:
        scene["potential"] = potential
    return scene


#: The paper's exponential potential (V0 = 0.175 pN, ξ = 1.6 µm) at its mode density
#: around the 5 µm filament (16 × 14 modes on a 9 × 10 µm sine box), Hermite tables.
def exponential(scale=1.0):
    from fenics_filament.potentials.parameters import paper_exponential_potential

    return paper_exponential_potential(length=5.0, count=1, amplitude_scale=scale, seed=3)


#: Energy-controlled field at a fine mode cut-off (k_max = 25/ξ with ξ = 1 µm): its steepest
#: gradients.
def energy_fine(scale=1.0):
    return {
        "kind": "energy_controlled",
        "amplitude": 0.175 * scale,
        "correlation_length": 1.0,
        "box": [9.0, 10.0],
        "modes": [72, 80],
        "origin": [-2.0, -5.0],
        "seed": 3,
        "evaluation": "hermite_table",
    }


def _advised_dt(scene: dict) -> float:
    """The Δt the step-size guard names for ``scene`` (parsed from its message)."""
    import re

    from fenics_filament.errors import SceneError
    from fenics_filament.plan import resolve
    from fenics_filament.scene import scene_from_mapping

    try:
        resolve(scene_from_mapping(scene))
    except SceneError as exc:
        return float(re.search(r"lower time.dt to ≤ ([0-9.e+-]+) s", str(exc)).group(1))
    return scene["time"]["dt"]


@dataclass
class Case:
    group: str
    name: str
    scene: dict | None = None
    kind: str = "cli"  # cli | release | soak | kill | disk
    expect: str = "finish"  # finish | refuse | any
    quick: bool = False
    timeout: float = 900.0
    options: dict = field(default_factory=dict)


def cases() -> list[Case]:
    out: list[Case] = []
    for s in SCHEMES:
        short = "IE-Gibbs" if s == "implicit_euler_gibbs" else "IE"
        # Time step: 1e-4 s (100 steps per slowest relaxation time) to 1 s (30 times it).
        for dt in (1e-4, 1e-3, 1e-2, 1e-1, 1.0):
            out.append(
                Case(
                    "time step",
                    f"{short}, Δt = {dt:g} s",
                    stress_scene(scheme=s, dt=dt),
                    quick=(dt == 1.0 and s == SCHEMES[0]),
                )
            )
        # Tension, and compression beyond the Euler load π²κ/L² ≈ 0.022 pN.
        for tau in (0.0, 0.1, 10.0, 50.0, -0.05):
            label = f"τ = {tau:g} pN" + (" (2.3× Euler, buckling)" if tau < 0 else "")
            out.append(Case("tension", f"{short}, {label}", stress_scene(scheme=s, tension=tau)))
        # Temperature: ℓ_P = 14 µm × 293 K / T.
        for factor, length in ((10, 5.0), (100, 5.0), (100, 1.0)):
            out.append(
                Case(
                    "temperature",
                    f"{short}, {factor}× room T, L = {length:g} µm",
                    stress_scene(scheme=s, temperature=factor * ROOM, length=length),
                    expect="refuse" if (factor == 100 and s != "implicit_euler") else "finish",
                    quick=(factor == 100 and length == 1.0),
                )
            )
            if factor == 100 and s != "implicit_euler":
                # What the guard advises: the Δt at which the tangent turns 0.7 rad per step.
                dt = _advised_dt(stress_scene(scheme=s, temperature=factor * ROOM, length=length))
                out.append(
                    Case(
                        "temperature",
                        f"{short}, {factor}× room T, L = {length:g} µm, advised Δt = {dt:.1e} s",
                        stress_scene(
                            scheme=s, temperature=factor * ROOM, length=length, dt=dt,
                            steps=2000, burn_in=500,
                        ),
                    )
                )  # fmt: skip
        # Elements per filament.
        for n, steps in ((10, 2000), (100, 2000), (1000, 600), (5000, 200)):
            out.append(
                Case(
                    "elements",
                    f"{short}, {n} elements",
                    stress_scene(scheme=s, elements=n, steps=steps, burn_in=steps // 4),
                    quick=(n == 10 and s == SCHEMES[1]),
                )
            )
        # The paper's potentials, up to 100× their amplitude.
        for scale in (1, 10, 100):
            out.append(
                Case(
                    "potential",
                    f"{short}, exponential × {scale}",
                    stress_scene(scheme=s, potential=exponential(scale), steps=1000, burn_in=200),
                    expect="any" if scale == 100 else "finish",
                )
            )
        out.append(
            Case(
                "potential",
                f"{short}, energy-controlled, k_max = 25/ξ",
                stress_scene(scheme=s, potential=energy_fine(), steps=1000, burn_in=200),
            )
        )
        # Large deflections: a cantilever under a tip load PL²/EI = 10 under noise; a
        # filament rolled to a full circle by an end moment, released (T = 0 and 293 K).
        kappa = 0.0559  # κ = E·I of the paper's filament, pN·µm²
        out.append(
            Case(
                "large deflection",
                f"{short}, tip load PL²/EI = 10, 293 K",
                stress_scene(
                    scheme=s,
                    left={"type": "clamped"},
                    right={"type": "free", "force": [0.0, 10 * kappa / 25.0]},
                ),
            )
        )
        out.append(
            Case(
                "large deflection",
                f"{short}, full circle released, 293 K",
                kind="release",
                options={"scheme": s, "temperature": ROOM},
            )
        )
    # At T = 0 implicit Euler with Gibbs noise is implicit Euler: the relaxation's energy
    # balance for implicit Euler and the split midpoint.
    for s, short in (("implicit_euler", "IE"), ("midpoint", "midpoint")):
        out.append(
            Case(
                "large deflection",
                f"{short}, full circle released, 0 K",
                kind="release",
                options={"scheme": s, "temperature": 0.0},
                quick=(s == "implicit_euler"),
            )
        )
    out.append(
        Case("soak", "IE-Gibbs, main job's filament, 10⁵ steps", kind="soak", timeout=3600.0)
    )
    out.append(Case("faults", "kill -9 of rank 1 of mpirun -n 2, then --resume", kind="kill"))
    out.append(
        Case(
            "faults",
            "disk full while writing (256 kB tmpfs), then --resume elsewhere",
            kind="disk",
            expect="stop",
        )
    )
    return out


# -- running a case -------------------------------------------------------------------


def _child_env() -> dict:
    """The environment of a child run: without the MPI launcher's variables (a singleton)."""
    env = {
        k: v
        for k, v in os.environ.items()
        if not k.startswith(("PMI_", "PMIX_", "HYDRA_", "MPIR_", "MPICH_", "OMPI_"))
    }
    env.setdefault("OMP_NUM_THREADS", "1")
    return env


def _spawn(argv, timeout, cwd=None, env=None):
    """Run ``argv``; return (exit code, stderr, wall s, peak RSS MB) — RSS of this child only."""
    start = time.perf_counter()
    with tempfile.TemporaryFile(mode="w+") as err:
        proc = subprocess.Popen(
            argv, stdout=subprocess.DEVNULL, stderr=err, cwd=cwd, env=env or _child_env()
        )
        deadline = start + timeout
        while True:
            pid, status, usage = os.wait4(proc.pid, os.WNOHANG)
            if pid:
                break
            if time.perf_counter() > deadline:
                proc.kill()
                pid, status, usage = os.wait4(proc.pid, 0)
                status = -1
                break
            time.sleep(0.05)
        proc.returncode = os.waitstatus_to_exitcode(status) if status != -1 else -9
        err.seek(0)
        stderr = err.read()
    return proc.returncode, stderr, time.perf_counter() - start, usage.ru_maxrss / 1024.0


def _last_line(stderr: str) -> str:
    lines = [ln for ln in stderr.strip().splitlines() if ln.startswith("fenics-filament:")]
    return lines[-1] if lines else ""


def _finite_outputs(out: Path) -> bool:
    import h5py

    def finite(_name, obj) -> bool | None:
        if isinstance(obj, h5py.Dataset) and obj.dtype.kind == "f":
            if not np.all(np.isfinite(obj[()])):
                return True  # a non-None value stops the visit
        return None

    for h5 in out.rglob("*.h5"):
        with h5py.File(h5, "r") as f:
            if f.visititems(finite):
                return False
    # The JSON files are written by io.output.write_json, which spells a non-finite
    # float as a string ("nan" is legitimate there: an error bar of one sample), so
    # the number a run is for is checked instead: ⟨ΔL⟩ of the summary.
    summary = out / "summary.json"
    if summary.exists():
        mean = json.loads(summary.read_text()).get("excess_length", {}).get("mean")
        if mean is not None and not (isinstance(mean, int | float) and math.isfinite(mean)):
            return False
    return True


def _dirichlet_holds(out: Path, scene: dict) -> bool | None:
    """Exact Dirichlet values in every system's final XDMF state (None: nothing written)."""
    import h5py

    files = sorted((out / "xdmf").glob("system_*.h5"))
    if not files:
        return None
    from fenics_filament.scene import scene_from_mapping

    resolved = scene_from_mapping(scene)
    x0, length = resolved.filament.origin[0], resolved.filament.length
    ends = {x0: resolved.supports.left.type, x0 + length: resolved.supports.right.type}
    for path in files:
        with h5py.File(path, "r") as h:
            X = h["Mesh/mesh/geometry"][()]
            disp = h["Function/displacement"]
            rot = h["Function/rotation"]
            last = sorted(disp.keys(), key=lambda k: float(k.replace("_", ".")))[-1]
            u, theta = disp[last][()], rot[last][()].ravel()
            for x_end, kind in ends.items():
                at = np.isclose(X[:, 0], x_end, atol=1e-9)
                if kind in ("pinned", "clamped") and np.any(u[at, :2] != 0.0):
                    return False
                if kind == "clamped" and np.any(theta[at] != 0.0):
                    return False
                if kind == "roller" and np.any(u[at, 1] != 0.0):
                    return False
    return True


def _row(case: Case, **values) -> dict:
    row = {
        "group": case.group,
        "case": case.name,
        "expect": case.expect,
        "finished": False,
        "its_mean": None,
        "its_max": None,
        "refined": None,
        "depth": None,
        "limited": None,
        "invariants": {},
        "wall": None,
        "message": "",
    }
    row.update(values)
    return row


def _newton_columns(newton: dict) -> dict:
    return {
        "its_mean": newton.get("iterations_per_step"),
        "its_max": newton.get("max_iterations"),
        "refined": newton.get("refined_steps"),
        "depth": newton.get("max_depth"),
        "limited": newton.get("limited_newton_steps"),
    }


def _delta_l_check(summary: dict):
    theory = summary.get("theory") or {}
    dev = theory.get("deviation_in_stderr")
    if dev is None or "chain_scheme" not in theory:
        return None
    if summary.get("excess_length", {}).get("filaments_without_plateau"):
        return None  # the error bar is not trustworthy: no verdict
    return bool(abs(dev) <= 4.0)


def run_cli_case(case: Case, work: Path) -> dict:
    work.mkdir(parents=True, exist_ok=True)
    scene_path = work / "scene.toml"
    scene_path.write_text(toml_dumps(case.scene))
    out = work / "out"
    code, stderr, wall, rss = _spawn(
        [*CLI, "run", str(scene_path), "--out", str(out), "--overwrite", "--no-progress"],
        case.timeout,
        cwd=ROOT,
    )
    row = _row(case, finished=code == 0, wall=wall, rss_mb=rss, exit_code=code)
    row["message"] = _last_line(stderr) if code != 0 else ""
    if code == -9:
        row["message"] = f"(timeout after {case.timeout:.0f} s)"
    summary_path = out / "summary.json"
    if out.exists():
        row["invariants"]["finite"] = _finite_outputs(out)
    if summary_path.exists():
        summary = json.loads(summary_path.read_text())
        row.update(_newton_columns(summary.get("newton", {})))
        row["invariants"]["bc"] = _dirichlet_holds(out, case.scene)
        row["invariants"]["ΔL"] = _delta_l_check(summary)
        row["mean_dl"] = summary.get("excess_length", {}).get("mean")
        theory = summary.get("theory") or {}
        row["deviation"] = theory.get("deviation_in_stderr")
    elif (out / "checkpoint").exists():
        row["invariants"]["checkpoint"] = _checkpoints_readable(out)
    return row


def _checkpoints_readable(out: Path) -> bool | None:
    from fenics_filament.ensemble.checkpoint import load_checkpoint

    files = sorted((out / "checkpoint").glob("system_*.npz"))
    files = [f for f in files if ".tmp" not in f.name]
    if not files:
        return None
    try:
        for f in files:
            snap = load_checkpoint(f)
            if not np.all(np.isfinite(snap.state)):
                return False
    except Exception:  # noqa: BLE001  (unreadable is the answer)
        return False
    return True


# -- in-process cases: release of a rolled-up filament -----------------------------------


def run_release(case: Case, work: Path) -> dict:
    """Clamped–free 5 µm filament rolled to a full circle by M = 2πκ/L, then released.

    At T = 0 the energy balance of the relaxation over 0.4 s is checked at two
    time steps: the stored energy released against the energy the drag
    dissipated, Σ_n Δwᵀ C Δw/Δt (C Δw/Δt is the step's drag residual, assembled
    and dotted with Δw). Implicit Euler releases more than its drag term
    dissipates — the rest is the scheme's own numerical dissipation, which must
    fall with Δt (slowly here: the released boundary layer at the free end has
    λΔt ≫ 1, far from the asymptotic regime); the split midpoint balances the
    two to within 1 %.
    """
    scheme, temperature = case.options["scheme"], case.options["temperature"]
    start = time.perf_counter()
    plans = [(1e-3, 400), (1e-4, 4000)] if temperature == 0 else [(1e-3, 400)]
    results = [_release(scheme, temperature, dt, steps) for dt, steps in plans]
    first = results[0]
    row = _row(case, finished=all(r["finished"] for r in results), message=first["message"])
    row["wall"] = time.perf_counter() - start
    row.update(_newton_columns(first["newton"]))
    row["invariants"]["bc"] = all(r["bc"] for r in results)
    row["invariants"]["finite"] = all(r["finite"] for r in results)
    row["rolled_tip_gap_um"] = first["tip_gap"]
    if temperature == 0:
        imbalance = [r["imbalance"] for r in results]
        row["energy_imbalance"] = dict(zip(("dt=1e-3", "dt=1e-4"), imbalance, strict=True))
        if scheme == "implicit_euler":
            ok = imbalance[0] > imbalance[1] > -1e-3
        else:
            ok = max(abs(x) for x in imbalance) < 1e-2
        row["invariants"]["energy"] = bool(ok)
        row["message"] = row["message"] or (
            "released − dissipated: "
            + ", ".join(f"{x:+.2%} of released at Δt = {dt:g} s" for x, (dt, _) in
                        zip(imbalance, plans, strict=True))
        )  # fmt: skip
    return row


def _release(scheme: str, temperature: float, dt: float, steps: int) -> dict:
    import dolfinx_solver  # noqa: F401

    from dolfinx import fem

    from fenics_filament.ensemble.tasks import brownian_stepper
    from fenics_filament.fe.system import FilamentSystem
    from fenics_filament.physics.overdamped import StepFailure
    from fenics_filament.physics.static import solve_static
    from fenics_filament.scene import scene_from_mapping

    length, kappa = 5.0, 0.0559
    scene = scene_from_mapping(
        {
            "filament": {"length": length, "elements": 100},
            "supports": {
                "left": {"type": "clamped"},
                "right": {"type": "free", "moment": 2 * math.pi * kappa / length},
            },
            "environment": {"temperature": temperature},
            "solver": {"rtol": 1e-10, "load_increments": 8},
            "time": {"dt": dt, "steps": steps, "scheme": scheme},
        }
    )
    system = FilamentSystem(scene.filament, scene.supports)
    solve_static(system, scene.solver)
    energy_form = fem.form(system.stored_energy())
    tip = system.nodal_positions()[np.argmax(system.node_coordinates[:, 0])]
    system.right_load.x.array[:] = 0.0  # release
    stepper = brownian_stepper(scene, solver=scene.solver, seed=2, system=system)
    drag_form = fem.form(stepper._forms.drag_form)
    e0 = fem.assemble_scalar(energy_form)
    dissipated, message, finished = 0.0, "", True
    try:
        for k in range(steps):
            before = system.w.x.array.copy()
            stepper.step(k)
            if temperature == 0:
                stepper.w_n.x.array[:] = before  # the drag residual of this step
                stepper.dt.value = dt  # (of the whole step, had it been substepped)
                r = fem.assemble_vector(drag_form).array
                dissipated += float(r @ (system.w.x.array - before))
    except StepFailure as exc:
        finished, message = False, f"fenics-filament: run failed ({exc})"
    released = e0 - fem.assemble_scalar(energy_form)
    a = system.w.x.array
    left = np.argmin(system.node_coordinates[:, 0])
    return {
        "finished": finished,
        "message": message,
        "newton": stepper.statistics.to_dict(),
        "bc": bool(np.all(a[system.node_dofs[left]] == 0.0)),
        "finite": bool(np.all(np.isfinite(a))),
        "tip_gap": float(np.hypot(*tip[:2])),  # a full circle brings the tip back to 0
        "imbalance": (released - dissipated) / released if temperature == 0 else None,
    }


# -- soak and faults ---------------------------------------------------------------


def run_soak(case: Case, work: Path) -> dict:
    """10⁵ steps of the main job's filament (400 elements, τ = 1 pN, Δt = 0.01 s).

    Peak RSS against a 10⁴-step run of the same scene; stopped once by SIGINT
    at 40 % (its checkpoint read back) and continued with ``--resume``.
    """
    from fenics_filament.scene import MAIN_SCENE

    work.mkdir(parents=True, exist_ok=True)
    rows = {}
    for steps in (10_000, 100_000):
        scene = json.loads(json.dumps(MAIN_SCENE))
        scene["filament"]["count"] = 1
        scene["time"].update(steps=steps, burn_in=300)
        scene["output"] = {"xdmf": True}
        path = work / f"soak_{steps}.toml"
        path.write_text(toml_dumps(scene))
        out = work / f"out_{steps}"
        argv = [*CLI, "run", str(path), "--out", str(out), "--overwrite", "--no-progress"]
        if steps == 100_000:
            # Interrupt at ~40 %, read the checkpoint, resume.
            env = _child_env()
            env["FENICS_FILAMENT_CHECKPOINT_EVERY"] = "5000"
            proc = subprocess.Popen(argv, cwd=ROOT, env=env, stderr=subprocess.DEVNULL)
            t_per_step = rows[10_000]["wall"] / 10_000
            time.sleep(max(5.0, 0.4 * steps * t_per_step))
            proc.send_signal(signal.SIGINT)
            proc.wait()
            readable = _checkpoints_readable(out)
            code, stderr, wall, rss = _spawn(
                [*CLI, "run", str(path), "--out", str(out), "--resume", "--no-progress"],
                case.timeout,
                cwd=ROOT,
                env=env,
            )
            rows[steps] = {"code": code, "stderr": stderr, "wall": wall, "rss": rss}
            rows[steps]["checkpoint"] = readable
        else:
            code, stderr, wall, rss = _spawn(argv, case.timeout, cwd=ROOT)
            rows[steps] = {"code": code, "stderr": stderr, "wall": wall, "rss": rss}
        rows[steps]["out"] = out
        rows[steps]["scene"] = scene
    big = rows[100_000]
    row = _row(case, finished=big["code"] == 0, wall=big["wall"], message=_last_line(big["stderr"]))
    summary_path = big["out"] / "summary.json"
    if summary_path.exists():
        summary = json.loads(summary_path.read_text())
        row.update(_newton_columns(summary["newton"]))
        row["invariants"]["bc"] = _dirichlet_holds(big["out"], big["scene"])
        row["invariants"]["ΔL"] = _delta_l_check(summary)
        row["mean_dl"] = summary["excess_length"]["mean"]
        row["deviation"] = summary["theory"].get("deviation_in_stderr")
        el, theory = summary["excess_length"], summary["theory"]
        row["message"] = row["message"] or (
            f"⟨ΔL⟩ = {el['mean']:.5f} ± {el['stderr']:.5f} µm against the chain's Gibbs "
            f"{theory['chain_gibbs']:.5f} µm ({row['deviation']:+.1f} SE: the +1.3 % "
            "frozen-mode metric effect, docs/dynamics.md); peak RSS "
            f"{rows[10_000]['rss']:.0f} MB (10⁴ steps), {big['rss']:.0f} MB (10⁵, resumed)"
        )
    row["invariants"]["finite"] = _finite_outputs(big["out"])
    row["invariants"]["checkpoint"] = big["checkpoint"]
    row["rss_mb"] = {"1e4 steps": rows[10_000]["rss"], "1e5 steps (resumed part)": big["rss"]}
    # The ΔL series is kept in memory (~120 B per step): 9·10⁴ steps ≈ 11 MB; more is a leak.
    row["invariants"]["memory"] = bool(big["rss"] - rows[10_000]["rss"] < 40.0)
    return row


def _mpirun() -> list[str] | None:
    exe = Path(sys.executable).with_name("mpirun")
    return [str(exe)] if exe.exists() else None


def run_kill(case: Case, work: Path) -> dict:
    """kill -9 of rank 1 of an ``mpirun -n 2`` ensemble mid-run, then ``--resume``.

    The resumed summary must equal, apart from wall times and rank counts, the
    summary of an uninterrupted run of the same scene.
    """
    launcher = _mpirun()
    if launcher is None:
        return _row(case, message="(skipped: no mpirun next to the Python executable)")
    work.mkdir(parents=True, exist_ok=True)
    scene = stress_scene(steps=4000, burn_in=200, systems=4, count=2)
    scene["output"] = {"xdmf": False}
    path = work / "scene.toml"
    path.write_text(toml_dumps(scene))
    ref, out = work / "uninterrupted", work / "killed"
    start = time.perf_counter()
    env = _child_env()
    env["FENICS_FILAMENT_CHECKPOINT_EVERY"] = "500"
    base = [*launcher, "-n", "2", *CLI, "run", str(path), "--no-progress"]
    code_ref, err_ref, _, _ = _spawn([*base, "--out", str(ref)], case.timeout, ROOT, env)
    proc = subprocess.Popen(
        [*base, "--out", str(out)],
        cwd=ROOT,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    # Wait for the first checkpoints, then kill the rank-1 Python process.
    deadline = time.perf_counter() + case.timeout
    while time.perf_counter() < deadline and not list((out / "checkpoint").glob("system_*.npz")):
        time.sleep(0.2)
    time.sleep(1.0)
    victims = _rank_pids(proc.pid, rank=1)
    for pid in victims:
        os.kill(pid, signal.SIGKILL)
    killed_err, _ = proc.communicate(timeout=case.timeout)
    code_res, err_res, _, _ = _spawn(
        [*base, "--out", str(out), "--resume"], case.timeout, ROOT, env
    )
    row = _row(case, wall=time.perf_counter() - start)
    row["finished"] = code_res == 0 and code_ref == 0 and bool(victims)
    launcher_says = [ln.strip("= ").strip() for ln in killed_err.splitlines() if "EXIT" in ln]
    row["message"] = _last_line(killed_err) or ("mpirun: " + "; ".join(launcher_says))
    if code_res == 0 and code_ref == 0:
        a = json.loads((ref / "summary.json").read_text())
        b = json.loads((out / "summary.json").read_text())
        row["invariants"]["summary equal"] = _strip(a) == _strip(b)
        row["invariants"]["finite"] = _finite_outputs(out)
        row.update(_newton_columns(b["newton"]))
    else:
        row["message"] += f" | resume: {_last_line(err_res) or _last_line(err_ref)}"
    return row


def _strip(d):
    if isinstance(d, dict):
        return {
            k: _strip(v)
            for k, v in d.items()
            if "wall_time" not in k and k not in ("ranks", "rank", "resumed", "figures")
        }
    if isinstance(d, list):
        return [_strip(v) for v in d]
    return d


def _rank_pids(root: int, rank: int) -> list[int]:
    """PIDs of the Python processes under ``root`` whose PMI_RANK is ``rank``."""
    found = []
    for proc in Path("/proc").iterdir():
        if not proc.name.isdigit():
            continue
        try:
            env = (proc / "environ").read_bytes().split(b"\0")
            cmd = (proc / "cmdline").read_bytes()
        except OSError:
            continue
        if f"PMI_RANK={rank}".encode() in env and b"fenics_filament" in cmd:
            found.append(int(proc.name))
    return found


def run_disk(case: Case, work: Path) -> dict:
    """A run whose output folder is a 256 kB tmpfs: the disk fills while it writes.

    Needs root (mount); the row says so where it cannot mount.
    """
    work.mkdir(parents=True, exist_ok=True)
    mount = work / "tmpfs"
    mount.mkdir(exist_ok=True)
    done = subprocess.run(
        ["mount", "-t", "tmpfs", "-o", "size=256k", "tmpfs", str(mount)],
        capture_output=True,
        text=True,
    )
    if done.returncode != 0:
        return _row(case, message=f"(skipped: cannot mount a tmpfs: {done.stderr.strip()})")
    try:
        scene = stress_scene(steps=3000, burn_in=100, systems=6, count=1, elements=200)
        scene["output"] = {"xdmf": True, "every": 50}
        path = work / "scene.toml"
        path.write_text(toml_dumps(scene))
        env = _child_env()
        env["FENICS_FILAMENT_CHECKPOINT_EVERY"] = "200"
        out = mount / "out"
        code, stderr, wall, rss = _spawn(
            [*CLI, "run", str(path), "--out", str(out), "--no-progress"], case.timeout, ROOT, env
        )
        row = _row(case, finished=code == 0, wall=wall, message=_last_line(stderr))
        row["exit_code"] = code
        row["invariants"]["checkpoint"] = _checkpoints_readable(out)
        row["invariants"]["no partial file"] = not list(out.rglob("*.tmp.npz"))
        row["invariants"]["one line"] = "Traceback" not in stderr
        # Free space: move what was written to a disk with room, and continue there.
        moved = work / "moved"
        shutil.rmtree(moved, ignore_errors=True)
        shutil.copytree(out, moved)
    finally:
        subprocess.run(["umount", str(mount)], capture_output=True)
    code, stderr, wall, _ = _spawn(
        [*CLI, "run", str(path), "--out", str(moved), "--resume", "--no-progress"],
        case.timeout,
        ROOT,
        env,
    )
    row["invariants"]["resumed"] = code == 0
    row["wall"] += wall
    return row


RUNNERS = {
    "cli": run_cli_case,
    "release": run_release,
    "soak": run_soak,
    "kill": run_kill,
    "disk": run_disk,
}


def run_case(case: Case, work: Path) -> dict:
    shutil.rmtree(work, ignore_errors=True)  # nothing of an earlier run is read as this one's
    try:
        return RUNNERS[case.kind](case, work)
    except Exception as exc:  # noqa: BLE001  (a broken case is a row, not a crash)
        return _row(case, message=f"(stress harness error: {type(exc).__name__}: {exc})")


def verdict(row: dict) -> bool:
    """Does the row meet what was expected of it?"""
    broken = any(v is False for v in row["invariants"].values())
    if row["expect"] == "refuse":
        return (not row["finished"]) and row.get("exit_code") == 2 and not broken
    if row["expect"] == "stop":  # a clean stop: one line, exit code 1, nothing broken
        return (
            not row["finished"]
            and row.get("exit_code") == 1
            and row["message"].startswith("fenics-filament:")
            and not broken
        )
    if row["expect"] == "any":
        return not broken and (row["finished"] or bool(row["message"]))
    if row["message"].startswith("(skipped"):
        return True
    return row["finished"] and not broken


# -- the table -------------------------------------------------------------------------


def _fmt(v, spec):
    return "—" if v is None else format(v, spec)


def markdown(rows: list[dict]) -> str:
    head = (
        "| group | case | finished | it/step (mean, max) | refined (depth) | limited "
        "| invariants | wall | message |\n|---|---|---|---|---|---|---|---|---|"
    )
    lines = [head]
    for r in rows:
        inv = ", ".join(
            f"{k} {'✓' if v else '✗'}" for k, v in r["invariants"].items() if v is not None
        )
        its = (
            f"{_fmt(r['its_mean'], '.1f')}, {_fmt(r['its_max'], 'd')}"
            if r["its_mean"] is not None
            else "—"
        )
        refined = f"{r['refined']} ({r['depth']})" if r["refined"] is not None else "—"
        finished = "yes" if r["finished"] else ("refused" if r.get("exit_code") == 2 else "no")
        if not verdict(r):
            finished += " **!**"
        message = r["message"].replace("|", "\\|")
        lines.append(
            f"| {r['group']} | {r['case']} | {finished} | {its} | {refined} "
            f"| {_fmt(r['limited'], 'd')} | {inv or '—'} | {_fmt(r['wall'], '.1f')} s "
            f"| {message} |"
        )
    return "\n".join(lines)


def write_markdown(path: Path, table: str, command: str, total: float) -> None:
    text = path.read_text() if path.exists() else f"{BEGIN}\n{END}\n"
    stamp = (
        f"Made by `{command}` on {time.strftime('%Y-%m-%d')} "
        f"({os.cpu_count()} cores, {total / 60:.1f} min in all).\n\n"
    )
    before, rest = text.split(BEGIN, 1)
    _, after = rest.split(END, 1)
    path.write_text(f"{before}{BEGIN}\n{stamp}{table}\n{END}{after}")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="the few cases of the default suite")
    parser.add_argument("--only", help="run one group (e.g. 'temperature')")
    parser.add_argument("--out", help="keep every run's folder here")
    parser.add_argument("--json", help="write the rows to this JSON file")
    parser.add_argument("--markdown", help="rewrite the table in this Markdown file")
    args = parser.parse_args(argv)

    try:
        from mpi4py import MPI

        comm = MPI.COMM_WORLD
    except ImportError:  # pragma: no cover
        comm = None
    rank, size = (comm.rank, comm.size) if comm is not None else (0, 1)

    chosen = [c for c in cases() if (c.quick or not args.quick)]
    if args.only:
        chosen = [c for c in chosen if c.group == args.only]
    root = Path(args.out) if args.out else Path(tempfile.mkdtemp(prefix="ff_stress_"))
    start = time.perf_counter()
    mine = []
    for i, case in enumerate(chosen):
        if i % size != rank:
            continue
        row = run_case(case, root / f"case_{i:02d}")
        row["index"] = i
        mine.append(row)
        print(f"[rank {rank}] {case.group}: {case.name}: "
              f"{'ok' if verdict(row) else 'UNEXPECTED'} ({row['wall'] or 0:.1f} s)",
              flush=True)  # fmt: skip
    if comm is not None and size > 1:
        done = comm.Ibarrier()  # wait without spinning: the other ranks' cases need the cores
        while not done.Test():
            time.sleep(0.5)
    gathered = comm.gather(mine, root=0) if comm is not None and size > 1 else [mine]
    if not args.out:  # every rank made its own temporary folder
        shutil.rmtree(root, ignore_errors=True)
    if rank != 0:
        return 0
    rows = sorted((r for part in gathered for r in part), key=lambda r: r["index"])
    total = time.perf_counter() - start
    table = markdown(rows)
    print(table)
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=1, default=str))
    if args.markdown:
        command = "tests/system/stress.py" + (" --quick" if args.quick else "")
        if size > 1:
            command = f"mpirun -n {size} python {command}"
        write_markdown(Path(args.markdown), table, command, total)
    bad = [r for r in rows if not verdict(r)]
    for r in bad:
        print(f"UNEXPECTED: {r['group']}: {r['case']}: {r['message']}", file=sys.stderr)
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
