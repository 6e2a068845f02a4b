"""What the control variates buy: ρ, the variance reduction and the CPU cost of a target error.

    .venv/bin/python benchmarks/bench_variance_reduction.py \\
        [--tensions 0.1 1 10] [--systems 8] [--controls 64] [--steps 1500] [--burn-in 300] \\
        [--elements 200] [--start end_load] [--out results/bench_variance_reduction]

The paper's filament (L0 = 20 µm, 293 K, Δt = 0.01 s, 5 filaments per system)
in the paper's exponential potential (the scenes of
demos/excess_length_vs_tension.py, ``--elements`` elements), one run per
tension with ``ensemble.control_variate = "athermal_twin"`` and
``athermal_systems`` = ``--controls``. From each run's stored systems both
controls are evaluated on the same Brownian samples: the athermal twin (μ̂ from
the M twins) and the exact linear-response ΔL (μ exact), with
`analysis.control_variates.control_variate_mean`. The cost model
(docs/variance_reduction.md): c_b the wall time of one Brownian system's
trajectory (a system's ``wall_time``, its twin's solve not included), c_a
that of one athermal control; with the optimal split of a budget between n
Brownian systems and M controls, the CPU time of a target error falls by
``cost_ratio`` = 1 / (√(1 − ρ²) + ρ √(c_a/c_b))².
Prints a Markdown table and writes ``bench_variance_reduction.json``.
"""

import argparse
import json
from pathlib import Path

import dolfinx_solver  # noqa: F401  (before dolfinx)
from mpi4py import MPI

import numpy as np

from fenics_filament.analysis.control_variates import control_variate_mean
from fenics_filament.analysis.references import athermal_reference
from fenics_filament.ensemble.runner import run_scene
from fenics_filament.io.output import write_json
from fenics_filament.physics.athermal import linear_response_excess_lengths
from fenics_filament.potentials import sample_field
from fenics_filament.potentials.parameters import paper_exponential_potential
from fenics_filament.scene import scene_from_mapping


def arguments(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--tensions", type=float, nargs="+", default=[0.1, 1.0, 10.0])
    parser.add_argument("--systems", type=int, default=8, help="Brownian systems n")
    parser.add_argument("--controls", type=int, default=64, help="athermal controls M >= n")
    parser.add_argument("--steps", type=int, default=1500)
    parser.add_argument("--burn-in", type=int, default=300, dest="burn_in")
    parser.add_argument("--elements", type=int, default=200)
    parser.add_argument("--start", default="end_load", choices=["end_load", "athermal"])
    parser.add_argument(
        "--analyse", action="store_true", help="no runs: analyse the runs already in --out"
    )
    parser.add_argument("--resume", action="store_true", help="continue the runs in --out")
    parser.add_argument("--out", default="results/bench_variance_reduction")
    return parser.parse_args(argv)


def paper_system_scene(tension, elements, steps, burn_in, ensemble):
    """Five of the paper's filaments in the paper's potential under ``tension`` [pN] (the
    scenes of demos/excess_length_vs_tension.py), Δt = 0.01 s; ``ensemble``: its keys."""
    return scene_from_mapping(
        {
            "filament": {"length": 20.0, "elements": elements, "count": 5, "spacing": 10.0},
            "supports": {"right": {"type": "roller", "force": [tension, 0.0]}},
            "potential": paper_exponential_potential(),
            "time": {"dt": 0.01, "steps": steps, "burn_in": burn_in},
            "solver": {"rtol": 1e-6},
            "ensemble": {"seed": 5, **ensemble},
            "output": {"xdmf": False},
        }
    )


def scene_for(tau, args):
    ensemble = {
        "systems": args.systems,
        "control_variate": "athermal_twin",
        "athermal_systems": args.controls,
        "start": args.start,
    }
    return paper_system_scene(tau, args.elements, args.steps, args.burn_in, ensemble)


def cost_ratio(rho, c_a, c_b):
    """Plain CPU / CPU with the optimal n : M split, same target error (module docstring)."""
    return 1.0 / (np.sqrt(1.0 - rho**2) + abs(rho) * np.sqrt(c_a / c_b)) ** 2


def projection(tau, by_twin, by_lr, c_a, c_b, spread, thermal, residual, args) -> dict:
    """CPU hours of the issue's target error at this run length, and the optimal steps.

    Target: relative SE 5 % below 1 pN, 2 % from 1 pN up. Plain: n = s_y² / SE²
    systems of c_b each; with a control, the plain cost divided by its cost ratio
    (twin: the optimal M; linear response: 1 / (1 − ρ²), its cost ≈ 0). Optimal
    averaged steps per system S* = √(B v / a) (docs/variance_reduction.md): B the
    burn-in, v = (thermal variance of a system mean) · S, a the disorder variance
    left (plain: s_y² − thermal; twin: the residual − thermal; floored at the thermal).
    """
    target = (0.05 if tau < 1.0 else 0.02) * by_twin["plain_mean"]
    plain_hours = spread / target**2 * c_b / 3600.0
    twin_ratio = cost_ratio(by_twin["correlation"], c_a, c_b)
    averaged = args.steps - args.burn_in
    v = thermal * averaged
    steps = {}
    for name, left in (("plain", spread - thermal), ("twin", residual - thermal)):
        steps[f"optimal_steps_{name}"] = float(np.sqrt(args.burn_in * v / max(left, thermal)))
    return {
        "target_stderr": float(target),
        "cpu_hours_plain": float(plain_hours),
        "cpu_hours_twin": float(plain_hours / twin_ratio),
        "cpu_hours_linear_response": float(plain_hours * (1 - by_lr["correlation"] ** 2)),
        **steps,
    }


def measure(tau, args, out: Path) -> dict:
    scene = scene_for(tau, args)
    folder = out / f"tau_{tau:g}"
    if args.analyse:
        summary = json.loads((folder / "summary.json").read_text())
    else:
        summary = run_scene(
            scene, folder, MPI.COMM_SELF, resume=args.resume, overwrite=not args.resume
        )
    n = args.systems
    stored = [
        json.loads((folder / "systems" / f"system_{k:04d}.json").read_text())
        for k in range(args.controls)
    ]
    y = np.array([np.mean([f["mean"] for f in r["filaments"]]) for r in stored[:n]])
    twin = np.array([np.mean(r["athermal_twin"]["excess_length"]) for r in stored])
    lr = np.array(
        [np.mean(linear_response_excess_lengths(sample_field(scene.potential, k), scene))
         for k in range(n)]
    )  # fmt: skip
    c_a = float(np.mean([r["wall_time"] for r in stored[n:]])) if args.controls > n else 0.0
    c_b = float(np.mean([r["wall_time"] for r in stored[:n]]))  # the twin's solve not in it
    exact = athermal_reference(scene)["mean_excess_length"]
    by_twin = control_variate_mean(y, twin[:n], extra=twin[n:])
    by_lr = control_variate_mean(y, lr, mean=exact)
    # Thermal variance of a system mean: its filaments' block-averaging errors, combined.
    thermal = np.mean(
        [np.sum([f["stderr"] ** 2 for f in r["filaments"]]) / len(r["filaments"]) ** 2
         for r in stored[:n]]
    )  # fmt: skip
    spread = np.var(y, ddof=1)
    residual = spread * (1 - by_twin["correlation"] ** 2) * (n - 1) / (n - 2)
    tau_int = np.mean([f["tau_int_samples"] for r in stored[:n] for f in r["filaments"]])
    row = {
        "tension": tau,
        "systems": n,
        "controls": args.controls,
        "steps": args.steps,
        "burn_in": args.burn_in,
        "start": args.start,
        "plain_mean": by_twin["plain_mean"],
        "plain_stderr": by_twin["plain_stderr"],
        "twin": by_twin,
        "linear_response": by_lr,
        "brownian_system_seconds": c_b,
        "athermal_control_seconds": c_a,
        "twin_cost_ratio": float(cost_ratio(by_twin["correlation"], c_a, c_b)),
        "linear_response_cost_ratio": float(1.0 / (1.0 - by_lr["correlation"] ** 2)),
        "filaments_without_plateau": summary["excess_length"]["filaments_without_plateau"],
        "system_mean_variance": float(spread),
        "thermal_variance": float(thermal),
        "twin_residual_variance": float(residual),
        "tau_int_steps": float(tau_int),
        **projection(tau, by_twin, by_lr, c_a, c_b, spread, thermal, residual, args),
    }
    return row


def main(argv=None):
    args = arguments(argv)
    out = Path(args.out)
    rows = [measure(tau, args, out) for tau in args.tensions]
    write_json(out / "bench_variance_reduction.json", {"arguments": vars(args), "rows": rows})
    print(
        "| τ [pN] | ⟨ΔL⟩ plain [µm] | twin CV | ρ twin | VR twin (M) | cost ratio twin "
        "| LR CV | ρ LR | VR LR | c_b [s] | c_a [s] |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        t, lr = r["twin"], r["linear_response"]
        print(
            f"| {r['tension']:g} | {r['plain_mean']:.4g} ± {r['plain_stderr']:.2g} "
            f"| {t['mean']:.4g} ± {t['stderr']:.2g} | {t['correlation']:.3f} "
            f"| {t['variance_reduction']:.2f} | {r['twin_cost_ratio']:.1f} "
            f"| {lr['mean']:.4g} ± {lr['stderr']:.2g} | {lr['correlation']:.3f} "
            f"| {lr['variance_reduction']:.2f} | {r['brownian_system_seconds']:.1f} "
            f"| {r['athermal_control_seconds']:.2f} |"
        )
    print()
    print("| τ [pN] | target SE [µm] | CPU h plain | CPU h twin | CPU h LR | S* plain | S* twin |")
    print("|---|---|---|---|---|---|---|")
    for r in rows:
        print(
            f"| {r['tension']:g} | {r['target_stderr']:.2g} | {r['cpu_hours_plain']:.3g} "
            f"| {r['cpu_hours_twin']:.3g} | {r['cpu_hours_linear_response']:.3g} "
            f"| {r['optimal_steps_plain']:.0f} | {r['optimal_steps_twin']:.0f} |"
        )
    print(f"wrote {out / 'bench_variance_reduction.json'}")
    return rows


if __name__ == "__main__":
    main()
