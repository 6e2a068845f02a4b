# # Brownian dynamics of a semiflexible filament under tension
#
# The paper's section VI set-up: a filament in water at 293 K, pinned at the
# left end, on a roller at the right end where the tension τ pulls; drag along
# and across the tangent and about the cross-section, thermal forces from a
# Wiener process with the covariance the fluctuation-dissipation theorem ties to
# the assembled drag (docs/dynamics.md). Each time step is one Newton solve
# (PETSc SNES) of the default scheme ``implicit_euler_gibbs``: implicit Euler
# with extra thermal loads that make it Gibbs on the soft modes, to their
# hard-energy fraction, about the linearised state (Eqs. D14, D15). The excess
# length ΔL = −u_x(L0) is recorded per filament; its mean after a burn-in is
# compared with the exact stationary mean of that scheme on the linearised FE
# chain (``chain_scheme``) and with the continuum equipartition result
# ΔL_T = Σ_n k_BT / (2(κ z_n² + τ)).
#
# Small by default (a 5 µm filament, 50 elements, 2 systems of 2 filaments):
#
#     .venv/bin/python demos/brownian_filament.py
#     .venv/bin/mpirun -n 2 .venv/bin/python demos/brownian_filament.py --systems 4
#
# The paper's own scene is ``demos/scenes/paper_thermal.toml`` (400 elements,
# Δt = 0.01 s): ``--scene demos/scenes/paper_thermal.toml``.

import argparse
from dataclasses import replace
from pathlib import Path

import dolfinx_solver  # noqa: F401  (before dolfinx)
from mpi4py import MPI

from fenics_filament.ensemble.runner import run_scene
from fenics_filament.scene import load_scene, scene_from_mapping

parser = argparse.ArgumentParser(description=__doc__)
parser.add_argument("--scene", default=None, help="scene TOML (default: the small one below)")
parser.add_argument("--systems", type=int, default=2)
parser.add_argument("--out", default="results/brownian_filament")
args = parser.parse_args()

# ## The scene
# Everything is in a scene: here written inline. ``[time]`` makes it a Brownian
# run; ``[drag]`` could override the slender-cylinder defaults ζ_∥ = 2πη,
# ζ_⊥ = 4πη, ζ_r = 4πη r².

if args.scene:
    scene = load_scene(args.scene)
else:
    scene = scene_from_mapping(
        {
            "filament": {"length": 5.0, "elements": 50, "count": 2, "spacing": 10.0},
            "supports": {
                "left": {"type": "pinned"},
                "right": {"type": "roller", "force": [1.0, 0.0]},
            },
            "time": {"dt": 0.002, "steps": 3000, "burn_in": 300},
            "solver": {"rtol": 1e-6},
            "ensemble": {"seed": 1},
            "output": {"xdmf": True},
        }
    )
scene = replace(scene, ensemble=replace(scene.ensemble, systems=args.systems))

# ## The run
# ``run_scene`` spreads the systems over the MPI ranks, writes the ΔL time
# series (``timeseries/*.h5``), the final states (``xdmf/``) and
# ``summary.json`` and ``excess_length.png`` (ΔL(t) with its running mean, the
# references and a histogram); it replaces the results of an earlier run of this demo
# (``overwrite``). From the command line the same run can be interrupted
# (Ctrl-C) and continued with ``fenics-filament run SCENE --out DIR --resume``.

summary = run_scene(scene, args.out, comm=MPI.COMM_WORLD, overwrite=True)

# ## The reference
# Without a potential the summary carries the analytic references
# (``fenics_filament.analysis.references.thermal_reference``), each the exact
# stationary mean of ΔL for the FE chain linearised about the static state:
# ``chain_scheme`` for the time scheme that ran (``time.scheme``; the one the
# run must match), ``chain_gibbs`` (Δt → 0), ``chain_implicit_euler`` (with
# implicit Euler's finite-Δt bias kT/(λ(1 + λΔt/2)) per mode,
# theory.thermal.implicit_euler_mean_quadratic), and ``continuum``
# equipartition. SE is the summary's ``excess_length.stderr``; the deviation
# from ``chain_scheme`` is measured in ``stderr_thermal`` (docs/conventions.md).

if MPI.COMM_WORLD.rank == 0:
    m = summary["excess_length"]
    print(
        f"<ΔL> simulated       = {m['mean']:.5e} ± {m['stderr']:.1e} µm (SE, "
        f"{m['filaments']} filaments)"
    )
    ref = summary.get("theory") or {}
    for key, value in ref.items():
        if key.startswith("chain_") or key == "continuum":
            print(f"{key:<21s}= {value:.5e} µm")
    if "deviation_in_stderr" in ref:
        print(f"(mean - chain_scheme) / stderr_thermal = {ref['deviation_in_stderr']:+.2f}")
    print(
        f"Newton: {summary['newton']['iterations_per_step']:.2f} iterations/step, "
        f"{summary['newton']['failed_solves']} substep retries"
    )
    # ## What was written
    # ``summary.json`` and the figure by rank 0; each system's time series and
    # final state by the rank that ran it.
    out = Path(args.out)
    for name in ["summary.json", *summary["figures"]]:
        print(f"wrote {out / name}")
    for folder in ("timeseries", "xdmf"):
        files = sorted((out / folder).glob("system_*"))
        if files:
            print(f"wrote {len(files)} files in {out / folder}")
