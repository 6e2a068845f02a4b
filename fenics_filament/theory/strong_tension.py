"""Strong tension: linear response of a nearly straight filament to the pinning force (sec. IV A).

With ``y = sum_n u_n sin(z_n x)`` and the pinning force per length
``f(x) = sum_n f_n sin(z_n x)`` the energy of one realisation is
(Eq. Energy-Fourier-modes)

    E = (L0/4) sum_n [(kappa z_n^4 + tau z_n^2) u_n^2 + 2 f_n u_n],

so the mean shape is ``u_n = -f_n / (kappa z_n^4 + tau z_n^2)``, the thermal
part adds ``2T / (L0 (kappa z^4 + tau z^2))`` to ``<u_n^2>`` (Eq. u-n-thermal)
and the excess length ``Delta L = (1/2) int y'^2 = (L0/4) sum z_n^2 u_n^2``
(Eq. contour-length).  The paper's ``f_n`` is ``-dV/dy`` sampled along the
box edge ``y = 0`` of its sine box; `force_mode_variance` is its
continuum (``L_y -> inf``) variance, Eq. force-variance.

Units: µm, pN, pN·µm; ``V0`` in pN (energy per length), ``f_n`` in pN/µm.
"""

from __future__ import annotations

import numpy as np
from scipy import optimize, special

from .mho import valley_spring_constant
from .sums import mode_wavenumber, sum_modes

__all__ = [
    "force_mode_variance",
    "mode_stiffness",
    "mode_amplitude_response",
    "excess_length_from_force_modes",
    "excess_length_from_force_realisation",
    "mode_variance_strong_tension",
    "thermal_bending_energy_mode",
    "bending_energy_mode",
    "excess_bending_energy_mode",
    "excess_tension_energy_mode",
    "potential_energy_mode",
    "potential_energy_mode_as_printed",
    "excess_length_strong_tension",
    "excess_length_large_tension",
    "excess_length_large_tension_sum",
    "excess_length_large_bending",
    "excess_length_large_bending_sum",
    "excess_length_large_xi",
    "hanging_rope_excess_length",
    "uniform_force_modes",
    "pinning_strength",
    "pinned_to_thermal_ratio",
    "pinned_free_transition",
    "tangent_correlation_strong_tension",
    "tangent_correlation_large_tension",
]


def force_mode_variance(n, L0, V0, xi, convention="box-edge"):
    """Continuum ``[f_n^2] = 2 V0^2 / (L_x xi^2 (sqrt(z_n^2 + 1/xi^2) + z_n))`` (Eq.
    force-variance), (pN/µm)².

    ``L_x = L0``.  Derived from Eq. Distrib-for-pot-Fourier with
    ``f_n = sum_{k_y} k_y V_{k_x k_y}`` (Eq. Force-from-the-pot): the force
    ``-d_y V`` at the box edge ``y = 0`` of the sine box, where
    ``cos(k_y y) = 1``.  ``convention="bulk"`` returns half of it: at a
    generic line ``y = eta`` each ``k_y`` term carries ``cos^2(k_y eta)``,
    whose average over ``eta`` is ``1/2``.  The exact finite-box/finite-mode
    variance for the sampled ensemble is in ``fenics_filament.theory.ensemble``.
    """
    z = mode_wavenumber(n, L0)
    val = 2.0 * V0**2 / (L0 * xi**2 * (np.sqrt(z**2 + 1.0 / xi**2) + z))
    if convention == "box-edge":
        return val
    if convention == "bulk":
        return 0.5 * val
    raise ValueError(f"convention: must be 'box-edge' or 'bulk' (got {convention!r})")


def mode_stiffness(z, kappa, tau):
    """``kappa z^4 + tau z^2`` (pN/µm³): the per-mode stiffness of Eq. Energy-Fourier-modes."""
    z = np.asarray(z, dtype=float)
    return kappa * z**4 + tau * z**2


def _check_stiff(kappa, tau):
    if kappa < 0 or tau < 0 or (kappa == 0 and tau == 0):
        raise ValueError(f"kappa, tau: need kappa >= 0, tau >= 0, not both 0 (got {kappa}, {tau})")


def mode_amplitude_response(f_n, n, kappa, tau, L0):
    """Mean-field mode amplitudes ``u_n = -f_n / (kappa z_n^4 + tau z_n^2)`` (Eq.
    Energy-Fourier-modes), µm."""
    _check_stiff(kappa, tau)
    z = mode_wavenumber(n, L0)
    return -np.asarray(f_n, dtype=float) / mode_stiffness(z, kappa, tau)


def excess_length_from_force_modes(force_mode_variance_n, n, kappa, tau, L0, per_mode=False):
    """Disorder-averaged excess length from a given force spectrum ``[f_n^2]`` (linear response).

    ``Delta L = sum_n (L0/4) z_n^2 [f_n^2] / (kappa z_n^4 + tau z_n^2)^2``
    (Eq. Energy-Fourier-modes with ``Delta L = (L0/4) sum z_n^2 u_n^2``).
    Exact for the mode set given (``n`` = mode indices, ``z_n = n pi/L0``);
    works for ``tau = 0`` (``kappa > 0``) and ``kappa = 0`` (``tau > 0``).
    ``per_mode=True`` returns the array of terms instead of the sum.
    This is the thermal-free (``T = 0``) part: it adds no ``kT`` term.
    """
    _check_stiff(kappa, tau)
    z = mode_wavenumber(n, L0)
    terms = (
        0.25
        * L0
        * z**2
        * np.asarray(force_mode_variance_n, float)
        / mode_stiffness(z, kappa, tau) ** 2
    )
    return terms if per_mode else float(np.sum(terms))


def excess_length_from_force_realisation(f_n, n, kappa, tau, L0):
    """Excess length of one deterministic realisation with force modes ``f_n`` (pN/µm).

    ``Delta L = (L0/4) sum z_n^2 u_n^2`` with
    ``u_n = -f_n/(kappa z^4 + tau z^2)`` (Eqs. Energy-Fourier-modes, contour-length).
    """
    f_n = np.asarray(f_n, dtype=float)
    return excess_length_from_force_modes(f_n**2, n, kappa, tau, L0)


def mode_variance_strong_tension(n, L0, kappa, tau, V0, xi, kT, convention="box-edge"):
    """Disorder-averaged
    ``[<u_n^2>] = 2T/(L0 (kappa z^4 + tau z^2)) + [f_n^2]/(kappa z^4 + tau z^2)^2``.

    Eq. u-n-thermal averaged with Eq. force-variance; µm².
    """
    _check_stiff(kappa, tau)
    z = mode_wavenumber(n, L0)
    K = mode_stiffness(z, kappa, tau)
    return 2 * kT / (L0 * K) + force_mode_variance(n, L0, V0, xi, convention) / K**2


def thermal_bending_energy_mode(n, L0, kappa, tau, kT):
    """Equipartition bending energy ``T kappa z^4 / (2 (kappa z^4 + tau z^2))`` (first term of Eq.
    bending-answer)."""
    z = mode_wavenumber(n, L0)
    return 0.5 * kT * kappa * z**4 / mode_stiffness(z, kappa, tau)


def excess_bending_energy_mode(n, L0, kappa, tau, V0, xi, convention="box-edge"):
    """``Delta E_n = kappa z^4 V0^2 / (2 (kappa z^4 + tau z^2)^2 xi^2 (sqrt(z^2 + 1/xi^2) + z))``
    (Eq. mode-storage).

    ``= (L0/4) kappa z^4 [f_n^2]/(kappa z^4 + tau z^2)^2``, pN·µm.
    """
    z = mode_wavenumber(n, L0)
    K = mode_stiffness(z, kappa, tau)
    return 0.25 * L0 * kappa * z**4 * force_mode_variance(n, L0, V0, xi, convention) / K**2


def bending_energy_mode(n, L0, kappa, tau, V0, xi, kT, convention="box-edge"):
    """``E_n^bend = T kappa z^4/(2 (kappa z^4 + tau z^2)) + Delta E_n`` (Eq. bending-answer),
    pN·µm."""
    return thermal_bending_energy_mode(n, L0, kappa, tau, kT) + excess_bending_energy_mode(
        n, L0, kappa, tau, V0, xi, convention
    )


def excess_tension_energy_mode(n, L0, kappa, tau, V0, xi, convention="box-edge"):
    """``Delta E_n^ten = Delta E_n^bend / (l_t^2 z_n^2)`` with ``l_t = sqrt(kappa/tau)`` (Eq.
    tension-energy-storage).

    ``= (L0/4) tau z^2 [f_n^2] / (kappa z^4 + tau z^2)^2``; the paper's
    undefined ``l_t`` is the bending length ``l_b = sqrt(kappa/tau)``.
    Written directly so that ``kappa = 0`` works.  ``sum_n Delta E_n^ten = tau Delta L``.
    """
    z = mode_wavenumber(n, L0)
    K = mode_stiffness(z, kappa, tau)
    return 0.25 * L0 * tau * z**2 * force_mode_variance(n, L0, V0, xi, convention) / K**2


def potential_energy_mode(n, L0, kappa, tau, V0, xi, convention="box-edge"):
    """Mean pinning energy of mode n in the linear-force model:
    ``-(L0/2) [f_n^2]/(kappa z^4 + tau z^2)``.

    From Eq. Energy-Fourier-modes, ``(L0/2) f_n u_n`` at ``u_n = -f_n/K_n``:
    ``E_n^pot = -2 (Delta E_n^bend + Delta E_n^ten)`` (the total is
    ``-(Delta E^bend + Delta E^ten)``, the minimum of a linearly forced spring).
    Eq. pot-energy-storage as printed is `potential_energy_mode_as_printed`.
    """
    z = mode_wavenumber(n, L0)
    K = mode_stiffness(z, kappa, tau)
    return -0.5 * L0 * force_mode_variance(n, L0, V0, xi, convention) / K


def potential_energy_mode_as_printed(n, L0, kappa, tau, V0, xi, convention="box-edge"):
    """Eq. pot-energy-storage, ``E_n^pot = (k / kappa z^4) Delta E_n^bend`` with
    ``k -> k~ = V0/xi^2``.

    Dimensionally ``k`` must be the valley curvature ``k~ = V0/xi^2``
    (pN/µm², not ``k = k~/T``); this is then the harmonic-valley energy
    ``(L0/4) k~ [u_n^2]`` of the disorder-induced undulation.
    """
    z = mode_wavenumber(n, L0)
    k = valley_spring_constant(V0, xi)
    return k / (kappa * z**4) * excess_bending_energy_mode(n, L0, kappa, tau, V0, xi, convention)


def excess_length_strong_tension(
    L0, kappa, tau, V0, xi, n_max=None, convention="box-edge", return_error=False
):
    """Exact ``Delta L = sum_n V0^2 / (2 (kappa z^2 + tau)^2 z^2 xi^2 (sqrt(z^2 + 1/xi^2) + z))``
    (sec. IV A).

    The disorder-averaged excess length of the force-controlled ensemble with
    the continuum spectrum Eq. force-variance (thermal part excluded).
    ``n_max=None``: infinite sum with truncation-error bound; else the finite
    mode set ``n = 1..n_max``.  Limits: `excess_length_large_tension`
    (Eq. Delta-L-large-tension), `excess_length_large_bending`
    (Eq. Delta-L-large-bending), `excess_length_large_xi` (zeta(3)).
    """
    _check_stiff(kappa, tau)
    fac = 1.0 if convention == "box-edge" else 0.5
    if convention not in ("box-edge", "bulk"):
        raise ValueError(f"convention: must be 'box-edge' or 'bulk' (got {convention!r})")

    def term(n):
        z = mode_wavenumber(n, L0)
        return (
            fac
            * V0**2
            / (2 * (kappa * z**2 + tau) ** 2 * z**2 * xi**2 * (np.sqrt(z**2 + 1 / xi**2) + z))
        )

    return sum_modes(term, n_max=n_max, return_error=return_error)


def excess_length_large_tension_sum(L0, tau, V0, xi, n_max=None):
    """Eq. Delta-L-large-tension as a sum, ``sum_n V0^2 / (2 tau^2 z_n^2 xi)`` (finite ``n_max``
    or inf)."""
    if n_max is None:
        return excess_length_large_tension(L0, tau, V0, xi)
    z = mode_wavenumber(np.arange(1, n_max + 1), L0)
    return float(np.sum(V0**2 / (2 * tau**2 * z**2 * xi)))


def excess_length_large_tension(L0, tau, V0, xi):
    """``Delta L = V0^2 L0^2 / (12 tau^2 xi)`` (Eq. Delta-L-large-tension summed).

    Regime: ``xi/L0 << 1`` *and* ``L0 sqrt(tau/kappa) >> 1`` — in fact every
    mode that matters needs ``xi z_n << 1`` and ``kappa z_n^2 << tau``.
    """
    return V0**2 * L0**2 / (12 * tau**2 * xi)


def excess_length_large_bending_sum(L0, kappa, V0, xi, n_max=None):
    """Eq. Delta-L-large-bending as a sum, ``sum_n V0^2 / (2 kappa^2 z_n^6 xi)``."""
    if n_max is None:
        return excess_length_large_bending(L0, kappa, V0, xi)
    z = mode_wavenumber(np.arange(1, n_max + 1), L0)
    return float(np.sum(V0**2 / (2 * kappa**2 * z**6 * xi)))


def excess_length_large_bending(L0, kappa, V0, xi):
    """``Delta L = V0^2 L0^6 / (1890 kappa^2 xi)`` (Eq. Delta-L-large-bending).

    Regime: ``L0 sqrt(tau/kappa) << 1`` and ``xi pi / L0 << 1`` (``xi z_1 << 1``).
    """
    return V0**2 * L0**6 / (1890 * kappa**2 * xi)


def excess_length_large_xi(L0, tau, V0, xi):
    """``Delta L = V0^2 L0^3 zeta(3) / (4 pi^3 tau^2 xi^2)`` (large correlation length, sec. IV A).

    Regime ``xi z_1 = pi xi / L0 >> 1`` and ``L0 sqrt(tau/kappa) >> 1``.  The
    summand is ``V0^2/(4 tau^2 z^3 xi^2)`` (``sqrt(z^2 + xi^-2) + z -> 2z``);
    the intermediate sum printed with ``2`` instead of ``4`` is a typo, the
    printed result is right.
    """
    return V0**2 * L0**3 * special.zeta(3.0) / (4 * np.pi**3 * tau**2 * xi**2)


def uniform_force_modes(n, g):
    """Sine coefficients of a uniform force per length ``g``: ``f_n = 4 g/(n pi)`` for odd n, 0
    else."""
    n = np.asarray(n)
    return np.where(n % 2 == 1, 4.0 * g / (np.pi * n), 0.0)


def hanging_rope_excess_length(L0, tau, g):
    """Excess length of a string under tension ``tau`` in a uniform force ``g`` per length.

    ``y = g x (L0 - x)/(2 tau)`` gives ``Delta L = g^2 L0^3 / (24 tau^2)``.
    The paper quotes ``g^2 L0^3/(6 tau^2)`` (sec. IV A); the power laws agree,
    the prefactor there is off by 4 (docs/theory.md).
    """
    return g**2 * L0**3 / (24.0 * tau**2)


def pinning_strength(V0, xi, tau, kT):
    """Dimensionless pinning strength ``E~ = V0^2 xi / (T tau)`` (sec. IV A)."""
    return V0**2 * xi / (kT * tau)


def pinned_to_thermal_ratio(q, E_tilde, b):
    """``Delta E_n / E_n^T = E~ / (q^2 (1 + b q^2)(q + sqrt(1 + q^2)))`` at ``q = xi z_n`` (Fig.
    fig:freedom).

    From Eqs. mode-storage / bending-answer; ``b = kappa/(tau xi^2) = (l_b/xi)^2``.
    """
    q = np.asarray(q, dtype=float)
    return E_tilde / (q**2 * (1 + b * q**2) * (q + np.sqrt(1 + q**2)))


def pinned_free_transition(E_tilde, b):
    """``q*``: the ``q = xi z`` at which the pinning excess equals the thermal bending energy.

    Root of `pinned_to_thermal_ratio` ``= 1`` (the ratio decreases
    monotonically in ``q``); modes with ``q < q*`` are pinned, ``q > q*`` free.
    """

    def h(lq):
        return np.log(pinned_to_thermal_ratio(np.exp(lq), E_tilde, b))

    return float(np.exp(optimize.brentq(h, -60.0, 60.0, xtol=1e-14)))


def tangent_correlation_strong_tension(
    x1, x2, L0, kappa, tau, V0, xi, kT=0.0, n_max=20000, convention="box-edge"
):
    """``G(x1, x2) = [<y'(x1) y'(x2)>] = sum_n z^2 cos(z x1) cos(z x2) [<u_n^2>]`` (sec. V).

    Uses Eq. u-n-thermal with Eq. force-variance (modes independent).
    ``kT = 0`` (default) gives the disorder part only; a thermal part needs
    ``kappa > 0`` to converge.  Finite sum to ``n_max``; the disorder summand
    falls as ``n^-3`` (``kappa = 0``) or ``n^-7``, so the truncation error is
    below ``[y'^2]`` times ``~ (L0/(pi xi n_max))`` resp. ``n_max^-6``.
    """
    n = np.arange(1, n_max + 1, dtype=float)
    z = mode_wavenumber(n, L0)
    u2 = mode_variance_strong_tension(n, L0, kappa, tau, V0, xi, kT, convention)
    if kT == 0.0:
        u2 = force_mode_variance(n, L0, V0, xi, convention) / mode_stiffness(z, kappa, tau) ** 2
    x1 = np.asarray(x1, dtype=float)
    x2 = np.asarray(x2, dtype=float)
    c1 = np.cos(np.multiply.outer(x1, z))
    c2 = np.cos(np.multiply.outer(x2, z))
    return np.sum(c1 * c2 * (z**2 * u2), axis=-1)


def _clausen_cos2(theta):
    """``sum_n cos(n theta)/n^2 = pi^2/6 - pi |theta|/2 + theta^2/4`` for ``|theta| <= 2 pi``."""
    t = np.mod(np.abs(theta), 2 * np.pi)
    return np.pi**2 / 6 - np.pi * t / 2 + t**2 / 4


def tangent_correlation_large_tension(x1, x2, L0, tau, V0, xi):
    """Closed form of the disorder tangent correlation for ``kappa -> 0``, ``xi z << 1``.

    ``[f_n^2] -> 2 V0^2/(L0 xi)`` gives
    ``G = (V0^2 L0 / (pi^2 xi tau^2)) [C(pi(x1 - x2)/L0) + C(pi(x1 + x2)/L0)]``
    with ``C(t) = Re Li_2(e^{i t}) = pi^2/6 - pi|t|/2 + t^2/4`` — the
    polylogarithm of sec. V: no exponential decay, no persistence length.
    ``(1/2) int_0^L0 G(x, x) dx`` reproduces Eq. Delta-L-large-tension.
    """
    pref = V0**2 * L0 / (np.pi**2 * xi * tau**2)
    x1 = np.asarray(x1, dtype=float)
    x2 = np.asarray(x2, dtype=float)
    return pref * (_clausen_cos2(np.pi * (x1 - x2) / L0) + _clausen_cos2(np.pi * (x1 + x2) / L0))
