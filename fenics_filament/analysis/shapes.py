r"""Filament shapes from the XDMF snapshots of a run: sine modes and tangent correlations.

A Brownian run with ``output.every = k`` writes, per system, the displacement of
every node every k steps (``xdmf/system_NNNN.h5``). The paper's mode analysis
(section IV A) expands the transverse deflection of a pinned filament in sine
modes, :math:`y(x) = \sum_n u_n \sin(z_n x)`, :math:`z_n = n\pi/L_0`, so that the
bending energy stored in mode n is
:math:`E_n^{bend} = \tfrac{L_0}{4}\kappa z_n^4 u_n^2` (Eq. mode-storage) and the
tangent correlation is
:math:`\langle y'(x_1) y'(x_2)\rangle = \sum_n z_n^2 \cos z_n x_1 \cos z_n x_2 \langle u_n^2\rangle`
(Eq. nonthermal-persistence-length). The deflection is taken in the reference
arclength (Lagrangian, y(X) with X the node's reference position), which is
the paper's x to the linear order of its theory.
"""

from pathlib import Path

import numpy as np


def read_snapshots(path: str | Path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(times (T,), reference nodes X (N, 2), displacements u (T, N, 2)) of one system."""
    import h5py

    with h5py.File(path, "r") as f:
        X = f["Mesh/mesh/geometry"][()][:, :2]
        group = f["Function/displacement"]
        keys = sorted(group.keys(), key=float)
        u = np.stack([group[k][()][:, :2] for k in keys])
    return np.array([float(k) for k in keys]), X, u


def filament_deflections(X, u, line_y: float, x0: float = 0.0):
    """Reference arclength s (sorted) and transverse deflection y(t, s) of one filament."""
    mine = np.flatnonzero(np.isclose(X[:, 1], line_y))
    mine = mine[np.argsort(X[mine, 0])]
    return X[mine, 0] - x0, u[:, mine, 1]


def sine_mode_amplitudes(s, y, length: float, n_modes: int) -> np.ndarray:
    r""":math:`u_n = \tfrac{2}{L_0}\int_0^{L_0} y \sin(z_n s)\,ds` (trapezoidal), (T, n_modes)."""
    z = np.arange(1, n_modes + 1) * np.pi / length
    basis = np.sin(np.outer(s, z))  # (N, n)
    weights = np.empty_like(s, dtype=float)
    weights[1:-1] = 0.5 * (s[2:] - s[:-2])
    weights[0], weights[-1] = 0.5 * (s[1] - s[0]), 0.5 * (s[-1] - s[-2])
    return (2.0 / length) * (y * weights) @ basis


def bending_energy_per_mode(amplitude_squared, length: float, kappa: float) -> np.ndarray:
    r""":math:`E_n^{bend} = \tfrac{L_0}{4}\kappa z_n^4 \langle u_n^2\rangle` (Eq. mode-storage),
    pN·µm."""
    a = np.asarray(amplitude_squared, dtype=float)
    z = np.arange(1, a.size + 1) * np.pi / length
    return 0.25 * length * kappa * z**4 * a


def slopes(s, y) -> tuple[np.ndarray, np.ndarray]:
    """Element midpoints and the slopes y' = Δy/Δs on them, (T, elements)."""
    return 0.5 * (s[1:] + s[:-1]), np.diff(y, axis=-1) / np.diff(s)


def tangent_correlation(s, y, separations, window=(0.25, 0.75)):
    r"""Measured :math:`G(\Delta) = \langle y'(x_1)\,y'(x_1+\Delta)\rangle` for x1 in the bulk.

    Averaged over time and over the element midpoints x1 in ``window`` (fractions
    of the length); Δ rounded to whole elements. Returns (Δ used, G).
    """
    mid, slope = slopes(s, y)
    h = mid[1] - mid[0]
    L = s[-1] - s[0]
    first = np.flatnonzero((mid >= window[0] * L) & (mid <= window[1] * L))
    shifts = np.unique(np.rint(np.asarray(separations) / h).astype(int))
    shifts = shifts[first[-1] + shifts < mid.size]
    G = np.array([np.mean(slope[:, first] * slope[:, first + k]) for k in shifts])
    return shifts * h, G, mid[first]


def tangent_correlation_from_modes(
    amplitude_squared, length, x1, separations, element: float = 0.0
) -> np.ndarray:
    r""":math:`\sum_n z_n^2\cos(z_n x_1)\cos(z_n (x_1+\Delta))\langle u_n^2\rangle`,
    averaged over the x1 given.

    ``element``: the slope measured as Δy/Δs over an element of this length (as
    :func:`tangent_correlation` does) sees mode n through
    :math:`\mathrm{sinc}(z_n h/2) = \sin(z_n h/2)/(z_n h/2)`; its square multiplies
    each term.
    """
    a = np.asarray(amplitude_squared, dtype=float)
    z = np.arange(1, a.size + 1) * np.pi / length
    weight = z**2 * a * np.sinc(z * element / (2 * np.pi)) ** 2  # np.sinc(x) = sin(πx)/(πx)
    out = []
    for d in np.asarray(separations, dtype=float):
        c = np.cos(np.outer(x1, z)) * np.cos(np.outer(x1 + d, z))  # (x1, n)
        out.append(np.mean(c @ weight))
    return np.array(out)
