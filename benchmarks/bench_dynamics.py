"""Cost of a Brownian step: Newton iterations and wall time per filament-step.

    .venv/bin/python benchmarks/bench_dynamics.py [--steps 400]

The paper's filament (L0 = 20 µm, 293 K, τ = 1 pN on the roller, Δt = 0.01 s)
with 100 and 400 elements, 1 and 5 filaments per system, V0 = 0, from the
straight state; the first 10% of the steps (the initial stretch) are excluded
from the timing. Prints a Markdown table (docs/benchmarks.md).
"""

import argparse
import time

import dolfinx_solver  # noqa: F401

from fenics_filament.ensemble.tasks import brownian_stepper
from fenics_filament.fe.system import FilamentSystem
from fenics_filament.scene import scene_from_mapping


def measure(elements, count, steps, dt=0.01, solver=None):
    scene = scene_from_mapping(
        {
            "filament": {"elements": elements, "count": count},
            "supports": {"right": {"type": "roller", "force": [1.0, 0.0]}},
            "solver": solver or {},
            "time": {"dt": dt, "steps": steps},
        }
    )
    system = FilamentSystem(scene.filament, scene.supports)
    stepper = brownian_stepper(scene, solver=scene.solver, system=system)
    warm = steps // 10
    for k in range(warm):
        stepper.step(k)
    its0 = stepper.statistics.newton_iterations
    t0 = time.perf_counter()
    for k in range(warm, steps):
        stepper.step(k)
    wall = time.perf_counter() - t0
    n = steps - warm
    its = (stepper.statistics.newton_iterations - its0) / n
    return its, 1e3 * wall / n, 1e3 * wall / n / count, stepper.statistics.failed_solves


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--steps", type=int, default=400)
    args = parser.parse_args()
    print("| elements | filaments | Newton its/step | ms/step | ms/filament-step | retries |")
    print("|---:|---:|---:|---:|---:|---:|")
    for elements in (100, 400):
        for count in (1, 5):
            its, ms, per, retries = measure(elements, count, args.steps)
            print(f"| {elements} | {count} | {its:.2f} | {ms:.2f} | {per:.2f} | {retries} |")


if __name__ == "__main__":
    main()
