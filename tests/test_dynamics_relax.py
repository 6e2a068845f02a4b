"""T = 0 relaxation to the static equilibrium; recovery of a failed step by substeps."""

import dataclasses

import dolfinx_solver  # noqa: F401

import numpy as np
import pytest

from fenics_filament.ensemble.tasks import brownian_stepper
from fenics_filament.fe.system import FilamentSystem
from fenics_filament.physics.static import solve_static
from fenics_filament.scene import scene_from_mapping


def _scene(
    temperature,
    moment=0.0,
    line_load=(0.0, 0.02),
    max_iterations=50,
    dt=2e-3,
    tangent="mip",
    max_rotation_step=0.5,
):
    return scene_from_mapping(
        {
            "filament": {"length": 2.0, "elements": 16, "line_load": list(line_load)},
            "supports": {"right": {"type": "roller", "force": [1.0, 0.0], "moment": moment}},
            "environment": {"temperature": temperature},
            "solver": {
                "max_iterations": max_iterations,
                "tangent": tangent,
                "max_rotation_step": max_rotation_step,
            },
            "time": {"dt": dt, "steps": 10},
        }
    )


def _stepper(scene, system, scheme, dt, **options):
    """The run's builder, on ``system`` as it is, at ``scheme`` and ``dt``."""
    time = dataclasses.replace(scene.time, scheme=scheme, dt=dt)
    scene = dataclasses.replace(scene, time=time)
    return brownian_stepper(scene, solver=scene.solver, system=system, **options)


def test_zero_temperature_relaxes_to_static_equilibrium():
    scene = _scene(0.0)
    reference = FilamentSystem(scene.filament, scene.supports)
    solve_static(reference, scene.solver)
    system = FilamentSystem(scene.filament, scene.supports)
    stepper = _stepper(scene, system, "implicit_euler", scene.time.dt)
    assert stepper.thermal is None  # nothing thermal is built at T = 0
    # Slowest mode: λ1 ≈ (κ z1⁴ + τ z1²)/ζ⊥ ≈ 220/s; 200 steps of 2 ms ≈ e^-90.
    for k in range(200):
        stepper.step(k)
    scale = np.max(np.abs(reference.w.x.array))
    assert scale > 1e-3  # a real deflection, not the straight state
    assert np.max(np.abs(system.w.x.array - reference.w.x.array)) < 1e-8 * scale
    assert np.allclose(system.excess_length(), reference.excess_length(), rtol=1e-8)


@pytest.mark.parametrize("scheme", ["implicit_euler", "midpoint", "implicit_euler_gibbs"])
def test_failed_step_recovers_by_substeps(scheme):
    """A large moment and Δt = 0.1 s with a 12-iteration cap and the consistent tangent:
    step 0 diverges from the straight state; the bridge-refined substeps converge; the
    trajectory is finite, reproducible and relaxes to the static equilibrium at T = 0.
    (The MIP tangent converges on this step without help, and so does the consistent
    one with the rotation limit of every Newton step: it is switched off here.)"""
    dt = 0.1
    for temperature in (293.0, 0.0):
        scene = _scene(
            temperature,
            moment=0.1,
            line_load=(0, 0),
            max_iterations=12,
            dt=dt,
            tangent="consistent",
            max_rotation_step=100.0,
        )
        runs = []
        for _ in range(2):
            system = FilamentSystem(scene.filament, scene.supports)
            stepper = _stepper(scene, system, scheme, dt, seed=1)
            for k in range(5):
                stepper.step(k)
            runs.append(system.w.x.array.copy())
            stats = stepper.statistics
            assert stats.failed_solves > 0 and stats.refined_steps >= 1 and stats.max_depth >= 1
            assert stats.steps == 5
            assert np.all(np.isfinite(system.w.x.array))
        assert np.array_equal(runs[0], runs[1])
        # Relaxed in 5 steps of 0.1 s: implicit Euler damps every mode with λΔt ≫ 1 at
        # once; the midpoint's amplification tends to −1 there, so it rings instead
        # (its relaxation is tested in the potential test below, at a smaller Δt).
        if temperature == 0.0 and scheme == "implicit_euler":
            reference = FilamentSystem(scene.filament, scene.supports)
            solve_static(reference, scene_from_mapping({"solver": {"load_increments": 8}}).solver)
            assert np.allclose(system.w.x.array, reference.w.x.array, atol=1e-6)


def test_rotation_limit_runs_a_filament_at_100_times_room_temperature():
    """5 µm, 50 elements, 29 300 K (ℓ_P ≈ 0.14 µm), τ = 1 pN, implicit Euler at Δt = 0.01 s.

    Without the rotation limit a Newton step turns elements by several radians and
    diverges, and even 1/64 substeps fail (step 11 for this seed); with
    solver.max_rotation_step = 0.5 rad all 300 steps finish, the limit is used and
    counted, and the pinned end stays at its support exactly."""
    from fenics_filament.physics.overdamped import StepFailure

    outcome = {}
    for limit in (100.0, 0.5):
        scene = scene_from_mapping(
            {
                "filament": {"length": 5.0, "elements": 50},
                "supports": {"right": {"type": "roller", "force": [1.0, 0.0]}},
                "environment": {"temperature": 29300.0},
                "solver": {"rtol": 1e-6, "max_rotation_step": limit},
                "time": {"dt": 0.01, "steps": 300, "scheme": "implicit_euler"},
            }
        )
        system = FilamentSystem(scene.filament, scene.supports)
        solve_static(system, scene.solver)
        stepper = _stepper(scene, system, "implicit_euler", 0.01, seed=0)
        try:
            for k in range(300):
                stepper.step(k)
        except StepFailure:
            outcome[limit] = ("failed", k, stepper.statistics)
        else:
            outcome[limit] = ("finished", 300, stepper.statistics)
            left = system.node_coordinates[:, 0].argmin()
            assert np.all(system.w.x.array[system.node_dofs[left, :2]] == 0.0)
            assert np.all(np.isfinite(system.w.x.array))
    assert outcome[100.0][0] == "failed"  # (its diverging iterates pass even 100 rad)
    assert outcome[0.5][0] == "finished" and outcome[0.5][2].limited_newton_steps > 0


@pytest.mark.parametrize(
    "scheme, dt, steps", [("implicit_euler", 2e-3, 200), ("midpoint", 1e-4, 3000)]
)
def test_zero_temperature_in_a_potential_relaxes_to_the_athermal_equilibrium(scheme, dt, steps):
    """With the potential coupled (realisation k as in athermal.py), T = 0 dynamics
    ends in the static equilibrium of the athermal solver (weak field: one minimum).

    The midpoint damps a mode of rate λ by |1 − λΔt/2|/(1 + λΔt/2) per step, slowly
    for λΔt ≫ 1 (the stiffest bending mode here has λΔt ≈ 175 at Δt = 1e-4 s:
    e^-34 over 3000 steps), so it takes a smaller step to relax as far."""
    from fenics_filament.fe.coupling import PotentialCoupling
    from fenics_filament.physics.athermal import CoupledStaticSolver
    from fenics_filament.potentials import sample_field

    scene = scene_from_mapping(
        {
            "filament": {"length": 2.0, "elements": 16},
            "supports": {"right": {"type": "roller", "force": [1.0, 0.0]}},
            "environment": {"temperature": 0.0},
            "potential": {
                "kind": "exponential",
                "amplitude": 0.05,
                "correlation_length": 1.6,
                "box": [4.0, 4.0],
                "modes": [8, 8],
                "boundary": "periodic",
                "origin": [-1.0, -2.0],
                "seed": 5,
            },
            "time": {"dt": 2e-3, "steps": 10},
        }
    )
    field = sample_field(scene.potential, 1)
    reference = FilamentSystem(scene.filament, scene.supports)
    CoupledStaticSolver(reference, field, scene.solver).solve(field)
    system = FilamentSystem(scene.filament, scene.supports)
    coupling = PotentialCoupling(system, field)
    stepper = _stepper(scene, system, scheme, dt, coupling=coupling)
    for k in range(steps):
        stepper.step(k)
    scale = np.max(np.abs(reference.w.x.array[stepper.uy]))
    assert scale > 1e-5
    assert np.max(np.abs(system.w.x.array - reference.w.x.array)) < 1e-6 * scale
