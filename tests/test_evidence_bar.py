"""The default scheme against the exact equilibrium sampler, paired by realisation (slow).

A compact version of the bar of docs/results.md, section 1 ("The default scheme against
the exact equilibrium"): the paper's filament and exponential potential at τ = 1 pN and
Δt = 0.01 s, `demos/excess_length_vs_tension.py --equilibrium` on realisations 0–3.
Run with ``-m slow`` (about 5 CPU-minutes).
"""

import sys
from pathlib import Path

import dolfinx_solver  # noqa: F401  (before dolfinx)

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.slow
def test_default_scheme_matches_the_exact_equilibrium_at_1_pN(tmp_path):
    """4 realisations × 5 filaments, 400 elements, 4000 Brownian steps (400 of burn-in)
    and 2 × 2000 sampler proposals per filament: the paired difference equilibrium −
    Brownian is within 4 of its SE, the SE from the filaments' own block errors (a
    filament and its equilibrium share the realisation: no disorder part), and that SE
    resolves 0.5 % of ⟨ΔL⟩ (the rule of docs/results.md, section 1, gives ≈ 0.3 % at
    this size); the sampler's chains mixed. 282 CPU-s. The 4-SE bound with ≈ 40
    independent block errors behind it is exceeded by chance with probability < 10⁻⁴;
    the seeds are fixed."""
    sys.path.insert(0, str(ROOT / "demos"))
    try:
        import excess_length_vs_tension as demo
    finally:
        sys.path.pop(0)
    args = ["--tensions", "1", "--systems", "4", "--steps", "4000", "--grid", "3"]
    sampler = ["--equilibrium", "--samples", "2000", "--burn-in", "500"]
    rows, _ = demo.main([*args, *sampler, "--out", str(tmp_path)])
    (row,) = rows
    assert row["equilibrium_mixed"] and row["paired_systems"] == 4
    mean = row["mean_with_unresolved_modes"]
    paired, se = row["paired_difference"], row["paired_difference_stderr_thermal"]
    assert se < 0.005 * mean, (se, mean)
    assert abs(paired) < 4 * se, (paired, se)
