"""Time per Brownian step of one configuration, for paired comparisons of two commits.

    OPENBLAS_NUM_THREADS=1 .venv/bin/python benchmarks/step_time.py 400 5

The paper's filament (L0 = 20 µm, τ = 1 pN, 293 K, pinned–roller, Δt = 0.01 s,
rtol 1e-6, the run's Newton settings), ``elements`` elements and ``filaments``
filaments in one system, from the static state; after 20 warm-up steps, three
blocks of steps (about 3000 filament-elements' worth each), the least time per
step of the three. One line: elements, filaments, ms/step. ``--cpu``: the
process's CPU time (``time.process_time``) instead of wall time, which other jobs
on a shared machine inflate less. ``--potential exponential`` (or another name of
``bench_throughput.POTENTIALS``): that potential over the filaments, built as
``bench_throughput.build`` builds it (the run's evaluation, the default backend).

A lever whose gain is a few % is timed against the commit before it, the two
alternated on the same machine (docs/throughput.md, "The levers taken")::

    git worktree add /tmp/before <commit>
    for tree in /tmp/before "$PWD" /tmp/before "$PWD"; do
        (cd /tmp && OPENBLAS_NUM_THREADS=1 PYTHONPATH=$tree \\
            "$OLDPWD"/.venv/bin/python "$OLDPWD"/benchmarks/step_time.py 400 5)
    done
"""

import sys
import time
from pathlib import Path

import dolfinx_solver  # noqa: F401  (MPI before dolfinx)

from fenics_filament.ensemble.tasks import brownian_stepper
from fenics_filament.scene import scene_from_mapping


def paper_filament_scene(elements: int, filaments: int):
    """The paper's filament under τ = 1 pN at Δt = 0.01 s, ``filaments`` 10 µm apart."""
    return scene_from_mapping(
        {
            "filament": {"length": 20.0, "elements": elements, "count": filaments, "spacing": 10.0},
            "supports": {
                "left": {"type": "pinned"},
                "right": {"type": "roller", "force": [1.0, 0.0]},
            },
            "time": {"dt": 0.01, "steps": 10},
            "solver": {"rtol": 1e-6},
        }
    )


def step_time(
    elements: int, filaments: int, blocks: int = 3, clock=time.perf_counter, potential=None
) -> float:
    """Least seconds per step over ``blocks`` blocks, after 20 warm-up steps (``clock``)."""
    if potential is not None:
        sys.path.insert(0, str(Path(__file__).resolve().parent))
        from bench_throughput import build

        stepper, _ = build(elements, filaments, potential, backend="compiled")
        return _blocks(stepper, elements, filaments, blocks, clock)
    stepper = brownian_stepper(paper_filament_scene(elements, filaments), seed=1)
    return _blocks(stepper, elements, filaments, blocks, clock)


def _blocks(stepper, elements, filaments, blocks, clock) -> float:
    for k in range(20):
        stepper.step(k)
    n = max(200, int(3000 / (elements * filaments / 40)))
    best = float("inf")
    for block in range(blocks):
        t0 = clock()
        for k in range(20 + block * n, 20 + (block + 1) * n):
            stepper.step(k)
        best = min(best, (clock() - t0) / n)
    return best


if __name__ == "__main__":
    elements, filaments = int(sys.argv[1]), int(sys.argv[2])
    options = sys.argv[3:]
    cpu = "--cpu" in options
    potential = options[options.index("--potential") + 1] if "--potential" in options else None
    clock = time.process_time if cpu else time.perf_counter
    seconds = step_time(elements, filaments, clock=clock, potential=potential)
    print(
        f"{elements} {filaments}{'' if potential is None else ' ' + potential} "
        f"{1e3 * seconds:.3f} ms/step{' (CPU)' if cpu else ''}"
    )
