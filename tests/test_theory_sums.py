"""Series evaluation: values and error bounds against known closed forms."""

import numpy as np
import pytest
from scipy import special

from fenics_filament.theory import mode_wavenumber, sum_modes, sum_positive_series


def test_mode_wavenumber_is_n_pi_over_L():
    n = np.arange(1, 6)
    assert np.allclose(mode_wavenumber(n, 2.0), n * np.pi / 2.0)


@pytest.mark.parametrize("p", [2.0, 3.0, 6.0, 1.5])
@pytest.mark.parametrize("n_terms", [5, 50, 4096])
def test_zeta_values_within_bound(p, n_terms):
    res = sum_positive_series(lambda n: n**-p, n_terms=n_terms)
    exact = special.zeta(p)
    assert abs(res.value - exact) <= res.error_bound * (1 + 1e-9) + 1e-15 * exact
    # the bound is informative, not vacuous
    assert res.error_bound < 0.05 * exact


def test_coth_sum_within_bound():
    a = 2.7
    exact = (np.pi * a / np.tanh(np.pi * a) - 1) / (2 * a**2)
    res = sum_positive_series(lambda n: 1 / (n**2 + a**2), n_terms=30)
    assert abs(res.value - exact) <= res.error_bound
    assert abs(res.value - exact) < 1e-4 * exact


def test_bound_shrinks_with_terms():
    b = [sum_positive_series(lambda n: n**-2.0, n_terms=N).error_bound for N in (10, 100, 1000)]
    assert b[0] > b[1] > b[2]


def test_finite_sum_is_plain_sum():
    v, e = sum_modes(lambda n: 1 / n**2, n_max=10, return_error=True)
    assert e == 0.0
    assert v == pytest.approx(sum(1 / k**2 for k in range(1, 11)), rel=1e-15)
