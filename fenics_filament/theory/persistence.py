"""Non-thermal persistence length and prestress (sec. V, Discussion).

Units: µm, pN, pN·µm.
"""

from __future__ import annotations

import numpy as np

from .mho import valley_frequencies
from .strong_tension import excess_bending_energy_mode, excess_tension_energy_mode
from .sums import sum_modes

__all__ = [
    "nonthermal_persistence_length",
    "persistence_length",
    "prestress",
    "prestress_as_printed",
    "excess_energies_strong_tension",
]


def persistence_length(kappa, kT):
    """Thermal persistence length ``l_P = kappa / T`` (sec. II), µm."""
    return kappa / kT


def nonthermal_persistence_length(kappa, tau, V0, xi):
    """``l~_P = max{1/Re(omega_1), 1/Re(omega_2), xi}`` (Eq. nonthermal-persistence-length-2), µm.

    ``omega_{1,2}`` from Eq. frequency-one (``k~ = V0/xi^2``).
    """
    w1, w2 = valley_frequencies(kappa, tau, V0, xi)
    return float(max(1.0 / np.real(w1), 1.0 / np.real(w2), xi))


def excess_energies_strong_tension(L0, kappa, tau, V0, xi, convention="box-edge"):
    """``(sum_n Delta E_n^bend, sum_n Delta E_n^ten)`` over all modes (Eqs. mode-storage,
    tension-energy-storage).

    Infinite sums (tail-corrected; both summands fall at least as ``n^-3``).
    ``sum Delta E^ten = tau Delta L``.
    """

    def bend(n):
        return excess_bending_energy_mode(n, L0, kappa, tau, V0, xi, convention)

    def ten(n):
        return excess_tension_energy_mode(n, L0, kappa, tau, V0, xi, convention)

    eb = sum_modes(bend) if kappa > 0 else 0.0
    et = sum_modes(ten) if tau > 0 else 0.0
    return eb, et


def prestress(L0, kappa, tau, V0, xi, polarizations=2, convention="box-edge"):
    """Prestress ``Delta F ~ p (Delta E^bend + Delta E^ten) / (L0 xi^2)`` with ``p`` polarizations
    (Eq. prestress).

    pN/µm² (energy per volume).  The text ("summing ``Delta E^bend +
    Delta E^ten`` ... two independent polarization states") gives
    ``2 (Delta E^bend + Delta E^ten)``; the equation prints
    ``2 Delta E^bend + Delta E^ten`` (`prestress_as_printed`).
    """
    eb, et = excess_energies_strong_tension(L0, kappa, tau, V0, xi, convention)
    return polarizations * (eb + et) / (L0 * xi**2)


def prestress_as_printed(L0, kappa, tau, V0, xi, convention="box-edge"):
    """Eq. prestress as printed: ``(2 Delta E^bend + Delta E^ten) / (L0 xi^2)``."""
    eb, et = excess_energies_strong_tension(L0, kappa, tau, V0, xi, convention)
    return (2 * eb + et) / (L0 * xi**2)
