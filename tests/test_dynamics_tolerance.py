"""The Newton settings of a Brownian step: the thermal step test and the LU ordering.

1. ``solver.xtol_thermal``: Newton stops once its step is that fraction of the rms
   thermal turn of the tangent per step (Eq. D16). Paired with a tight solve (the
   same start, the same noise), the ⟨ΔL⟩ it puts out differs by less than 1 % of the
   run's own standard error of ⟨ΔL⟩ (issue 10's accuracy rule), while a
   tolerance 30× looser shows that the comparison can see a bias.
2. The LU factorisation of the Newton matrix in the natural ordering makes no fill-in.
"""

import dataclasses

import dolfinx_solver  # noqa: F401  (before dolfinx)

import numpy as np
import pytest
from conftest import pinned_roller_scene

from fenics_filament.analysis.statistics import mean_and_error
from fenics_filament.ensemble.tasks import brownian_stepper
from fenics_filament.fe.system import FilamentSystem
from fenics_filament.physics.static import solve_static
from fenics_filament.plan import brownian_solver, tangent_step

STEPS = 300


def _scene(count=1, **solver):
    return pinned_roller_scene(
        1.0,
        filament={"length": 20.0, "elements": 100, "count": count, "spacing": 10.0},
        time={"dt": 0.01, "steps": STEPS},
        solver={"rtol": 1e-6, **solver},
        ensemble={"seed": 1},
    )


def _run(scene, start=None):
    """ΔL after every step, Newton iterations per step, and the stepper."""
    system = FilamentSystem(scene.filament, scene.supports)
    if start is None:
        solve_static(system, scene.solver)
    else:
        system.w.x.array[:] = start
    stepper = brownian_stepper(scene, seed=4, system=system)  # the run's Newton settings
    series = np.empty((STEPS, scene.filament.count))
    for k in range(STEPS):
        stepper.step(k)
        series[k] = system.excess_length()
    return series, stepper.statistics.newton_iterations / STEPS, stepper


@pytest.fixture(scope="module")
def tight():
    scene = _scene(rtol=1e-10, xtol_thermal=0.0)
    system = FilamentSystem(scene.filament, scene.supports)
    solve_static(system, scene.solver)
    start = system.w.x.array.copy()
    series, its, _ = _run(scene, start)
    return start, series, its


def test_thermal_step_test_costs_under_one_percent_of_the_error_bar(tight):
    start, reference, tight_its = tight
    stderr = mean_and_error(reference[:, 0])["stderr"]
    default = _scene()
    assert brownian_solver(default).xtol == pytest.approx(0.01 * tangent_step(default))
    series, its, _ = _run(default, start)
    _, rtol_only_its, _ = _run(_scene(xtol_thermal=0.0), start)
    bias = np.mean(series - reference)
    assert abs(bias) < 0.01 * stderr, (bias, stderr)
    assert its < rtol_only_its - 0.5 < tight_its  # the iterations it saves
    loose, _, _ = _run(_scene(xtol_thermal=0.3), start)
    assert abs(np.mean(loose - reference)) > 0.01 * stderr  # the comparison has power


def test_static_and_athermal_runs_keep_their_solver():
    scene = _scene()
    static = dataclasses.replace(scene, time=None)
    cold = dataclasses.replace(
        scene, environment=dataclasses.replace(scene.environment, temperature=0.0)
    )
    assert brownian_solver(static) is static.solver
    assert brownian_solver(cold) is cold.solver


def test_natural_ordering_lu_has_no_fill_in():
    """Three filaments in one system: the factor has exactly the matrix's nonzeros.

    The SNES backend's LU (the compiled backend has no PETSc factor to inspect).
    """
    scene = _scene(count=3)
    system = FilamentSystem(scene.filament, scene.supports)
    solve_static(system, scene.solver)
    snes = dataclasses.replace(scene.solver, backend="snes")
    stepper = brownian_stepper(scene, solver=snes, seed=4, system=system)
    stepper.step(0)
    snes = stepper.problem.solver
    matrix = snes.getJacobian()[0].getInfo()["nz_used"]
    factor = snes.getKSP().getPC().getFactorMatrix().getInfo()["nz_used"]
    assert factor == matrix
