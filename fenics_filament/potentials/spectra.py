"""Mode sets and Fourier-amplitude variances derived from each statistical weight.

Every weight of section II is Gaussian, exp{-(1/2V0²) ∫ d²x V w(-∇²) V}, with the
symbol (docs/potentials.md, "Normalisation")

* energy controlled, Eq. potential-distribution-1: w(k) = k² + ξ⁻²,
* force controlled, Eq. Force-Distribution:        w(k) = k² (1 + ξ² k²),
* exponential, Eq. Exponential-suppression:        w(k) = ξ⁻² exp(ξ² k²).

Sine box V = Σ V_mn sin(k_x x) sin(k_y y), k = π(m/Lx, n/Ly), m, n >= 1:
∫_box V w V = (Lx Ly / 4) Σ w(k) V_mn², hence [V_mn²] = 4 V0² / (Lx Ly w(k)),
which reproduces Eq. Distrib-for-pot-Fourier and Eq. Exponential-suppression exactly.

Periodic box V = Σ_{k in half plane} (a_k cos k·x + b_k sin k·x), k = 2π(m/Lx, n/Ly):
∫_box V w V = (Lx Ly / 2) Σ w (a² + b²), hence [a_k²] = [b_k²] = 2 V0² / (Lx Ly w(k));
the constant mode has [a_0²] = V0² / (Lx Ly w(0)) (zero for force controlled, whose
w(0) = 0 leaves it undetermined: it exerts no force and is left out).
"""

from __future__ import annotations

import numpy as np

from fenics_filament.potentials.parameters import PotentialParameters


def inverse_weight(kind: str, k2: np.ndarray, xi: float) -> np.ndarray:
    """1 / w(k) of the weight ``kind`` at squared wavenumbers ``k2`` (section II).

    Returns +inf where w = 0 (the force controlled k = 0 mode); callers drop it.
    """
    k2 = np.asarray(k2, dtype=float)
    if kind == "energy_controlled":  # Eq. potential-distribution-1
        return 1.0 / (k2 + xi**-2)
    if kind == "force_controlled":  # Eq. Force-Distribution
        with np.errstate(divide="ignore"):
            return 1.0 / (k2 * (1.0 + xi**2 * k2))
    if kind == "exponential":  # Eq. Exponential-suppression, written without overflow
        return xi**2 * np.exp(-(xi**2) * k2)
    raise ValueError(f"unknown potential kind {kind!r}")


def sine_wavenumbers(params: PotentialParameters) -> tuple[np.ndarray, np.ndarray]:
    """k_x = π m / Lx (m = 1..Mx), k_y = π n / Ly (n = 1..My): the sine box modes."""
    (lx, ly), (mx, my) = params.box, params.modes
    return np.pi * np.arange(1, mx + 1) / lx, np.pi * np.arange(1, my + 1) / ly


def periodic_wavenumbers(params: PotentialParameters) -> tuple[np.ndarray, np.ndarray]:
    """k_x = 2π m / Lx (m = -Mx..Mx), k_y = 2π n / Ly (n = 0..My): the half plane."""
    (lx, ly), (mx, my) = params.box, params.modes
    return 2 * np.pi * np.arange(-mx, mx + 1) / lx, 2 * np.pi * np.arange(0, my + 1) / ly


def sine_amplitude_variance(params: PotentialParameters) -> np.ndarray:
    """[V_mn²] = 4 V0² / (Lx Ly w(k)) for the sine box, shape (Mx, My).

    Force controlled: 4V0²/(LxLy(ξ²k⁴ + k²)), Eq. Distrib-for-pot-Fourier;
    exponential: 4V0²ξ² exp(-ξ²k²)/(LxLy), Eq. Exponential-suppression.
    """
    kx, ky = sine_wavenumbers(params)
    k2 = kx[:, None] ** 2 + ky[None, :] ** 2
    lx, ly = params.box
    w_inv = inverse_weight(params.kind, k2, params.correlation_length)
    return 4.0 * params.amplitude**2 * w_inv / (lx * ly)


def periodic_amplitude_variance(params: PotentialParameters) -> np.ndarray:
    """[a_k²] = [b_k²] of the periodic box on the half plane, shape (2Mx+1, My+1).

    Entry [m + Mx, n] holds 2V0²/(LxLy w(k)); modes outside the half plane (n = 0,
    m < 0) are 0, and the constant mode [Mx, 0] holds the variance V0²/(LxLy w(0))
    of its (real) amplitude, 0 for force controlled.
    """
    kx, ky = periodic_wavenumbers(params)
    k2 = kx[:, None] ** 2 + ky[None, :] ** 2
    lx, ly = params.box
    mx = params.modes[0]
    w_inv = inverse_weight(params.kind, k2, params.correlation_length)
    zero = w_inv[mx, 0]
    w_inv[mx, 0] = 0.0
    variance = 2.0 * params.amplitude**2 * w_inv / (lx * ly)
    variance[:mx, 0] = 0.0
    variance[mx, 0] = 0.0 if not np.isfinite(zero) else params.amplitude**2 * zero / (lx * ly)
    return variance
