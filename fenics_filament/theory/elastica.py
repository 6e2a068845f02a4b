"""Reference solutions of the inextensible elastica (beam mechanics, not the paper).

Used to verify the Reissner beam (tests/test_beam_static.py, demos/elastica.py).
All for a beam of length ``L`` and bending stiffness ``EI``.
"""

import numpy as np
from scipy.optimize import brentq
from scipy.special import ellipe, ellipeinc, ellipk, ellipkinc

__all__ = [
    "arc_tip_position",
    "cantilever_tip_load",
    "euler_critical_load",
    "pinned_column_postbuckling",
]


def arc_tip_position(moment, L, EI):
    """Tip (x, y) of a cantilever rolled up by an end moment M into a circular arc.

    x = (EI/M) sin(ML/EI), y = (EI/M)(1 − cos(ML/EI)).
    """
    phi = moment * L / EI
    R = EI / moment
    return R * np.sin(phi), R * (1.0 - np.cos(phi))


def cantilever_tip_load(alpha, L):
    """Tip of a cantilever (clamped at s = 0) under a dead transverse tip force P.

    ``alpha = P L² / EI``. Returns ``(x_tip, deflection, tip_angle)`` with the
    deflection measured along the force. With λ² = P/EI and the substitution
    1 + sin θ = 2k² sin²φ (k² = (1 + sin θ_L)/2, θ_L the tip angle):

    λL = K(k) − F(φ0, k),  sin φ0 = 1/(√2 k),
    x_tip = √(2 sin θ_L)/λ,
    deflection = L − (2/λ)(E(k) − E(φ0, k)).

    (scipy's elliptic integrals take the parameter m = k².)
    """
    lam = np.sqrt(alpha) / L

    def length_mismatch(k):
        phi0 = np.arcsin(1.0 / (np.sqrt(2.0) * k))
        return ellipk(k**2) - ellipkinc(phi0, k**2) - np.sqrt(alpha)

    k = brentq(length_mismatch, 1.0 / np.sqrt(2.0) + 1e-15, 1.0 - 1e-15, xtol=1e-15)
    m = k**2
    phi0 = np.arcsin(1.0 / (np.sqrt(2.0) * k))
    sin_tip = 2.0 * m - 1.0
    x_tip = np.sqrt(2.0 * sin_tip) / lam
    deflection = L - 2.0 / lam * (ellipe(m) - ellipeinc(phi0, m))
    return x_tip, deflection, np.arcsin(sin_tip)


def euler_critical_load(L, EI):
    """Euler load π² EI / L² of a pinned–pinned (pinned–roller) column."""
    return np.pi**2 * EI / L**2


def pinned_column_postbuckling(load_ratio, L):
    """Midspan deflection of a buckled pinned–pinned elastica at P/P_cr = ``load_ratio`` > 1.

    Each half is a cantilever of length L/2: with k = sin(α/2) (α the end
    rotation), P/P_cr = (2K(k)/π)² and the midspan deflection is k L / K(k).
    Returns ``(deflection, end_rotation)``.
    """
    if load_ratio <= 1.0:
        return 0.0, 0.0
    k = brentq(lambda k: (2 * ellipk(k**2) / np.pi) ** 2 - load_ratio, 1e-12, 1 - 1e-12)
    return k * L / ellipk(k**2), 2 * np.arcsin(k)
