"""The run layer: results are never lost, slices merge exactly, the console says what ran.

In-process tests use ``run_scene`` on a small static scene; the slice/merge
tests run the CLI as subprocesses on the Brownian scene of
``tests/test_dynamics_run.py`` (3 systems, few steps).
"""

import json
import shutil
import subprocess
import sys
from pathlib import Path

import dolfinx_solver  # noqa: F401  (before dolfinx)
from mpi4py import MPI

import pytest
from conftest import BROWNIAN_SCENE, strip_timings

from fenics_filament.ensemble import runner
from fenics_filament.ensemble.runner import SharedProgress, parse_systems, run_scene
from fenics_filament.errors import SceneError
from fenics_filament.io.console import NOTHING_TO_COMPUTE, result_block, steps_for_plateau
from fenics_filament.scene import scene_from_mapping

CLI = str(Path(sys.executable).parent / "fenics-filament")


def static(force=2.0):
    return scene_from_mapping(
        {
            "filament": {"length": 5.0, "elements": 20},
            "supports": {"right": {"type": "roller", "force": [force, 0.0]}},
            "output": {"xdmf": False},
        }
    )


# ---------------------------------------------------------------- never lose a result


def test_refused_resume_keeps_every_file(tmp_path):
    out = tmp_path / "out"
    run_scene(static(), out, MPI.COMM_SELF)
    before = {p: p.read_bytes() for p in out.rglob("*") if p.is_file()}
    assert out / "summary.json" in before
    with pytest.raises(SceneError, match="different scene"):
        run_scene(static(force=3.0), out, MPI.COMM_SELF, resume=True)
    assert {p: p.read_bytes() for p in out.rglob("*") if p.is_file()} == before


def test_results_folder_is_refused_and_overwrite_replaces_it(tmp_path):
    out = tmp_path / "out"
    first = run_scene(static(), out, MPI.COMM_SELF)
    with pytest.raises(SceneError) as refused:
        run_scene(static(force=3.0), out, MPI.COMM_SELF)
    assert "--resume" in str(refused.value) and "--overwrite" in str(refused.value)
    assert json.loads((out / "summary.json").read_text()) == json.loads(json.dumps(first))
    second = run_scene(static(force=3.0), out, MPI.COMM_SELF, overwrite=True)
    stored = json.loads((out / "summary.json").read_text())
    assert stored["scene"]["supports"]["right"]["force"] == [3.0, 0.0]
    assert stored["filaments"] == second["filaments"] != first["filaments"]


def test_resume_without_checkpoint_and_an_empty_scene_say_so(tmp_path):
    told = []
    summary = run_scene(static(), tmp_path / "a", MPI.COMM_SELF, resume=True, notify=told.append)
    assert "no checkpoint" in summary["notes"]["resume"] and told == [summary["notes"]["resume"]]
    told.clear()
    empty = run_scene(scene_from_mapping({}), tmp_path / "b", MPI.COMM_SELF, notify=told.append)
    assert told == [NOTHING_TO_COMPUTE] == [empty["notes"]["nothing_to_compute"]]
    assert "nothing_to_compute" not in (summary.get("notes") or {})


def test_parse_systems():
    assert parse_systems(None, 5) == range(5)
    assert parse_systems("1:3", 5) == range(1, 3)
    assert parse_systems(":2", 5) == range(0, 2) and parse_systems("3:", 5) == range(3, 5)
    for bad in ("3", "a:b", "2:2", "0:6", "-1:2"):
        with pytest.raises(SceneError, match="--systems"):
            parse_systems(bad, 5)


class FakeComm:
    def __init__(self, rank, size):
        self.rank, self.size = rank, size


def test_progress_counts_every_rank(tmp_path, monkeypatch):
    """Rank 0's bar gets the units of rank 1 (posted to out/.progress), then the posts go."""
    monkeypatch.setattr(runner, "PROGRESS_EVERY", 0.01)
    got = []
    zero = SharedProgress(tmp_path, FakeComm(0, 2), got.append)
    one = SharedProgress(tmp_path, FakeComm(1, 2), lambda n: pytest.fail("rank 1 has no bar"))
    for _ in range(7):
        one(1)
    zero(2)
    one.flush()
    zero.close()
    assert sum(got) == 9
    assert not (tmp_path / runner.PROGRESS_DIR).exists()


# ---------------------------------------------------------------- the console block


BROWNIAN = {
    "mode": "brownian",
    "excess_length": {
        "mean": 0.0123,
        "stderr": 0.0004,
        "stderr_thermal": 0.0002,
        "stderr_ensemble": 0.0004,
        "filaments": 4,
        "ensemble_samples": 4,
        "filaments_without_plateau": 2,
        "averaged_steps": 1000,
    },
    "filaments": [
        {"mean": 0.01, "tau_int_samples": 30.0, "plateau": False},
        {"mean": 0.01, "tau_int_samples": 3.0, "plateau": False},
        {"mean": 0.01, "tau_int_samples": 90.0, "plateau": True},
        {"mean": 0.01, "tau_int_samples": 2.0, "plateau": True},
    ],
    "theory": {
        "scheme": "midpoint",
        "chain_scheme": 0.0120,
        "chain_implicit_euler": 0.0110,
        "deviation_in_stderr": 1.5,
    },
    "wall_time": 12.0,
    "ranks": 2,
}


def test_result_block_names_the_error_bars_of_the_summary():
    text = result_block(BROWNIAN, "out")
    assert "⟨ΔL⟩ = 0.0123 µm ± 0.0004 µm" in text
    assert "excess_length.stderr = stderr_ensemble" in text
    assert "theory.chain_scheme = 0.012 µm (midpoint scheme): deviation +1.50" in text
    assert "(theory.deviation_in_stderr, in units of " in text
    assert "excess_length.stderr_thermal)" in text
    # The hidden warning, with the plateau rule: max(2·1000, 256·30) steps.
    assert steps_for_plateau(BROWNIAN["filaments"], 1000) == 7680
    assert "filaments_without_plateau = 2 of 4" in text and "~7680 averaged steps" in text
    assert "out/summary.json" in text and "12.0 s on 2 ranks" in text
    athermal = {
        "mode": "athermal",
        "ensemble": {
            "mean": 0.5,
            "standard_error": 0.02,
            "systems": 8,
            "count": 8,
            "deviation_from_theory_in_se": -0.5,
        },
        "theory": {"mean_excess_length": 0.51},
    }
    text = result_block(athermal, "o")
    assert "± 0.02 µm  (± is ensemble.standard_error" in text
    assert "deviation -0.50 (ensemble.deviation_from_theory_in_se" in text


def test_result_block_warns_when_many_steps_were_solved_again():
    """More than 1 % of the steps refined (measured: 11 % in the paper's potential at
    0.01 pN and Δt = 1 s, with a biased result) is said on the console; a few are not."""
    for refined, warned in ((544, True), (3, False)):
        newton = {"steps": 4800, "iterations_per_step": 8.9, "refined_steps": refined}
        text = result_block({**BROWNIAN, "newton": newton}, "out")
        assert f"{refined} of 4800 steps solved again" in text
        assert ("time.dt is large for this scene" in text) is warned, text


# ---------------------------------------------------------------- slices and merge

SCENE = BROWNIAN_SCENE.format(steps=60)


def cli(*args, cwd):
    return subprocess.run(
        [CLI, *args], cwd=cwd, capture_output=True, text=True, timeout=300, check=False
    )


def summary(path):
    data = strip_timings(json.loads((Path(path) / "summary.json").read_text()))
    data.pop("merged_from", None)
    return data


@pytest.fixture(scope="module")
def slices(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("slices")
    (tmp / "scene.toml").write_text(SCENE)
    runs = [
        cli("run", "scene.toml", "--out", out, "--no-progress", *extra, cwd=tmp)
        for out, extra in (("full", []), ("a", ["--systems", "0:2"]), ("b", ["--systems", "2:3"]))
    ]
    for run in runs:
        assert run.returncode == 0, run.stderr
    return tmp, runs[0]


def test_full_run_prints_the_result_block(slices):
    tmp, full = slices
    mean = json.loads((tmp / "full" / "summary.json").read_text())["excess_length"]["mean"]
    assert f"⟨ΔL⟩ = {mean:.4g} µm ±" in full.stdout
    assert "(± is excess_length.stderr = stderr_ensemble" in full.stdout
    assert "theory.deviation_in_stderr" in full.stdout


def test_slices_merge_to_the_full_run(slices):
    tmp, _ = slices
    assert json.loads((tmp / "a" / "summary.json").read_text())["slice"] == [0, 2]
    merged = cli("merge", "b", "a", "--out", "merged", cwd=tmp)
    assert merged.returncode == 0, merged.stderr
    assert summary(tmp / "merged") == summary(tmp / "full")
    assert "merged" in merged.stdout and "⟨ΔL⟩" in merged.stdout


def test_merge_refuses_gaps_overlaps_and_other_scenes(slices):
    tmp, _ = slices
    gap = cli("merge", "a", "--out", "m1", cwd=tmp)
    assert gap.returncode == 2 and "system 2 missing" in gap.stderr, gap.stderr
    shutil.copytree(tmp / "b", tmp / "b2")
    shutil.copy(tmp / "a" / "systems" / "system_0001.json", tmp / "b2" / "systems")
    both = cli("merge", "a", "b2", "--out", "m2", cwd=tmp)
    assert both.returncode == 2 and "system 1 in both a and b2" in both.stderr, both.stderr
    shutil.copytree(tmp / "b", tmp / "b3")
    path = tmp / "b3" / "systems" / "system_0002.json"
    result = json.loads(path.read_text())
    result["scene_fingerprint"], result["scene"]["time"]["dt"] = "other", 0.001
    path.write_text(json.dumps(result))
    other = cli("merge", "a", "b3", "--out", "m3", cwd=tmp)
    assert other.returncode == 2 and "different scenes (time.dt differs" in other.stderr
    assert not any((tmp / m).exists() for m in ("m1", "m2", "m3"))
