"""Control variates and the athermal start in real (small) Brownian runs in a potential."""

import json

import dolfinx_solver  # noqa: F401  (before dolfinx)
from mpi4py import MPI

import h5py
import numpy as np
import pytest

from fenics_filament.ensemble.runner import run_scene
from fenics_filament.ensemble.tasks import TWIN_ATOL
from fenics_filament.errors import SceneError
from fenics_filament.scene import scene_from_mapping

#: Two 2 µm filaments of 12 elements, 1 µm apart, in an 8 × 8-mode exponential potential.
BASE = {
    "filament": {"length": 2.0, "elements": 12, "count": 2, "spacing": 1.0},
    "supports": {"right": {"type": "roller", "force": [1.0, 0.0]}},
    "potential": {
        "kind": "exponential",
        "amplitude": 0.175,
        "correlation_length": 0.5,
        "box": [2.0, 2.0],
        "modes": [8, 8],
        "seed": 5,
        "evaluation": "direct",
    },
    "time": {"dt": 0.002, "steps": 60, "burn_in": 10},
    "ensemble": {"systems": 4, "seed": 7},
    "output": {"xdmf": False},
}


def scene(ensemble=None, **sections):
    data = {k: dict(v) if isinstance(v, dict) else v for k, v in BASE.items()}
    data["ensemble"] |= ensemble or {}
    for name, table in sections.items():
        data[name] = table
    return scene_from_mapping({k: v for k, v in data.items() if v is not None})


def stored(out, k):
    return json.loads((out / "systems" / f"system_{k:04d}.json").read_text())


def test_the_twin_is_the_athermal_task_and_the_summary_carries_both_estimates(tmp_path):
    """4 Brownian systems with their athermal twins, 6 athermal controls in all: system k's
    twin ΔL equals system k of an athermal run of the same realisations with the twin's
    Newton settings (to 1e-12); the
    summary gives the control-variate estimate beside the plain one (the same number as
    ``excess_length.mean``), with ρ, β, the reduction, n = 4 pairs and M = 6 controls."""
    brownian = scene({"control_variate": "athermal_twin", "athermal_systems": 6})
    summary = run_scene(brownian, tmp_path / "brownian", MPI.COMM_SELF)
    static = scene_from_mapping(
        {
            **{k: v for k, v in BASE.items() if k != "time"},
            "ensemble": {"systems": 6},
            "solver": {"atol": TWIN_ATOL},  # the twin's Newton settings
        }
    )
    athermal = run_scene(static, tmp_path / "athermal", MPI.COMM_SELF)
    for k in range(6):
        twin = stored(tmp_path / "brownian", k)["athermal_twin"]["excess_length"]
        expected = [f["excess_length"] for f in athermal["systems"][k]["filaments"]]
        np.testing.assert_allclose(twin, expected, rtol=1e-12, atol=0)
    assert stored(tmp_path / "brownian", 5).get("athermal_only") is True
    cv = summary["control_variate"]
    assert cv["kind"] == "athermal_twin" and cv["pairs"] == 4 and cv["controls"] == 6
    assert cv["plain_mean"] == pytest.approx(summary["excess_length"]["mean"], rel=1e-12)
    controls = [np.mean([f["excess_length"] for f in s["filaments"]]) for s in athermal["systems"]]
    assert cv["control_mean"] == pytest.approx(np.mean(controls), rel=1e-12)
    for key in ("mean", "stderr", "beta", "correlation", "variance_reduction"):
        assert np.isfinite(cv[key]), key
    assert summary["excess_length"]["ensemble_samples"] == 4  # the controls have no dynamics


def test_linear_response_control_is_the_athermal_runs_own(tmp_path):
    """ensemble.control_variate = "linear_response": each system's control is the
    linear-response ΔL its realisation has in an athermal run, and the control mean is
    the exact ensemble mean (no error of its own)."""
    brownian = scene({"control_variate": "linear_response"})
    summary = run_scene(brownian, tmp_path / "brownian", MPI.COMM_SELF)
    static = scene_from_mapping(
        {**{k: v for k, v in BASE.items() if k != "time"}, "ensemble": {"systems": 4}}
    )
    athermal = run_scene(static, tmp_path / "athermal", MPI.COMM_SELF)
    for k in range(4):
        lr = stored(tmp_path / "brownian", k)["linear_response"]
        expected = [f["excess_length_linear_response"] for f in athermal["systems"][k]["filaments"]]
        np.testing.assert_allclose(lr, expected, rtol=1e-12)
    cv = summary["control_variate"]
    assert cv["control_mean"] == pytest.approx(athermal["theory"]["mean_excess_length"])
    assert cv["control_mean_stderr"] == 0.0 and cv["controls"] is None


def test_the_athermal_start_is_the_equilibrium_of_the_dynamics_at_zero_temperature(tmp_path):
    """At T = 0 a trajectory started from its realisation's athermal equilibrium stays
    there: ΔL of every step within 1e-5 of the twin's (measured: the dynamics' fixed
    point lies 1.2e-6 from the static solve's), while one from the end-load start is
    still more than half of ΔL away after its first step."""
    runs = {}
    for start in ("athermal", "end_load"):
        s = scene({"start": start, "systems": 1}, environment={"temperature": 0.0})
        run_scene(s, tmp_path / start, MPI.COMM_SELF)
        with h5py.File(tmp_path / start / "timeseries" / "system_0000.h5") as h5:
            runs[start] = h5["excess_length"][...]
    twin = np.array(stored(tmp_path / "athermal", 0)["athermal_twin"]["excess_length"])
    np.testing.assert_allclose(runs["athermal"], np.tile(twin, (60, 1)), rtol=1e-5)
    assert np.all(np.abs(runs["end_load"][0] - twin) > 0.5 * twin)


@pytest.mark.parametrize(
    ("ensemble", "sections", "key"),
    [
        ({"control_variate": "twin"}, {}, "ensemble.control_variate"),
        ({"control_variate": "athermal_twin"}, {"potential": None}, "ensemble.control_variate"),
        ({"control_variate": "athermal_twin"}, {"time": None}, "ensemble.control_variate"),
        (
            {"control_variate": "athermal_twin"},
            {"time": None, "sampling": {"samples": 100}},
            "ensemble.control_variate",
        ),
        ({"control_variate": "athermal_twin", "systems": 2}, {}, "ensemble.control_variate"),
        (
            {"control_variate": "linear_response"},
            {"supports": {"right": {"type": "pinned"}}},
            "ensemble.control_variate",
        ),
        ({"athermal_systems": 8}, {}, "ensemble.athermal_systems"),
        (
            {"control_variate": "athermal_twin", "athermal_systems": 3},
            {},
            "ensemble.athermal_systems",
        ),
        ({"start": "athermal"}, {"potential": None}, "ensemble.start"),
        ({"start": "straight"}, {}, "ensemble.start"),
    ],
)
def test_bad_variance_reduction_keys_name_their_field(ensemble, sections, key):
    with pytest.raises(SceneError) as err:
        scene(ensemble, **sections)
    assert err.value.field == key


def test_a_slice_of_extra_twins_alone_says_so_and_merges_into_the_whole_run(tmp_path):
    """Systems n … M−1 are twins without dynamics: a slice of only those has no ⟨ΔL⟩ and
    its summary says which twins it holds (it crashed on the empty ensemble); merged with
    the slice of the Brownian systems it gives the whole run's control-variate estimate."""
    from fenics_filament.ensemble.merge import merge

    cv = {"control_variate": "athermal_twin", "athermal_systems": 8}
    twins = run_scene(scene(cv), tmp_path / "twins", systems="4:8")
    assert twins["athermal_twins_only"] == [4, 5, 6, 7] and "excess_length" not in twins
    run_scene(scene(cv), tmp_path / "brownian", systems="0:4")
    merged = merge([tmp_path / "twins", tmp_path / "brownian"], tmp_path / "merged")
    whole = run_scene(scene(cv), tmp_path / "whole")
    for key in ("mean", "stderr", "controls", "pairs"):
        assert merged["control_variate"][key] == whole["control_variate"][key], key
