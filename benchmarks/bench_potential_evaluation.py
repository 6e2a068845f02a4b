"""Cost against error of the evaluation methods of RandomField (issue 4, item 2).

Run: .venv/bin/python benchmarks/bench_potential_evaluation.py
Prints a markdown table: µs per ``evaluate`` call (V, ∇V, ∇∇V) at 400 and 2000 points,
one-off setup time, and the max error against the direct series, relative to the
field's max |V|, |∇V|, |∇∇V| at the points. BLAS runs single-threaded (as under MPI,
one rank per core) unless OPENBLAS_NUM_THREADS is set.
"""

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import time  # noqa: E402

import numpy as np  # noqa: E402

from fenics_filament.potentials import PotentialParameters, sample_field  # noqa: E402

CASES = {
    # the paper's force controlled set: L0 = 5 µm, ξ = 1 µm, k_max = 20 µm⁻¹ both ways
    "force, sine 5x20, 32x128 modes": dict(
        kind="force_controlled", correlation_length=1.0, box=[5.0, 20.0], modes=[32, 128]
    ),
    # the paper's exponential set: L0 = 20 µm, ξ = 1.6 µm, ξ k_max ≈ 6
    "exponential, sine 20x40, 24x48 modes": dict(
        kind="exponential", correlation_length=1.6, box=[20.0, 40.0], modes=[24, 48]
    ),
    "force, periodic 5x20, 16x64 modes": dict(
        kind="force_controlled",
        correlation_length=1.0,
        box=[5.0, 20.0],
        modes=[16, 64],
        boundary="periodic",
    ),
}


def time_call(function, repeats=30):
    """Median wall time of ``function()`` in µs."""
    function()
    samples = []
    for _ in range(repeats):
        start = time.perf_counter()
        function()
        samples.append(time.perf_counter() - start)
    return 1e6 * float(np.median(samples))


def filament_points(params, count, rng):
    """Points scattered over the box (the filament nodes can be anywhere)."""
    (x0, y0), (lx, ly) = params.origin, params.box
    return rng.uniform([x0, y0], [x0 + lx, y0 + ly], (count, 2))


def main():
    rng = np.random.default_rng(1)
    columns = ["case", "method", "grid", "setup ms", "µs/call 400", "µs/call 2000"]
    print("| " + " | ".join([*columns, "err V", "err ∇V", "err ∇∇V"]) + " |")
    print("|---|---|---|---|---|---|---|---|---|")
    for name, table in CASES.items():
        base = PotentialParameters(amplitude=1.0, seed=0, **table)
        variants = [("direct", None)]
        default_grid = base.grid_intervals()
        for method in ("spectral_hermite", "grid_fd_bilinear"):
            variants.append((method, default_grid))
            variants.append((method, tuple(2 * g for g in default_grid)))
        reference = sample_field(base)
        check = filament_points(base, 2000, rng)
        exact = reference.evaluate(check, method="direct")
        scale = [np.abs(e).max() for e in exact]
        for method, grid in variants:
            params = PotentialParameters(
                amplitude=1.0, seed=0, evaluation=method, grid=grid, **table
            )
            field = sample_field(params)
            start = time.perf_counter()
            field.evaluate(check[:1])  # builds the grids of the gridded methods
            setup = 1e3 * (time.perf_counter() - start)
            costs = []
            for count in (400, 2000):
                pts = filament_points(params, count, rng)
                costs.append(time_call(lambda pts=pts, field=field: field.evaluate(pts)))
            approx = field.evaluate(check)
            errors = [np.abs(a - e).max() / s for a, e, s in zip(approx, exact, scale, strict=True)]
            grid_text = "—" if grid is None else f"{grid[0]}x{grid[1]}"
            cells = [name, method, grid_text, f"{setup:.1f}", f"{costs[0]:.0f}", f"{costs[1]:.0f}"]
            print("| " + " | ".join(cells + [f"{e:.1e}" for e in errors]) + " |")


if __name__ == "__main__":
    main()
