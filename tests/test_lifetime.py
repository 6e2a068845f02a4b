"""The FE objects of a solver are freed when the solver is dropped.

An ensemble rank builds systems and solvers one after another (a twin, a
reference, a test suite's hundreds); each dolfinx mesh holds duplicated MPI
communicators, of which MPICH has about 2000. The SNES keeps its callbacks in
PETSc, where Python's cycle collector cannot see them, so a callback that
refers back to its own solver would keep the mesh alive for the whole process:
this suite, run in one process, once ran out of communicators half-way
("MatCreate: General MPI error").
"""

import gc
import weakref

import dolfinx_solver  # noqa: F401

import pytest
from conftest import COARSE_EXPONENTIAL, pinned_roller_scene

from fenics_filament.ensemble.tasks import brownian_evaluation, brownian_stepper
from fenics_filament.fe.system import FilamentSystem
from fenics_filament.physics.athermal import CoupledStaticSolver
from fenics_filament.potentials.sampling import sample_field

POTENTIAL = {**COARSE_EXPONENTIAL, "evaluation": "hermite_table"}


def _scene(backend, tangent="mip", potential=True):
    return pinned_roller_scene(
        1.0,
        filament={"length": 20.0, "elements": 8, "count": 2, "spacing": 10.0},
        time={"dt": 0.01, "steps": 2},
        solver={"backend": backend, "tangent": tangent},
        **({"potential": POTENTIAL} if potential else {}),
    )


def _is_freed(ref) -> bool:
    gc.collect()
    return ref() is None


@pytest.mark.parametrize("backend", ["snes", "compiled"])
@pytest.mark.parametrize("potential", [False, True])
def test_a_dropped_stepper_frees_its_mesh(backend, potential):
    scene = _scene(backend, potential=potential)
    stepper = brownian_stepper(scene, brownian_evaluation(scene.potential) if potential else None)
    stepper.step(0)
    mesh = weakref.ref(stepper.system.mesh)
    del stepper
    assert _is_freed(mesh)


def test_a_dropped_athermal_solver_frees_its_mesh():
    scene = _scene("snes")
    system = FilamentSystem(scene.filament, scene.supports)
    solver = CoupledStaticSolver(system, sample_field(scene.potential, 0), scene.solver)
    solver.solve()
    assert solver.history  # the monitor, held weakly, still records
    mesh = weakref.ref(system.mesh)
    del solver, system
    assert _is_freed(mesh)
