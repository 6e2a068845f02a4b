"""V0 = 0 equilibrium of a pinned–roller filament under tension (docs/dynamics.md, "Tests").

References: the exact stationary statistics of implicit Euler for the FE
chain linearised about the static state (K, C from the forms the stepper
assembles; G of Eq. (D9)), from `fenics_filament.theory.thermal`.
Every tolerance is a multiple of the block-averaged standard error of the
sample itself; variances' errors come from the series of squares.
"""

import dolfinx_solver  # noqa: F401

import numpy as np
import pytest
from conftest import assert_apart, assert_within, pinned_roller_scene

from fenics_filament.analysis.statistics import mean_and_error
from fenics_filament.ensemble.tasks import brownian_stepper
from fenics_filament.fe.linearisation import excess_length_hessian, sine_mode_functionals
from fenics_filament.fe.system import FilamentSystem
from fenics_filament.physics.static import solve_static
from fenics_filament.theory import thermal

TAU = 1.0  # pN


def _run(dt, steps, elements=16, length=2.0, seed=3, modes=(1, 2, 3), scheme="implicit_euler"):
    scene = pinned_roller_scene(
        TAU,
        filament={"length": length, "elements": elements},
        time={"dt": dt, "steps": steps, "scheme": scheme},
    )
    system = FilamentSystem(scene.filament, scene.supports)
    solve_static(system, scene.solver)
    static = system.w.x.array.copy()
    dl_static = system.excess_length()[0]
    stepper = brownian_stepper(scene, solver=scene.solver, seed=seed, system=system)
    K, C, free = stepper.linearisation()
    G = excess_length_hessian(system, free)
    A = sine_mode_functionals(system, free, modes)
    lam, Phi, _ = thermal.implicit_euler_mode_variances(K, C, stepper.kT, dt)
    P = (C @ Phi[:, :3]).T  # C-orthonormal coordinates of the three slowest modes
    dl, un, am = [], [], []
    for k in range(steps):
        stepper.step(k)
        y = (system.w.x.array - static)[free]
        dl.append(system.excess_length()[0])
        un.append(A @ y)
        am.append(P @ y)
    burn = steps // 20
    return {
        "stepper": stepper,
        "K": K,
        "C": C,
        "G": G,
        "A": A,
        "lam": lam[:3],
        "dl_static": dl_static,
        "dl": np.array(dl[burn:]),
        "un": np.array(un[burn:]),
        "am": np.array(am[burn:]),
    }


@pytest.fixture(scope="module")
def finite_dt():
    return _run(dt=2e-3, steps=8000)


def test_excess_length_matches_implicit_euler_chain(finite_dt):
    r = finite_dt
    kT, dt = r["stepper"].kT, 2e-3
    expected = r["dl_static"] + thermal.implicit_euler_mean_quadratic(
        r["K"], r["C"], r["G"], kT, dt
    )
    gibbs = r["dl_static"] + thermal.chain_gibbs_mean_quadratic(r["K"], r["G"], kT)
    m = mean_and_error(r["dl"])
    assert_within(m, expected, what="<dL>")
    # The finite-Δt bias is resolved: the Gibbs value is far outside the error bar.
    assert_apart(m, gibbs, 10, what="<dL> against Gibbs")
    assert r["stepper"].statistics.failed_solves == 0


def test_mode_variances_match_implicit_euler_chain(finite_dt):
    r = finite_dt
    S = thermal.implicit_euler_stationary_covariance(r["K"], r["C"], r["stepper"].kT, 2e-3)
    expected = np.einsum("ni,ij,nj->n", r["A"], S, r["A"])
    for n in range(len(expected)):
        m = mean_and_error(r["un"][:, n] ** 2)
        assert_within(m, expected[n], what=f"<u_{n + 1}^2>")
        assert m["stderr"] < 0.1 * expected[n]  # the test has power
    # Mode 1 carries implicit Euler's bias 1/(1 + λ dt/2) visibly.
    gibbs = thermal.chain_gibbs_covariance(r["K"], r["stepper"].kT)
    g1 = r["A"][0] @ gibbs @ r["A"][0]
    m1 = mean_and_error(r["un"][:, 0] ** 2)
    assert_apart(m1, g1, 3, what="<u_1^2> against Gibbs")


def _equipartition(steps, power):
    dt = 1e-4
    r = _run(dt=dt, steps=steps, seed=5)
    kT = r["stepper"].kT
    slow = r["lam"] * dt < 0.05
    assert slow[0]
    for i in np.flatnonzero(slow):
        energy = r["lam"][i] * r["am"][:, i] ** 2
        m = mean_and_error(energy)
        assert m["stderr"] < power * kT  # the test has power
        assert_within(m, kT, what=f"energy of mode {i + 1}")


def test_equipartition_as_dt_to_zero():
    """Energy per slow C-orthonormal mode → k_BT as Δt → 0 (λ Δt < 0.05)."""
    _equipartition(steps=6000, power=0.2)


@pytest.mark.slow
def test_equipartition_as_dt_to_zero_long():
    _equipartition(steps=60000, power=0.05)
