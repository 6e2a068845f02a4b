r"""Overdamped Brownian dynamics of the Reissner beam: drag and thermal loads, in pure UFL.

Like `fenics_filament.forms.reissner`, nothing here knows about a mesh
or a solver: the functions take UFL coefficients, constants and measures.
The derivations (drag operator, its Itô drift, the fluctuation-dissipation
covariance of the thermal loads) are in ``docs/dynamics.md``; equation
numbers below refer to that file.

Two time schemes share the drag and thermal terms: the split midpoint
(`split_midpoint_internal_work`, Eq. (D11), the default) and implicit
Euler for the overdamped balance of drag, elastic, external, potential and
thermal virtual work (docs/dynamics.md, Eq. (D1)):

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

from fenics_filament.forms import reissner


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
    r"""Virtual work of the thermal forces and moments, `\int (\mathbf f_{th}\cdot\mathbf v
    + m_{th}\eta)\,ds` with the nodal rule (Eq. (D4)).

    ``thermal_load`` is a 3-vector coefficient `(f_x, f_y, m)` per unit
    length, nodal (P1) and refreshed every step.
    """
    return (thermal_load[0] * v[0] + thermal_load[1] * v[1] + thermal_load[2] * eta) * dx


def midpoint_state(u, theta, u_n, theta_n):
    r"""The midpoint `w_{n+1/2} = (w_n + w)/2` of a step, as (u, θ)."""
    return 0.5 * (u + u_n), 0.5 * (theta + theta_n)


def split_midpoint_internal_work(u, theta, u_n, theta_n, v, eta, t0, EA, GAs, EI, dx):
    r"""Internal virtual work of the split midpoint step, docs/dynamics.md Eq. (D11).

    .. math::
        \int \big[N(w)\,\delta\Gamma_1(w_{n+1/2}) + Q(w)\,\delta\Gamma_2(w_{n+1/2})
        + M(w_{n+1/2})\,\delta K\big]\,ds,

    with `N = EA\,\Gamma_1`, `Q = GA_s\,\Gamma_2` of the end-of-step
    state ``(u, theta)`` (the stiff section forces: damped like implicit
    Euler) and the kinematics, the bending moment `M = EI\,K` and hence
    the tension's geometric stiffness at the midpoint (θ = ½: exact stationary
    variance for every soft mode). ``dx`` the reduced (one-point) rule.
    """
    u_m, theta_m = midpoint_state(u, theta, u_n, theta_n)
    axial, shear, _ = reissner.material_strains(u, theta, t0)
    _, _, curvature_m = reissner.material_strains(u_m, theta_m, t0)
    d_axial, d_shear, d_curvature = reissner.strain_variations(u_m, theta_m, v, eta, t0)
    return (EA * axial * d_axial + GAs * shear * d_shear + EI * curvature_m * d_curvature) * dx


def split_midpoint_jacobian_mip(
    u, theta, u_n, theta_n, v, eta, w, dw, t0, EA, GAs, EI, section_forces, dx
):
    r"""MIP Newton tangent of `split_midpoint_internal_work`.

    As `fenics_filament.forms.reissner.elastic_jacobian_mip`: the
    material part is the exact derivative, the geometric part multiplies the
    derivative of the midpoint variations by independent section forces
    ``section_forces`` `(N_k, Q_k)`, updated from the linearised
    end-of-step strains after every Newton step:

    .. math::
        J = \int \big(EA\,d\Gamma_1\,\delta\Gamma_1^{m} + GA_s\,d\Gamma_2\,\delta\Gamma_2^{m}
        + EI\,dK^{m}\,\delta K + N_k\,d\delta\Gamma_1^{m} + Q_k\,d\delta\Gamma_2^{m}\big)\,ds,

    where the superscript m marks quantities at `w_{n+1/2}`, whose
    derivative with respect to `w` carries the factor ½.
    """
    u_m, theta_m = midpoint_state(u, theta, u_n, theta_n)
    axial, shear, _ = reissner.material_strains(u, theta, t0)
    _, _, curvature_m = reissner.material_strains(u_m, theta_m, t0)
    variations = reissner.strain_variations(u_m, theta_m, v, eta, t0)
    strains = (axial, shear, curvature_m)
    return reissner.mip_tangent(strains, variations, w, dw, EA, GAs, EI, section_forces, dx)


def stiffness_noise_work(moment, tilt_force, theta, v, eta, t0, dx):
    r"""Virtual work of the soft-stiffness thermal loads of ``implicit_euler_gibbs``, Eq. (D14).

    Implicit Euler whose thermal impulses have the covariance
    `2k_BT\,\Delta t\,(C + \tfrac{\Delta t}{2}K_{soft})` instead of
    `2k_BT\,\Delta t\,C` samples the linearised chain's Gibbs law at any
    Δt (docs/dynamics.md). The extra part `k_BT\,\Delta t^2 K_{soft}` is the
    impulse of a random load of covariance `k_BT\,K_{soft}`,
    `K_{soft} = \int (EI\,\delta K\,dK + N\,\delta\gamma\,d\gamma)\,ds` (bending
    and the tension's string stiffness, `\gamma = \mathbf v'\cdot\mathbf t_2(\theta)`):

    .. math::
        \int \big(m\,\eta' + q\,\mathbf v'\cdot\mathbf t_2(\theta)\big)\,ds,

    with per-element independent `m \sim N(0, k_BT\,EI/h)` (a thermal
    bending moment) and `q \sim N(0, k_BT\,N/h)` (a thermal transverse
    force), DG0 coefficients ``moment`` and ``tilt_force`` refreshed every
    (sub)step, and ``dx`` the one-point rule. ``theta``: the rotation whose
    normal t2 carries the transverse force — the end-of-step state (a follower
    load; the time step passes its unknown θ).
    """
    _, t2 = reissner.director_frame(theta)
    dv_ds = reissner.reference_tangent_derivative(v, t0)
    d_eta = reissner.reference_tangent_derivative(eta, t0)
    return (moment * d_eta + tilt_force * ufl.dot(dv_ds, t2)) * dx


def soft_stiffness(v, eta, dv, deta, theta_n, t0, EI, tension, dx):
    r"""The bilinear form `K_{soft}` whose `k_BT` multiple is the covariance of
    `stiffness_noise_work`'s load (for tests and the linear analysis)."""
    _, t2 = reissner.director_frame(theta_n)
    gamma = ufl.dot(reissner.reference_tangent_derivative(v, t0), t2)
    d_gamma = ufl.dot(reissner.reference_tangent_derivative(dv, t0), t2)
    bend = EI * reissner.reference_tangent_derivative(eta, t0)
    return (bend * reissner.reference_tangent_derivative(deta, t0) + tension * gamma * d_gamma) * dx


def transverse_curvature_stiffness(v, dv, theta_n, curvature, dx):
    r"""The potential's part of `K_{soft}` (docs/dynamics.md, Eq. (D19)).

    `\int k_\perp\,(\mathbf v\cdot\mathbf t_2)(d\mathbf v\cdot\mathbf t_2)\,ds` with
    the nodal rule ``dx``, `k_\perp = \mathbf t_2\cdot\nabla\nabla V\,\mathbf t_2` at
    `\theta_n` (a P1 ``curvature``).
    """
    _, t2 = reissner.director_frame(theta_n)
    return curvature * ufl.dot(v, t2) * ufl.dot(dv, t2) * dx


def shear_soft_stiffness(v, eta, dv, deta, theta_n, t0, GAs, dx):
    r"""The shear stiffness as a part of `K_{soft}` of the banded impulse:
    `\int GA_s\,(\gamma - \eta)(d\gamma - d\eta)\,ds`, `\gamma = \mathbf v'\cdot
    \mathbf t_2(\theta_n)` (the linearised shear strain; one-point rule ``dx``).

    With it the string stiffness of a compressed element is bounded below by the
    drag of the shape it turns, and `C + \tfrac12\Delta t K_{soft}` stays positive
    for `\Delta t\,N^2 < 8\,EI\,\zeta_\perp` (docs/dynamics.md, Eq. (D19)).
    """
    _, t2 = reissner.director_frame(theta_n)
    shear = ufl.dot(reissner.reference_tangent_derivative(v, t0), t2) - eta
    d_shear = ufl.dot(reissner.reference_tangent_derivative(dv, t0), t2) - deta
    return GAs * shear * d_shear * dx
