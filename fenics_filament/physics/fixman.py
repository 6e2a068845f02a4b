r"""The Fixman potential of the frozen inextensibility constraints (docs/dynamics.md).

Implicit-Euler-type steps freeze the stiff axial modes (λΔt ~ 10¹⁰), so on the
modes they resolve they are a drag-projected scheme on the inextensible
manifold, whose invariant law is exp(−U/kT) dσ_C, the surface measure of the
drag metric C. The stiff-spring Gibbs law the scheme should sample is
exp(−U/kT) dσ_C / √det Z, with the constraint mobility matrix

.. math:: Z_{ee'} = \sum_i \nabla_i\Gamma_{1,e}\cdot M_i\,\nabla_i\Gamma_{1,e'}

(Fixman 1974; Ciccotti, Lelièvre & Vanden-Eijnden 2008; Eq. D17). Adding the
Fixman potential

.. math:: U_F = \tfrac12 k_BT \ln\det Z \qquad \text{(D18)}

to U makes the projected law the Gibbs one. Z is the bead–rod matrix of the
inextensibility rows Γ1 (the shear rows' block is dominated by the constant
rotational mobility 1/ζ_r and carries no configuration dependence to leading
order, docs/dynamics.md): tridiagonal in the elements of each filament, with

.. math::
    Z_{ee} = q_i(e, e) + q_j(e, e), \quad Z_{e,e+1} = -q_j(e, e+1), \quad
    q_n(e, f) = \mathbf t_e\cdot M_n\,\mathbf t_f,

`\mathbf t_e = (\cos\varphi_e, \sin\varphi_e)` the tangent of element e
(φ_e the mean of its nodal rotations: on the shear-rigid manifold the element
direction), i, j its nodes, and the nodal mobility of the free translations of
node n, `M_n = (\mathbf t\mathbf t^T/\zeta_\parallel + (I - \mathbf t\mathbf
t^T)/\zeta_\perp)/w_n` (t = t1(θ_n), w_n the node's trapezoidal weight), its
restriction `\mathbf e\mathbf e^T/(\mathbf e\cdot C_n\mathbf e)` at a roller
and 0 at a pinned node. The constant factor 1/h² of every entry is left out
(it does not change the gradient).

Everything is a function of the nodal rotations only, so U_F acts as a nodal
moment `m_k = -\partial U_F/\partial\theta_k`:
`\partial_k \ln\det Z = \operatorname{tr}(Z^{-1}\partial_k Z)`, with the
diagonal and first off-diagonal of `Z^{-1}` from the LDLᵀ factors
(LAPACK ``dpttrf``) by Takahashi's recursion, solved as one bidiagonal system:
O(elements), no Python loop.

Not a default of any scheme: evaluated at the start of a step the moments remove
about 40 % of the measured bias at Δt ≤ 0.01 s, at the end of the step they
over-correct at every Δt (docs/dynamics.md, "A Fixman potential, measured";
``research/fixman_correction.py``). ``OverdampedStepper(fixman=True)`` adds them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import lapack, solve_banded

#: Node kinds by their free translations.
FREE, X_ONLY, Y_ONLY, FIXED = 0, 1, 2, 3


@dataclass(frozen=True)
class FixmanChain:
    """The chains of a system, as the Fixman potential needs them.

    ``left``, ``right``: node indices of every element's ends, elements ordered
    along each filament, filaments one after the other; ``link``: whether element
    e and e + 1 share a node (False at a filament boundary); ``kind``: per node,
    FREE, X_ONLY, Y_ONLY or FIXED (its free translations); ``weight``: per node,
    w_n = ∫ φ_n ds; ``zeta``: (ζ_∥, ζ_⊥) per unit length.
    """

    left: np.ndarray
    right: np.ndarray
    link: np.ndarray
    kind: np.ndarray
    weight: np.ndarray
    zeta: tuple[float, float]

    @classmethod
    def from_nodes(cls, coordinates, fixed_x, fixed_y, weight, zeta) -> FixmanChain:
        """Chains of straight reference filaments along x (rows of equal y), nodes in x order."""
        coordinates = np.asarray(coordinates, dtype=float)
        scale = max(np.ptp(coordinates[:, 0]), 1.0)
        rows = np.round(coordinates[:, 1] / (1e-9 * scale)).astype(np.int64)
        order = np.lexsort((coordinates[:, 0], rows))
        same = rows[order][1:] == rows[order][:-1]
        left, right = order[:-1][same], order[1:][same]
        link = right[:-1] == left[1:]
        kind = np.where(
            fixed_x & fixed_y, FIXED, np.where(fixed_x, Y_ONLY, np.where(fixed_y, X_ONLY, FREE))
        )
        return cls(left, right, link, kind, np.asarray(weight, dtype=float), tuple(zeta))


def _mobility_products(chain: FixmanChain, theta, nodes, phi_a, phi_b):
    """q_n(a, b) = t_a · M_n t_b and its partial derivatives in θ_n, φ_a, φ_b."""
    zpar, zperp = chain.zeta
    kind = chain.kind[nodes]
    w = chain.weight[nodes]
    th = theta[nodes]
    ca, sa, cb, sb = np.cos(phi_a), np.sin(phi_a), np.cos(phi_b), np.sin(phi_b)
    q, dth, da, db = (np.zeros_like(th) for _ in range(4))

    free = kind == FREE
    if free.any():
        dmu, mu = 1 / zpar - 1 / zperp, 1 / zperp
        t, a, b, wf = th[free], phi_a[free], phi_b[free], w[free]
        q[free] = (dmu * np.cos(t - a) * np.cos(t - b) + mu * np.cos(a - b)) / wf
        dth[free] = -dmu * np.sin(2 * t - a - b) / wf
        da[free] = (dmu * np.sin(t - a) * np.cos(t - b) - mu * np.sin(a - b)) / wf
        db[free] = (dmu * np.cos(t - a) * np.sin(t - b) + mu * np.sin(a - b)) / wf
    for k, (ea, eb, dea, deb, z_cos, z_sin) in (
        (X_ONLY, (ca, cb, -sa, -sb, zpar, zperp)),
        (Y_ONLY, (sa, sb, ca, cb, zperp, zpar)),
    ):
        m = kind == k
        if not m.any():
            continue
        t, wf = th[m], w[m]
        # e·C_n e/w = ζ_cos cos²θ + ζ_sin sin²θ, e the free direction
        drag = z_cos * np.cos(t) ** 2 + z_sin * np.sin(t) ** 2
        ddrag = (z_sin - z_cos) * np.sin(2 * t)
        q[m] = ea[m] * eb[m] / (wf * drag)
        dth[m] = -ea[m] * eb[m] * ddrag / (wf * drag**2)
        da[m] = dea[m] * eb[m] / (wf * drag)
        db[m] = ea[m] * deb[m] / (wf * drag)
    return q, dth, da, db


def log_det_and_gradient(chain: FixmanChain, theta: np.ndarray) -> tuple[float, np.ndarray]:
    """ln det Z (Eq. D17, up to a constant) and its gradient in the nodal rotations θ."""
    theta = np.asarray(theta, dtype=float)
    left, right = chain.left, chain.right
    phi = 0.5 * (theta[left] + theta[right])
    # diagonal: both nodes of each element
    qi, dqi_th, dqi_a, dqi_b = _mobility_products(chain, theta, left, phi, phi)
    qj, dqj_th, dqj_a, dqj_b = _mobility_products(chain, theta, right, phi, phi)
    diagonal = qi + qj
    # off-diagonal between e and e + 1 (shared node right[e] = left[e + 1])
    e = np.flatnonzero(chain.link)
    qo, dqo_th, dqo_a, dqo_b = _mobility_products(chain, theta, right[e], phi[e], phi[e + 1])
    off = np.zeros(len(phi) - 1)
    off[e] = -qo

    # LDLᵀ (dpttrf: d, and l_e = off_e / d_e) and the band of Z⁻¹ (Takahashi):
    # Σ_ee = 1/d_e + l_e² Σ_{e+1,e+1}, Σ_{e,e+1} = −l_e Σ_{e+1,e+1}.
    d, lower, info = lapack.dpttrf(diagonal, off)
    if info != 0:
        raise FloatingPointError(f"Fixman matrix Z not positive definite (dpttrf info {info})")
    n = len(d)
    band = np.zeros((2, n))
    band[0, 1:] = -(lower**2)
    band[1] = 1.0
    sigma_diag = solve_banded((0, 1), band, 1.0 / d)
    sigma_off = -lower * sigma_diag[1:]
    log_det = float(np.sum(np.log(d)))

    # ∂ ln det Z = Σ_e Σ_ee ∂Z_ee + 2 Σ_e Σ_{e,e+1} ∂Z_{e,e+1}; φ_e = (θ_i + θ_j)/2.
    grad = np.zeros_like(theta)
    g_phi = sigma_diag * (dqi_a + dqi_b + dqj_a + dqj_b)
    np.add.at(grad, left, sigma_diag * dqi_th)
    np.add.at(grad, right, sigma_diag * dqj_th)
    s = -2.0 * sigma_off[e]  # Z_{e,e+1} = −q: its derivative carries the minus sign
    np.add.at(grad, right[e], s * dqo_th)
    g_phi_off = np.zeros_like(phi)
    np.add.at(g_phi_off, e, s * dqo_a)
    np.add.at(g_phi_off, e + 1, s * dqo_b)
    g_phi = g_phi + g_phi_off
    np.add.at(grad, left, 0.5 * g_phi)
    np.add.at(grad, right, 0.5 * g_phi)
    return log_det, grad


def fixman_moments(chain: FixmanChain, theta: np.ndarray, kT: float) -> np.ndarray:
    r"""Nodal moments `m_k = -\partial U_F/\partial\theta_k` of Eq. (D18), pN µm."""
    return -0.5 * kT * log_det_and_gradient(chain, theta)[1]
