r"""Planar geometrically exact Reissner beam: the weak forms, in pure UFL.

Nothing here knows about a mesh, a solver or a scene: every function takes
UFL objects (coefficients, test functions, constants, measures) and returns
UFL expressions or forms. The FE side (`fenics_filament.fe.system`) builds
the spaces and the measures and hands them in.

Kinematics (docs/conventions.md, "The filament"). The reference configuration is
straight, with unit tangent `\mathbf t_0` (the mesh direction) and
arclength `s`. Unknowns: displacement `\mathbf u = (u_x, u_y)`
and cross-section rotation `\theta`, measured from the x axis. The
current centreline is `\mathbf r = \mathbf X + \mathbf u`, the
cross-section frame `\mathbf t_1 = (\cos\theta, \sin\theta)`,
`\mathbf t_2 = (-\sin\theta, \cos\theta)`, and the material strains

.. math::
    \Gamma_1 = \mathbf r'\cdot\mathbf t_1 - 1, \qquad
    \Gamma_2 = \mathbf r'\cdot\mathbf t_2, \qquad
    K = \theta' .

Stored energy per unit reference length
`\tfrac12 EA\,\Gamma_1^2 + \tfrac12 GA_s\,\Gamma_2^2 + \tfrac12 EI\,K^2`.

Locking. With P1 interpolation of (u, θ) the axial and shear strains are
integrated with the one-point (midpoint) rule: uniformly reduced
integration, the classic cure of shear and membrane locking for two-node
Reissner elements. The bending strain θ' is constant on a P1 element, so the
one-point rule integrates it exactly as well; the whole elastic energy then
uses ``quadrature_degree = 0``. The convergence tests in
``tests/test_beam_static.py`` show that the cure works down to the paper's
slenderness (EA L²/EI ≈ 1.8·10⁹).
"""

import ufl


def reference_tangent_derivative(f, t0):
    r"""Derivative `df/ds` along a straight reference line with tangent ``t0``.

    On an interval mesh embedded in the plane, ``ufl.grad`` is the tangential
    gradient `(df/ds)\,\mathbf t_0`; contracting with ``t0`` gives
    `df/ds` for scalar and vector ``f`` alike.
    """
    return ufl.dot(ufl.grad(f), t0)


def director_frame(theta):
    r"""Cross-section frame `(\mathbf t_1, \mathbf t_2)` for rotation ``theta``."""
    t1 = ufl.as_vector((ufl.cos(theta), ufl.sin(theta)))
    t2 = ufl.as_vector((-ufl.sin(theta), ufl.cos(theta)))
    return t1, t2


def material_strains(u, theta, t0):
    r"""Axial, shear and bending strains `(\Gamma_1, \Gamma_2, K)` (docs/conventions.md)."""
    dr_ds = t0 + reference_tangent_derivative(u, t0)
    t1, t2 = director_frame(theta)
    axial = ufl.dot(dr_ds, t1) - 1
    shear = ufl.dot(dr_ds, t2)
    curvature = reference_tangent_derivative(theta, t0)
    return axial, shear, curvature


def strain_variations(u, theta, v, eta, t0):
    r"""Variations `(\delta\Gamma_1, \delta\Gamma_2, \delta K)` in the direction ``(v, eta)``.

    `\delta\Gamma_1 = \mathbf v'\cdot\mathbf t_1 + \eta\,\mathbf r'\cdot\mathbf t_2`,
    `\delta\Gamma_2 = \mathbf v'\cdot\mathbf t_2 - \eta\,\mathbf r'\cdot\mathbf t_1`,
    `\delta K = \eta'`.
    """
    dr_ds = t0 + reference_tangent_derivative(u, t0)
    t1, t2 = director_frame(theta)
    dv_ds = reference_tangent_derivative(v, t0)
    d_axial = ufl.dot(dv_ds, t1) + eta * ufl.dot(dr_ds, t2)
    d_shear = ufl.dot(dv_ds, t2) - eta * ufl.dot(dr_ds, t1)
    return d_axial, d_shear, reference_tangent_derivative(eta, t0)


def stored_energy_density(u, theta, t0, EA, GAs, EI):
    r"""Elastic energy per unit reference length of the Reissner beam."""
    axial, shear, curvature = material_strains(u, theta, t0)
    return 0.5 * EA * axial**2 + 0.5 * GAs * shear**2 + 0.5 * EI * curvature**2


def elastic_residual(u, theta, v, eta, t0, EA, GAs, EI, dx):
    r"""Internal virtual work `\delta\Pi_{int}` for test functions ``(v, eta)``.

    Written out from the strains rather than by differentiating the energy, so
    that the form reads as the virtual work of the section forces:

    .. math::
        \delta\Pi_{int} = \int \big(N\,\delta\Gamma_1 + Q\,\delta\Gamma_2
        + M\,\delta K\big)\,ds,

    with `N = EA\,\Gamma_1`, `Q = GA_s\,\Gamma_2`,
    `M = EI\,K` and the variations
    `\delta\Gamma_1 = \mathbf v'\cdot\mathbf t_1 + \eta\,\mathbf r'\cdot\mathbf t_2`,
    `\delta\Gamma_2 = \mathbf v'\cdot\mathbf t_2 - \eta\,\mathbf r'\cdot\mathbf t_1`,
    `\delta K = \eta'`. ``dx`` must carry the reduced (one-point) rule.
    """
    axial, shear, curvature = material_strains(u, theta, t0)
    d_axial, d_shear, d_curvature = strain_variations(u, theta, v, eta, t0)
    return (EA * axial * d_axial + GAs * shear * d_shear + EI * curvature * d_curvature) * dx


def end_load_work(end_load, v, eta, ds_end):
    r"""Virtual work of a point force and moment at a filament end.

    ``end_load`` is a 3-vector coefficient `(F_x, F_y, M)` and
    ``ds_end`` the exterior-facet (vertex) measure of that end.
    """
    return (end_load[0] * v[0] + end_load[1] * v[1] + end_load[2] * eta) * ds_end


def line_load_work(line_load, v, dx):
    r"""Virtual work `\int \mathbf q\cdot\delta\mathbf r\,ds` of a dead line load."""
    return ufl.dot(line_load, v) * dx


def elastic_jacobian_mip(u, theta, v, eta, w, dw, t0, EA, GAs, EI, section_forces, dx):
    r"""Tangent of `elastic_residual` with independent section forces (MIP Newton).

    The "mixed integration point" Newton method (Magisano, Leonetti & Garcea,
    2017) treats the axial and shear forces `(N, Q)` at the
    integration point as independent unknowns during the iterations and
    condenses them out element by element. The residual is unchanged (so is
    the converged solution); only the tangent differs from UFL's derivative:
    its geometric part uses ``section_forces`` `(N_k, Q_k)`, updated
    after every Newton step from the *linearised* strains,
    `N_{k+1} = EA\,(\Gamma_1 + d\Gamma_1[\Delta w])`, instead of
    `EA\,\Gamma_1(w_{k+1})`. For an almost inextensible beam this avoids
    the huge spurious axial forces that the nonlinearity of
    `\Gamma_1` throws up after a large rotation step:

    .. math::
        J = \int \big(EA\,d\Gamma_1\,\delta\Gamma_1 + GA_s\,d\Gamma_2\,\delta\Gamma_2
        + EI\,dK\,\delta K + N_k\,d\delta\Gamma_1 + Q_k\,d\delta\Gamma_2\big)\,ds .

    ``w`` is the state the strains depend on and ``dw`` the trial function.
    """
    strains = material_strains(u, theta, t0)
    variations = strain_variations(u, theta, v, eta, t0)
    return mip_tangent(strains, variations, w, dw, EA, GAs, EI, section_forces, dx)


def mip_tangent(strains, variations, w, dw, EA, GAs, EI, section_forces, dx):
    r"""The MIP tangent of an internal work with given strains and variations.

    The work is `\int (EA\,\Gamma_1\,\delta\Gamma_1 + GA_s\,\Gamma_2\,\delta\Gamma_2
    + EI\,K\,\delta K)\,ds`, its strains and variations expressions of ``w``.

    Exact material part, geometric part with the independent section forces
    `(N_k, Q_k)` = ``section_forces``; shared by the static/implicit-Euler
    residual and the split midpoint one (whose strains and variations are
    taken at different states).
    """
    axial, shear, curvature = strains
    d_axial, d_shear, d_curvature = variations

    def lin(expr):
        return ufl.derivative(expr, w, dw)

    material = EA * lin(axial) * d_axial + GAs * lin(shear) * d_shear
    material += EI * lin(curvature) * d_curvature
    geometric = section_forces[0] * lin(d_axial) + section_forces[1] * lin(d_shear)
    return (material + geometric) * dx


def linearised_section_forces(u, theta, w, dw, t0, EA, GAs):
    r"""Section forces `C\,(\Gamma + d\Gamma[\Delta w])` from the linearised strains.

    With ``dw`` a zero function this is just `(EA\,\Gamma_1, GA_s\,\Gamma_2)`.
    """
    axial, shear, _ = material_strains(u, theta, t0)
    return ufl.as_vector(
        (
            EA * (axial + ufl.derivative(axial, w, dw)),
            GAs * (shear + ufl.derivative(shear, w, dw)),
        )
    )
