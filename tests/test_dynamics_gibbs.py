"""``implicit_euler_gibbs``: implicit Euler whose stationary law is Gibbs at any Δt (Eq. (D14)).

1. Linear analysis on the assembled chain: with the soft-stiffness thermal loads
   (covariance k_BT K_soft) the discrete Lyapunov solution of the linearised step
   is the chain's Gibbs covariance at every Δt; without them it is implicit Euler's.
2. The nonlinear beam, the main job's filament (400 elements, τ = 1 pN, 293 K,
   Δt = 0.01 s): equipartition of sine modes whose λΔt spans 0.02 … 7e5, and
   ⟨ΔL⟩ against the chain's Gibbs value, where implicit Euler is > 10 SE low.
"""

import dolfinx_solver  # noqa: F401  (before dolfinx)

import numpy as np
import pytest
from conftest import ar1_mean_square_stderr, assert_apart, assert_within, pinned_roller_scene

from fenics_filament.analysis.statistics import mean_and_error
from fenics_filament.ensemble.runner import run_scene
from fenics_filament.ensemble.tasks import brownian_stepper
from fenics_filament.fe.linearisation import excess_length_hessian, sine_mode_functionals
from fenics_filament.theory import thermal

TAU = 1.0  # pN


def _scene(elements=20, length=4.0, dt=0.01, scheme="implicit_euler_gibbs", count=1, steps=10):
    return pinned_roller_scene(
        TAU,
        filament={"length": length, "elements": elements, "count": count},
        time={"dt": dt, "steps": steps, "burn_in": min(500, steps // 5), "scheme": scheme},
        solver={"rtol": 1e-6},
        ensemble={"seed": 5},
        output={"xdmf": False},
    )


def _stepper(scene, seed=3):
    stepper = brownian_stepper(scene, solver=scene.solver, seed=seed)
    return stepper.system, stepper


@pytest.mark.parametrize("dt", [1e-3, 1e-2, 1e-1])
def test_linearised_step_is_gibbs_at_any_dt(dt):
    """⟨ΔL⟩ of the linearised chain, 20 elements of 4 µm (λΔt ~ 1e-2 … 1e9): Gibbs to 1e-4.

    The soft-stiffness noise covers bending and the tension's string stiffness;
    what it leaves out (the stiff axial and shear parts, the difference between
    the Reissner geometric stiffness and the string form off the shear
    constraint) acts on modes that carry no ΔL.
    """
    system, stepper = _stepper(_scene(dt=dt))
    K, C, free = stepper.linearisation()
    K_noise = stepper.noise_stiffness()
    G = excess_length_hessian(system, free)
    kT = stepper.kT
    gibbs = thermal.chain_gibbs_mean_quadratic(K, G, kT)
    S = thermal.implicit_euler_lyapunov_covariance(K, C, kT, dt, K_noise=K_noise)
    assert abs(0.5 * float(np.sum(G * S)) / gibbs - 1) < 1e-4
    euler = thermal.implicit_euler_mean_quadratic(K, C, G, kT, dt)
    assert euler / gibbs < 0.97  # the bias the extra noise removes
    assert 0.5 * float(
        np.sum(G * thermal.implicit_euler_lyapunov_covariance(K, C, kT, dt))
    ) == pytest.approx(euler, rel=1e-5)


def test_equipartition_mode_by_mode_on_the_main_job_filament():
    """⟨u_n²⟩ of sine modes n = 1 … 360 of the paper's filament at Δt = 0.01 s, 2000 steps.

    Against the chain's Gibbs variances a_n·(k_BT K⁻¹)·a_n, each within 4 of its
    own block-averaged standard errors; where the blocks have no plateau (mode 1,
    whose τ_int ≈ 25 steps is long against 1900 samples) within 4 of the larger of
    that and the error of a linear mode of its rate (`ar1_mean_square_stderr`).
    λΔt runs from 0.02 (n = 1) to ~4e5 (n = 360); implicit Euler would give
    1/(1 + λΔt/2) of Gibbs, below 0.5 from n = 5 on (its errors are ~2 % there:
    the test can fail it many times over).
    The last modes below the mesh's limit (n ≳ 0.95 N: 0.64 of Gibbs at n = 390,
    0.015 at 399, measured) are shear-dominated zig-zags, stiff modes that the
    soft-stiffness noise leaves to implicit Euler; they carry < 0.3 % of ⟨ΔL⟩.
    """
    modes = (1, 2, 3, 5, 8, 16, 32, 64, 128, 256, 360)
    scene = _scene(elements=400, length=20.0, dt=0.01)
    system, stepper = _stepper(scene, seed=8)
    static = system.w.x.array.copy()
    K, C, free = stepper.linearisation()
    A = sine_mode_functionals(system, free, modes)
    gibbs = np.einsum("ni,ij,nj->n", A, thermal.chain_gibbs_covariance(K, stepper.kT), A)
    lam = thermal.implicit_euler_mode_variances(K, C, stepper.kT, 0.01)[0]
    assert lam[0] * 0.01 < 0.05 and lam[-1] * 0.01 > 1e5  # the chain's λΔt range
    amplitudes = []
    for k in range(2000):
        stepper.step(k)
        if k >= 100:
            amplitudes.append(A @ (system.w.x.array - static)[free])
    u2 = np.array(amplitudes) ** 2
    for i, n in enumerate(modes):
        est = mean_and_error(u2[:, i])
        if not est["plateau"]:  # mode 1: 1900 steps ≈ 80 τ_int, too short for blocks
            model = ar1_mean_square_stderr(gibbs[i], 1 / (1 + lam[n - 1] * 0.01), u2.shape[0])
            est = {**est, "stderr": max(est["stderr"], model), "plateau": None}
        assert_within(est, gibbs[i], what=f"<u_{n}^2>")
        if n >= 5:
            assert est["stderr"] / gibbs[i] < 0.1  # sharp where implicit Euler is < 0.5
    assert stepper.statistics.max_depth <= 1


def test_main_job_filament_matches_gibbs_and_implicit_euler_does_not(tmp_path):
    """The main job's filament (5 per system, 400 elements, τ = 1 pN, 293 K, Δt = 0.01 s).

    ``implicit_euler_gibbs``: ⟨ΔL⟩ within 4 correlated standard errors
    (stderr_thermal) of the chain's Gibbs value plus 2 % of it, the bias budget of
    the scheme at this mesh and step (the frozen-constraint effect, predicted
    +1.4 % as Δt → 0 at 400 elements and measured +1.3 ± 0.3 %, docs/dynamics.md);
    the paper's implicit Euler in the same set-up more than 10 of its standard
    errors below it (it is 74 % low).
    """
    gibbs = run_scene(_scene(400, 20.0, 0.01, count=5, steps=2000), tmp_path / "g")
    euler = run_scene(_scene(400, 20.0, 0.01, "implicit_euler", count=5, steps=600), tmp_path / "e")
    g, e = gibbs["excess_length"], euler["excess_length"]
    reference = gibbs["theory"]["chain_gibbs"]
    assert gibbs["theory"]["chain_scheme"] == reference
    assert_within((g["mean"], g["stderr_thermal"]), reference, budget=0.02 * reference)
    assert e["mean"] < reference
    assert_apart((e["mean"], e["stderr_thermal"]), reference, 10)
    assert euler["theory"]["deviation_in_stderr"] == pytest.approx(
        (e["mean"] - euler["theory"]["chain_implicit_euler"]) / e["stderr_thermal"]
    )


def test_coarse_mesh_plus_unresolved_modes_gives_the_continuum(tmp_path):
    """40 elements of the paper's filament at Δt = 0.01 s: the chain's Gibbs ⟨ΔL⟩ is only
    0.0405 µm of the continuum 0.0845 µm; adding the exact equilibrium contribution of
    the modes the mesh does not carry (continuum − chain Gibbs at V0 = 0) must give the
    continuum within 4 of the run's standard errors (stderr_thermal, 5 × 7500 steps)
    plus 1 % of it: the scheme's own bias at this mesh and step, +1.3 … +2 % of the
    resolved ΔL (≤ 1 % of the total), the frozen-constraint (Fixman) effect measured
    and derived in docs/dynamics.md. Without the correction the error is ~50 %.
    """
    scene = _scene(40, 20.0, 0.01, count=5, steps=8000)
    summary = run_scene(scene, tmp_path)
    el, theory = summary["excess_length"], summary["theory"]
    continuum = theory["continuum"]
    assert continuum - theory["chain_gibbs"] > 0.4 * continuum
    corrected = (el["mean_with_unresolved_modes"], el["stderr_thermal"])
    assert_within(corrected, continuum, budget=0.01 * continuum, what="corrected <dL>")
    assert abs(el["mean"] - continuum) > 0.4 * continuum  # the correction is what matters
