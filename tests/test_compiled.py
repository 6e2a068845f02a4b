"""The compiled Newton backend (fe/compiled.py) against SNES, the reference path.

Both backends solve the same equations (the same FFCx kernels) with different
linear solvers (block-tridiagonal LU + one refinement against PETSc's block LU +
one refinement), so on the same scene and noise they must take the same Newton
iterations at every step and stay together to round-off: max |Δw| < 1e-10 over
200 steps (measured 1e-14 … 2e-13 on every case below). No statistics: the
comparison is deterministic.
"""

import itertools

import dolfinx_solver  # noqa: F401

import numpy as np
import pytest
from conftest import COARSE_EXPONENTIAL, SUPPORT_PAIRS

from fenics_filament.ensemble.tasks import brownian_evaluation, brownian_stepper
from fenics_filament.fe import compiled
from fenics_filament.fe.newton import NewtonFailure
from fenics_filament.scene import SceneError, scene_from_mapping

SUPPORTS = SUPPORT_PAIRS
POTENTIAL = COARSE_EXPONENTIAL  # a coarse table (1.2 MB): both backends read the same one
SCHEMES = ("implicit_euler_gibbs", "midpoint", "implicit_euler")


def _stepper(scheme, potential, count, supports, backend, evaluation="hermite_table"):
    table = {
        "filament": {"length": 20.0, "elements": 10, "count": count, "spacing": 10.0},
        "supports": SUPPORTS[supports],
        "time": {"dt": 0.01, "steps": 10, "scheme": scheme},
        "solver": {"rtol": 1e-6, "backend": backend},
    }
    if potential:
        table["potential"] = {**POTENTIAL, "evaluation": evaluation}
    scene = scene_from_mapping(table)
    resolved = brownian_evaluation(scene.potential) if potential else None
    return brownian_stepper(scene, resolved, seed=3)


def _trajectory(stepper, steps):
    """Newton iterations per step and the state after each step."""
    iterations, states = [], []
    for k in range(steps):
        before = stepper.statistics.newton_iterations
        stepper.step(k)
        iterations.append(stepper.statistics.newton_iterations - before)
        states.append(stepper.system.w.x.array.copy())
    return np.array(iterations), np.array(states)


def _assert_same(case, steps=200, evaluation="hermite_table"):
    snes = _stepper(*case, "snes", evaluation)
    fast = _stepper(*case, "compiled", evaluation)
    assert fast.backend == "compiled", fast.backend_note
    assert fast.problem.A.getType() == snes.problem.A.getType()  # the self-check left SNES alone
    its_snes, w_snes = _trajectory(snes, steps)
    its_fast, w_fast = _trajectory(fast, steps)
    np.testing.assert_array_equal(its_fast, its_snes)
    assert np.abs(w_fast - w_snes).max() < 1e-10
    assert fast.statistics.limited_newton_steps == snes.statistics.limited_newton_steps
    assert fast.statistics.compiled_fallbacks == 0


CASES = list(itertools.product(SCHEMES, (False, True), (1, 5), tuple(SUPPORTS)))


@pytest.mark.parametrize("case", CASES, ids=lambda c: "-".join(map(str, c)))
def test_backends_take_the_same_newton_steps(case):
    """Each scheme × {no potential, exponential} × {1, 5 filaments} × both support sets."""
    _assert_same(case)


def test_potential_without_a_table_is_evaluated_by_callback():
    """``direct`` evaluation: the coupling's own update, called back from the C loop."""
    fast = _stepper("implicit_euler_gibbs", True, 1, "pinned-roller", "compiled", "direct")
    assert fast.compiled.evaluation == "callback"
    _assert_same(("implicit_euler_gibbs", True, 1, "pinned-roller"), 50, "direct")


def test_a_failed_compiled_solve_is_solved_again_by_snes(monkeypatch):
    """Every third compiled solve forced to fail: SNES solves those, with SNES's result."""
    case = ("implicit_euler_gibbs", True, 5, "pinned-roller")
    snes = _stepper(*case, "snes")
    fast = _stepper(*case, "compiled")
    solve, calls = fast.compiled.solve, itertools.count()

    def failing():
        if next(calls) % 3 == 0:
            solve()  # moves the state: the fallback must restart from the step's start
            raise NewtonFailure("compiled", -5, 50, 1.0)
        return solve()

    monkeypatch.setattr(fast.compiled, "solve", failing)
    its_snes, w_snes = _trajectory(snes, 30)
    its_fast, w_fast = _trajectory(fast, 30)
    assert fast.statistics.compiled_fallbacks == 10
    np.testing.assert_array_equal(its_fast, its_snes)
    assert np.abs(w_fast - w_snes).max() < 1e-10


def test_self_check_disables_the_backend_by_name(monkeypatch):
    """A packing that disagrees with dolfinx's (here: coefficient columns reversed)."""
    gather = compiled.CompiledNewton._gather
    monkeypatch.setattr(
        compiled.CompiledNewton, "_gather", lambda self, form: gather(self, form)[:, ::-1].copy()
    )
    with pytest.warns(compiled.CompiledBackendWarning, match="self-check failed"):
        stepper = _stepper("implicit_euler_gibbs", False, 1, "pinned-roller", "compiled")
    assert stepper.backend == "snes" and "self-check" in stepper.backend_note
    assert stepper.compiled is None


def test_unknown_backend_is_refused_by_name():
    table = {"time": {"dt": 0.01, "steps": 10}, "solver": {"backend": "numba"}}
    with pytest.raises(SceneError, match="solver.backend"):
        scene_from_mapping(table)


def test_end_loads_changed_between_steps_reach_the_compiled_solve():
    """The compiled step assembles the end loads again when they change (load_factor doubled)."""
    case = ("implicit_euler_gibbs", False, 5, "pinned-roller")
    snes, fast = _stepper(*case, "snes"), _stepper(*case, "compiled")
    runs = []
    for stepper in (snes, fast):
        first = _trajectory(stepper, 10)
        stepper.system.load_factor.value = 2.0
        second = _trajectory(stepper, 10)
        runs.append([np.concatenate(parts) for parts in zip(first, second, strict=True)])
    (its_snes, w_snes), (its_fast, w_fast) = runs
    np.testing.assert_array_equal(its_fast, its_snes)
    assert np.abs(w_fast - w_snes).max() < 1e-10


def test_thermal_load_on_node_blocks_equals_the_indexed_one():
    """The strided-view thermal load (node blocks) is bit-identical to the indexed one."""
    stepper = _stepper("implicit_euler_gibbs", False, 5, "clamped-free", "compiled")
    stepper.step(0)
    stepper.w_n.x.array[:] = stepper.system.w.x.array
    dW = stepper.noise.increment(1)
    assert stepper._block_weight is not None
    stepper.set_thermal_load(dW, 0.005)
    blocked = stepper.thermal.x.array.copy()
    stepper._block_weight = None
    stepper.thermal.x.array[:] = 0.0
    stepper.set_thermal_load(dW, 0.005)
    np.testing.assert_array_equal(blocked, stepper.thermal.x.array)
    assert np.abs(blocked).max() > 0
