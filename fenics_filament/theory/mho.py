"""The modified harmonic oscillator (appendix B, app:MHO) and the valley frequencies.

The semiflexible filament in a straight harmonic valley ``V = (k~/2) y^2``
(``k~ = V0/xi^2``, Eq. harmonic-approximation-potential) has mode stiffness
``(L0/2)(kappa z^4 + tau z^2 + k~)``.  In physical units the paper's
``m/l_P = tau/kappa`` and ``k/l_P = k~/kappa`` (``m = tau/T``, ``k = k~/T``,
``l_P = kappa/T``), so its frequencies (Eq. frequency-one) are the roots
``omega^2`` of ``kappa w^2 - tau w + k~ = 0``.

All functions: lengths µm, ``kappa`` pN·µm², ``tau`` pN, ``V0`` pN, ``kT`` pN·µm.
"""

from __future__ import annotations

import numpy as np

from .sums import mode_wavenumber, sum_modes

__all__ = [
    "valley_spring_constant",
    "valley_frequencies",
    "phi_parameter",
    "log_sinhc",
    "mho_free_energy",
    "mho_free_energy_shift",
    "mho_free_energy_shift_long",
    "excess_length_mho",
    "excess_length_mho_long",
]


def valley_spring_constant(V0, xi):
    """Valley curvature ``k~ = V0 / xi^2`` (Eq. harmonic-approximation-potential), pN/µm²."""
    return V0 / xi**2


def valley_frequencies(kappa, tau, V0, xi):
    """Frequencies ``omega_{1,2}`` of Eq. frequency-one, in 1/µm (complex in general).

    ``omega_{1,2}^2 = (tau / 2 kappa) [1 ± sqrt(1 - 4 kappa k~ / tau^2)]`` with
    ``k~ = V0/xi^2``; returned as principal square roots (``Re >= 0``), so for
    ``4 kappa k~ > tau^2`` (``phi > 1/2``) they are complex conjugates.
    ``omega_2`` is computed without cancellation, so ``kappa -> 0`` gives
    ``omega_1 -> inf``, ``omega_2 -> sqrt(k~/tau)`` as the paper states.
    Sum rules: ``omega_1^2 + omega_2^2 = tau/kappa``,
    ``omega_1 omega_2 = sqrt(k~/kappa)``.
    """
    k = valley_spring_constant(V0, xi)
    disc = np.sqrt(complex(tau * tau - 4.0 * kappa * k))
    w2 = 2.0 * k / (tau + disc)
    w1 = k / (kappa * w2)
    return np.sqrt(w1), np.sqrt(w2)


def phi_parameter(kappa, tau, V0, xi):
    """Dimensionless ``phi = sqrt(l_P nu) T / (xi tau) = sqrt(kappa V0) / (xi tau)`` (Eq.
    phi-definition).

    Temperature cancels (``l_P = kappa/T``, ``nu = V0/T``).  Equivalently
    ``phi = s / r`` with ``s = omega_1 omega_2``, ``r = omega_1^2 + omega_2^2``.
    """
    return np.sqrt(kappa * V0) / (xi * tau)


def log_sinhc(x):
    """``ln(sinh(x)/x)`` for real or complex ``x`` (Re x >= 0), stable for large and small
    ``|x|``."""
    x = np.asarray(x, dtype=complex)
    small = np.abs(x) < 1e-3
    xs = np.where(small, 1.0, x)
    big = xs + np.log(-np.expm1(-2.0 * xs)) - np.log(2.0 * xs)
    series = x**2 / 6.0 - x**4 / 180.0
    out = np.where(small, series, big)
    return out if out.ndim else out[()]


def mho_free_energy(L0, kappa, tau, V0, xi, kT):
    """``F_MHO`` as printed in Eq. MHO-free-energy:
    ``T ln(2 sinh(w1 L0/2)) + T ln(2 sinh(w2 L0/2))``.

    This is the oscillator trace (periodic paths); it diverges
    logarithmically as ``V0 -> 0``.  Its extensive part
    ``T (w1 + w2) L0 / 2`` agrees with the pinned-end result
    (`mho_free_energy_shift`, which is measured from the ``V0 = 0``
    filament); the sub-extensive parts differ (boundary conditions).
    """
    w1, w2 = valley_frequencies(kappa, tau, V0, xi)
    out = 0.0
    for w in (w1, w2):
        x = w * L0 / 2.0
        out = out + x + np.log(-np.expm1(-2.0 * x))  # ln(2 sinh x)
    return float(np.real(kT * out))


def mho_free_energy_shift(L0, kappa, tau, V0, xi, kT, n_max=None):
    """Exact pinned-end ``F_MHO(V0) - F_MHO(0) = (T/2) sum_n ln(1 + k~/(kappa z_n^4 + tau z_n^2))``.

    This is ``-T ln(Z_MHO/Z_free)`` over the sine modes (Eq. Z-MHO,
    Dirichlet ends).  Infinite sum in closed form by
    ``prod_n (1 + a^2/z_n^2) = sinh(a L0)/(a L0)``:
    ``(T/2)[ln sinhc(w1 L0) + ln sinhc(w2 L0) - ln sinhc(sqrt(tau/kappa) L0)]``;
    ``n_max`` gives the finite sum over ``n = 1..n_max``.
    """
    k = valley_spring_constant(V0, xi)
    if n_max is not None:
        z = mode_wavenumber(np.arange(1, n_max + 1), L0)
        return float(0.5 * kT * np.sum(np.log1p(k / (kappa * z**4 + tau * z**2))))
    if kappa == 0:
        return float(np.real(0.5 * kT * log_sinhc(L0 * np.sqrt(k / tau))))
    w1, w2 = valley_frequencies(kappa, tau, V0, xi)
    a = np.sqrt(tau / kappa)
    val = log_sinhc(w1 * L0) + log_sinhc(w2 * L0) - log_sinhc(a * L0)
    return float(np.real(0.5 * kT * val))


def mho_free_energy_shift_long(L0, kappa, tau, V0, xi, kT):
    """Long-filament MHO free energy shift ``(T L0/2)(w1 + w2 - sqrt(tau/kappa))`` (appendix B).

    ``w1 + w2 = sqrt(tau/kappa + 2 sqrt(k~/kappa))``; valid for
    ``Re(w_{1,2}) L0 >> 1``.  This is the paper's
    ``F_MHO = (T L0/2) sqrt(m/l_P + 2 sqrt(k/l_P))`` minus its ``k = 0`` value.
    """
    k = valley_spring_constant(V0, xi)
    r = tau / kappa
    s = np.sqrt(k / kappa)
    return 0.5 * kT * L0 * (np.sqrt(r + 2 * s) - np.sqrt(r))


def _mho_length_term(L0, kappa, tau, V0, xi, kT):
    k = valley_spring_constant(V0, xi)

    def term(n):
        z = mode_wavenumber(n, L0)
        bt = kappa * z**2 + tau
        return 0.5 * kT * k / (bt * (bt * z**2 + k))

    return term


def excess_length_mho(L0, kappa, tau, V0, xi, kT, n_max=None, return_error=False):
    """Exact ``Delta L_MHO = d/d tau [F_MHO(V0) - F_MHO(0)]`` over the sine modes (appendix B).

    ``Delta L_MHO = -(T/2) sum_n k~ / ((kappa z^2 + tau)(kappa z^4 + tau z^2 + k~))``
    (negative: the harmonic valley suppresses thermal undulations).
    Infinite sum with error bound (``n_max=None``) or finite mode set.
    """
    out = sum_modes(
        _mho_length_term(L0, kappa, tau, V0, xi, kT), n_max=n_max, return_error=return_error
    )
    if return_error:
        return -out[0], out[1]
    return -out


def excess_length_mho_long(L0, kappa, tau, V0, xi, kT):
    """Long-filament ``Delta L_MHO = (T L0 / 4 sqrt(tau kappa)) (1/sqrt(1 + 2 phi) - 1)``
    (appendix B).

    The last equation of appendix B, and the first term of Eq.
    semiflexible-filament-length.  Valid for ``Re(w_{1,2}) L0 >> 1``.
    """
    phi = phi_parameter(kappa, tau, V0, xi)
    return kT * L0 / (4.0 * np.sqrt(tau * kappa)) * (1.0 / np.sqrt(1.0 + 2.0 * phi) - 1.0)
