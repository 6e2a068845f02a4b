"""The burn-in an athermal start saves: end-load (straight) against athermal starts, same noise.

    .venv/bin/python benchmarks/bench_athermal_start.py \\
        [--tension 0.1] [--systems 4] [--steps 3000] [--elements 200] [--windows 15] \\
        [--out results/bench_athermal_start]

The paper's filament (L0 = 20 µm, 293 K, Δt = 0.01 s, 5 filaments per system) in
the paper's exponential potential (the scenes of
demos/excess_length_vs_tension.py, ``--elements`` elements). Every system runs
twice on the same thermal noise and realisation (common random numbers), once
from the static state of the end load (``ensemble.start = "end_load"``, today's
start) and once from its realisation's athermal equilibrium
(``"athermal"``). Per window of time: the ensemble mean ΔL (systems' filament
means) of each start and their paired difference d ± SE over the systems. The
end-load start's transient is d: ``settled`` is the start of the first window
from which every later |d| is below 2 SE; per filament, the two trajectories
(same noise, same field) merge: the merge time (within 1 % of ΔL for the rest of
the run) is the burn-in the end-load start needs more than the athermal one,
and a filament that never merges sits in another state for the whole run.
Prints a Markdown table and writes
``bench_athermal_start.json``.
"""

import argparse
import sys
import time
from pathlib import Path

import dolfinx_solver  # noqa: F401  (before dolfinx)
from mpi4py import MPI

import h5py
import numpy as np

from fenics_filament.ensemble.runner import run_scene
from fenics_filament.io.output import write_json

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_variance_reduction import paper_system_scene  # noqa: E402  (a sibling script)


def arguments(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--tension", type=float, default=0.1)
    parser.add_argument("--systems", type=int, default=4)
    parser.add_argument("--steps", type=int, default=3000)
    parser.add_argument("--elements", type=int, default=200)
    parser.add_argument("--windows", type=int, default=15)
    parser.add_argument(
        "--analyse", action="store_true", help="no runs: analyse the runs already in --out"
    )
    parser.add_argument("--resume", action="store_true", help="continue the runs in --out")
    parser.add_argument("--out", default="results/bench_athermal_start")
    return parser.parse_args(argv)


def scene_for(start, args):
    ensemble = {"systems": args.systems, "start": start}
    return paper_system_scene(args.tension, args.elements, args.steps, 0, ensemble)


def filament_series(folder: Path, systems: int) -> np.ndarray:
    """[systems × steps × filaments] ΔL."""
    out = []
    for k in range(systems):
        with h5py.File(folder / "timeseries" / f"system_{k:04d}.h5") as h5:
            out.append(h5["excess_length"][...])
    return np.array(out)


def merge_times(end, ath, dt, tolerance=0.01) -> list[float | None]:
    """Per filament: the time after which its two trajectories (same noise) stay within
    ``tolerance`` of its mean ΔL (athermal start) of each other; None: not in the run."""
    times = []
    n_sys, steps, count = end.shape
    for k in range(n_sys):
        for i in range(count):
            far = np.abs(end[k, :, i] - ath[k, :, i]) > tolerance * np.mean(np.abs(ath[k, :, i]))
            last = np.flatnonzero(far)
            if last.size and last[-1] == steps - 1:
                times.append(None)
            else:
                times.append(float((last[-1] + 1) * dt) if last.size else 0.0)
    return times


def main(argv=None):
    args = arguments(argv)
    out = Path(args.out) / f"tau_{args.tension:g}"
    filaments, walls = {}, {}
    for start in ("end_load", "athermal"):
        began = time.perf_counter()
        if not args.analyse:
            run_scene(
                scene_for(start, args), out / start, MPI.COMM_SELF,
                resume=args.resume, overwrite=not args.resume,
            )  # fmt: skip
        walls[start] = None if args.analyse else time.perf_counter() - began
        filaments[start] = filament_series(out / start, args.systems)
    series = {start: f.mean(axis=2) for start, f in filaments.items()}
    dt, n = 0.01, args.systems
    merged = merge_times(filaments["end_load"], filaments["athermal"], dt)
    done = [t for t in merged if t is not None]
    edges = np.linspace(0, args.steps, args.windows + 1).astype(int)
    rows = []
    for a, b in zip(edges[:-1], edges[1:], strict=True):
        end, ath = series["end_load"][:, a:b].mean(axis=1), series["athermal"][:, a:b].mean(axis=1)
        d = end - ath
        rows.append(
            {
                "t_start": a * dt,
                "t_end": b * dt,
                "end_load": float(end.mean()),
                "end_load_stderr": float(end.std(ddof=1) / np.sqrt(n)),
                "athermal": float(ath.mean()),
                "athermal_stderr": float(ath.std(ddof=1) / np.sqrt(n)),
                "difference": float(d.mean()),
                "difference_stderr": float(d.std(ddof=1) / np.sqrt(n)),
            }
        )
    settled = None
    for i in range(len(rows)):
        if all(abs(r["difference"]) < 2 * r["difference_stderr"] for r in rows[i:]):
            settled = rows[i]["t_start"]
            break
    report = {
        "arguments": vars(args),
        "rows": rows,
        "settled": settled,
        "merge_times": merged,
        "merge_time_median": float(np.median(done)) if done else None,
        "merge_time_max": max(done) if done else None,
        "never_merged": len(merged) - len(done),
        "wall_time": walls,
    }
    write_json(Path(args.out) / f"bench_athermal_start_tau_{args.tension:g}.json", report)
    print(f"τ = {args.tension:g} pN, {n} systems × 5 filaments, {args.elements} elements")
    print("| t [s] | ⟨ΔL⟩ end-load start [µm] | ⟨ΔL⟩ athermal start [µm] | difference [µm] |")
    print("|---|---|---|---|")
    for r in rows:
        print(
            f"| {r['t_start']:g}–{r['t_end']:g} | {r['end_load']:.4g} ± {r['end_load_stderr']:.2g} "
            f"| {r['athermal']:.4g} ± {r['athermal_stderr']:.2g} "
            f"| {r['difference']:.3g} ± {r['difference_stderr']:.2g} |"
        )
    print(f"settled (every later |d| < 2 SE) from t = {settled} s; wall {walls}")
    print(
        f"trajectories merged (within 1 % of ΔL, same noise): {len(done)} of {len(merged)} "
        f"filaments, median {report['merge_time_median']} s, max {report['merge_time_max']} s"
    )
    return report


if __name__ == "__main__":
    main()
