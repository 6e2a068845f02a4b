r"""Virtual work of a quenched potential on the filament, in pure UFL.

The potential V(x, y) is an energy per unit length fixed in space (one-way
coupling, paper section VI.B). Its potential energy and first variation are
(Eq. eq:sim_virtual_work_pot, with the sign of a residual "internal minus
external")

.. math::
    \Pi_V = \int_0^{L_0} V(\mathbf r(s))\,ds, \qquad
    \delta\Pi_V = \int_0^{L_0} \nabla V(\mathbf r(s))\cdot\delta\mathbf r\,ds ,

and the consistent linearisation, with `\delta\mathbf r = \mathbf v` and
the increment `\Delta\mathbf r = \Delta\mathbf u`,

.. math::
    \Delta\delta\Pi_V = \int_0^{L_0} \mathbf v\cdot(\nabla\nabla V)\,\Delta\mathbf u\,ds .

V, ∇V and ∇∇V enter as coefficients (Functions evaluated at the current
nodal positions by the caller). With P1 coefficients and the two-point
nodal (GLL, trapezoidal) rule per element the integrals are exactly the
paper's trapezoidal rule: every quadrature point is a node where the
coefficient holds the exact value at r = X + u of that node.
"""

import ufl


def potential_energy(V, dx):
    r"""`\int V(\mathbf r)\,ds` (rank-0 form) for the nodal values ``V``."""
    return V * dx


def potential_residual(grad_V, v, dx):
    r"""Residual term `+\int \nabla V\cdot\mathbf v\,ds` (Eq. eq:sim_virtual_work_pot)."""
    return ufl.dot(grad_V, v) * dx


def potential_jacobian(hess_V, v, du, dx):
    r"""Its linearisation `\int \mathbf v\cdot(\nabla\nabla V)\,\Delta\mathbf u\,ds`."""
    return ufl.dot(v, ufl.dot(hess_V, du)) * dx
