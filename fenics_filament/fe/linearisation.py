r"""The FE chain linearised about a state: dense K, C, G and mode functionals.

Feeds the exact discrete references of :mod:`fenics_filament.theory.thermal`
(``implicit_euler_*``, ``chain_gibbs_*``) with the matrices the dynamics
really assembles (docs/dynamics.md, "Linearised chain").

Excess length to second order (Eq. (D9)). For P1 elements with the
one-point rule, :math:`u_x'` is constant on an element and equals
:math:`(1+\Gamma_1)\cos\theta_m - \Gamma_2\sin\theta_m - 1` exactly, with
:math:`\theta_m` the midpoint rotation. With :math:`\langle\Gamma_1\rangle
= \tau/EA` (up to relative :math:`O(\tau\theta^2/EA)`) and the linear
shear strain :math:`\Gamma_2 \approx u_y' - \theta_m`,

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
    """The same as a :class:`scipy.sparse.csr_matrix` (for chains too large for ``dense``)."""
    return fem.assemble_matrix(fem.form(a)).to_scipy().tocsr()


def assembled(a, sparse: bool):
    """``sparse_matrix(a)`` or ``dense(a)``."""
    return sparse_matrix(a) if sparse else dense(a)


def excess_length_hessian(system, free, sparse: bool = False):
    """G of Eq. (D9) on the free dofs (one filament or several: the sum over all).

    ``sparse``: a :class:`scipy.sparse.csr_matrix` instead of a dense array.
    """
    w = system.w
    uy_s = reference_tangent_derivative(w[1], system.t0)
    quadratic = (uy_s * w[2] - 0.5 * w[2] ** 2) * system.dx_reduced
    G = assembled(ufl.derivative(ufl.derivative(quadratic, w), w), sparse)
    return G[free][:, free] if sparse else G[np.ix_(free, free)]


def sine_mode_functionals(system, free, modes) -> np.ndarray:
    r"""Rows a_n with :math:`u_n = a_n\cdot y`: discrete sine amplitudes of u_y (one filament).

    :math:`u_n = (2/N)\sum_i u_y(s_i)\sin(n\pi s_i/L_0)` over the N elements'
    nodes, the inverse of :math:`u_y(s_i) = \sum_n u_n \sin(n\pi s_i/L_0)`.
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
