r"""The FE chain linearised about a state: dense K, C, G and mode functionals.

Feeds the exact discrete references of `fenics_filament.theory.thermal`
(``implicit_euler_*``, ``chain_gibbs_*``) with the matrices the dynamics
really assembles (docs/dynamics.md, "Linearised chain").

Excess length to second order (Eq. (D9)). For P1 elements with the
one-point rule, `u_x'` is constant on an element and equals
`(1+\Gamma_1)\cos\theta_m - \Gamma_2\sin\theta_m - 1` exactly, with
`\theta_m` the midpoint rotation. With `\langle\Gamma_1\rangle
= \tau/EA` (up to relative `O(\tau\theta^2/EA)`) and the linear
shear strain `\Gamma_2 \approx u_y' - \theta_m`,

.. math::
    \Delta L = -\sum_e h_e u_x' \approx \Delta L_{static}
    + \sum_e h_e\big(u_y'\theta_m - \tfrac12\theta_m^2\big)
    = \Delta L_{static} + \tfrac12\,y^T G\,y .
"""

import numpy as np
import ufl
from dolfinx import fem

from fenics_filament.forms.reissner import reference_tangent_derivative


def dense(a) -> np.ndarray:
    """Dense matrix of a bilinear UFL form (no boundary conditions)."""
    return fem.assemble_matrix(fem.form(a)).to_dense()


def sparse_matrix(a):
    """The same as a `scipy.sparse.csr_matrix` (for chains too large for ``dense``)."""
    return fem.assemble_matrix(fem.form(a)).to_scipy().tocsr()


def assembled(a, sparse: bool):
    """``sparse_matrix(a)`` or ``dense(a)``."""
    return sparse_matrix(a) if sparse else dense(a)


def excess_length_hessian(system, free, sparse: bool = False):
    """G of Eq. (D9) on the free dofs (one filament or several: the sum over all).

    ``sparse``: a `scipy.sparse.csr_matrix` instead of a dense array.
    """
    w = system.w
    uy_s = reference_tangent_derivative(w[1], system.t0)
    quadratic = (uy_s * w[2] - 0.5 * w[2] ** 2) * system.dx_reduced
    G = assembled(ufl.derivative(ufl.derivative(quadratic, w), w), sparse)
    return G[free][:, free] if sparse else G[np.ix_(free, free)]


def sine_mode_functionals(system, free, modes) -> np.ndarray:
    r"""Rows a_n with `u_n = a_n\cdot y`: discrete sine amplitudes of u_y (one filament).

    `u_n = (2/N)\sum_i u_y(s_i)\sin(n\pi s_i/L_0)` over the N elements'
    nodes, the inverse of `u_y(s_i) = \sum_n u_n \sin(n\pi s_i/L_0)`.
    """
    f = system.filament
    V, _ = system.W.sub(1).collapse()
    s = V.tabulate_dof_coordinates()[:, 0] - f.origin[0]
    index = {int(d): k for k, d in enumerate(free)}
    A = np.zeros((len(modes), len(free)))
    for row, n in enumerate(modes):
        for dof, si in zip(system.node_dofs[:, 1], s, strict=True):
            if int(dof) in index:
                A[row, index[int(dof)]] = 2.0 / f.elements * np.sin(n * np.pi * si / f.length)
    return A


class QuasiStaticBalance:
    r"""The section forces of the static balance of a shape, docs/dynamics.md Eq. (D19).

    For every filament, element e between its nodes e and e+1 (ordered along s)
    carries the section force of the static balance of the part beyond it,

    .. math::
        \mathbf n_e = \mathbf n(L) - \sum_{i > e} w_i\,\big(\nabla V(\mathbf r_i) - \mathbf f\big),

    the nodal (trapezoidal) version of `\mathbf n(s) = \mathbf n(L) - \int_s^L
    (\nabla V - \mathbf f)\,ds'` (``f`` the dead line load), and its axial force
    `N_e = \mathbf n_e\cdot\mathbf t_1(\theta_e)` at the element's one-point
    rotation. `\mathbf n(L)` is the right end's applied force, plus, on a
    roller opposite a pinned end, the roller's reaction `R\,\mathbf e_y` from
    the moment balance `\sum_e \Delta\mathbf r_e\times\mathbf n_e = -(M_0 + M_L)`
    (the sum of the rotational equations). Only these supports are statically
    determinate: `determinate` is False for the others (pinned–pinned,
    clamped–roller, …), whose axial force the shape alone does not fix.
    """

    def __init__(self, system, element_space, node_weight):
        supports = system.supports
        self.determinate = supports.right.type == "free" or (
            supports.right.type == "roller" and supports.left.type == "pinned"
        )
        self.roller = supports.right.type == "roller"
        self.end_force = np.array(supports.right.force, dtype=float)
        self.end_moments = supports.left.moment + supports.right.moment
        self.line_load = np.array(system.filament.line_load, dtype=float)
        self.node_dofs = system.node_dofs
        self.node_weight = np.asarray(node_weight, dtype=float)
        self._system = system
        X = system.node_coordinates
        # Nodes of each filament along s (filaments lie along x at distinct y).
        rows = np.round(X[:, 1], 9)
        self.filaments = [
            np.flatnonzero(rows == y)[np.argsort(X[rows == y, 0])] for y in np.unique(rows)
        ]
        # The DG0 dof of each element, in the same order.
        mid = element_space.tabulate_dof_coordinates()[:, :2]
        lookup = {(round(p[0], 9), round(p[1], 9)): k for k, p in enumerate(mid)}
        self.elements = [
            np.array(
                [lookup[(round(p[0], 9), round(p[1], 9))] for p in 0.5 * (X[n[:-1]] + X[n[1:]])]
            )
            for n in self.filaments
        ]
        # Every filament has the same elements: one (filaments, nodes) array each.
        self._nodes, self._cells = np.array(self.filaments), np.array(self.elements)

    def axial_force(self, w: np.ndarray, grad_V: np.ndarray | None = None) -> np.ndarray:
        """N_e per DG0 dof for the state ``w`` (W dof array); ``grad_V`` per node, or None."""
        nodes = self._nodes
        positions = self._system.nodal_positions(w)[nodes]  # (filaments, nodes, 2)
        theta = w[self.node_dofs[:, 2]][nodes]
        load = -self.line_load if grad_V is None else grad_V[nodes] - self.line_load
        g = self.node_weight[nodes][..., None] * load
        beyond = np.cumsum(g[:, ::-1], axis=1)[:, ::-1][:, 1:]  # Σ_{i > e}, e = 0 … N−1
        dr = np.diff(positions, axis=1)
        n_end = np.broadcast_to(self.end_force, (len(nodes), 2)).copy()
        if self.roller:  # Σ_e Δr_e × (n(L) + R e_y − F_e) = −(M_0 + M_L)
            cross = dr[..., 0] * beyond[..., 1] - dr[..., 1] * beyond[..., 0]
            moment = np.sum(dr[..., 0] * n_end[:, 1:2] - dr[..., 1] * n_end[:, 0:1] - cross, 1)
            n_end[:, 1] += (-self.end_moments - moment) / np.sum(dr[..., 0], axis=1)
        n = n_end[:, None, :] - beyond
        theta_e = 0.5 * (theta[:, :-1] + theta[:, 1:])
        out = np.empty(self._cells.size)
        out[self._cells] = n[..., 0] * np.cos(theta_e) + n[..., 1] * np.sin(theta_e)
        return out
