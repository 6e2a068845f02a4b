"""Wiener increments and Brownian-bridge refinement (fenics_filament/noise.py, Eq. (D8))."""

import numpy as np

from fenics_filament.physics.noise import bridge_split, wiener_increment


def test_streams_are_keyed_and_reproducible():
    a = wiener_increment(3, 1, 10, 50, 0.01)
    assert np.array_equal(a, wiener_increment(3, 1, 10, 50, 0.01))
    for other in ((4, 1, 10), (3, 2, 10), (3, 1, 11)):
        assert not np.allclose(a, wiener_increment(*other, 50, 0.01))


def test_bridge_halves_sum_and_have_the_right_law():
    """ΔW1 + ΔW2 = ΔW exactly; ΔW1, ΔW2 ~ N(0, h/2) and uncorrelated (sample of 2e5)."""
    h, n = 0.02, 200_000
    dW = wiener_increment(0, 0, 0, n, h)
    first, second = bridge_split(dW, h, 0, 0, 0, ())
    assert np.allclose(first + second, dW, rtol=0, atol=1e-15)
    # Var of a sample variance of N normals: 2σ⁴/N; 5 standard errors.
    se_var = np.sqrt(2 / n) * h / 2
    assert abs(np.var(first) - h / 2) < 5 * se_var
    assert abs(np.var(second) - h / 2) < 5 * se_var
    assert abs(np.mean(first * second)) < 5 * h / 2 / np.sqrt(n)
    # Deterministic per path; different paths differ.
    again, _ = bridge_split(dW, h, 0, 0, 0, ())
    assert np.array_equal(first, again)
    deeper, _ = bridge_split(first, h / 2, 0, 0, 0, (0,))
    other, _ = bridge_split(first, h / 2, 0, 0, 0, (1,))
    assert not np.allclose(deeper, other)


def test_antithetic_twin_negates_every_random_number():
    """ensemble.noise_sign = -1: the increment, both bridge halves at every depth and the
    soft-stiffness normals are exactly the negated ones of the same key (the twin samples
    the negated Brownian path), and anything else is refused."""
    import pytest

    from fenics_filament.physics.noise import ThermalNoise

    plus, minus = ThermalNoise(3, 2, 0.01, 7), ThermalNoise(3, 2, 0.01, 7, sign=-1)
    dW_p, dW_m = plus.increment(5), minus.increment(5)
    assert np.array_equal(dW_m, -dW_p) and np.any(dW_p != 0)
    halves_p = plus.split(dW_p, 0.01, 5, (0, 1))
    halves_m = minus.split(dW_m, 0.01, 5, (0, 1))
    for p, m in zip(halves_p, halves_m, strict=True):
        assert np.array_equal(m, -p)
    assert np.allclose(sum(halves_m), dW_m)
    assert np.array_equal(minus.stiffness_normals(5, (1,), 4), -plus.stiffness_normals(5, (1,), 4))
    with pytest.raises(ValueError):
        ThermalNoise(3, 2, 0.01, 7, sign=0)
