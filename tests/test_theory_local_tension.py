"""Bending-energy equipartition under a non-uniform axial force (theory.local_tension)."""

import numpy as np
import pytest

from fenics_filament.theory import local_tension as lt
from fenics_filament.theory.sums import mode_wavenumber

L0, KAPPA, KT = 20.0, 0.0575, 4.0453e-3  # the paper's filament at 293 K
ELEMENTS = 400
S = (np.arange(ELEMENTS) + 0.5) * L0 / ELEMENTS  # element midpoints
MODES = np.arange(1, ELEMENTS)


@pytest.mark.parametrize("tau", [0.01, 1.0])
def test_uniform_force_gives_the_uniform_tension_equipartition(tau):
    """N(s) = τ: both mode sums are (kT/2) κz²/(κz² + τ), mode by mode."""
    uniform = 0.5 * KT * KAPPA * mode_wavenumber(MODES, L0) ** 2
    uniform /= KAPPA * mode_wavenumber(MODES, L0) ** 2 + tau
    N = np.full(ELEMENTS, tau)
    np.testing.assert_allclose(
        lt.uniform_tension_equipartition(MODES, L0, KAPPA, tau, KT), uniform, rtol=1e-14
    )
    for energies in (
        lt.tension_operator_equipartition(N, MODES, L0, KAPPA, KT),
        lt.local_average_equipartition(N, MODES, L0, KAPPA, KT),
    ):
        np.testing.assert_allclose(energies, uniform, rtol=1e-12)


def test_operator_and_local_average_differ_at_first_order_by_the_2z_component():
    """δN = ε cos(2 z_q s): to first order in ε the operator's mode q is shifted from the
    local average by −(kT/2) κz_q² N̂_2q / (κz_q² + N̄)², N̂_2q = ⟨δN cos 2z_q s⟩ (module
    doc); every other mode by O(ε²). ε = 1e-6 N̄, so the second order is 1e-6 of the first."""
    mean, q = 0.05, 7
    eps = 1e-6 * mean
    z = mode_wavenumber(MODES, L0)
    edges = np.linspace(0.0, L0, ELEMENTS + 1)
    dN = eps * np.cos(2 * z[q - 1] * S)
    operator = lt.tension_operator_equipartition(mean + dN, MODES, L0, KAPPA, KT)
    local = lt.local_average_equipartition(mean + dN, MODES, L0, KAPPA, KT)
    # N̂_2n of the piecewise-constant profile, integrated exactly per element.
    phase = np.sin(2 * np.outer(z, edges))
    hat = (np.diff(phase, axis=1) @ dN) / (2 * z) / L0
    predicted = -0.5 * KT * KAPPA * z**2 * hat / (KAPPA * z**2 + mean) ** 2
    difference = operator - local
    assert hat[q - 1] == pytest.approx(eps / 2, rel=1e-3)  # ⟨cos²⟩ = 1/2: the test's own set-up
    assert difference[q - 1] == pytest.approx(predicted[q - 1], rel=1e-4)
    others = np.delete(np.arange(MODES.size), q - 1)
    first_order = np.abs(predicted[q - 1])
    assert np.max(np.abs(difference[others] - predicted[others])) < 1e-4 * first_order


def test_local_average_is_the_slowly_varying_limit():
    """N(s) varying over the filament's length (±80 %): the long modes' energies are not
    the local average (mode 1: −50 %), the short ones converge to it."""
    N = 0.05 + 0.04 * np.cos(2 * np.pi * S / L0)
    operator = lt.tension_operator_equipartition(N, MODES, L0, KAPPA, KT)
    local = lt.local_average_equipartition(N, MODES, L0, KAPPA, KT)
    error = np.abs(operator / local - 1)
    assert error[0] > 0.1
    assert error[9] > error[19] > error[39]
    assert error[39] < 1e-4


def test_a_buckling_profile_is_refused():
    N = np.full(ELEMENTS, -0.01)  # compression beyond the first mode's κz_1² = 1.4e-3 pN
    with pytest.raises(ValueError, match="positive definite"):
        lt.tension_operator_equipartition(N, MODES, L0, KAPPA, KT)
    with pytest.raises(ValueError, match="buckles"):
        lt.local_average_equipartition(N, MODES, L0, KAPPA, KT)
