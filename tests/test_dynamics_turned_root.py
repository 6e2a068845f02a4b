"""A time step must not accept a far root of its equation (docs/dynamics.md, "Newton").

The main job's filament (L0 = 20 µm, 400 elements, τ = 1 pN, 293 K, Δt = 0.01 s,
pinned–roller, `implicit_euler_gibbs`), one filament with ``ensemble.seed = 1``: at
step 12385 Newton, walking in rotation-limited steps (12 of them, 39 iterations),
converged to a root of the step's equation in which the part of the filament beyond
a small loop had turned by 2π (a section turned by 5.93 rad; the steps before turn one
by at most 0.66 rad). The loop lived 900 steps and raised that run's ⟨ΔL⟩ by 18 %
(docs/notes/2026-12-frozen-constraint-study.md). The data file is the state before
that step: ``research/mode_bias.py``'s scene, ``brownian_stepper(scene, seed=1)``
stepped 12385 times from the static state (``research/turned_root.py``).
"""

from pathlib import Path

import dolfinx_solver  # noqa: F401  (before dolfinx)

import numpy as np

from fenics_filament.ensemble.tasks import brownian_stepper
from fenics_filament.physics.overdamped import MAX_SECTION_TURN
from fenics_filament.scene import scene_from_mapping

STATE = Path(__file__).parent / "data" / "main_job_seed1_before_step12385.npy"
STEP = 12385


def main_job_filament():
    return scene_from_mapping(
        {
            "filament": {"length": 20.0, "elements": 400},
            "supports": {
                "left": {"type": "pinned"},
                "right": {"type": "roller", "force": [1.0, 0.0]},
            },
            "time": {"dt": 0.01, "steps": STEP + 1},
            "solver": {"rtol": 1e-6},
        }
    )


def test_a_step_rejects_the_root_that_turns_a_section_over():
    """From the stored state, step 12385 of seed 1: the accepted solution turns no
    section by more than half a revolution (the far root turned one by 5.93 rad) and
    leaves ΔL thermal (the looped root had ΔL = 0.47 µm against 0.09 µm before); the
    far root was met and rejected (one refined step, recovered by the continuation with
    the same noise), so the test still exercises the check."""
    stepper = brownian_stepper(main_job_filament(), seed=1)
    w = stepper.system.w.x.array
    w[:] = np.load(STATE)
    start = w[stepper.th].copy()
    right = np.argmax(stepper.system.node_coordinates[:, 0])
    assert -w[stepper.ux][right] < 0.2  # the state before the step is an ordinary one
    stepper.step(STEP)
    turn = np.max(np.abs(w[stepper.th] - start))
    assert turn < MAX_SECTION_TURN, turn
    assert np.max(np.abs(w[stepper.th])) < 1.0
    assert -w[stepper.ux][right] < 0.2, -w[stepper.ux][right]
    stats = stepper.statistics
    assert stats.refined_steps == 1 and stats.continued_solves == 1, stats.to_dict()
