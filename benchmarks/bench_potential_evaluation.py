"""Cost against error of the evaluation methods of RandomField (issues 4 and 10).

Run: OPENBLAS_NUM_THREADS=1 .venv/bin/python benchmarks/bench_potential_evaluation.py
Prints a markdown table: µs per ``evaluate`` call (V, ∇V, ∇∇V) at 401 points (one
400-element filament) and 2005 points (five of them, one call per system), the
one-off setup (tables/grids) in ms and MB, and the max error against the direct
series over 2005 random points in the box, relative to the max |V|, |∇V|, |∇∇V|
there. Timings: minimum and median of 50 calls on points scattered uniformly over
the box (the cache-unfriendly case). BLAS runs single-threaded (as under MPI, one
rank per core) unless OPENBLAS_NUM_THREADS is set.
"""

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import time  # noqa: E402
import warnings  # noqa: E402

import numpy as np  # noqa: E402

from fenics_filament.potentials import PotentialParameters, sample_field  # noqa: E402

CASES = {
    # the paper's exponential field: V0 = 0.175 pN, ξ = 1.6 µm, 3096 = 43 × 72 sine modes;
    # box [21.5, 36] µm: k_max = 2π/µm both ways (ξ k_max ≈ 10, the cut-off is invisible)
    "paper exponential, sine 21.5x36, 43x72 modes": dict(
        kind="exponential",
        amplitude=0.175,
        correlation_length=1.6,
        box=[21.5, 36.0],
        modes=[43, 72],
    ),
    # the paper's force controlled set: L0 = 5 µm, ξ = 1 µm, k_max = 20 µm⁻¹ both ways
    "force, sine 5x20, 32x128 modes": dict(
        kind="force_controlled",
        amplitude=1.0,
        correlation_length=1.0,
        box=[5.0, 20.0],
        modes=[32, 128],
    ),
    "force, periodic 5x20, 16x64 modes": dict(
        kind="force_controlled",
        amplitude=1.0,
        correlation_length=1.0,
        box=[5.0, 20.0],
        modes=[16, 64],
        boundary="periodic",
    ),
}
COUNTS = (401, 2005)


def time_call(function, repeats=50):
    """(minimum, median) wall time of ``function()`` in µs."""
    function()
    samples = []
    for _ in range(repeats):
        start = time.perf_counter()
        function()
        samples.append(time.perf_counter() - start)
    return 1e6 * min(samples), 1e6 * float(np.median(samples))


def filament_points(params, count, rng):
    """Points scattered over the box (the filament nodes can be anywhere)."""
    (x0, y0), (lx, ly) = params.origin, params.box
    return rng.uniform([x0, y0], [x0 + lx, y0 + ly], (count, 2))


def setup(field, method):
    """(ms, MB, grid text) of the one-off tables of ``method``."""
    start = time.perf_counter()
    field.evaluate(np.zeros((1, 2)), method=method)  # builds the tables
    ms = 1e3 * (time.perf_counter() - start)
    if method == "direct":
        return ms, 0.0, "—"
    if method == "hermite_table":
        table = field.hermite_table
        return ms, table.nbytes / 1e6, "{}x{} (box)".format(*table.cells)
    return ms, field._fd_data.nbytes / 1e6, "{}x{}".format(*field.params.grid_intervals())


def main():
    rng = np.random.default_rng(1)
    columns = ["case", "method", "grid", "setup ms", "MB"]
    columns += [f"µs/call {n} (min/med)" for n in COUNTS] + ["err V", "err ∇V", "err ∇∇V"]
    print("| " + " | ".join(columns) + " |")
    print("|" + "---|" * len(columns))
    for name, table in CASES.items():
        base = PotentialParameters(seed=0, **table)
        default_grid = base.grid_intervals()
        variants = [("direct", None), ("hermite_table", None)]
        variants += [
            ("grid_fd_bilinear", g) for g in (default_grid, tuple(2 * g for g in default_grid))
        ]
        check = filament_points(base, 2005, rng)
        exact = sample_field(base).evaluate(check, method="direct")
        scale = [np.abs(e).max() for e in exact]
        for method, grid in variants:
            field = sample_field(PotentialParameters(seed=0, grid=grid, **table))
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always")
                ms, mb, grid_text = setup(field, method)
            if caught:
                grid_text += " capped"
            costs = []
            for count in COUNTS:
                pts = filament_points(base, count, rng)
                costs.append(time_call(lambda p=pts, f=field, m=method: f.evaluate(p, method=m)))
            approx = field.evaluate(check, method=method)
            errors = [np.abs(a - e).max() / s for a, e, s in zip(approx, exact, scale, strict=True)]
            cells = [name, method, grid_text, f"{ms:.0f}", f"{mb:.1f}"]
            cells += [f"{lo:.0f} / {med:.0f}" for lo, med in costs]
            print("| " + " | ".join(cells + [f"{e:.1e}" for e in errors]) + " |", flush=True)


if __name__ == "__main__":
    main()
