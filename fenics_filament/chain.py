r"""The FE chain linearised about a static state: K, C, G and mode functionals.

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


def excess_length_hessian(system, free) -> np.ndarray:
    """G of Eq. (D9) on the free dofs (one filament or several: the sum over all)."""
    w = system.w
    uy_s = reference_tangent_derivative(w[1], system.t0)
    quadratic = (uy_s * w[2] - 0.5 * w[2] ** 2) * system.dx_reduced
    G = dense(ufl.derivative(ufl.derivative(quadratic, w), w))
    return G[np.ix_(free, free)]


def sine_mode_functionals(stepper, free, modes) -> np.ndarray:
    r"""Rows a_n with :math:`u_n = a_n\cdot y`: discrete sine amplitudes of u_y (one filament).

    :math:`u_n = (2/N)\sum_i u_y(s_i)\sin(n\pi s_i/L_0)` over the N elements'
    nodes, the inverse of :math:`u_y(s_i) = \sum_n u_n \sin(n\pi s_i/L_0)`.
    """
    system = stepper.system
    f = system.filament
    V, _ = system.W.sub(1).collapse()
    s = V.tabulate_dof_coordinates()[:, 0] - f.origin[0]
    index = {int(d): k for k, d in enumerate(free)}
    A = np.zeros((len(modes), len(free)))
    for row, n in enumerate(modes):
        for dof, si in zip(stepper.uy, s, strict=True):
            if int(dof) in index:
                A[row, index[int(dof)]] = 2.0 / f.elements * np.sin(n * np.pi * si / f.length)
    return A


def thermal_reference(scene) -> dict | None:
    r"""The analytic ⟨ΔL⟩ a V0 = 0 Brownian run of ``scene`` should reproduce.

    For filaments with no potential, linearised about their static
    equilibrium (end loads only): ⟨ΔL⟩ per filament from

    - ``chain_implicit_euler``: the exact stationary mean of implicit Euler at
      the scene's Δt for the FE chain the stepper assembles
      (:func:`fenics_filament.theory.thermal.implicit_euler_mean_quadratic`),
      what the run must match within its error bar;
    - ``chain_gibbs``: the same chain's Boltzmann mean (Δt → 0);
    - ``continuum``: equipartition, ΔL_T = Σ k_BT / (2(κ z_n² + τ))
      (:func:`fenics_filament.theory.thermal.thermal_excess_length`), for a
      pinned–roller filament under a tension τ = ``scene.end_tension`` > 0.

    Each includes the static ΔL (the axial stretch −τL0/EA). None for a scene
    with a potential or at T = 0. The linearised chain has a stationary
    distribution only if it is stable, so ``{"note": reason}`` (no values)
    when the supports leave a rigid-body motion free (free–free,
    pinned–free, roller–free, …) or the stiffness K about the static state
    is not positive definite (e.g. a roller compressed beyond buckling).
    Costs one dense generalised eigenproblem of the system's size (about a
    second at 400 elements).
    """
    from fenics_filament.beam import FilamentSystem
    from fenics_filament.dynamics import BrownianStepper
    from fenics_filament.scene import _fixes_rigid_motion
    from fenics_filament.static import solve_static
    from fenics_filament.theory import thermal

    if scene.potential is not None or scene.environment.temperature == 0 or scene.is_static:
        return None
    left, right = scene.supports.left, scene.supports.right
    if not _fixes_rigid_motion(left, right):
        return {
            "note": f"no reference: supports left={left.type}, right={right.type} leave a "
            "rigid-body motion free (no stationary distribution of the linearised chain)"
        }
    single = scene.filament.__class__(**{**scene.filament.__dict__, "count": 1})
    system = FilamentSystem(single, scene.supports)
    solve_static(system, scene.solver)
    static = float(system.excess_length()[0])
    dt = scene.time.dt
    stepper = BrownianStepper(
        system, scene.environment, scene.drag, dt, scene.solver, name="reference"
    )
    K, C, free = stepper.linearisation()
    try:
        np.linalg.cholesky(K)
    except np.linalg.LinAlgError:
        lowest = float(np.linalg.eigvalsh(K)[0])
        return {
            "note": "no reference: the stiffness linearised about the static state is not "
            f"positive definite (lowest eigenvalue {lowest:.3g}; compressed beyond buckling?)",
            "static": static,
        }
    G = excess_length_hessian(system, free)
    out = {
        "static": static,
        "chain_implicit_euler": static
        + thermal.implicit_euler_mean_quadratic(K, C, G, stepper.kT, dt),
        "chain_gibbs": static + thermal.chain_gibbs_mean_quadratic(K, G, stepper.kT),
        "note": "per filament, V0 = 0, linearised about the static state",
    }
    tau = scene.end_tension
    if left.type == "pinned" and tau is not None and tau > 0:
        out["continuum"] = static + thermal.thermal_excess_length(
            scene.filament.length, scene.filament.bending_stiffness, tau, stepper.kT
        )
    return out
