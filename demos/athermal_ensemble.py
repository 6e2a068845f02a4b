# # Athermal ensemble: a filament in a quenched random potential
#
# The paper's force-controlled set (section VI.B): V0 = 1/256² pN, ξ = 1 µm,
# L0 = 5 µm, tension τ = 0.006 pN, the paper's filament. Each system is a static
# equilibrium (T = 0) in its own realisation of the potential; the ensemble mean
# of the excess length ΔL is compared with the theory module's exact mode sum for
# the sampled ensemble and with the paper's printed limit (Eq. Delta-L-large-tension).
#
# Run (a small ensemble by default; ``--systems 256`` for a tight mean):
#
#     .venv/bin/python demos/athermal_ensemble.py --out results/athermal
#     .venv/bin/mpirun -n 2 .venv/bin/python demos/athermal_ensemble.py --systems 64
#
# Writes ``summary.json``, ``excess_length.png`` (the histogram of ΔL against the
# exact mean), ``field.xdmf``/``beam.xdmf`` (open both in ParaView: the paper's
# Fig. 1 view) and ``field.png``; each written once, by rank 0 under mpirun.

import argparse
from dataclasses import replace
from pathlib import Path

import dolfinx_solver  # noqa: F401  (before dolfinx)
from mpi4py import MPI

from fenics_filament.ensemble.runner import run_scene
from fenics_filament.scene import load_scene

# ## The scene
# A TOML file holds everything: filament, supports (pinned left, roller with the
# tension on the right), the ``[potential]`` table (sine box of the paper with the
# filament on its edge y = 0, Lx = L0: the Eq. force-variance convention).

parser = argparse.ArgumentParser(description=__doc__)
here = Path(__file__).parent
parser.add_argument("--scene", default=str(here / "scenes" / "force_controlled_tension.toml"))
parser.add_argument("--systems", type=int, default=8)
parser.add_argument("--out", default="results/athermal_ensemble")
args = parser.parse_args()

scene = load_scene(args.scene)
scene = replace(scene, ensemble=replace(scene.ensemble, systems=args.systems))

# ## Solve
# ``run_scene`` dispatches a static scene with a potential to
# the athermal task (``fenics_filament.ensemble.tasks.AthermalTask``): systems
# round-robin over the ranks,
# each on its own process; the potential term (trapezoidal rule at the nodes,
# Hessian in the Jacobian) is refreshed before every residual evaluation.

summary = run_scene(scene, args.out, MPI.COMM_WORLD, overwrite=True)

# ## Compare with the theory
if summary is not None:
    e, t = summary["ensemble"], summary["theory"]
    print(f"ΔL (geometric), {e['count']} filaments: {e['mean']:.3e} ± {e['standard_error']:.2e} µm")
    print(
        f"exact mode sum, this ensemble ({t['lines'][0]['convention']}): "
        f"{t['mean_excess_length']:.3e} µm"
    )
    if "paper" in t:
        p = t["paper"]
        print(
            f"continuum exact sum (edge): {p['exact_sum_continuum']:.3e} µm; "
            f"paper's limit Eq. {p['equation']}: {p['limit']:.3e} µm"
        )
    print(
        f"Newton iterations: {summary['solver']['newton_iterations']}, "
        f"wall time {summary['wall_time']:.2f} s"
    )
    # ## What was written (by rank 0 for the summary and the figures)
    out = Path(args.out)
    for name in ["summary.json", *summary["figures"], "field.png", "field.xdmf", "beam.xdmf"]:
        if (out / name).exists():
            print(f"wrote {out / name}")
