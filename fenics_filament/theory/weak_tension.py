"""Weak tension: the filament follows a force-controlled valley (sec. IV B).

Energy Eq. semiflexible-energy with ``k~ = V0/xi^2`` and a valley floor with
sine modes ``y0^n`` of variance Eq. disorder-average-variance-y-b.  Per mode,
``D_n = kappa z^4 + tau z^2 + V0/xi^2``.

Units: µm, pN, pN·µm; ``kT`` in pN·µm.
"""

from __future__ import annotations

from .mho import valley_spring_constant
from .sums import mode_wavenumber
from .valley import valley_path_variance

__all__ = [
    "weak_tension_mode_stiffness",
    "mode_variance_weak_tension",
    "mode_variance_weak_tension_averaged",
    "bending_energy_weak_tension",
    "bending_energy_weak_tension_as_printed",
    "tortuosity_bending_energy",
]


def weak_tension_mode_stiffness(n, L0, kappa, tau, V0, xi):
    """``D_n = kappa z_n^4 + tau z_n^2 + V0/xi^2`` (pN/µm³)."""
    z = mode_wavenumber(n, L0)
    return kappa * z**4 + tau * z**2 + valley_spring_constant(V0, xi)


def mode_variance_weak_tension(n, L0, kappa, tau, V0, xi, kT, y0_n):
    """``<u_n^2> = 2T/(L0 D_n) + V0^2 (y0^n)^2 / (xi^4 D_n^2)`` (Eq. u-n-thermal-weak-tension),
    one valley."""
    D = weak_tension_mode_stiffness(n, L0, kappa, tau, V0, xi)
    return 2 * kT / (L0 * D) + (V0 / xi**2) ** 2 * y0_n**2 / D**2


def mode_variance_weak_tension_averaged(n, L0, kappa, tau, V0, xi, kT, ensemble="force"):
    """Disorder average of Eq. u-n-thermal-weak-tension with ``[(y0^n)^2]`` (Eq.
    disorder-average-variance-y-b)."""
    D = weak_tension_mode_stiffness(n, L0, kappa, tau, V0, xi)
    y2 = valley_path_variance(n, L0, xi, ensemble)
    return 2 * kT / (L0 * D) + (V0 / xi**2) ** 2 * y2 / D**2


def tortuosity_bending_energy(n, L0, kappa, tau, V0, xi, ensemble="force"):
    """Second term of ``[E_n^bend]`` (sec. IV B widetext):
    ``kappa V0^2 z^4 / (4 xi^4 D_n^2 (z^2/(2 xi) + xi z^4/2))`` (force-controlled valleys).

    ``= (L0/4) kappa z^4 (V0/xi^2)^2 [(y0^n)^2] / D_n^2``; peaks near ``xi z_n ~ 1``
    (Fig. fig:E-xi).
    """
    z = mode_wavenumber(n, L0)
    D = weak_tension_mode_stiffness(n, L0, kappa, tau, V0, xi)
    y2 = valley_path_variance(n, L0, xi, ensemble)
    return 0.25 * L0 * kappa * z**4 * (V0 / xi**2) ** 2 * y2 / D**2


def bending_energy_weak_tension(n, L0, kappa, tau, V0, xi, kT, ensemble="force"):
    """``[E_n^bend] = (L0/4) kappa z^4 [<u_n^2>]`` (sec. IV B widetext, corrected).

    ``= T kappa z^4 / (2 D_n) + tortuosity term``, ``D_n = kappa z^4 + tau z^2 + V0/xi^2``.
    The paper prints ``V0/(2 xi^2)`` in the first denominator; Eq.
    u-n-thermal-weak-tension (and the second term) need ``V0/xi^2``.
    """
    z = mode_wavenumber(n, L0)
    D = weak_tension_mode_stiffness(n, L0, kappa, tau, V0, xi)
    return 0.5 * kT * kappa * z**4 / D + tortuosity_bending_energy(
        n, L0, kappa, tau, V0, xi, ensemble
    )


def bending_energy_weak_tension_as_printed(n, L0, kappa, tau, V0, xi, kT):
    """The widetext ``[E_n^bend]`` exactly as printed (``V0/(2 xi^2)`` in the first term)."""
    z = mode_wavenumber(n, L0)
    D_half = kappa * z**4 + tau * z**2 + 0.5 * V0 / xi**2
    return 0.5 * kT * kappa * z**4 / D_half + tortuosity_bending_energy(
        n, L0, kappa, tau, V0, xi, "force"
    )
