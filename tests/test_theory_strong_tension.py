"""Strong tension (sec. IV A): spectrum, linear response, mode energies, excess length, limits."""

import numpy as np
import pytest
from scipy import integrate, special

from fenics_filament.theory import (
    bending_energy_mode,
    excess_bending_energy_mode,
    excess_length_from_force_modes,
    excess_length_from_force_realisation,
    excess_length_large_bending,
    excess_length_large_bending_sum,
    excess_length_large_tension,
    excess_length_large_tension_sum,
    excess_length_large_xi,
    excess_length_strong_tension,
    excess_tension_energy_mode,
    force_mode_variance,
    hanging_rope_excess_length,
    mode_amplitude_response,
    mode_variance_strong_tension,
    mode_wavenumber,
    pinned_free_transition,
    pinned_to_thermal_ratio,
    potential_energy_mode,
    potential_energy_mode_as_printed,
    tangent_correlation_large_tension,
    tangent_correlation_strong_tension,
    thermal_bending_energy_mode,
    uniform_force_modes,
)

# the paper's force-controlled parameter sets (sec. Simulations)
V0P, XIP, LP = 1 / 256**2, 1.0, 5.0
EI = 1.3e10 * 4.3e-12


def test_paper_large_tension_number():
    """Eq. Delta-L-large-tension at V0 = 1/256^2 pN, tau = 0.006 pN, xi = 1, L0 = 5: ~1.3e-5 um."""
    v = excess_length_large_tension(LP, 0.006, V0P, XIP)
    assert round(v, 6) == pytest.approx(1.3e-5, abs=1e-12)
    # the printed summation: sum V0^2/(2 tau^2 z_n^2 xi) = V0^2 L^2 /(12 tau^2 xi)
    assert excess_length_large_tension_sum(LP, 0.006, V0P, XIP, n_max=200000) == pytest.approx(
        v, rel=1e-5
    )


def test_paper_large_bending_number():
    """Eq. Delta-L-large-bending at tau = 0, kappa = 0.0125 pN um^2: ~1.2e-5 um."""
    v = excess_length_large_bending(LP, 0.0125, V0P, XIP)
    assert round(v, 6) == pytest.approx(1.2e-5, abs=1e-12)
    assert excess_length_large_bending_sum(LP, 0.0125, V0P, XIP, n_max=2000) == pytest.approx(
        v, rel=1e-12
    )


def test_exact_sums_at_paper_parameters_bracketed():
    """The exact sums are far below the printed limits; bounds from the summand, not the code."""
    tau = 0.006
    exact_a = excess_length_strong_tension(LP, EI, tau, V0P, XIP)
    lim_a = excess_length_large_tension(LP, tau, V0P, XIP)
    z1 = np.pi / LP
    # term / limit term = tau^2/(kappa z^2 + tau)^2 / (xi (sqrt(z^2 + xi^-2) + z)),
    # which is largest at n = 1
    upper = lim_a * (tau / (EI * z1**2 + tau)) ** 2 / (XIP * (np.sqrt(z1**2 + XIP**-2) + z1))
    first = V0P**2 / (2 * (EI * z1**2 + tau) ** 2 * z1**2 * XIP**2 * (np.sqrt(z1**2 + 1) + z1))
    assert first < exact_a < upper
    assert exact_a / lim_a < 0.05  # bending is not negligible: L0 sqrt(tau/kappa) = 1.6
    exact_b = excess_length_strong_tension(LP, 0.0125, 0.0, V0P, XIP)
    lim_b = excess_length_large_bending(LP, 0.0125, V0P, XIP)
    upper_b = lim_b / (XIP * (np.sqrt(z1**2 + 1) + z1))
    first_b = V0P**2 / (2 * 0.0125**2 * z1**6 * XIP**2 * (np.sqrt(z1**2 + 1) + z1))
    assert first_b < exact_b < upper_b
    assert 0.4 < exact_b / lim_b < 0.6  # xi z_1 = 0.63 is not << 1


def test_force_variance_from_Ly_integral():
    """Eq. force-variance from the k_y integral of Eq. Distrib-for-pot-Fourier (L_y -> inf)."""
    L, xi, V0 = 4.0, 0.7, 0.3
    for n in (1, 3, 17):
        kx = n * np.pi / L

        def dens(ky, kx=kx):
            k2 = kx**2 + ky**2
            var = 1.0 / (2 * (xi**2 * k2**2 + k2) / (8 * V0**2))  # per unit L_x L_y
            return ky**2 * var

        # sum_{k_y = m pi / L_y} -> (L_y/pi) int dk_y ; the 1/(L_x L_y) leaves 1/(pi L_x)
        val, _ = integrate.quad(dens, 0, np.inf, epsrel=1e-12)
        assert force_mode_variance(n, L, V0, xi) == pytest.approx(val / (np.pi * L), rel=1e-9)
    assert force_mode_variance(2, L, V0, xi, "bulk") == pytest.approx(
        0.5 * force_mode_variance(2, L, V0, xi)
    )
    with pytest.raises(ValueError):
        force_mode_variance(1, L, V0, xi, "middle")


def test_force_variance_finite_box_sum_converges():
    L, xi, V0 = 4.0, 0.7, 0.3
    n = 2
    kx = n * np.pi / L
    Ly = 4000.0
    exact = force_mode_variance(n, L, V0, xi)
    errs = []
    for m in (400_000, 4_000_000):
        ky = np.arange(1, m) * np.pi / Ly
        k2 = kx**2 + ky**2
        s = np.sum(ky**2 / (2 * L * Ly * (xi**2 * k2**2 + k2) / (8 * V0**2)))
        errs.append(abs(s / exact - 1))
    # the k_y cut-off error falls like 1/k_max
    assert errs[1] < 1e-3 and errs[1] < 0.2 * errs[0]


@pytest.mark.parametrize("kappa,tau", [(EI, 0.006), (0.0125, 0.0), (0.0, 0.3), (0.1, 1.0)])
def test_exact_sum_equals_generic_linear_response(kappa, tau):
    n = np.arange(1, 3001)
    fv = force_mode_variance(n, LP, V0P, XIP)
    generic = excess_length_from_force_modes(fv, n, kappa, tau, LP)
    finite = excess_length_strong_tension(LP, kappa, tau, V0P, XIP, n_max=3000)
    assert generic == pytest.approx(finite, rel=1e-12)
    full, err = excess_length_strong_tension(LP, kappa, tau, V0P, XIP, return_error=True)
    assert full >= finite * (1 - 1e-12)
    assert err < 1e-6 * full


def test_linear_response_realisation():
    rng = np.random.default_rng(3)
    n = np.arange(1, 40)
    f = rng.normal(size=n.size)
    kappa, tau, L = 0.05, 0.2, 3.0
    u = mode_amplitude_response(f, n, kappa, tau, L)
    z = mode_wavenumber(n, L)
    # u minimises Eq. Energy-Fourier-modes: gradient vanishes
    grad = (kappa * z**4 + tau * z**2) * u + f
    assert np.allclose(grad, 0, atol=1e-12)
    # Delta L = 1/2 int y'^2 on a fine grid
    x = np.linspace(0, L, 20001)
    yp = (u * z) @ np.cos(np.outer(z, x))
    dl = 0.5 * integrate.trapezoid(yp**2, x)
    assert excess_length_from_force_realisation(f, n, kappa, tau, L) == pytest.approx(dl, rel=1e-6)
    with pytest.raises(ValueError):
        excess_length_from_force_modes(f**2, n, 0.0, 0.0, L)


def test_hanging_rope():
    """Uniform force g: sine modes give g^2 L^3/(24 tau^2), the paper's 6 is 4x too large."""
    L, tau, g = 2.0, 0.7, 0.11
    n = np.arange(1, 200001)
    f = uniform_force_modes(n, g)
    dl = excess_length_from_force_realisation(f, n, 0.0, tau, L)
    assert dl == pytest.approx(hanging_rope_excess_length(L, tau, g), rel=1e-5)
    # direct: y = g x (L-x)/(2 tau)
    val, _ = integrate.quad(lambda x: 0.5 * (g * (L - 2 * x) / (2 * tau)) ** 2, 0, L)
    assert dl == pytest.approx(val, rel=1e-5)
    assert g**2 * L**3 / (6 * tau**2) / dl == pytest.approx(4, rel=1e-4)


def test_large_xi_limit_and_rope_shape():
    """xi >> L0: zeta(3) result; Delta L ~ L0^3 / tau^2 like the hanging rope."""
    tau, V0 = 1.0, 1.0
    r = []
    for xi in (10.0, 100.0, 1000.0):
        r.append(
            excess_length_strong_tension(5.0, 0.0, tau, V0, xi)
            / excess_length_large_xi(5.0, tau, V0, xi)
        )
    errs = np.abs(np.array(r) - 1)
    assert errs[-1] < 1e-4 and errs[0] > errs[1] > errs[2]
    xi = 1e3
    a = excess_length_strong_tension(2.0, 0.0, tau, V0, xi)
    b = excess_length_strong_tension(4.0, 0.0, tau, V0, xi)
    c = excess_length_strong_tension(2.0, 0.0, 2 * tau, V0, xi)
    assert b / a == pytest.approx(8, rel=1e-3)
    assert a / c == pytest.approx(4, rel=1e-12)
    assert excess_length_large_xi(1.0, 1.0, 1.0, 1.0) == pytest.approx(
        special.zeta(3) / (4 * np.pi**3)
    )


def test_large_tension_limit_regimes():
    """Ratio exact/limit -> 1 only when xi/L0 -> 0 AND L0 sqrt(tau/kappa) -> inf."""
    L, V0, tau = 5.0, 1.0, 1.0
    good = [
        excess_length_strong_tension(L, 1e-8, tau, V0, xi)
        / excess_length_large_tension(L, tau, V0, xi)
        for xi in (1e-2, 1e-3, 1e-4)
    ]
    assert abs(good[-1] - 1) < 2e-3 and abs(good[0] - 1) > abs(good[-1] - 1)
    # small xi but bending-dominated: far off
    bad = excess_length_strong_tension(L, 10.0, tau, V0, 1e-4) / excess_length_large_tension(
        L, tau, V0, 1e-4
    )
    assert bad < 0.1
    # flexible but xi ~ L0: far off
    bad2 = excess_length_strong_tension(L, 0.0, tau, V0, 5.0) / excess_length_large_tension(
        L, tau, V0, 5.0
    )
    assert bad2 < 0.5


def test_large_bending_limit_regimes():
    L, V0, kappa = 5.0, 1.0, 1.0
    good = excess_length_strong_tension(L, kappa, 1e-9, V0, 1e-4) / excess_length_large_bending(
        L, kappa, V0, 1e-4
    )
    assert good == pytest.approx(1, abs=1e-3)
    bad = excess_length_strong_tension(L, kappa, 10.0, V0, 1e-4) / excess_length_large_bending(
        L, kappa, V0, 1e-4
    )
    assert bad < 0.01


def test_mode_energies_relations():
    n = np.arange(1, 50)
    L, kappa, tau, V0, xi, kT = 5.0, 0.05, 0.02, 0.01, 0.8, 4e-3
    z = mode_wavenumber(n, L)
    dEb = excess_bending_energy_mode(n, L, kappa, tau, V0, xi)
    dEt = excess_tension_energy_mode(n, L, kappa, tau, V0, xi)
    # Eq. mode-storage as printed
    printed = (
        kappa
        * z**4
        * V0**2
        / (2 * (kappa * z**4 + tau * z**2) ** 2 * xi**2 * (np.sqrt(z**2 + xi**-2) + z))
    )
    assert np.allclose(dEb, printed, rtol=1e-12)
    # Eq. tension-energy-storage with l_t = sqrt(kappa/tau)
    assert np.allclose(dEt, dEb / ((kappa / tau) * z**2), rtol=1e-12)
    # potential energy of the linear-force model
    Ep = potential_energy_mode(n, L, kappa, tau, V0, xi)
    assert np.allclose(Ep, -2 * (dEb + dEt), rtol=1e-12)
    # as printed with k -> V0/xi^2 is (L/4) k~ [u^2]
    u2 = force_mode_variance(n, L, V0, xi) / (kappa * z**4 + tau * z**2) ** 2
    assert np.allclose(
        potential_energy_mode_as_printed(n, L, kappa, tau, V0, xi),
        0.25 * L * V0 / xi**2 * u2,
        rtol=1e-12,
    )
    # Eq. bending-answer = (L/4) kappa z^4 [<u_n^2>] (Eq. u-n-thermal)
    Eb = bending_energy_mode(n, L, kappa, tau, V0, xi, kT)
    assert np.allclose(
        Eb,
        0.25 * L * kappa * z**4 * mode_variance_strong_tension(n, L, kappa, tau, V0, xi, kT),
        rtol=1e-12,
    )
    assert np.allclose(
        thermal_bending_energy_mode(n, L, kappa, tau, kT) * 2 / kT,
        kappa * z**2 / (kappa * z**2 + tau),
    )
    # sum of tension storage is tau Delta L
    full_n = np.arange(1, 200001)
    s = np.sum(excess_tension_energy_mode(full_n, L, kappa, tau, V0, xi))
    assert s == pytest.approx(tau * excess_length_strong_tension(L, kappa, tau, V0, xi), rel=1e-9)


def test_thermal_mean_of_mode_by_quadrature():
    """Eq. u-n-thermal for one mode: Boltzmann average of (L/4)(K u^2 + 2 f u)."""
    L, K, f, kT = 3.0, 2.0, 0.7, 0.5

    def w(u):
        return np.exp(-(L / 4) * (K * u**2 + 2 * f * u) / kT)

    Z, _ = integrate.quad(w, -50, 50)
    m2, _ = integrate.quad(lambda u: u**2 * w(u), -50, 50)
    assert m2 / Z == pytest.approx(2 * kT / (L * K) + f**2 / K**2, rel=1e-9)


def test_pinned_free_transition():
    for E, b in [(10.0, 1.0), (1.0, 0.1), (100.0, 5.0)]:
        q = pinned_free_transition(E, b)
        assert pinned_to_thermal_ratio(q, E, b) == pytest.approx(1, rel=1e-10)
        assert pinned_to_thermal_ratio(0.5 * q, E, b) > 1 > pinned_to_thermal_ratio(2 * q, E, b)
    # ratio formula vs mode energies
    L, kappa, tau, V0, xi, kT = 5.0, 0.05, 0.02, 0.01, 0.8, 4e-3
    n = np.arange(1, 30)
    r = excess_bending_energy_mode(n, L, kappa, tau, V0, xi) / thermal_bending_energy_mode(
        n, L, kappa, tau, kT
    )
    q = xi * mode_wavenumber(n, L)
    assert np.allclose(
        r, pinned_to_thermal_ratio(q, V0**2 * xi / (kT * tau), kappa / (tau * xi**2))
    )
    # stronger pinning frees fewer modes
    assert pinned_free_transition(100.0, 1.0) > pinned_free_transition(10.0, 1.0)


def test_tangent_correlation():
    L, kappa, tau, V0, xi = 5.0, 0.0, 1.0, 1.0, 1e-4
    x = np.linspace(0, L, 801)
    G = tangent_correlation_strong_tension(x, x, L, kappa, tau, V0, xi, n_max=20000)
    dl = 0.5 * integrate.trapezoid(G, x)
    assert dl == pytest.approx(
        excess_length_strong_tension(L, kappa, tau, V0, xi, n_max=20000), rel=1e-4
    )
    # closed (polylog) form of the small-xi, kappa -> 0 limit
    x1 = 1.3
    Gs = tangent_correlation_strong_tension(x1, x, L, kappa, tau, V0, xi, n_max=20000)
    Gl = tangent_correlation_large_tension(x1, x, L, tau, V0, xi)
    assert np.allclose(Gs, Gl, rtol=2e-3, atol=2e-3 * np.max(np.abs(Gl)))
    dl_l = 0.5 * integrate.trapezoid(tangent_correlation_large_tension(x, x, L, tau, V0, xi), x)
    assert dl_l == pytest.approx(excess_length_large_tension(L, tau, V0, xi), rel=1e-5)
