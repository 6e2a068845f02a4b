"""The split midpoint scheme (docs/dynamics.md, Eqs. (D11)–(D13)).

1. Linear analysis on the assembled chain: the stationary covariance of the
   linearised step (end-of-step stiff section forces K_end, midpoint bending
   and geometric stiffness K_mid), by a discrete Lyapunov solve, is the
   chain's Gibbs covariance k_BT K⁻¹ at every Δt, where implicit Euler
   falls short by the factor 1/(1 + λΔt/2) per mode.
2. The nonlinear beam: equipartition of the sine modes at a Δt where most
   modes have λΔt ≫ 1, against the same chain's Gibbs variances.
"""

import dolfinx_solver  # noqa: F401  (before dolfinx)

import numpy as np
import pytest
from conftest import ar1_mean_square_stderr, assert_within, pinned_roller_scene

from fenics_filament.analysis.statistics import mean_and_error
from fenics_filament.ensemble.tasks import brownian_stepper
from fenics_filament.fe.linearisation import excess_length_hessian, sine_mode_functionals
from fenics_filament.fe.system import FilamentSystem
from fenics_filament.physics.static import solve_static
from fenics_filament.theory import thermal

TAU = 1.0  # pN


def _chain(elements=20, length=4.0, dt=0.01, scheme="midpoint", seed=3):
    scene = pinned_roller_scene(
        TAU,
        filament={"length": length, "elements": elements},
        time={"dt": dt, "steps": 10, "scheme": scheme},
        solver={"rtol": 1e-8},
    )
    system = FilamentSystem(scene.filament, scene.supports)
    solve_static(system, scene.solver)
    stepper = brownian_stepper(scene, solver=scene.solver, seed=seed, system=system)
    return scene, system, stepper


@pytest.mark.parametrize("dt", [1e-3, 1e-2, 1e-1])
def test_linearised_split_midpoint_is_gibbs_at_any_dt(dt):
    """⟨ΔL⟩ of the linearised chain: split midpoint = Gibbs to 1e-4, implicit Euler far below.

    At 20 elements of a 4 µm filament λΔt spans ~1e-2 … 1e3 (bending) and up to
    ~1e9 (axial); the stiff parts at t_{n+1} shift ⟨ΔL⟩ only through the
    shear/axial fluctuations, O(N kT/GA_s) ~ 1e-6 of it.
    """
    _, system, stepper = _chain(dt=dt)
    K_end, K_mid, C, free = stepper.linearisation_split()
    K = K_end + K_mid
    K = 0.5 * (K + K.T)
    G = excess_length_hessian(system, free)
    kT = stepper.kT
    gibbs = thermal.chain_gibbs_mean_quadratic(K, G, kT)
    S = thermal.split_midpoint_lyapunov_covariance(K_end, K_mid, C, kT, dt)
    midpoint = 0.5 * float(np.sum(G * S))
    euler = thermal.implicit_euler_mean_quadratic(K, C, G, kT, dt)
    assert abs(midpoint / gibbs - 1) < 1e-4, (midpoint, gibbs)
    assert euler / gibbs < 0.97  # the bias the midpoint removes (0.3-0.9 here)
    # And K_mid is what carries it: the same chain with everything at t_{n+1} is implicit Euler.
    S_ie = thermal.split_midpoint_lyapunov_covariance(K, 0 * K, C, kT, dt)
    assert 0.5 * float(np.sum(G * S_ie)) == pytest.approx(euler, rel=1e-5)


def test_equipartition_mode_by_mode_at_large_dt():
    """Sine-mode variances ⟨u_n²⟩ of the nonlinear beam at Δt = 0.01 s against the chain's Gibbs
    variances a_n·(kT K⁻¹)·a_n, for modes n = 1 … 12 whose λΔt spans ~0.5 … 1e3.

    Each mode's variance is estimated with its block-averaged error (u_n² is a
    correlated series; where its blocks have no plateau, the larger of that and the
    error of a linear mode of its rate, `ar1_mean_square_stderr`); the tolerance is
    4 standard errors per mode. Implicit
    Euler at this Δt gives 1/(1 + λΔt/2) of Gibbs: < 0.5 for n ≥ 3, so the test
    has the power to fail a first-order scheme.
    """
    modes = tuple(range(1, 13))
    scene, system, stepper = _chain(elements=24, length=4.0, dt=0.01, seed=11)
    static = system.w.x.array.copy()
    K, C, free = stepper.linearisation()
    A = sine_mode_functionals(system, free, modes)
    gibbs = np.einsum("ni,ij,nj->n", A, thermal.chain_gibbs_covariance(K, stepper.kT), A)
    lam = np.sort(np.real(np.linalg.eigvals(np.linalg.solve(C, K))))[: len(modes)]
    steps, burn = 6000, 200
    amplitudes = []
    for k in range(steps):
        stepper.step(k)
        if k >= burn:
            amplitudes.append(A @ (system.w.x.array - static)[free])
    u2 = np.array(amplitudes) ** 2
    for i, n in enumerate(modes):
        est = mean_and_error(u2[:, i])
        if not est["plateau"]:  # a slow mode: too few correlation times for blocks
            x = lam[i] * 0.01
            model = ar1_mean_square_stderr(gibbs[i], (1 - x / 2) / (1 + x / 2), u2.shape[0])
            est = {**est, "stderr": max(est["stderr"], model), "plateau": None}
        assert_within(est, gibbs[i], what=f"<u_{n}^2> (lambda dt = {lam[i] * 0.01:.3g})")
    assert lam[0] * 0.01 < 1 and lam[len(modes) - 1] * 0.01 > 100
