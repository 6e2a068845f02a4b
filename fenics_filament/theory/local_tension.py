r"""Equipartition of the bending energy under a non-uniform axial force N(s).

A pinned filament (both ends at fixed positions, free to rotate) with bending
stiffness κ under a uniform tension τ holds in its sine mode n, z_n = nπ/L0
(Eq. z-n), the bending energy

.. math:: E_n = \frac{k_BT}{2}\,\frac{\kappa z_n^2}{\kappa z_n^2 + \tau}

(equipartition of the first term of Eq. u-n-thermal: k_BT/2 per mode, split
between bending and tension). In a potential the axial force is not τ but a
profile N(s) (docs/dynamics.md, Eq. (D19)). With the harmonic energy

.. math:: U = \frac12\int_0^{L_0}\big(\kappa\,u''^2 + N(s)\,u'^2\big)\,ds ,

whose operator is `\kappa\partial^4 - \partial(N\partial)`, the Gibbs law gives
the amplitudes `u = \sum_m a_m \sin z_m s` the covariance `k_BT\,K^{-1}` with

.. math:: K_{mn} = \frac{L_0}{2}\,\kappa z_m^4\,\delta_{mn}
    + z_m z_n \int_0^{L_0} N(s)\cos(z_m s)\cos(z_n s)\,ds ,

and the bending energy of sine mode n is exactly

.. math:: E_n = \frac{k_BT}{2}\,\frac{L_0}{2}\,\kappa z_n^4\,[K^{-1}]_{nn}

(`tension_operator_equipartition`).

**How the mode sum is taken.** The summaries quote this operator form: it is
exact for the harmonic filament in the profile N(s), at the cost of one
Cholesky factorisation per filament. Its slowly-varying limit is the local
average

.. math:: E_n \approx \frac{k_BT}{2}\,\Big\langle\frac{\kappa z_n^2}{\kappa z_n^2
    + N(s)}\Big\rangle_s

(`local_average_equipartition`), the mode's equipartition at the local tension
averaged along the filament. To first order in δN = N − N̄ the two differ by exactly

.. math:: E_n^{operator} - E_n^{local} = -\frac{k_BT}{2}\,
    \frac{\kappa z_n^2\,\hat N_{2n}}{(\kappa z_n^2 + \bar N)^2},
    \qquad \hat N_{2n} = \frac{1}{L_0}\int_0^{L_0}\delta N\cos(2 z_n s)\,ds ,

the component of δN at twice the mode's wavenumber: the local average is
valid for modes whose wavelength is short against the scale on which N(s)
varies (z_n ξ_N ≫ 1), and wrong for the long modes of a profile that
varies on their own scale. Both leave out the potential's own curvature
(the modes it pins) and the fluctuations of N about its time average.
For N = τ both are the uniform form above.

N(s) is given per element of a uniform mesh (the FE chain's elements, in
order along s); the integrals are exact for that piecewise-constant profile.
"""

from __future__ import annotations

import numpy as np
from scipy import linalg

from .sums import mode_wavenumber

__all__ = [
    "uniform_tension_equipartition",
    "local_average_equipartition",
    "tension_operator_equipartition",
]


def uniform_tension_equipartition(modes, L0, kappa, tau, kT):
    """Bending energy ``(kT/2) κz_n²/(κz_n² + τ)`` of each sine mode in ``modes``, pN·µm."""
    k = kappa * mode_wavenumber(modes, L0) ** 2
    return 0.5 * kT * k / (k + tau)


def local_average_equipartition(axial_force, modes, L0, kappa, kT):
    """Bending energy ``(kT/2) ⟨κz_n²/(κz_n² + N(s))⟩_s`` of each mode, pN·µm (module doc).

    ``axial_force``: N per element of a uniform mesh, pN. Raises ValueError where
    κz_n² + N(s) ≤ 0 for a mode in ``modes`` (it buckles there: no equipartition).
    """
    N = np.asarray(axial_force, dtype=float)
    k = kappa * mode_wavenumber(modes, L0)[:, None] ** 2
    if np.any(k + N[None, :] <= 0):
        raise ValueError("axial_force: κ z_n² + N(s) <= 0 for a mode asked for (it buckles)")
    return 0.5 * kT * np.mean(k / (k + N[None, :]), axis=1)


def tension_operator_matrix(axial_force, basis: int, L0, kappa) -> np.ndarray:
    """K of the module doc in the sine modes m, n = 1 … ``basis`` (N per uniform element)."""
    N = np.asarray(axial_force, dtype=float)
    edges = np.linspace(0.0, L0, N.size + 1)
    p = np.arange(1, 2 * basis + 1)
    # c(p) = ∫ N cos(pπs/L0) ds, exact for the piecewise-constant N.
    phase = np.sin(np.outer(p, edges) * np.pi / L0)
    c = np.concatenate([[np.sum(N) * L0 / N.size], (np.diff(phase, axis=1) @ N) * L0 / (p * np.pi)])
    m = np.arange(1, basis + 1)
    z = mode_wavenumber(m, L0)
    cc = 0.5 * (c[np.abs(m[:, None] - m[None, :])] + c[m[:, None] + m[None, :]])
    return np.diag(0.5 * L0 * kappa * z**4) + np.outer(z, z) * cc


def tension_operator_equipartition(axial_force, modes, L0, kappa, kT, basis=None):
    r"""Bending energy ``(kT/2)(L0/2) κ z_n⁴ [K⁻¹]_nn`` of each mode, pN·µm (module doc).

    The exact sine-mode bending energies of the harmonic pinned filament with
    the axial force ``axial_force`` (per element of a uniform mesh, pN), K in the
    sine modes 1 … ``basis`` (default: the larger of the highest mode asked for
    and the number of elements). Raises ValueError if K is not positive definite
    (the filament buckles under its compressed parts).
    """
    modes = np.asarray(modes, dtype=int)
    basis = int(max(modes.max(), np.size(axial_force)) if basis is None else basis)
    K = tension_operator_matrix(axial_force, basis, L0, kappa)
    try:
        factor = linalg.cholesky(K, lower=True)
    except linalg.LinAlgError:
        raise ValueError(
            "axial_force: κ∂⁴ − ∂(N∂) is not positive definite (the filament buckles)"
        ) from None
    # [K⁻¹]_nn = |L⁻¹ e_n|² summed over rows: the columns of L⁻¹ for the modes asked for.
    unit = np.zeros((basis, modes.size))
    unit[modes - 1, np.arange(modes.size)] = 1.0
    inverse_columns = linalg.solve_triangular(factor, unit, lower=True)
    diagonal = np.sum(inverse_columns**2, axis=0)
    z = mode_wavenumber(modes, L0)
    return 0.5 * kT * 0.5 * L0 * kappa * z**4 * diagonal
