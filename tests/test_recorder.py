"""The recorder of a Brownian trajectory: named observables, checkpointed, combined per name.

A trajectory stopped, checkpointed and resumed records bit for bit what an
uninterrupted one records, series and time-averaged profiles alike.
"""

import dolfinx_solver  # noqa: F401  (before dolfinx)

import numpy as np

from fenics_filament.ensemble import checkpoint as store
from fenics_filament.ensemble.tasks import brownian_stepper
from fenics_filament.io.scene import scene_from_mapping
from fenics_filament.physics.recorder import EXCESS_LENGTH, Observable
from fenics_filament.physics.trajectory import Trajectory

TAU = 1.0  # pN


def _scene(elements=20, length=4.0, count=1, steps=10, burn_in=0):
    return scene_from_mapping(
        {
            "filament": {"length": length, "elements": elements, "count": count},
            "supports": {
                "left": {"type": "pinned"},
                "right": {"type": "roller", "force": [TAU, 0]},
            },
            "time": {"dt": 0.01, "steps": steps, "burn_in": burn_in},
            "solver": {"rtol": 1e-6},
            "ensemble": {"seed": 5},
            "output": {"xdmf": False},
        }
    )


def _rotation_probe(system):
    theta = system.node_dofs[:, 2]
    return lambda: system.w.x.array[theta][None, :]


#: A profile defined in one place: the nodal rotations, time-averaged.
ROTATION = Observable("rotation", "rad", "nodal rotations", _rotation_probe, averaged=True)


def test_a_resumed_trajectory_records_what_an_uninterrupted_one_records(tmp_path):
    """30 + 30 steps through a checkpoint file = 60 steps, bit for bit (burn-in 20)."""
    scene = _scene(steps=60, burn_in=20)
    stepper = brownian_stepper(scene, solver=scene.solver, seed=3)
    start = stepper.system.w.x.array.copy()
    observables = (EXCESS_LENGTH, ROTATION)

    def trajectory():
        return Trajectory(stepper, 0, 60, start, observables, burn_in=20)

    whole = trajectory()
    whole.advance(60)
    first = trajectory()
    first.advance(30)
    path = tmp_path / "checkpoint" / "system_0000.npz"
    store.save_checkpoint(path, first.snapshot(), 0, scene)
    store.check_resumable(scene, tmp_path, observables)  # every record is there
    second = trajectory()
    second.restore(store.load_checkpoint(path))
    second.advance(60)
    assert np.array_equal(second.series, whole.series) and second.series.shape == (60, 1)
    a, b = second.recorder, whole.recorder
    assert a.averaged_steps == b.averaged_steps == 40
    assert np.array_equal(a.average("rotation"), b.average("rotation"))
    assert np.max(np.abs(a.average("rotation"))) > 0  # the rotations moved
