"""The valley approximation (section III, appendix A).

The filament sits in a harmonic valley ``V = (k~/2)(y - y0(x))^2``,
``k~ = V0/xi^2`` (Eq. harmonic-approximation-potential), whose floor ``y0``
is a Gaussian random curve with weight ``exp(-int y0 G y0)``:

* energy controlled: ``G = -(1/2 xi) d^2`` (Eq. valley-path-weight),
  ``[(y0^n)^2] = 2 xi / (L0 z_n^2)``;
* force controlled: ``G_F = (xi/2) d^4 - (1/2 xi) d^2`` (Eq. G-force),
  ``[(y0^n)^2] = 1 / (L0 z_n^2 / 2 xi + L0 xi z_n^4 / 2)``
  (Eq. disorder-average-variance-y-b).

Everything is diagonal in the sine modes, so each result is a mode sum.  The
pinned ends (``y(0) = y(L0) = 0``) select ``n >= 1``; the paper's sums run
from ``n = 0`` (its appendix A uses ``Psi(0) = Psi(L0)``).  The ``n = 0``
term adds the ``L0``-independent constant ``xi tau / 2`` to ``Delta F`` and
``xi / 2`` to ``Delta L``; it is included only with
``include_zero_mode=True``.  Long-filament limits are unaffected.

Units: µm, pN, pN·µm; temperature as ``kT`` in pN·µm.
"""

from __future__ import annotations

import numpy as np
from scipy import integrate

from .mho import (
    excess_length_mho,
    excess_length_mho_long,
    log_sinhc,
    phi_parameter,
    valley_spring_constant,
)
from .sums import mode_wavenumber, sum_modes

__all__ = [
    "valley_path_variance",
    "flexible_free_energy_shift",
    "flexible_free_energy_shift_sum",
    "flexible_free_energy",
    "flexible_free_energy_long",
    "excess_length_flexible",
    "excess_length_flexible_long",
    "semiflexible_free_energy_shift",
    "semiflexible_free_energy_shift_long",
    "excess_length_semiflexible",
    "excess_length_semiflexible_long",
    "excess_length_semiflexible_long_as_printed",
    "valley_free_energy_force_controlled",
    "valley_free_energy_force_controlled_integral",
    "valley_free_energy_force_controlled_long",
    "valley_free_energy_force_controlled_short",
    "valley_fg_functions",
    "excess_length_valley_force_controlled",
    "excess_length_valley_force_controlled_long",
]


def valley_path_variance(n, L0, xi, ensemble="force"):
    """Disorder variance ``[(y0^n)^2]`` of the valley floor's sine modes, µm².

    ``ensemble="force"``: Eq. disorder-average-variance-y-b,
    ``1 / (L0 z^2/(2 xi) + L0 xi z^4/2)`` (weight of Eq. G-force);
    ``ensemble="energy"``: ``2 xi / (L0 z^2)`` (weight of Eq. xb-distribution).
    From ``int y0 G y0 = (L0/2) sum_n g(z_n) (y0^n)^2``, variance ``1/(L0 g)``.
    """
    z = mode_wavenumber(n, L0)
    if ensemble == "force":
        return 1.0 / (L0 * z**2 / (2 * xi) + L0 * xi * z**4 / 2)
    if ensemble == "energy":
        return 2 * xi / (L0 * z**2)
    raise ValueError(f"ensemble: must be 'force' or 'energy' (got {ensemble!r})")


# --------------------------------------------------------------------------
# Flexible filament, energy-controlled valleys (kappa = 0)
# --------------------------------------------------------------------------


def _omega_flexible(L0, tau, V0, xi):
    return L0 * np.sqrt(valley_spring_constant(V0, xi) / tau)


def _x_coth_x_minus_1(w):
    w = np.asarray(w, dtype=float)
    small = w < 1e-3
    ws = np.where(small, 1.0, w)
    return np.where(small, w**2 / 3 - w**4 / 45, ws / np.tanh(ws) - 1.0)


def flexible_free_energy_shift(L0, tau, V0, xi, include_zero_mode=False):
    """Disorder part of the flexible valley free energy, closed form (appendix A, app:traces).

    ``Delta F = (T k xi / 2) sum_n 1/(z_n^2 + w^2)`` with ``w^2 = k~/tau``, which in
    physical units is ``(xi tau / 4)(w L0 coth(w L0) - 1)`` for ``n >= 1``
    (``+ xi tau / 2`` for the paper's ``n = 0`` term, giving its printed
    ``(k xi/4)(1 + w L0 coth w L0)/w^2``).  Temperature cancels.
    """
    w = _omega_flexible(L0, tau, V0, xi)
    out = 0.25 * xi * tau * _x_coth_x_minus_1(w)
    if include_zero_mode:
        out = out + 0.5 * xi * tau
    return out


def flexible_free_energy_shift_sum(L0, tau, V0, xi, n_max=None, return_error=False):
    """The same ``Delta F`` as the mode sum ``sum_{n>=1} xi k~ tau / (2 (tau z_n^2 + k~))``
    (appendix A)."""
    k = valley_spring_constant(V0, xi)

    def term(n):
        z = mode_wavenumber(n, L0)
        return 0.5 * xi * k * tau / (tau * z**2 + k)

    return sum_modes(term, n_max=n_max, return_error=return_error)


def flexible_free_energy(L0, tau, V0, xi, kT, include_zero_mode=False):
    """Exact ``[F] - F(V0=0)`` of the flexible filament in the valley ensemble (Eq.
    Free-energy-flexible averaged).

    ``= (T/2) ln(sinh(w L0)/(w L0)) + Delta F`` — the pinned-end SHO part
    (relative to the free string) plus `flexible_free_energy_shift`.
    Its long-filament limit is Eq. flexible-filament-free-energy.
    """
    w = _omega_flexible(L0, tau, V0, xi)
    sho = 0.5 * kT * np.real(log_sinhc(w))
    return float(sho + flexible_free_energy_shift(L0, tau, V0, xi, include_zero_mode))


def flexible_free_energy_long(L0, tau, V0, xi, kT):
    """``[F] = (L0 sqrt(V0 tau)/4) [1 + 2T/(xi tau)]`` (Eq. flexible-filament-free-energy).

    Long filaments, ``L0 sqrt(V0/tau)/xi >> 1``; measured from ``V0 = 0``.
    """
    return 0.25 * L0 * np.sqrt(V0 * tau) * (1.0 + 2.0 * kT / (xi * tau))


def excess_length_flexible(L0, tau, V0, xi, kT, include_zero_mode=False):
    """Exact ``Delta L = d[F]/d tau`` for the flexible filament (Eqs. definition-excess-length,
    stretching).

    Closed form, with ``W = L0 sqrt(k~/tau)``:
    ``(xi/4)(W coth W - 1) - (xi/8) W (coth W - W/sinh^2 W) - (T/4 tau)(W coth W - 1)``
    (``+ xi/2`` with the zero mode); the mode sum is
    ``sum_n [xi k~^2 / (2 (tau z^2 + k~)^2) - T k~ / (2 tau (tau z^2 + k~))]``.
    """
    W = float(_omega_flexible(L0, tau, V0, xi))
    X = float(_x_coth_x_minus_1(W))  # W coth W - 1
    if W < 1e-3:
        dX = 2 * W / 3 - 4 * W**3 / 45  # d/dW (W coth W)
    else:
        # W / sinh^2 W = 4 W e^{-2W} / (1 - e^{-2W})^2, overflow-free
        e = np.exp(-2.0 * W)
        dX = 1.0 / np.tanh(W) - 4.0 * W * e / (1.0 - e) ** 2
    dis = xi / 4 * X - xi / 8 * W * dX
    th = -kT / (4 * tau) * X
    out = dis + th
    if include_zero_mode:
        out += 0.5 * xi
    return float(out)


def excess_length_flexible_long(L0, tau, V0, xi, kT):
    """``Delta L = (L0/8) sqrt(V0/tau) [1 - 2T/(tau xi)]`` (Eq. stretching), long filaments."""
    return 0.125 * L0 * np.sqrt(V0 / tau) * (1.0 - 2.0 * kT / (tau * xi))


# --------------------------------------------------------------------------
# Semiflexible filament, energy-controlled valleys
# --------------------------------------------------------------------------


def semiflexible_free_energy_shift(
    L0, kappa, tau, V0, xi, n_max=None, include_zero_mode=False, return_error=False
):
    """Disorder part ``Delta F`` of Eq. free-energy-stiff-postaveraged, exact sum.

    The two sums of the paper combine into the convergent
    ``(xi k~/2) sum_n (kappa z^2 + tau)/(kappa z^4 + tau z^2 + k~)``
    (``= (T k xi/2) sum (z^2 + w1^2 + w2^2)/((z^2+w1^2)(z^2+w2^2))``).
    """
    k = valley_spring_constant(V0, xi)

    def term(n):
        z = mode_wavenumber(n, L0)
        return 0.5 * xi * k * (kappa * z**2 + tau) / (kappa * z**4 + tau * z**2 + k)

    out = sum_modes(term, n_max=n_max, return_error=return_error)
    zero = 0.5 * xi * tau if include_zero_mode else 0.0
    return (out[0] + zero, out[1]) if return_error else out + zero


def semiflexible_free_energy_shift_long(L0, kappa, tau, V0, xi):
    """``[F] - F_MHO = (sqrt(k m) L0 / 4q)(1 + phi)/sqrt(1 + 2 phi)`` (Eq.
    semiflexible-filament-free-energy).

    In physical units (the paper's ``1/q`` is ``T xi``, see docs/theory.md):
    ``(L0 sqrt(V0 tau)/4)(1 + phi)/sqrt(1 + 2 phi)``; ``omega_{1,2} L0 >> 1``.
    """
    phi = phi_parameter(kappa, tau, V0, xi)
    return 0.25 * L0 * np.sqrt(V0 * tau) * (1 + phi) / np.sqrt(1 + 2 * phi)


def excess_length_semiflexible(
    L0, kappa, tau, V0, xi, kT, n_max=None, include_zero_mode=False, return_error=False
):
    """Exact ``Delta L`` of the semiflexible filament, energy-controlled valleys (sec. III B).

    ``= Delta L_MHO + sum_n xi k~^2 / (2 D_n^2)``, ``D_n = kappa z^4 + tau z^2 + k~``:
    the ``tau``-derivative of `mho_free_energy_shift` plus
    `semiflexible_free_energy_shift` (equivalently
    ``(L0/4) sum z^2 ([<u_n^2>] - <u_n^2>_{V0=0})``).  Long-filament limit:
    Eq. semiflexible-filament-length (corrected; see docs/theory.md).
    """
    k = valley_spring_constant(V0, xi)

    def term(n):
        z = mode_wavenumber(n, L0)
        return 0.5 * xi * k**2 / (kappa * z**4 + tau * z**2 + k) ** 2

    dis = sum_modes(term, n_max=n_max, return_error=return_error)
    return _with_thermal_part(dis, L0, kappa, tau, V0, xi, kT, n_max, return_error,
                              include_zero_mode)  # fmt: skip


def excess_length_semiflexible_long(L0, kappa, tau, V0, xi, kT):
    """Long-filament ``Delta L`` (Eq. semiflexible-filament-length, corrected).

    ``Delta L / L0 = (T / 4 sqrt(tau kappa))(1/sqrt(1 + 2 phi) - 1)
    + (1/8) sqrt(V0/tau) (1 + 3 phi)/(1 + 2 phi)^{3/2}``.
    The paper prints ``(1 + phi)^{3/2}`` in the last denominator; the
    ``tau``-derivative of Eq. semiflexible-filament-free-energy gives
    ``(1 + 2 phi)^{3/2}`` (docs/theory.md).  ``kappa -> 0`` gives Eq. stretching.
    """
    phi = phi_parameter(kappa, tau, V0, xi)
    dis = 0.125 * L0 * np.sqrt(V0 / tau) * (1 + 3 * phi) / (1 + 2 * phi) ** 1.5
    return excess_length_mho_long(L0, kappa, tau, V0, xi, kT) + dis


def excess_length_semiflexible_long_as_printed(L0, kappa, tau, V0, xi, kT):
    """Eq. semiflexible-filament-length exactly as printed (``(1 + phi)^{3/2}``); for comparison
    only."""
    phi = phi_parameter(kappa, tau, V0, xi)
    dis = 0.125 * L0 * np.sqrt(V0 / tau) * (1 + 3 * phi) / (1 + phi) ** 1.5
    return excess_length_mho_long(L0, kappa, tau, V0, xi, kT) + dis


# --------------------------------------------------------------------------
# Semiflexible filament, force-controlled valleys (sec. III C)
# --------------------------------------------------------------------------


def valley_free_energy_force_controlled(
    L0, kappa, tau, V0, xi, n_max=None, include_zero_mode=False, return_error=False
):
    """Force-controlled valley free energy (sec. III C), exact sum:
    ``Delta F = (T k / 2 xi) sum_n (z^2 + w1^2 + w2^2)/((z^2 + Omega^2)(z^2 + w1^2)(z^2 + w2^2))``.

    ``Omega = 1/xi``.  Physical units:
    ``(k~/2 xi) sum_n (kappa z^2 + tau)/((z^2 + Omega^2)(kappa z^4 + tau z^2 + k~))``.
    The paper's ``n = 0`` term is ``xi tau / 2`` (its short-filament limit).
    """
    k = valley_spring_constant(V0, xi)
    Om2 = 1.0 / xi**2

    def term(n):
        z = mode_wavenumber(n, L0)
        return (
            0.5 * k / xi * (kappa * z**2 + tau) / ((z**2 + Om2) * (kappa * z**4 + tau * z**2 + k))
        )

    out = sum_modes(term, n_max=n_max, return_error=return_error)
    zero = valley_free_energy_force_controlled_short(kappa, tau, V0, xi) if include_zero_mode else 0
    return (out[0] + zero, out[1]) if return_error else out + zero


def valley_free_energy_force_controlled_short(kappa, tau, V0, xi):
    """Short-filament limit (``omega L0 << 1``): the ``n = 0`` term
    ``(T k/2 xi)(w1^2 + w2^2)/(Omega^2 w1^2 w2^2)``.

    In physical units this is simply ``xi tau / 2`` (independent of ``V0``, ``kappa``).
    """
    return 0.5 * xi * tau


def valley_free_energy_force_controlled_integral(L0, kappa, tau, V0, xi):
    """``Delta F`` of Eq. delta-F-integral by numerical quadrature (``omega L0 >> 1``)."""
    k = valley_spring_constant(V0, xi)
    Om2 = 1.0 / xi**2

    def f(z):
        return (kappa * z**2 + tau) / ((z**2 + Om2) * (kappa * z**4 + tau * z**2 + k))

    val, _ = integrate.quad(f, 0.0, np.inf, epsabs=0.0, epsrel=1e-12, limit=200)
    return 0.5 * k / xi * L0 / np.pi * val


def valley_fg_functions(r, s, Omega):
    """Auxiliary ``f(r), g(r)`` of sec. III C and their ``r``-derivatives.

    ``f = Omega (r + s) + r sqrt(r + 2s)``, ``g = sqrt(r + 2s)(Omega^2 + Omega sqrt(r + 2s) + s)``,
    with ``r = tau/kappa`` (= ``m/l_P``), ``s = sqrt(k~/kappa)``, ``Omega = 1/xi``.
    Returns ``(f, g, df/dr, dg/dr)``.
    """
    p = np.sqrt(r + 2 * s)
    f = Omega * (r + s) + r * p
    g = p * (Omega**2 + Omega * p + s)
    df = Omega + p + r / (2 * p)
    dg = (Omega**2 + 2 * Omega * p + s) / (2 * p)
    return f, g, df, dg


def valley_free_energy_force_controlled_long(L0, kappa, tau, V0, xi):
    """Closed form of Eq. delta-F-integral:
    ``(T k L0/4 xi) N / (Omega w1 w2 (w1+w2)(w1+Omega)(w2+Omega))``.

    ``N = (w1^2 + w2^2)(w1 + w2) + Omega (w1^2 + w2^2 + w1 w2)``; equal to
    ``(T sqrt(k l_P) L0/4) f(r)/g(r) = (sqrt(k~ kappa) L0 / 4) f/g``.
    """
    k = valley_spring_constant(V0, xi)
    f, g, _, _ = valley_fg_functions(tau / kappa, np.sqrt(k / kappa), 1.0 / xi)
    return 0.25 * np.sqrt(k * kappa) * L0 * f / g


def excess_length_valley_force_controlled_long(L0, kappa, tau, V0, xi, kT):
    """``Delta L = Delta L_MHO + (L0/4) sqrt(k/l_P) (f' g - g' f)/g^2`` (sec. III C), long
    filaments.

    ``sqrt(k/l_P) = s = sqrt(k~/kappa)``; ``Delta L_MHO`` from
    `excess_length_mho_long`.
    """
    k = valley_spring_constant(V0, xi)
    s = np.sqrt(k / kappa)
    f, g, df, dg = valley_fg_functions(tau / kappa, s, 1.0 / xi)
    dis = 0.25 * L0 * s * (df * g - dg * f) / g**2
    return excess_length_mho_long(L0, kappa, tau, V0, xi, kT) + dis


def excess_length_valley_force_controlled(
    L0, kappa, tau, V0, xi, kT, n_max=None, include_zero_mode=False, return_error=False
):
    """Exact ``Delta L`` for force-controlled valleys:
    ``Delta L_MHO + sum_n xi k~^2 / (2 (1 + xi^2 z^2) D_n^2)``.

    The sum is ``(L0/4) sum z^2 k~^2 [(y0^n)^2] / D_n^2`` with
    Eq. disorder-average-variance-y-b, i.e. the ``tau``-derivative of
    `valley_free_energy_force_controlled`.
    """
    k = valley_spring_constant(V0, xi)

    def term(n):
        z = mode_wavenumber(n, L0)
        return 0.5 * xi * k**2 / ((1 + xi**2 * z**2) * (kappa * z**4 + tau * z**2 + k) ** 2)

    dis = sum_modes(term, n_max=n_max, return_error=return_error)
    return _with_thermal_part(dis, L0, kappa, tau, V0, xi, kT, n_max, return_error,
                              include_zero_mode)  # fmt: skip


def _with_thermal_part(dis, L0, kappa, tau, V0, xi, kT, n_max, return_error, include_zero_mode):
    """Disorder sum ``dis`` plus the MHO (thermal) excess length and the optional n = 0 term."""
    mho = excess_length_mho(L0, kappa, tau, V0, xi, kT, n_max=n_max, return_error=return_error)
    zero = 0.5 * xi if include_zero_mode else 0.0
    if return_error:
        return dis[0] + mho[0] + zero, dis[1] + mho[1]
    return dis + mho + zero
