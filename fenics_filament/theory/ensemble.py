"""Exact spectra of the ensemble the sampler really draws (finite box, finite mode set).

Everything here is a finite mode sum over the modes of
`fenics_filament.potentials.spectra`, for the sine box of the paper
(filament on the edge y = 0 or on a bulk line y = y0) and for the periodic
(stationary) box. Beside them, the paper's continuum limits.

The filament runs from x = x_start to x_start + L0 on the line y = line_y (scene
coordinates); its force modes are (Eq. Fourier-for-the-force)

    f_n = (2/L0) ∫_0^L0 (-∂_y V)(x_start + s, line_y) sin(z_n s) ds,  z_n = nπ/L0.

For the sine box with Lx = L0 on the edge this is Eq. Force-from-the-pot,
f_n = -Σ_{k_y} k_y V_{z_n, k_y}, and the modes are independent; otherwise the
projection couples modes and [f_n f_m] is a full covariance.
"""

from __future__ import annotations

import numpy as np
from scipy import integrate

from fenics_filament.potentials import PotentialParameters, RandomField
from fenics_filament.potentials.spectra import (
    inverse_weight,
    periodic_amplitude_variance,
    periodic_wavenumbers,
    sine_amplitude_variance,
    sine_wavenumbers,
)

#: Filament modes used in the theory's mode sums (f_n for n > 256 do not matter:
#: the response falls like z_n^-2 [f_n²]).
THEORY_MODES = 256


def filament_wavenumbers(filament_length: float, n_modes: int) -> np.ndarray:
    """z_n = n π / L0, n = 1..n_modes (the filament's sine modes)."""
    return np.pi * np.arange(1, n_modes + 1) / filament_length


def _segment_integral(q: np.ndarray, length: float) -> np.ndarray:
    """∫_0^L exp(i q s) ds = L exp(i q L / 2) sinc(q L / 2π), stable at q = 0."""
    return length * np.exp(0.5j * q * length) * np.sinc(q * length / (2 * np.pi))


def projection_integrals(k: np.ndarray, filament_length: float, n_modes: int) -> np.ndarray:
    """e_n(k) = (2/L0) ∫_0^L0 exp(i k s) sin(z_n s) ds, shape (len(k), n_modes)."""
    z = filament_wavenumbers(filament_length, n_modes)[None, :]
    k = np.asarray(k, dtype=float)[:, None]
    plus = _segment_integral(k + z, filament_length)
    minus = _segment_integral(k - z, filament_length)
    return (plus - minus) / (1j * filament_length)


# ----------------------------------------------------------------- pointwise spectra
def potential_variance(params: PotentialParameters, points) -> np.ndarray:
    """Exact [V(x)²] at ``points`` (N, 2) for the drawn ensemble.

    Sine box: Σ [V_k²] sin²(k_x x) sin²(k_y y) (not stationary); periodic: Σ of all
    mode variances (stationary).
    """
    points = np.atleast_2d(np.asarray(points, dtype=float))
    if params.boundary == "periodic":
        return np.full(points.shape[0], _periodic_total(params, power_x=0, power_y=0))
    kx, ky = sine_wavenumbers(params)
    x, y = _relative(params, points)
    sx2 = np.sin(np.outer(x, kx)) ** 2
    sy2 = np.sin(np.outer(y, ky)) ** 2
    return np.einsum("pm,mn,pn->p", sx2, sine_amplitude_variance(params), sy2)


def gradient_variance(params: PotentialParameters, points) -> np.ndarray:
    """Exact [(∂_x V)²], [(∂_y V)²] at ``points`` (N, 2), shape (N, 2).

    On the sine box edge y = 0, [(∂_y V)²] = Σ k_y² [V_k²] sin²(k_x x) (cos² = 1);
    in the bulk cos²(k_y y) averages to 1/2: the box-edge versus bulk factor 1/2
    of docs/conventions.md.
    """
    points = np.atleast_2d(np.asarray(points, dtype=float))
    if params.boundary == "periodic":
        gx = _periodic_total(params, power_x=2, power_y=0)
        gy = _periodic_total(params, power_x=0, power_y=2)
        return np.tile([gx, gy], (points.shape[0], 1))
    kx, ky = sine_wavenumbers(params)
    x, y = _relative(params, points)
    var = sine_amplitude_variance(params)
    sx, cx = np.sin(np.outer(x, kx)), np.cos(np.outer(x, kx))
    sy, cy = np.sin(np.outer(y, ky)), np.cos(np.outer(y, ky))
    gx = np.einsum("pm,mn,pn->p", (cx * kx) ** 2, var, sy**2)
    gy = np.einsum("pm,mn,pn->p", sx**2, var, (cy * ky) ** 2)
    return np.stack([gx, gy], axis=-1)


def _relative(params: PotentialParameters, points: np.ndarray):
    return points[:, 0] - params.origin[0], points[:, 1] - params.origin[1]


def _periodic_total(params: PotentialParameters, power_x: int, power_y: int) -> float:
    """Σ_k k_x^px k_y^py [a_k²] over the half plane (+ the constant mode): stationary."""
    kx, ky = periodic_wavenumbers(params)
    var = periodic_amplitude_variance(params)
    return float(np.sum(var * kx[:, None] ** power_x * ky[None, :] ** power_y))


# ----------------------------------------------------------------- force modes f_n
def force_mode_covariance(
    params: PotentialParameters,
    filament_length: float,
    n_modes: int,
    line_y: float = 0.0,
    x_start: float = 0.0,
) -> np.ndarray:
    """Exact [f_n f_m], n, m = 1..n_modes, of the transverse force along the filament.

    Sine box: f_n = -Σ_k A_k k_y cos(k_y η) P_n(k_x), P_n = Im[exp(i k_x d) e_n(k_x)],
    with η = line_y - y0, d = x_start - x0, so [f_n f_m] = Σ_kx g(k_x) P_n P_m with
    g(k_x) = Σ_ky [A_k²] k_y² cos²(k_y η). Periodic: [f_n f_m] =
    Σ_kx g(k_x) Re[e_n conj(e_m)] with g = Σ_ky [a_k²] k_y² (independent of the line).
    """
    if params.boundary == "sine":
        kx, ky = sine_wavenumbers(params)
        eta = line_y - params.origin[1]
        d = x_start - params.origin[0]
        g = sine_amplitude_variance(params) @ (ky**2 * np.cos(ky * eta) ** 2)
        p = np.imag(
            np.exp(1j * kx * d)[:, None] * projection_integrals(kx, filament_length, n_modes)
        )
        return p.T @ (g[:, None] * p)
    kx, ky = periodic_wavenumbers(params)
    g = periodic_amplitude_variance(params) @ ky**2
    e = projection_integrals(kx, filament_length, n_modes)
    return np.real(e.T @ (g[:, None] * np.conj(e)))


def force_mode_variance(
    params: PotentialParameters,
    filament_length: float,
    n_modes: int,
    line_y: float = 0.0,
    x_start: float = 0.0,
) -> np.ndarray:
    """Exact [f_n²], n = 1..n_modes: the diagonal of `force_mode_covariance`."""
    return np.diag(force_mode_covariance(params, filament_length, n_modes, line_y, x_start)).copy()


def force_modes(
    field: RandomField,
    filament_length: float,
    n_modes: int,
    line_y: float = 0.0,
    x_start: float = 0.0,
) -> np.ndarray:
    """The force modes f_n of one realisation along the straight filament, exactly."""
    params = field.params
    d = x_start - params.origin[0]
    eta = line_y - params.origin[1]
    if params.boundary == "sine":
        kx, ky = sine_wavenumbers(params)
        p = np.imag(
            np.exp(1j * kx * d)[:, None] * projection_integrals(kx, filament_length, n_modes)
        )
        return -(p.T @ (field.amplitudes @ (ky * np.cos(ky * eta))))
    kx, ky = periodic_wavenumbers(params)
    # -∂_y V = Re Σ c (-i k_y) exp(i(k_x x + k_y y)) along the line
    line = field.amplitudes @ (-1j * ky * np.exp(1j * ky * eta))
    e = projection_integrals(kx, filament_length, n_modes)
    return np.real((np.exp(1j * kx * d) * line) @ e)


# ----------------------------------------------------------------- continuum limits
def paper_force_variance(
    amplitude: float, correlation_length: float, box_length_x: float, z: np.ndarray
) -> np.ndarray:
    """Eq. force-variance: [f_n²] = 2V0² / (Lx ξ² (√(z² + ξ⁻²) + z)).

    Force controlled, sine box edge y = 0, Lx = L0, continuum in k_y (Ly → ∞) and no
    cut-off. The bulk of the box, or a stationary field, gives half of it.
    """
    z = np.asarray(z, dtype=float)
    xi = correlation_length
    return 2 * amplitude**2 / (box_length_x * xi**2 * (np.sqrt(z**2 + xi**-2) + z))


def continuum_force_variance(
    kind: str,
    amplitude: float,
    correlation_length: float,
    filament_length: float,
    z: np.ndarray,
    line: str = "edge",
) -> np.ndarray:
    """[f_n²] in the continuum limit (Ly → ∞, no cut-off, L0 ≫ ξ for ``bulk``).

    ``edge``: sine box edge with Lx = L0, (4V0²/(π L0)) ∫_0^∞ k_y² / w(z, k_y) dk_y,
    exactly Eq. force-variance for force controlled. ``bulk``: half of it, which is
    also the stationary (periodic) field's value, 2 S_f(z) / L0 with
    S_f(q) = ∫ dk_y/2π k_y² V0²/w(q, k_y).
    """
    if line not in ("edge", "bulk"):
        raise ValueError(f"line must be 'edge' or 'bulk', got {line!r}")
    z = np.atleast_1d(np.asarray(z, dtype=float))
    xi = correlation_length

    def integrand(ky, zn):
        return ky**2 * inverse_weight(kind, zn**2 + ky**2, xi)

    integral = np.array([integrate.quad(integrand, 0.0, np.inf, args=(zn,))[0] for zn in z])
    edge = 4 * amplitude**2 * integral / (np.pi * filament_length)
    return edge if line == "edge" else 0.5 * edge


# ----------------------------------------------------------------- excess length
def linear_response_excess_length(
    force_variance: np.ndarray,
    filament_length: float,
    bending_modulus: float,
    tension: float,
) -> float:
    """Mean athermal ΔL = Σ_n (L0/4) z_n² [f_n²] / (κ z_n⁴ + τ z_n²)².

    From minimising Eq. Energy-Fourier-modes: u_n = -f_n / (κ z_n⁴ + τ z_n²), and
    ΔL = ∫ ½ y'² dx = (L0/4) Σ z_n² u_n². Only the diagonal [f_n²] enters.
    """
    force_variance = np.asarray(force_variance, dtype=float)
    z = filament_wavenumbers(filament_length, force_variance.size)
    stiffness = bending_modulus * z**4 + tension * z**2
    return float(np.sum(0.25 * filament_length * z**2 * force_variance / stiffness**2))


def mean_excess_length(
    params: PotentialParameters,
    filament_length: float,
    bending_modulus: float,
    tension: float,
    n_modes: int,
    line_y: float = 0.0,
    x_start: float = 0.0,
) -> float:
    """Exact mean athermal ΔL (linear response) for the drawn ensemble, n_modes filament modes."""
    variance = force_mode_variance(params, filament_length, n_modes, line_y, x_start)
    return linear_response_excess_length(variance, filament_length, bending_modulus, tension)
