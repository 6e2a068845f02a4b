"""Block averaging (analysis.statistics): error bars and the plateau flag on AR(1) series."""

import numpy as np
import pytest

from fenics_filament.analysis.statistics import block_analysis, mean_and_error

N = 2**14


def _ar1(tau, seed, n=N):
    """x_t = φ x_{t-1} + √(1-φ²) ε_t, φ = exp(-1/τ): unit variance, τ_int ≈ τ samples."""
    rng = np.random.default_rng(seed)
    phi = np.exp(-1.0 / tau)
    eps = rng.standard_normal(n) * np.sqrt(1 - phi**2)
    x = np.empty(n)
    x[0] = rng.standard_normal()
    for t in range(1, n):
        x[t] = phi * x[t - 1] + eps[t]
    return x


def _exact_stderr(tau, n=N):
    phi = np.exp(-1.0 / tau)
    return np.sqrt((1 + phi) / (1 - phi) / n)  # large-n limit


@pytest.mark.parametrize("tau", [1.0, 4.0])
def test_short_correlation_time_has_a_plateau(tau):
    # False alarms happen in ~1.5 % of such series (statistics.py); seed 0 is not one.
    m = mean_and_error(_ar1(tau, seed=0))
    assert m["plateau"] is True
    assert abs(m["stderr"] / _exact_stderr(tau) - 1) < 0.3
    assert m["tau_int_samples"] > 0.5


def test_correlation_time_of_the_longest_blocks_is_flagged():
    tau = N / 64
    x = _ar1(tau, seed=0)
    blocks = block_analysis(x)
    assert blocks["plateau"] is False
    assert mean_and_error(x)["plateau"] is False
    # It is flagged because the error bar is indeed too small.
    assert blocks["stderr"] < 0.9 * _exact_stderr(tau)
    # The top two levels still rise.
    (prev, _), (top, _) = blocks["levels"][-2:]
    assert top > prev


def test_too_short_for_two_levels_is_not_a_plateau():
    assert mean_and_error(np.arange(40.0))["plateau"] is False
    assert mean_and_error(np.ones(1))["plateau"] is False
