"""Cost per effective sample of ⟨ΔL⟩: the equilibrium sampler against Brownian dynamics.

    OPENBLAS_NUM_THREADS=1 .venv/bin/python benchmarks/bench_sampler.py --tension 1.0 \\
        --samples 6000 --burn-in 1000 --steps 3000

The paper's filament (400 elements, 293 K, pinned–roller under ``--tension`` τ) in
realisation 0 of the paper's exponential potential (``paper_exponential_potential``,
five filaments 10 µm apart, ``hermite_table`` evaluation), or without it
(``--no-potential``). Per filament (the first ``--filaments`` of the five):

- the sampler (`fenics_filament.sampling`, as ``EquilibriumTask`` runs it:
  pCNL from the straight state, δ adapted in ``--burn-in`` proposals, then
  ``--samples`` recorded; ``--replicas`` > 1: replica exchange in V0 (rungs
  ``(k/(K − 1))^p``, ``--ladder-power`` p); ``--chains 2``:
  a second chain from the athermal equilibrium, for R̂): ⟨ΔL⟩, its block error,
  τ_int in proposals, acceptance, CPU-s per proposal (``time.process_time``, every
  replica included);
- Brownian dynamics (``fenics-filament run``'s default scheme, Δt = 0.01 s, from the
  straight state, ``--steps`` steps, burn-in ``--brownian-burn-in``): the same numbers
  per step, the CPU-s per step the marginal cost between a 100-step run and the
  ``--steps`` run (one system of five filaments, so per filament-step ÷ 5).

Cost per effective independent sample = 2 τ_int × CPU-s per proposal (or step).
A τ_int whose block error has no plateau is a lower bound (flagged). Prints
Markdown; the numbers recorded in docs/sampling.md come from the commands there.
"""

import argparse
import json
import tempfile
import time
from pathlib import Path

import dolfinx_solver  # noqa: F401  (before dolfinx)
from mpi4py import MPI

import numpy as np

from fenics_filament.ensemble.equilibrium import EquilibriumTask
from fenics_filament.ensemble.runner import run_scene
from fenics_filament.potentials.parameters import paper_exponential_potential
from fenics_filament.sampling import (
    PCNLChain,
    ReplicaExchange,
    amplitude_ladder,
    chain_statistics,
)
from fenics_filament.scene import scene_from_mapping


def scene_table(args) -> dict:
    table = {
        "filament": {"length": 20.0, "elements": args.elements, "count": 5, "spacing": 10.0},
        "supports": {
            "left": {"type": "pinned"},
            "right": {"type": "roller", "force": [args.tension, 0.0]},
        },
        "solver": {"rtol": 1e-6},
        "ensemble": {"systems": 1, "seed": args.seed},
        "output": {"xdmf": False},
    }
    if not args.no_potential:
        table["potential"] = paper_exponential_potential()
    return table


def sample(args) -> list[dict]:
    scene = scene_from_mapping({**scene_table(args), "sampling": {"chains": args.chains}})
    task = EquilibriumTask(scene, Path(tempfile.mkdtemp()))
    field = None
    if task.potential is not None:
        from fenics_filament.potentials import sample_field

        field = sample_field(task.potential, 0)
    starts = task.athermal_states(field) if args.chains > 1 and field is not None else None
    scales = amplitude_ladder(args.replicas, args.ladder_power)
    rows = []
    for i in range(args.filaments):
        chain = task.filament_chain(i, field)
        reference = task.reference_gaussian(chain)
        series, acceptance, swaps, cpu = [], [], [], 0.0
        for c in range(args.chains):
            x0 = reference.mean if c == 0 or starts is None else chain.from_fe_state(starts[i])
            seeds = np.random.SeedSequence([args.seed, 0, i, c]).spawn(len(scales) + 1)
            replicas = [
                PCNLChain(reference, chain, x0, np.random.default_rng(s), step=1.0, scale=k)
                for s, k in zip(seeds[:-1], scales, strict=True)
            ]
            exchange = ReplicaExchange(replicas, np.random.default_rng(seeds[-1]))
            out = []
            begin = time.process_time()
            for n in range(args.burn_in + args.samples):
                if n == args.burn_in:
                    for r in replicas:
                        r.proposals = r.accepted = 0
                    exchange.swap_attempts[:] = exchange.swap_accepts[:] = 0
                exchange.sweep(n if n < args.burn_in else None)
                if n >= args.burn_in:
                    out.append(chain.excess_length(exchange.physical.evaluation.z))
            cpu += time.process_time() - begin
            series.append(out)
            acceptance.append(exchange.physical.acceptance)
            swaps.append(exchange.swap_acceptance)
        stats = chain_statistics(series)
        per = cpu / (args.chains * (args.burn_in + args.samples))
        rows.append(
            {
                "filament": i,
                **stats,
                "acceptance": acceptance,
                "swap_acceptance_min": min((min(s) for s in swaps if s), default=None),
                "swap_acceptance": swaps,
                "cpu_per_proposal": per,
                "cost_per_effective_sample": 2 * stats["tau_int"] * per,
            }
        )
    return rows


def brownian(args) -> list[dict]:
    def run(steps):
        table = scene_table(args)
        burn = min(args.brownian_burn_in, steps // 2)
        table["time"] = {"dt": 0.01, "steps": steps, "burn_in": burn}
        scene = scene_from_mapping(table)
        begin = time.process_time()
        summary = run_scene(scene, Path(tempfile.mkdtemp()) / "out", MPI.COMM_SELF)
        return summary, time.process_time() - begin

    _, short = run(100)
    summary, full = run(args.steps)
    per_step = (full - short) / (args.steps - 100) / 5  # per filament-step
    rows = []
    for f in summary["filaments"][: args.filaments]:
        rows.append(
            {
                "filament": f["filament"],
                "mean": f["mean"],
                "stderr": f["stderr"],
                "tau_int": f["tau_int_samples"],
                "plateau": f["plateau"],
                "cpu_per_step": per_step,
                "cost_per_effective_sample": 2 * f["tau_int_samples"] * per_step,
            }
        )
    return rows


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--tension", type=float, default=1.0)
    parser.add_argument("--elements", type=int, default=400)
    parser.add_argument("--samples", type=int, default=6000)
    parser.add_argument("--burn-in", type=int, default=1000)
    parser.add_argument("--replicas", type=int, default=1)
    parser.add_argument("--chains", type=int, default=1)
    parser.add_argument("--ladder-power", type=float, default=1.0, help="s_k = (k/(K-1))^p")
    parser.add_argument("--filaments", type=int, default=5)
    parser.add_argument("--steps", type=int, default=3000)
    parser.add_argument("--brownian-burn-in", type=int, default=300)
    parser.add_argument("--no-brownian", action="store_true")
    parser.add_argument("--no-potential", action="store_true")
    parser.add_argument("--seed", type=int, default=5)
    parser.add_argument("--json", type=Path, help="also write the rows here")
    args = parser.parse_args()

    rows = {"sampler": sample(args)}
    if not args.no_brownian:
        rows["brownian"] = brownian(args)
    print(f"τ = {args.tension} pN, {args.elements} elements, potential: {not args.no_potential}")
    print("| filament | method | ⟨ΔL⟩ [µm] | SE [µm] | τ_int | plateau | R̂ | acceptance "
          "| CPU ms per proposal/step | CPU ms per effective sample |")  # fmt: skip
    print("|---:|---|---:|---:|---:|---|---:|---:|---:|---:|")
    for i in range(args.filaments):
        s = rows["sampler"][i]
        acc = "/".join(f"{a:.3f}" for a in s["acceptance"])
        print(
            f"| {i} | sampler | {s['mean']:.5g} | {s['stderr']:.2g} | {s['tau_int']:.3g} | "
            f"{s['plateau']} | {s['rhat']:.3f} | {acc} | {1e3 * s['cpu_per_proposal']:.3g} | "
            f"{1e3 * s['cost_per_effective_sample']:.3g} |"
        )
        if "brownian" in rows:
            b = rows["brownian"][i]
            print(
                f"| {i} | Brownian | {b['mean']:.5g} | {b['stderr']:.2g} | {b['tau_int']:.3g} | "
                f"{b['plateau']} | | | {1e3 * b['cpu_per_step']:.3g} | "
                f"{1e3 * b['cost_per_effective_sample']:.3g} |"
            )
    if args.json:
        args.json.write_text(json.dumps({"args": vars(args) | {"json": str(args.json)}, **rows}))


if __name__ == "__main__":
    main()
