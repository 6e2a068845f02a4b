"""Weak tension (sec. IV B), non-thermal persistence length and prestress (sec. V)."""

import numpy as np
import pytest
from scipy import integrate

from fenics_filament.theory import (
    bending_energy_weak_tension,
    bending_energy_weak_tension_as_printed,
    excess_bending_energy_mode,
    excess_length_strong_tension,
    mode_variance_weak_tension,
    mode_variance_weak_tension_averaged,
    mode_wavenumber,
    nonthermal_persistence_length,
    persistence_length,
    prestress,
    prestress_as_printed,
    tortuosity_bending_energy,
    valley_frequencies,
)

L, KAPPA, TAU, V0, XI, KT = 5.0, 0.0559, 0.05, 0.175, 1.6, 4.0453e-3


def test_weak_tension_mode_by_quadrature():
    """Eq. u-n-thermal-weak-tension: Boltzmann average over one mode of Eq. semiflexible-energy."""
    n, y0 = 2, 0.3
    z = mode_wavenumber(n, L)
    k = V0 / XI**2
    kb = KAPPA * z**4 + TAU * z**2

    def w(u):  # (L/4)[kb u^2 + k (u - y0)^2]
        return np.exp(-(L / 4) * (kb * u**2 + k * (u - y0) ** 2) / KT)

    Z, _ = integrate.quad(w, -5, 5, points=[0, y0])
    m2, _ = integrate.quad(lambda u: u**2 * w(u), -5, 5, points=[0, y0])
    assert mode_variance_weak_tension(n, L, KAPPA, TAU, V0, XI, KT, y0) == pytest.approx(
        m2 / Z, rel=1e-8
    )


def test_weak_tension_bending_energy_corrected():
    n = np.arange(1, 40)
    z = mode_wavenumber(n, L)
    Eb = bending_energy_weak_tension(n, L, KAPPA, TAU, V0, XI, KT)
    avg = mode_variance_weak_tension_averaged(n, L, KAPPA, TAU, V0, XI, KT)
    assert np.allclose(Eb, 0.25 * L * KAPPA * z**4 * avg, rtol=1e-12)
    # printed form differs in the thermal term (V0/(2 xi^2) instead of V0/xi^2)
    pr = bending_energy_weak_tension_as_printed(n, L, KAPPA, TAU, V0, XI, KT)
    assert np.all(pr > Eb)
    # second term as printed in the widetext equation
    D = KAPPA * z**4 + TAU * z**2 + V0 / XI**2
    second = KAPPA * V0**2 * z**4 / (4 * XI**4 * D**2 * (z**2 / (2 * XI) + XI * z**4 / 2))
    assert np.allclose(tortuosity_bending_energy(n, L, KAPPA, TAU, V0, XI), second, rtol=1e-12)
    # Monte Carlo over valley floors reproduces the average (independent of the formula for [y0^2])
    rng = np.random.default_rng(0)
    z3 = z[3]
    var = 1.0 / (L * z3**2 / (2 * XI) + L * XI * z3**4 / 2)
    y0 = rng.normal(scale=np.sqrt(var), size=200_000)
    mc = np.mean(mode_variance_weak_tension(4, L, KAPPA, TAU, V0, XI, KT, y0))
    assert mc == pytest.approx(avg[3], rel=1e-2)


def test_tortuosity_resonance_at_fixed_curvature():
    """Fig. fig:E-xi: at fixed V0/xi^2 the tortuosity energy peaks exactly at xi z_n = 1."""
    Ln = np.pi  # z_1 = 1
    xis = np.logspace(-1, 1, 2001)
    c = 40.0  # V0/xi^2
    E = np.array([tortuosity_bending_energy(1, Ln, 1.0, 1.0, c * x**2, x) for x in xis])
    assert xis[np.argmax(E)] == pytest.approx(1.0, rel=5e-3)


def test_nonthermal_persistence_length():
    assert persistence_length(0.0559, KT) == pytest.approx(13.82, rel=1e-3)
    # weak potential, real frequencies: 1/omega_2 -> sqrt(tau/k~) is the longest
    lp = nonthermal_persistence_length(KAPPA, 1.0, 1e-4, XI)
    w1, w2 = valley_frequencies(KAPPA, 1.0, 1e-4, XI)
    assert lp == pytest.approx(1 / np.real(w2), rel=1e-12)
    assert lp == pytest.approx(np.sqrt(1.0 / (1e-4 / XI**2)), rel=1e-3)
    # strong pinning, low tension: complex frequencies, Re omega = (k~/kappa)^{1/4} cos(angle/2)
    lp2 = nonthermal_persistence_length(KAPPA, 1e-4, V0, XI)
    w1, w2 = valley_frequencies(KAPPA, 1e-4, V0, XI)
    assert abs(np.imag(w1)) > 0
    assert lp2 == pytest.approx(max(1 / np.real(w1), XI), rel=1e-12)
    assert nonthermal_persistence_length(KAPPA, 1e-4, 100.0, XI) == pytest.approx(XI)


def test_prestress():
    Lp, kappa, tau, V0p, xi = 5.0, 0.0559, 0.006, 1 / 256**2, 1.0
    n = np.arange(1, 100_001)
    eb = np.sum(excess_bending_energy_mode(n, Lp, kappa, tau, V0p, xi))
    et = tau * excess_length_strong_tension(Lp, kappa, tau, V0p, xi)
    assert prestress(Lp, kappa, tau, V0p, xi) == pytest.approx(
        2 * (eb + et) / (Lp * xi**2), rel=1e-8
    )
    assert prestress_as_printed(Lp, kappa, tau, V0p, xi) == pytest.approx(
        (2 * eb + et) / (Lp * xi**2), rel=1e-8
    )
