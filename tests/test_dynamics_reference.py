"""chain.thermal_reference on supports it cannot serve, and run_brownian's summary around it."""

import math

import dolfinx_solver  # noqa: F401

import numpy as np
import pytest

import fenics_filament.ensemble.brownian as tasks
from fenics_filament.ensemble.references import thermal_reference
from fenics_filament.ensemble.runner import run_scene
from fenics_filament.fe.system import FilamentSystem
from fenics_filament.physics.overdamped import StepStatistics
from fenics_filament.scene import scene_from_mapping


def _scene(left, right, force=0.0, steps=10, systems=1, elements=8):
    right_support = {"type": right}
    if right == "roller":
        right_support["force"] = [force, 0.0]
    return scene_from_mapping(
        {
            "filament": {"length": 2.0, "elements": elements},
            "supports": {"left": {"type": left}, "right": right_support},
            "time": {"dt": 0.002, "steps": steps, "burn_in": 0, "scheme": "implicit_euler"},
            "ensemble": {"systems": systems, "seed": 3},
            "output": {"xdmf": False},
        }
    )


def _euler_load(scene):
    return scene.filament.bending_stiffness * math.pi**2 / scene.filament.length**2


def test_linearisation_without_boundary_conditions_frees_every_dof():
    scene = _scene("free", "free")
    system = FilamentSystem(scene.filament, scene.supports)
    stepper = tasks.brownian_stepper(scene, solver=scene.solver, system=system)
    K, C, free = stepper.linearisation()
    assert np.array_equal(free, np.arange(stepper.size))
    assert K.shape == C.shape == (stepper.size, stepper.size)
    # Three rigid-body motions: K is singular, C is not.
    assert np.sum(np.abs(np.linalg.eigvalsh(K)) < 1e-8 * np.abs(K).max()) == 3
    assert np.linalg.eigvalsh(C).min() > 0


@pytest.mark.parametrize("left, right", [("free", "free"), ("pinned", "free"), ("roller", "free")])
def test_no_reference_when_rigid_motion_is_free(left, right):
    ref = thermal_reference(_scene(left, right))
    assert set(ref) == {"note"} and "rigid-body motion" in ref["note"]


def test_no_reference_beyond_buckling():
    scene = _scene("pinned", "roller")
    ref = thermal_reference(_scene("pinned", "roller", force=-2 * _euler_load(scene)))
    assert "chain_implicit_euler" not in ref and "not positive definite" in ref["note"]


def test_reference_under_compression_below_buckling_has_no_continuum_value():
    scene = _scene("pinned", "roller")
    ref = thermal_reference(_scene("pinned", "roller", force=-0.5 * _euler_load(scene)))
    assert ref["chain_gibbs"] > ref["chain_implicit_euler"] > 0
    assert "continuum" not in ref  # equipartition formula: τ > 0 only
    tension = thermal_reference(_scene("pinned", "roller", force=1.0))
    assert "continuum" in tension and tension["chain_gibbs"] < ref["chain_gibbs"]


def test_free_free_run_writes_its_summary(tmp_path):
    summary = run_scene(_scene("free", "free"), tmp_path)
    assert (tmp_path / "summary.json").exists()
    assert "rigid-body motion" in summary["theory"]["note"]
    assert summary["newton"]["steps"] == 10


def test_a_failing_reference_never_costs_the_summary(tmp_path, monkeypatch):
    def broken(scene):
        raise np.linalg.LinAlgError("not positive definite")

    monkeypatch.setattr(tasks, "thermal_reference", broken)
    summary = run_scene(_scene("pinned", "roller", force=1.0), tmp_path)
    assert (tmp_path / "summary.json").exists()
    assert "not positive definite" in summary["theory"]["error"]


def test_deviation_is_in_thermal_standard_errors(tmp_path):
    summary = run_scene(_scene("pinned", "roller", force=1.0, systems=2), tmp_path)
    m, ref = summary["excess_length"], summary["theory"]
    expected = (m["mean"] - ref["chain_implicit_euler"]) / m["stderr_thermal"]
    assert ref["deviation_in_stderr"] == pytest.approx(expected, rel=1e-12)
    assert "stderr_thermal" in ref["note"]
    assert m["ensemble_samples"] == 2  # no potential: one per filament
    assert m["filaments_without_plateau"] == 2  # 10 samples: too short to tell


def test_ensemble_error_with_a_potential_is_over_systems():
    """Filaments of a system share its realisation: the samples are the system means."""
    scene = _scene("pinned", "roller", force=1.0)
    results = [
        {
            "system": k,
            "filaments": [
                {"mean": m, "stderr": 0.01, "plateau": True},
                {"mean": m + 0.001, "stderr": 0.01, "plateau": False},
            ],
            "newton": StepStatistics().to_dict(),
            "wall_time": 0.0,
        }
        for k, m in enumerate([1.0, 2.0, 4.0])
    ]
    pooled = tasks.combine_brownian(results, scene)["excess_length"]
    means = [1.0, 1.001, 2.0, 2.001, 4.0, 4.001]
    assert pooled["stderr_ensemble"] == pytest.approx(np.std(means, ddof=1) / np.sqrt(6))
    assert pooled["ensemble_samples"] == 6
    assert pooled["filaments_without_plateau"] == 3
    with_potential = scene.__class__(**{**scene.__dict__, "potential": object()})
    by_system = tasks.combine_brownian(results, with_potential)["excess_length"]
    system_means = [1.0005, 2.0005, 4.0005]
    assert by_system["stderr_ensemble"] == pytest.approx(np.std(system_means, ddof=1) / np.sqrt(3))
    assert by_system["ensemble_samples"] == 3
    assert by_system["stderr_ensemble"] > pooled["stderr_ensemble"]
    assert "per-system means" in by_system["note"]
