"""The step's thermal loads in C (physics/step_noise.py, fe/compiled.py) against numpy's.

In a potential the whole thermal impulse of an ``implicit_euler_gibbs`` (sub)step is
drawn from banded Cholesky factors of 2kTh(C + ½hK_soft) (docs/dynamics.md, Eq.
(D19)). `CompiledBandedImpulse` computes it in one C call (K_soft from the FFCx
kernel of the stepper's own form, its own banded Cholesky); the reference is the
dolfinx-assembled, scipy-factored ``_banded_impulse``; the quasi-static axial force
and transverse curvature K_soft is taken about (`CompiledQuasiStaticBalance`) are
compared with `QuasiStaticBalance.axial_force` and numpy's. Same random numbers, same
data: the two loads agree to round-off, and trajectories driven by them take the
same Newton iterations and stay together to round-off. Deterministic: no statistics.
"""

import dolfinx_solver  # noqa: F401

import numpy as np
import pytest
from conftest import COARSE_EXPONENTIAL, SUPPORT_PAIRS

from fenics_filament.ensemble.tasks import brownian_evaluation, brownian_stepper
from fenics_filament.scene import scene_from_mapping

SUPPORTS = SUPPORT_PAIRS
POTENTIAL = COARSE_EXPONENTIAL


def _stepper(supports, count, elements=20):
    scene = scene_from_mapping(
        {
            "filament": {"length": 20.0, "elements": elements, "count": count, "spacing": 10.0},
            "supports": SUPPORTS[supports],
            "time": {"dt": 0.01, "steps": 10},
            "solver": {"rtol": 1e-6},
            "potential": {**POTENTIAL, "evaluation": "hermite_table"},
        }
    )
    return brownian_stepper(scene, brownian_evaluation(scene.potential), seed=3)


def _thermal_load(stepper, step, compiled):
    """The (sub)step's whole thermal load at the current state, by either path."""
    saved = stepper._compiled_impulse
    if not compiled:
        stepper._compiled_impulse = None
    try:
        stepper.w_n.x.array[:] = stepper.system.w.x.array
        stepper.set_thermal_load(stepper.noise.increment(step), stepper.step_size)
        stepper.set_stiffness_noise(step, ())
    finally:
        stepper._compiled_impulse = saved
    return stepper.thermal.x.array.copy()


@pytest.mark.parametrize("supports", sorted(SUPPORTS))
@pytest.mark.parametrize("count", [1, 3])
def test_compiled_banded_impulse_is_scipys_to_round_off(supports, count):
    stepper = _stepper(supports, count)
    assert stepper.banded_noise and stepper._compiled_impulse is not None
    for k in range(5):  # states away from the start, where K_soft moves with the shape
        stepper.step(k)
        reference = _thermal_load(stepper, 100 + k, compiled=False)
        fast = _thermal_load(stepper, 100 + k, compiled=True)
        assert np.abs(fast - reference).max() <= 1e-13 * np.abs(reference).max()


@pytest.mark.parametrize("supports", sorted(SUPPORTS))
def test_compiled_quasi_static_balance_is_numpys_to_round_off(supports):
    """N_e and the transverse curvature of set_reference_tension, in C and in numpy."""
    stepper = _stepper(supports, 3)
    assert stepper._compiled_balance is not None
    for k in range(5):
        stepper.step(k)
        out = {}
        for compiled in (True, False):
            saved = stepper._compiled_balance
            if not compiled:
                stepper._compiled_balance = None
            stepper.set_reference_tension()
            stepper._compiled_balance = saved
            out[compiled] = (
                stepper.reference_tension.x.array.copy(),
                stepper.transverse_curvature.x.array.copy(),
            )
        for fast, reference in zip(out[True], out[False], strict=True):
            assert np.abs(fast - reference).max() <= 1e-12 * np.abs(reference).max()


def test_trajectories_on_the_compiled_impulse_are_scipys():
    """50 steps, 2 filaments: identical Newton iterations, max |Δw| < 1e-10."""
    runs = {}
    for compiled in (True, False):
        stepper = _stepper("pinned-roller", 2)
        if not compiled:
            stepper._compiled_impulse = stepper._compiled_balance = None
        iterations, states = [], []
        for k in range(50):
            before = stepper.statistics.newton_iterations
            stepper.step(k)
            iterations.append(stepper.statistics.newton_iterations - before)
            states.append(stepper.system.w.x.array.copy())
        runs[compiled] = (iterations, np.array(states))
    assert runs[True][0] == runs[False][0]
    assert np.abs(runs[True][1] - runs[False][1]).max() < 1e-10


def test_thermal_load_in_c_is_numpys_bit_for_bit(monkeypatch):
    """set_thermal_load (Eq. (D5)) on node blocks: the C loop and numpy's strided views."""
    from fenics_filament.physics import step_noise

    stepper = _stepper("clamped-free", 3)
    stepper.step(0)
    stepper.w_n.x.array[:] = stepper.system.w.x.array
    dW = stepper.noise.increment(1)
    assert stepper._block_weight is not None and step_noise.thermal_load_kernel() is not None
    stepper.set_thermal_load(dW, 0.005)
    fast = stepper.thermal.x.array.copy()
    monkeypatch.setattr(step_noise, "thermal_load_kernel", lambda: None)
    stepper.thermal.x.array[:] = 0.0
    stepper.set_thermal_load(dW, 0.005)
    np.testing.assert_array_equal(fast, stepper.thermal.x.array)
    assert np.abs(fast).max() > 0
