"""The potential's virtual work (Eq. eq:sim_virtual_work_pot) in the weak form.

- the assembled force is the derivative of the assembled energy, and the Jacobian
  term the derivative of the force (central finite differences);
- Newton with the Hessian term converges quadratically, without it linearly;
- one realisation, small V0: the nonlinear FE ΔL equals the linear response of
  that realisation's own force modes, converging with the elements.
"""

import dolfinx_solver  # noqa: F401  (before dolfinx)
from petsc4py import PETSc

import dolfinx.fem.petsc
import numpy as np
import pytest
from dolfinx import fem

from fenics_filament.fe.coupling import PotentialCoupling
from fenics_filament.fe.problem import static_residual
from fenics_filament.fe.system import FilamentSystem
from fenics_filament.physics.athermal import CoupledStaticSolver
from fenics_filament.physics.static import StaticSolver
from fenics_filament.potentials import PotentialParameters, sample_field
from fenics_filament.scene import Filament, Solver, Support, Supports
from fenics_filament.theory.ensemble import force_modes, linear_response_excess_length

V0_PAPER = 1.0 / 256**2  # pN
L0 = 5.0
KAPPA_BENDING = 0.0125  # pN µm²
E = 1.3e10


def paper_potential(amplitude=V0_PAPER, seed=7):
    """Force controlled, sine box edge y = 0 with Lx = L0 (Eq. force-variance setting)."""
    return PotentialParameters(
        kind="force_controlled",
        amplitude=amplitude,
        correlation_length=1.0,
        box=(L0, 20.0),
        modes=(40, 160),
        seed=seed,
    )


def filament(elements, kappa=None, area=1.9e-5):
    inertia = 4.3e-12 if kappa is None else kappa / E
    return Filament(length=L0, elements=elements, area=area, inertia=inertia)


def supports(tau):
    return Supports(left=Support("pinned"), right=Support("roller", force=(tau, 0.0)))


def test_force_and_hessian_are_derivatives():
    """FD of the assembled energy = assembled force; FD of the force = Jacobian term."""
    params = paper_potential(amplitude=1e-2)
    system = FilamentSystem(filament(20), supports(0.0))
    coupling = PotentialCoupling(system, sample_field(params, 0))
    rng = np.random.default_rng(1)
    w = system.w.x.array
    w[:] = 0.05 * rng.standard_normal(w.size)  # a curved, displaced state (µm, rad)
    w0 = w.copy()
    d = rng.standard_normal(w.size)

    residual = fem.form(coupling.residual())
    jacobian = fem.form(coupling.jacobian())

    def force():
        coupling.update(system.w.x.array)
        b = dolfinx.fem.petsc.assemble_vector(residual)
        out = b.array.copy()
        b.destroy()
        return out

    def energy_at(x):
        system.w.x.array[:] = x
        return coupling.energy()

    def force_at(x):
        system.w.x.array[:] = x
        return force()

    b0 = force_at(w0)
    coupling.update(w0)
    A = dolfinx.fem.petsc.assemble_matrix(jacobian)
    A.assemble()
    Ad = A.createVecLeft()
    x = A.createVecRight()
    x.array[:] = d
    A.mult(x, Ad)

    h = 1e-5
    dE = (energy_at(w0 + h * d) - energy_at(w0 - h * d)) / (2 * h)
    assert dE == pytest.approx(b0 @ d, rel=1e-8)
    db = (force_at(w0 + h * d) - force_at(w0 - h * d)) / (2 * h)
    assert np.max(np.abs(db - Ad.array)) <= 1e-7 * np.max(np.abs(Ad.array))
    # The θ dofs carry no potential force.
    theta = np.asarray(system.node_dofs[:, 2])
    assert np.all(b0[theta] == 0.0)


def _solve_with_steps(system, field, with_hessian):
    params = Solver(max_iterations=100)
    coupling = PotentialCoupling(system, field)
    steps = []

    def monitor(snes, iteration, norm):
        if iteration > 0:
            steps.append(snes.getSolutionUpdate().norm(PETSc.NormType.INFINITY))

    solver = StaticSolver(
        system,
        params,
        coupling,
        # False: UFL's derivative of the force term, blind to the Hessian of V
        potential_hessian=with_hessian,
        monitor=monitor,
    )
    result = solver.solve()
    return result.newton_iterations, steps


def test_newton_converges_quadratically():
    """Step norms: s_{k+1} <= C s_k² with the Hessian term; linear rate without it."""
    field = sample_field(paper_potential(amplitude=1e-3, seed=2024), 0)
    its, steps = _solve_with_steps(
        FilamentSystem(filament(50, kappa=KAPPA_BENDING), supports(0.006)), field, True
    )
    its_plain, steps_plain = _solve_with_steps(
        FilamentSystem(filament(50, kappa=KAPPA_BENDING), supports(0.006)), field, False
    )
    above = [s for s in steps if s > 1e-10]
    s_k, s_next = above[-2], above[-1]
    assert s_k < 1e-4
    assert s_next <= 10.0 * s_k**2, steps  # quadratic
    tail = np.array(steps_plain[-6:])
    rates = tail[1:] / tail[:-1]
    assert np.all((rates > 0.05) & (rates < 0.9)), steps_plain  # linear
    assert its_plain > its + 3


@pytest.mark.parametrize("tau, kappa", [(0.006, None), (0.0, KAPPA_BENDING)])
def test_single_realisation_matches_linear_response(tau, kappa):
    """Sine box edge (∂_xV = 0 on the line: no axial force at first order), V0/4.

    The geometric ΔL (contour minus projection, no axial stretch) against
    Σ (L0/4) z_n² f_n² / (κ z_n⁴ + τ z_n²)² of this realisation's own f_n.
    Relative error = O(h²) + O(V0²): measured 2.9e-3, 7.3e-4, 1.8e-4, 4.7e-5
    (τ = 0.006) for 25, 50, 100, 200 elements.
    """
    params = paper_potential(amplitude=V0_PAPER / 4)
    field = sample_field(params, 3)
    kappa_value = kappa if kappa is not None else E * 4.3e-12
    fn = force_modes(field, L0, 256)
    expected = linear_response_excess_length(fn**2, L0, kappa_value, tau)
    errors = []
    for elements in (25, 50, 100, 200):
        system = FilamentSystem(filament(elements, kappa), supports(tau))
        solver = CoupledStaticSolver(system, field, Solver())
        solver.solve()
        dl = system.geometric_excess_length()[0]
        errors.append(abs(dl / expected - 1))
    assert errors[-1] < 3e-4, errors
    assert all(a > b for a, b in zip(errors, errors[1:], strict=False)), errors
    assert errors[0] / errors[2] > 8, errors  # second order in h


def test_coupling_absent_without_potential():
    """A scene without a potential never builds a potential term (run_static path)."""

    system = FilamentSystem(filament(4), supports(0.006))
    F = static_residual(system)
    names = {c.name for c in F.coefficients()}
    assert not {"grad_V", "hess_V", "potential"} & names


def test_update_accepts_petsc_vec_and_reuses_evaluations():
    system = FilamentSystem(filament(4), supports(0.0))
    coupling = PotentialCoupling(system, sample_field(paper_potential(), 0))
    n = coupling.evaluations
    coupling.update(system.w.x.petsc_vec)
    assert coupling.evaluations == n  # same positions: cached
    system.w.x.array[system.node_dofs[:, 1]] = 0.1
    coupling.update(system.w.x.petsc_vec)
    assert coupling.evaluations == n + 1
    expected = coupling.field.gradient(system.node_coordinates + [0.0, 0.1])
    got = coupling.grad_V.x.array.reshape(-1, 2)
    assert np.allclose(np.sort(got[:, 1]), np.sort(expected[:, 1]), rtol=1e-13, atol=0)
