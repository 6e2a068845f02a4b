r"""Filament shapes from the XDMF snapshots of a run: sine modes and tangent correlations.

A Brownian run with ``output.every = k`` writes, per system, the displacement and
the rotation θ of every node every k steps (``xdmf/system_NNNN.h5``). The
paper's mode analysis (section IV A) expands the deflection of a pinned
filament in sine modes, `y = \sum_n u_n \sin(z_n x)`, `z_n = n\pi/L_0`,
so that the bending energy stored in mode n is
`E_n^{bend} = \tfrac{L_0}{4}\kappa z_n^4 u_n^2` (Eq. mode-storage) and the
tangent correlation is
`\langle \dot y(x_1)\dot y(x_2)\rangle = \sum_n z_n^2 \cos z_n x_1 \cos z_n x_2
\langle u_n^2\rangle` (Eq. nonthermal-persistence-length).

The amplitudes are taken from the **tangent angle** of the deformed centreline,
the angle φ_e of each element's chord, in the reference arclength s:
`\theta = \sum_n z_n u_n \cos(z_n s)` and a chord averages θ over its
element, which multiplies mode n by `\mathrm{sinc}(z_n h/2)` (divided out).
Then `\tfrac{\kappa}{2}\int \theta'^2 ds = \sum_n E_n^{bend}` (Parseval),
whereas a projection of y(s) would understate every mode by
⟨cos²θ⟩ ≈ 1 − 2ΔL/L0, since y'' = θ' cos θ (measured: 14 % at τ = 0.1 pN in the
paper's potential, where ΔL/L0 ≈ 7 %). The beam's own rotation dof is not used:
it is the cross-section's director, which at high mode numbers reads a few %
more variance than the centreline (measured: +3 % in E_n, +14 % in ⟨θ²⟩ at 5 pN).
"""

from pathlib import Path

import numpy as np


def read_snapshots(path: str | Path):
    """(times (T,), reference nodes X (N, 2), displacements u (T, N, 2), rotations θ (T, N))."""
    import h5py

    with h5py.File(path, "r") as f:
        X = f["Mesh/mesh/geometry"][()][:, :2]
        # DOLFINx names a time's dataset by its value with "." written "_" (and
        # float() would read "_" as a digit separator: "0_5" -> 5.0).
        keys = sorted(f["Function/displacement"].keys(), key=_time)
        u = np.stack([f["Function/displacement"][k][()][:, :2] for k in keys])
        theta = np.stack([f["Function/rotation"][k][()].ravel() for k in keys])
    return np.array([_time(k) for k in keys]), X, u, theta


def _time(key: str) -> float:
    """The time of an XDMF dataset name written by DOLFINx ("0_25" is 0.25)."""
    return float(key.replace("_", "."))


def filament_nodes(X, line_y: float, x0: float = 0.0):
    """(node indices sorted by arclength, reference arclength s) of the filament on ``line_y``."""
    mine = np.flatnonzero(np.isclose(X[:, 1], line_y))
    mine = mine[np.argsort(X[mine, 0])]
    return mine, X[mine, 0] - x0


def chord_angles(s, positions):
    """Element midpoints (reference arclength) and chord angles φ_e (T, elements).

    ``positions``: the deformed nodal positions X + u, (T, N, 2), nodes in the order of ``s``.
    """
    d = np.diff(positions, axis=1)
    return 0.5 * (s[1:] + s[:-1]), np.arctan2(d[..., 1], d[..., 0])


def sine_mode_amplitudes(midpoints, angles, length: float, n_modes: int) -> np.ndarray:
    r"""`u_n = \tfrac{2}{L_0 z_n}\int_0^{L_0}\theta\cos(z_n s)\,ds / \mathrm{sinc}(z_n h/2)`,
    (T, n_modes), from the chord angles (midpoint rule on a uniform mesh of elements h)."""
    z = np.arange(1, n_modes + 1) * np.pi / length
    h = midpoints[1] - midpoints[0]
    basis = np.cos(np.outer(midpoints, z)) / (z * np.sinc(z * h / (2 * np.pi)))
    return (2.0 / length) * h * angles @ basis


def bending_energy_per_mode(amplitude_squared, length: float, kappa: float) -> np.ndarray:
    r"""`E_n^{bend} = \tfrac{L_0}{4}\kappa z_n^4 \langle u_n^2\rangle` (Eq. mode-storage),
    pN·µm."""
    a = np.asarray(amplitude_squared, dtype=float)
    z = np.arange(1, a.size + 1) * np.pi / length
    return 0.25 * length * kappa * z**4 * a


def tangent_correlation(midpoints, angles, separations, window=(0.25, 0.75)):
    r"""Measured `G(\Delta) = \langle \phi(x_1)\,\phi(x_1+\Delta)\rangle` of the chord
    angles (φ ≈ ẏ to the theory's linear order) for x1 in the bulk.

    Averaged over time and over the element midpoints x1 in ``window`` (fractions
    of the length); Δ rounded to whole elements. Returns (Δ used, G, the x1 used).
    """
    h = midpoints[1] - midpoints[0]
    L = midpoints[-1] - midpoints[0] + h
    first = np.flatnonzero((midpoints >= window[0] * L) & (midpoints <= window[1] * L))
    shifts = np.unique(np.rint(np.asarray(separations) / h).astype(int))
    shifts = shifts[first[-1] + shifts < midpoints.size]
    G = np.array([np.mean(angles[:, first] * angles[:, first + k]) for k in shifts])
    return shifts * h, G, midpoints[first]


def tangent_correlation_from_modes(
    amplitude_squared, length, x1, separations, element: float = 0.0
) -> np.ndarray:
    r"""`\sum_n z_n^2\cos(z_n x_1)\cos(z_n (x_1+\Delta))\langle u_n^2\rangle`,
    averaged over the x1 given; ``element``: the chord angle over an element of this
    length sees mode n through sinc(z_n h/2), whose square multiplies each term."""
    a = np.asarray(amplitude_squared, dtype=float)
    z = np.arange(1, a.size + 1) * np.pi / length
    weight = z**2 * a * np.sinc(z * element / (2 * np.pi)) ** 2  # np.sinc(x) = sin(πx)/(πx)
    out = []
    for d in np.asarray(separations, dtype=float):
        c = np.cos(np.outer(x1, z)) * np.cos(np.outer(x1 + d, z))  # (x1, n)
        out.append(np.mean(c @ weight))
    return np.array(out)


def e_folding_length(separations, G) -> float:
    r"""The first separation Δ at which `G(\Delta) \le G(0)/e`, linearly interpolated.

    A model-free decay length of a tangent correlation: for
    `G \propto e^{-\Delta/\ell}` it is ℓ (Eq. nonthermal-persistence-length);
    for the thermal correlation of an infinite filament under tension τ it is the
    tension length `\sqrt{\kappa/\tau}` (`G = \frac{k_BT}{2\sqrt{\kappa\tau}}
    e^{-\Delta\sqrt{\tau/\kappa}}`); pinned ends of a filament of length L lower G by
    `k_BT/(L\tau)` at every Δ, which shortens it (tests/test_shapes.py). NaN where
    G(0) ≤ 0, where G stays above G(0)/e over the separations given
    (``separations[0]`` must be 0), or where a NaN precedes the crossing.
    """
    d, g = np.asarray(separations, dtype=float), np.asarray(G, dtype=float)
    if d[0] != 0.0 or not g[0] > 0.0:
        return float("nan")
    level = g[0] / np.e
    below = np.flatnonzero(g <= level)
    if below.size == 0 or not np.all(np.isfinite(g[: below[0]])):
        return float("nan")
    k = below[0]
    return float(d[k - 1] + (g[k - 1] - level) / (g[k - 1] - g[k]) * (d[k] - d[k - 1]))
