r"""Overdamped Brownian dynamics of the Reissner beam: drag and thermal loads, in pure UFL.

Like :mod:`fenics_filament.forms.reissner`, nothing here knows about a mesh
or a solver: the functions take UFL coefficients, constants and measures.
The derivations (drag operator, its Itô drift, the fluctuation-dissipation
covariance of the thermal loads) are in ``docs/dynamics.md``; equation
numbers below refer to that file.

Implicit Euler for the overdamped balance of drag, elastic, external,
potential and thermal virtual work (docs/dynamics.md, Eq. (D1)):

.. math::
    \int \Big[\frac{\mathbf u - \mathbf u_n}{\Delta t}\cdot\boldsymbol\zeta(\theta_n)\,\mathbf v
    + \zeta_r\,\frac{\theta - \theta_n}{\Delta t}\,\eta\Big]\,ds
    + \delta\Pi_{int} - \delta\Pi_{ext} + \delta\Pi_V
    - \int \big(\mathbf f_{th}\cdot\mathbf v + m_{th}\,\eta\big)\,ds = 0,

with the translational drag tensor per unit length (Eq. (D2))

.. math::
    \boldsymbol\zeta(\theta_n) = \zeta_\parallel\,\mathbf t\otimes\mathbf t
    + \zeta_\perp\,(\mathbf I - \mathbf t\otimes\mathbf t),
    \qquad \mathbf t = (\cos\theta_n, \sin\theta_n),

frozen at the start of the step. Drag and thermal work are integrated with
the nodal (trapezoidal) rule, so that the assembled drag matrix is
block-diagonal per node (lumped) and the thermal load is a set of nodal
impulses (Eq. (D4)).
"""

import ufl


def drag_tensor(theta_n, zeta_parallel, zeta_perpendicular):
    r"""Translational drag per unit length about the tangent of ``theta_n``, Eq. (D2)."""
    t = ufl.as_vector((ufl.cos(theta_n), ufl.sin(theta_n)))
    tt = ufl.outer(t, t)
    return zeta_parallel * tt + zeta_perpendicular * (ufl.Identity(2) - tt)


def drag_residual(u, theta, u_n, theta_n, v, eta, dt, zeta_parallel, zeta_perpendicular,
                  zeta_rotational, dx):  # fmt: skip
    r"""Virtual work of the viscous drag over one implicit Euler step, Eq. (D1).

    ``(u, theta)`` the unknown end-of-step state, ``(u_n, theta_n)`` the state
    at the start of the step, ``dt`` the step (a Constant), ``dx`` the nodal
    (trapezoidal) measure.
    """
    zeta = drag_tensor(theta_n, zeta_parallel, zeta_perpendicular)
    velocity = (u - u_n) / dt
    spin = (theta - theta_n) / dt
    return (ufl.dot(ufl.dot(zeta, velocity), v) + zeta_rotational * spin * eta) * dx


def thermal_work(thermal_load, v, eta, dx):
    r"""Virtual work of the thermal forces and moments, :math:`\int (\mathbf f_{th}\cdot\mathbf v
    + m_{th}\eta)\,ds` with the nodal rule (Eq. (D4)).

    ``thermal_load`` is a 3-vector coefficient :math:`(f_x, f_y, m)` per unit
    length, nodal (P1) and refreshed every step.
    """
    return (thermal_load[0] * v[0] + thermal_load[1] * v[1] + thermal_load[2] * eta) * dx
