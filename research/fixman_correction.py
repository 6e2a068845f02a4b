"""Does a Fixman potential remove the frozen-constraint bias of implicit_euler_gibbs?

    OPENBLAS_NUM_THREADS=1 .venv/bin/python research/fixman_correction.py \\
        --elements 50 --filaments 10 --dt 0.01 --steps 6000 --burn 500

The paper's filament (L0 = 20 µm, τ = 1 pN, 293 K, pinned–roller) with ``elements``
elements, ``filaments`` filaments in one system, from the static state; per Δt
three runs with the same noise (seed 11):

- ``off``: the scheme as it is;
- ``explicit``: + the Fixman moments m = −∂U_F/∂θ, U_F = (kT/2) ln det Z
  (``physics.fixman``, Eq. D18), evaluated at the start of each step
  (``OverdampedStepper(fixman=True)``);
- ``implicit``: the same moments at the current Newton iterate, added to the
  residual in a wrapper of the SNES residual callback (the end-of-step value; no
  tangent term, so Newton converges a little slower).

One line per run: ⟨ΔL⟩ against the chain's (harmonic) Gibbs value, the error from
the spread of the filament means, Newton iterations per step. The runs share
their noise, so the differences between the three lines are far better
determined than each line. Results: docs/notes/2026-12-frozen-constraint-study.md,
"A Fixman potential, measured".
"""

import argparse
import time

import dolfinx_solver  # noqa: F401  (MPI before dolfinx)

import numpy as np

from fenics_filament.ensemble.references import thermal_reference
from fenics_filament.ensemble.tasks import brownian_stepper
from fenics_filament.physics.fixman import fixman_moments
from fenics_filament.scene import scene_from_mapping


def scene_for(elements: int, filaments: int, dt: float, steps: int):
    return scene_from_mapping(
        {
            "filament": {"length": 20.0, "elements": elements, "count": filaments, "spacing": 10.0},
            "supports": {
                "left": {"type": "pinned"},
                "right": {"type": "roller", "force": [1.0, 0.0]},
            },
            "time": {"dt": dt, "steps": steps},
            "solver": {"rtol": 1e-6},
        }
    )


def end_of_step_fixman(stepper) -> None:
    """Move the Fixman moments from the start-of-step loads into the residual at the iterate."""
    chain, stepper.fixman = stepper.fixman, None
    snes = stepper.problem.solver
    b, (function, _, kwargs) = snes.getFunction()
    rotations = stepper.th

    def residual(snes_, x, b_):
        function(snes_, x, b_, **(kwargs or {}))
        b_.array[rotations] -= fixman_moments(chain, x.array_r[rotations], stepper.kT)

    snes.setFunction(residual, b)


def run(scene, variant: str, burn: int) -> dict:
    stepper = brownian_stepper(scene, seed=11, fixman=variant != "off")
    system = stepper.system
    if variant == "implicit":
        end_of_step_fixman(stepper)
    steps = scene.time.steps
    series = np.empty((steps, scene.filament.count))
    t0 = time.perf_counter()
    for k in range(steps):
        stepper.step(k)
        series[k] = system.excess_length()
    means = series[burn:].mean(axis=0)
    return {
        "mean": float(means.mean()),
        "spread": float(means.std(ddof=1) / np.sqrt(len(means))),
        "its": stepper.statistics.newton_iterations / steps,
        "wall": time.perf_counter() - t0,
    }


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--elements", type=int, default=50)
    parser.add_argument("--filaments", type=int, default=10)
    parser.add_argument("--dt", type=float, nargs="+", default=[0.01])
    parser.add_argument("--steps", type=int, default=6000)
    parser.add_argument("--burn", type=int, default=500)
    args = parser.parse_args()
    print("| elements | Δt [s] | Fixman | ⟨ΔL⟩ / Gibbs − 1 | ± | its/step | wall [s] |")
    print("|---:|---:|---|---:|---:|---:|---:|")
    for dt in args.dt:
        scene = scene_for(args.elements, args.filaments, dt, args.steps)
        gibbs = thermal_reference(scene)["chain_gibbs"]
        for variant in ("off", "explicit", "implicit"):
            r = run(scene, variant, args.burn)
            print(
                f"| {args.elements} | {dt:g} | {variant} | {100 * (r['mean'] / gibbs - 1):+.2f} % "
                f"| {100 * r['spread'] / gibbs:.2f} % | {r['its']:.2f} | {r['wall']:.0f} |",
                flush=True,
            )


if __name__ == "__main__":
    main()
