"""Cost of the soft-stiffness noise of ``implicit_euler_gibbs`` per Brownian step (Eq. (D19)).

    OPENBLAS_NUM_THREADS=1 .venv/bin/python benchmarks/noise_cost.py 400 1 400 5 40 50

The benchmark scene of ``bench_throughput.py`` (the paper's filament, τ = 1 pN, the
paper's exponential potential, Δt = 0.01 s, the default compiled backend), for each
pair ``elements filaments``: after 20 warm-up steps, three blocks of steps (about
3000 filament-elements' worth each); per step, the least over the blocks of the
whole step and of the time inside ``OverdampedStepper.set_stiffness_noise`` (in a
potential: the field at the nodes, the quasi-static balance, K_soft's assembly,
the banded Cholesky factor and the impulse), in CPU seconds of the process
(``time.process_time``: other jobs on a shared machine inflate it less than wall
time). One line per pair: elements, filaments, ms/step, ms/step in the noise, its
share.
"""

import sys
import time
from pathlib import Path

import dolfinx_solver  # noqa: F401  (MPI before dolfinx)

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_throughput import build  # noqa: E402


def noise_cost(elements: int, filaments: int, blocks: int = 3) -> tuple[float, float]:
    """(seconds per step, seconds per step in set_stiffness_noise), least over blocks."""
    stepper, _ = build(elements, filaments, "exponential", backend="compiled")
    inside = [0.0]
    draw = stepper.set_stiffness_noise

    def timed(step, path):
        t0 = time.process_time()
        draw(step, path)
        inside[0] += time.process_time() - t0

    stepper.set_stiffness_noise = timed
    for k in range(20):
        stepper.step(k)
    n = max(200, int(3000 / (elements * filaments / 40)))
    best = best_noise = float("inf")
    for block in range(blocks):
        inside[0] = 0.0
        t0 = time.process_time()
        for k in range(20 + block * n, 20 + (block + 1) * n):
            stepper.step(k)
        best = min(best, (time.process_time() - t0) / n)
        best_noise = min(best_noise, inside[0] / n)
    return best, best_noise


if __name__ == "__main__":
    pairs = [int(a) for a in sys.argv[1:]]
    for elements, filaments in zip(pairs[::2], pairs[1::2], strict=True):
        step, noise = noise_cost(elements, filaments)
        print(
            f"{elements} {filaments} {1e3 * step:.3f} ms/step, {1e3 * noise:.3f} ms/step "
            f"in the noise ({100 * noise / step:.0f} %)"
        )
