"""Valley approximation (sec. III, appendices A, B): closed forms, derivatives, limits."""

import numpy as np
import pytest
from scipy import integrate

from fenics_filament.theory import (
    excess_length_flexible,
    excess_length_flexible_long,
    excess_length_mho,
    excess_length_mho_long,
    excess_length_semiflexible,
    excess_length_semiflexible_long,
    excess_length_semiflexible_long_as_printed,
    excess_length_valley_force_controlled,
    excess_length_valley_force_controlled_long,
    flexible_free_energy,
    flexible_free_energy_long,
    flexible_free_energy_shift,
    flexible_free_energy_shift_sum,
    mho_free_energy,
    mho_free_energy_shift,
    mho_free_energy_shift_long,
    mode_wavenumber,
    phi_parameter,
    semiflexible_free_energy_shift,
    semiflexible_free_energy_shift_long,
    valley_fg_functions,
    valley_free_energy_force_controlled,
    valley_free_energy_force_controlled_integral,
    valley_free_energy_force_controlled_long,
    valley_free_energy_force_controlled_short,
    valley_frequencies,
    valley_path_variance,
)

# exponential-potential parameters of Fig. fig:arclength, paper filament
V0, XI, KT, KAPPA = 0.175, 1.6, 4.0453e-3, 0.0559


def dtau(f, tau, h=1e-5):
    return (f(tau * (1 + h)) - f(tau * (1 - h))) / (2 * tau * h)


def assert_limit_approached(ratio, lengths=(30.0, 300.0, 3000.0), tol=5e-3):
    """ratio(L) -> 1 as L grows, with the 1/L approach of an extensive limit."""
    errs = np.array([abs(ratio(L) - 1) for L in lengths])
    assert errs[-1] < tol, errs
    assert np.all(errs[1:] < 0.2 * errs[:-1]), errs


@pytest.mark.parametrize("kappa,tau", [(0.0559, 1.0), (0.0559, 0.01), (1.0, 0.05), (1e-3, 3.0)])
def test_frequency_sum_rules(kappa, tau):
    w1, w2 = valley_frequencies(kappa, tau, V0, XI)
    k = V0 / XI**2
    assert w1**2 + w2**2 == pytest.approx(tau / kappa, rel=1e-12)
    assert w1 * w2 == pytest.approx(np.sqrt(k / kappa), rel=1e-12)
    # Eq. frequency-one written out
    disc = np.sqrt(complex(1 - 4 * kappa * k / tau**2))
    assert w1**2 == pytest.approx(tau / (2 * kappa) * (1 + disc), rel=1e-10)
    phi = phi_parameter(kappa, tau, V0, XI)
    assert phi == pytest.approx(np.real(w1 * w2) / (tau / kappa), rel=1e-12)
    # complex exactly when phi > 1/2
    assert (abs(np.imag(w1)) > 0) == (phi > 0.5)


def test_flexible_limit_of_frequencies():
    w1, w2 = valley_frequencies(1e-12, 1.0, V0, XI)
    assert abs(w1) > 1e5
    assert w2 == pytest.approx(np.sqrt(V0 / XI**2 / 1.0), rel=1e-6)


def test_valley_path_variance_forms():
    n = np.arange(1, 20)
    L = 7.0
    z = mode_wavenumber(n, L)
    # Eq. disorder-average-variance-y-b as printed
    assert np.allclose(
        valley_path_variance(n, L, XI), 1 / (L / (2 * XI) * z**2 + L * XI / 2 * z**4)
    )
    assert np.allclose(valley_path_variance(n, L, XI, "energy"), 2 * XI / (L * z**2))
    with pytest.raises(ValueError):
        valley_path_variance(n, L, XI, "nope")


@pytest.mark.parametrize("L", [0.5, 5.0, 50.0])
def test_flexible_closed_form_equals_sum(L):
    tau = 0.3
    s, err = flexible_free_energy_shift_sum(L, tau, V0, XI, return_error=True)
    assert flexible_free_energy_shift(L, tau, V0, XI) == pytest.approx(s, rel=1e-9, abs=err)
    # paper's printed n>=0 form (k xi/4)(1 + w L coth wL)/w^2, times T cancels
    w = np.sqrt(V0 / XI**2 / tau)
    printed = XI * tau / 4 * (1 + w * L / np.tanh(w * L))
    assert flexible_free_energy_shift(L, tau, V0, XI, include_zero_mode=True) == pytest.approx(
        printed, rel=1e-12
    )


@pytest.mark.parametrize("L,tau", [(3.0, 0.2), (40.0, 1.0), (0.2, 2.0)])
def test_flexible_length_is_tau_derivative(L, tau):
    exact = excess_length_flexible(L, tau, V0, XI, KT)
    num = dtau(lambda t: flexible_free_energy(L, t, V0, XI, KT), tau, h=1e-3)
    assert exact == pytest.approx(num, rel=1e-5)


def test_flexible_long_limits():
    tau = 1.0
    assert_limit_approached(
        lambda L: (
            excess_length_flexible(L, tau, V0, XI, KT)
            / excess_length_flexible_long(L, tau, V0, XI, KT)
        )
    )
    assert_limit_approached(
        lambda L: (
            flexible_free_energy(L, tau, V0, XI, KT) / flexible_free_energy_long(L, tau, V0, XI, KT)
        )
    )
    # short filament: the limit is far off
    L = 0.5
    r = excess_length_flexible(L, tau, V0, XI, KT) / excess_length_flexible_long(L, tau, V0, XI, KT)
    assert abs(r - 1) > 0.3


def test_semiflexible_kappa_to_zero_is_flexible():
    L, tau = 20.0, 0.5
    a = excess_length_semiflexible(L, 1e-10, tau, V0, XI, KT)
    b = excess_length_flexible(L, tau, V0, XI, KT)
    assert a == pytest.approx(b, rel=1e-4)
    assert excess_length_semiflexible_long(L, 1e-12, tau, V0, XI, KT) == pytest.approx(
        excess_length_flexible_long(L, tau, V0, XI, KT), rel=1e-4
    )


@pytest.mark.parametrize("kappa,tau", [(0.0559, 1.0), (0.0559, 0.02), (1.0, 0.1)])
def test_semiflexible_free_energy_long_limit(kappa, tau):
    """Eq. semiflexible-filament-free-energy vs the exact sum (free-energy-stiff-postaveraged)."""
    L = 4000.0
    ex = semiflexible_free_energy_shift(L, kappa, tau, V0, XI)
    lim = semiflexible_free_energy_shift_long(L, kappa, tau, V0, XI)
    assert ex / lim == pytest.approx(1, abs=2e-3)
    # and the integral it comes from
    k = V0 / XI**2
    integral, _ = integrate.quad(
        lambda z: (kappa * z**2 + tau) / (kappa * z**4 + tau * z**2 + k), 0, np.inf, limit=200
    )
    assert lim == pytest.approx(0.5 * XI * k * L / np.pi * integral, rel=1e-8)


@pytest.mark.parametrize("kappa,tau", [(0.0559, 1.0), (0.5, 0.05), (2.0, 0.01)])
def test_semiflexible_length_corrected_form(kappa, tau):
    """d/dtau of the long free energy gives (1+2phi)^{3/2}, not the printed (1+phi)^{3/2}."""
    L = 1.0  # extensive forms: L cancels in the comparison

    def F(t):
        return semiflexible_free_energy_shift_long(
            L, kappa, t, V0, XI
        ) + mho_free_energy_shift_long(L, kappa, t, V0, XI, KT)

    num = dtau(F, tau)
    assert excess_length_semiflexible_long(L, kappa, tau, V0, XI, KT) == pytest.approx(
        num, rel=1e-7
    )
    phi = phi_parameter(kappa, tau, V0, XI)
    printed = excess_length_semiflexible_long_as_printed(L, kappa, tau, V0, XI, KT)
    if phi > 0.1:
        assert abs(printed / num - 1) > 1e-2


@pytest.mark.parametrize("kappa,tau", [(0.0559, 1.0), (0.0559, 0.05)])
def test_semiflexible_exact_length_approaches_long_limit(kappa, tau):
    assert_limit_approached(
        lambda L: (
            excess_length_semiflexible(L, kappa, tau, V0, XI, KT)
            / excess_length_semiflexible_long(L, kappa, tau, V0, XI, KT)
        )
    )


@pytest.mark.parametrize("kappa,tau", [(0.0559, 1.0), (0.0559, 0.01), (0.3, 0.2)])
def test_mho_closed_form_and_derivative(kappa, tau):
    L = 10.0
    closed = mho_free_energy_shift(L, kappa, tau, V0, XI, KT)
    finite = mho_free_energy_shift(L, kappa, tau, V0, XI, KT, n_max=200000)
    assert closed == pytest.approx(finite, rel=1e-6)
    num = dtau(lambda t: mho_free_energy_shift(L, kappa, t, V0, XI, KT), tau)
    assert excess_length_mho(L, kappa, tau, V0, XI, KT) == pytest.approx(num, rel=1e-6)
    # long limits
    assert_limit_approached(
        lambda Lb: (
            mho_free_energy_shift(Lb, kappa, tau, V0, XI, KT)
            / mho_free_energy_shift_long(Lb, kappa, tau, V0, XI, KT)
        ),
        lengths=(300.0, 3000.0, 30000.0),
    )
    assert_limit_approached(
        lambda Lb: (
            excess_length_mho(Lb, kappa, tau, V0, XI, KT)
            / excess_length_mho_long(Lb, kappa, tau, V0, XI, KT)
        ),
        lengths=(300.0, 3000.0, 30000.0),
    )


def test_mho_printed_free_energy_extensive_part():
    """Eq. MHO-free-energy (periodic) and the pinned-end result share the extensive part."""
    kappa, tau = 0.0559, 1.0
    w1, w2 = valley_frequencies(kappa, tau, V0, XI)
    d = []
    for L in (1e3, 2e3):
        x = np.sqrt(tau / kappa) * L / 2  # k=0 'omega_1' oscillator, ln(2 sinh x)
        F_free = KT * (x + np.log1p(-np.exp(-2 * x)))
        d.append(mho_free_energy(L, kappa, tau, V0, XI, KT) - F_free)
    slope = (d[1] - d[0]) / 1e3
    assert slope == pytest.approx(mho_free_energy_shift_long(1.0, kappa, tau, V0, XI, KT), rel=1e-6)


@pytest.mark.parametrize("kappa,tau", [(0.0559, 1.0), (0.0559, 0.01), (0.5, 0.3)])
def test_force_valley_integral_closed_form(kappa, tau):
    L = 3.0
    integral = valley_free_energy_force_controlled_integral(L, kappa, tau, V0, XI)
    closed = valley_free_energy_force_controlled_long(L, kappa, tau, V0, XI)
    assert closed == pytest.approx(integral, rel=1e-8)
    # the omega-form printed after Eq. delta-F-integral
    w1, w2 = valley_frequencies(kappa, tau, V0, XI)
    Om = 1 / XI
    k = V0 / XI**2
    N = (w1**2 + w2**2) * (w1 + w2) + Om * (w1**2 + w2**2 + w1 * w2)
    D = Om * w1 * w2 * (w1 + w2) * (w1 + Om) * (w2 + Om)
    # T k = k~; the omegas are already in 1/um
    printed = np.real(k * L / (4 * XI) * N / D)
    assert closed == pytest.approx(printed, rel=1e-10)


@pytest.mark.parametrize("kappa,tau", [(0.0559, 1.0), (0.5, 0.3)])
def test_force_valley_sum_limits(kappa, tau):
    # long filament: sum -> integral
    assert_limit_approached(
        lambda L: (
            valley_free_energy_force_controlled(L, kappa, tau, V0, XI)
            / valley_free_energy_force_controlled_long(L, kappa, tau, V0, XI)
        )
    )
    # short filament: only the zeroth term survives
    Ls = 1e-3
    s = valley_free_energy_force_controlled(Ls, kappa, tau, V0, XI, include_zero_mode=True)
    short = valley_free_energy_force_controlled_short(kappa, tau, V0, XI)
    assert s / short == pytest.approx(1, abs=1e-3)
    w1, w2 = valley_frequencies(kappa, tau, V0, XI)
    printed = np.real(V0 / XI**2 / (2 * XI) * (w1**2 + w2**2) / (XI**-2 * w1**2 * w2**2))
    assert short == pytest.approx(printed, rel=1e-10)


@pytest.mark.parametrize("kappa,tau", [(0.0559, 1.0), (0.0559, 0.05), (0.5, 0.3)])
def test_force_valley_length_fg_and_sum(kappa, tau):
    L = 1.0
    num = dtau(lambda t: valley_free_energy_force_controlled_long(L, kappa, t, V0, XI), tau)
    fg = excess_length_valley_force_controlled_long(L, kappa, tau, V0, XI, KT)
    assert fg - excess_length_mho_long(L, kappa, tau, V0, XI, KT) == pytest.approx(num, rel=1e-6)
    # exact sum tends to the long form
    assert_limit_approached(
        lambda Lb: (
            excess_length_valley_force_controlled(Lb, kappa, tau, V0, XI, KT)
            / excess_length_valley_force_controlled_long(Lb, kappa, tau, V0, XI, KT)
        )
    )


def test_fg_derivatives():
    r, s, Om = 3.0, 1.7, 0.6
    h = 1e-6
    f0, g0, df, dg = valley_fg_functions(r, s, Om)
    fp, gp, _, _ = valley_fg_functions(r + h, s, Om)
    fm, gm, _, _ = valley_fg_functions(r - h, s, Om)
    assert df == pytest.approx((fp - fm) / (2 * h), rel=1e-7)
    assert dg == pytest.approx((gp - gm) / (2 * h), rel=1e-7)
