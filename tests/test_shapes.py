"""The decay length of a tangent correlation (analysis.shapes) and the jackknife error.

The thermal tangent correlation of a filament of length L under tension τ, pinned at
both ends, is in the bulk (Poisson summation of the sine-mode sum, Eq.
nonthermal-persistence-length with the thermal ⟨u_n²⟩ of Eq. u-n-thermal)

    G(Δ) = k_BT/(2√(κτ)) e^{−Δ/ℓ_τ} − k_BT/(Lτ),   ℓ_τ = √(κ/τ):

the infinite filament's exponential, less a constant because y(0) = y(L) = 0
forces ∫ ẏ ds = 0 (the n = 0 term missing from the sine series, once for the
direct and once for the image sum). Its e-folding length is therefore somewhat
shorter than ℓ_τ (0.88 ℓ_τ at τ = 0.1 pN on 20 µm).
"""

import numpy as np
import pytest

from fenics_filament import theory
from fenics_filament.analysis.shapes import e_folding_length, tangent_correlation_from_modes
from fenics_filament.analysis.statistics import jackknife

L0, KAPPA, KT = 20.0, 0.0559, 4.0453e-3


@pytest.mark.parametrize("tau", [0.1, 1.0])
def test_thermal_tangent_correlation_decays_over_the_tension_length(tau):
    n = np.arange(1, 20001)  # z_max √(κ/τ) ≥ 700: the truncated tail is < 0.1 % of G(0)
    u2 = theory.thermal_mode_variance(n, L0, KAPPA, tau, KT)
    x1 = np.linspace(0.25 * L0, 0.75 * L0, 41)
    length = np.sqrt(KAPPA / tau)
    separations = np.linspace(0.0, 3.0 * length, 151)
    G = tangent_correlation_from_modes(u2, L0, x1, separations)
    amplitude, offset = KT / (2 * np.sqrt(KAPPA * tau)), KT / (L0 * tau)
    exact = amplitude * np.exp(-separations / length) - offset
    assert np.allclose(G, exact, rtol=0, atol=2e-3 * exact[0])
    # G(Δ)/G(0) = 1/e where A e^{−Δ/ℓ} = c + (A − c)/e:
    expected = -length * np.log((offset + (amplitude - offset) / np.e) / amplitude)
    assert e_folding_length(separations, G) == pytest.approx(expected, rel=2e-3)
    assert expected < length  # the zero-mean constraint shortens the decay


def test_e_folding_length_is_nan_where_undefined():
    d = np.linspace(0.0, 1.0, 11)
    assert np.isnan(e_folding_length(d, np.ones_like(d)))  # never decays by 1/e
    assert np.isnan(e_folding_length(d, -np.exp(-d)))  # G(0) < 0
    assert np.isnan(e_folding_length(d[1:], np.exp(-d[1:])))  # no Δ = 0
    g = np.exp(-d / 0.35)
    g[2] = np.nan
    assert np.isnan(e_folding_length(d, g))  # a hole before the crossing


def test_e_folding_length_on_and_between_grid_points():
    d = np.array([0.0, 0.5, 1.0, 1.5])
    assert e_folding_length(d, np.array([1.0, 0.6, 1 / np.e, 0.1])) == 1.0  # on a point
    # linear between 0.6 at 0.5 and 0.2 at 1.0: the level 1/e at 0.5 + (0.6 − 1/e)/0.8
    between = e_folding_length(d, np.array([1.0, 0.6, 0.2, 0.1]))
    assert between == pytest.approx(0.5 + (0.6 - 1 / np.e) / 0.8, rel=1e-12)


def test_jackknife_of_a_mean_is_its_standard_error():
    """For a linear estimator the delete-one jackknife is the standard error of the mean."""
    rows = np.random.default_rng(3).normal(size=(7, 4))
    estimate, error = jackknife(lambda row: row[2], rows)
    assert estimate == pytest.approx(rows[:, 2].mean())
    assert error == pytest.approx(rows[:, 2].std(ddof=1) / np.sqrt(7), rel=1e-12)
    assert np.isnan(jackknife(lambda row: row[0], rows[:1])[1])
