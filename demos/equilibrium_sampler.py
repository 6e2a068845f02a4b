# # The exact equilibrium of a filament in a quenched potential
#
# Brownian dynamics reaches the thermal equilibrium only as Δt → 0 and only
# after it has relaxed; at weak tension in the paper's potential it may not
# relax at all in a feasible run. The equilibrium sampler (docs/sampling.md)
# draws from the FE model's Gibbs law itself: pCNL proposals on the harmonic
# chain, exact Metropolis–Hastings, optionally replica exchange in the
# potential amplitude. Here: the same scene twice, first without a potential
# (the answer is known: the FE chain's Gibbs value), then in the paper's
# exponential potential with two chains per filament (one from the straight
# state, one from the athermal equilibrium) so that R̂ can say whether they mixed.
#
#     .venv/bin/python demos/equilibrium_sampler.py
#     .venv/bin/mpirun -n 2 .venv/bin/python demos/equilibrium_sampler.py --systems 4
#
# Options: ``--tension`` (pN), ``--samples``, ``--replicas`` (> 1: tempering),
# ``--systems`` (realisations), ``--out``.

import argparse
from pathlib import Path

import dolfinx_solver  # noqa: F401  (before dolfinx)
from mpi4py import MPI

from fenics_filament.ensemble.runner import run_scene
from fenics_filament.io.console import result_block
from fenics_filament.potentials.parameters import paper_exponential_potential
from fenics_filament.scene import scene_from_mapping

parser = argparse.ArgumentParser(description=__doc__)
parser.add_argument("--tension", type=float, default=0.1)
parser.add_argument("--samples", type=int, default=4000)
parser.add_argument("--replicas", type=int, default=1)
parser.add_argument("--systems", type=int, default=2)
parser.add_argument("--out", default="results/equilibrium_sampler")
args = parser.parse_args()
out = Path(args.out)
rank = MPI.COMM_WORLD.rank

# ## The scene
# The paper's filament shortened to 5 µm (50 elements, the same element length
# as the paper's 400 on 20 µm), two filaments per system, pinned–roller under
# the tension τ. ``[sampling]`` in place of ``[time]`` makes it an equilibrium
# run: ``samples`` recorded proposals per chain after ``burn_in`` (where the
# step δ adapts), ``chains = 2`` for R̂.


def scene(potential: bool):
    table = {
        "filament": {"length": 5.0, "elements": 50, "count": 2, "spacing": 10.0},
        "supports": {
            "left": {"type": "pinned"},
            "right": {"type": "roller", "force": [args.tension, 0.0]},
        },
        "sampling": {"samples": args.samples, "burn_in": 500, "chains": 2},
        "ensemble": {"systems": args.systems, "seed": 3},
        "output": {"xdmf": False},
    }
    if potential:
        table["potential"] = paper_exponential_potential(length=5.0, count=2)
        table["sampling"]["replicas"] = args.replicas
    return scene_from_mapping(table)


# ## Without a potential: the known answer
# ``theory.chain_gibbs`` is the FE chain's exact Gibbs ⟨ΔL⟩ (linearised), which
# the sampler must reproduce within its error (up to the chain's small
# nonlinear correction); a Brownian run would carry its scheme's Δt bias.

free = run_scene(scene(False), out / "no_potential", overwrite=True)
if rank == 0:
    print(result_block(free, out / "no_potential"))
    el, theory = free["excess_length"], free["theory"]
    print(
        f"sampler {el['mean']:.5g} ± {el['stderr_thermal']:.2g} µm against chain_gibbs "
        f"{theory['chain_gibbs']:.5g} µm ({theory['deviation_in_stderr']:+.2f} stderr)"
    )
    for name in ("summary.json", *free["figures"]):
        print(f"wrote {out / 'no_potential' / name}")

# ## In the paper's potential
# Each system is one realisation; the two chains of a filament start from the
# straight state and from the athermal equilibrium of that realisation. R̂ close
# to 1 says they agree; above 1.05 the console warns (at weak tension raise
# ``--replicas``: the landscape is glassy, docs/sampling.md).

field = run_scene(scene(True), out / "potential", overwrite=True)
if rank == 0:
    print(result_block(field, out / "potential"))
    for name in ("summary.json", *field["figures"]):
        print(f"wrote {out / 'potential' / name}")
