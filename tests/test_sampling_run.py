"""The equilibrium run mode: the [sampling] scene section and the run layer around it.

A scene with ``[sampling]`` runs `EquilibriumTask`; bad input is refused naming
the field; one rank and two, a slice merged, and an interrupted run resumed give the
same summary bit for bit (a small potential scene with two chains per filament, one
from the athermal equilibrium, and two replicas).
"""

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import strip_timings

from fenics_filament.errors import SceneError
from fenics_filament.io.console import result_block
from fenics_filament.scene import scene_from_mapping

BIN = Path(sys.executable).parent

SCENE = """
[filament]
length = 2.0
elements = 12
count = 2
spacing = 2.0
[supports]
left = { type = "pinned" }
right = { type = "roller", force = [0.5, 0.0] }
[potential]
kind = "exponential"
amplitude = 0.175
correlation_length = 1.6
box = [6.0, 4.0]
modes = [10, 6]
origin = [-2.0, -1.0]
[sampling]
samples = 300
burn_in = 50
replicas = 2
chains = 2
[ensemble]
systems = 3
seed = 7
[output]
xdmf = false
"""

#: Proposals of one system: (burn_in + samples) × chains × filaments.
PER_SYSTEM = 350 * 2 * 2

BASE = {
    "supports": {"right": {"type": "roller", "force": [1.0, 0.0]}},
    "sampling": {"samples": 10},
}


@pytest.mark.parametrize(
    "change, field",
    [
        ({"sampling": {"sample": 10}}, "sampling.sample"),
        ({"sampling": {"samples": 0}}, "sampling.samples"),
        ({"sampling": {"samples": 10, "step": 5.0}}, "sampling.step"),
        ({"sampling": {"samples": 10, "chains": 3}}, "sampling.chains"),
        ({"sampling": {"samples": 10, "replicas": 4}}, "sampling.replicas"),
        ({"time": {"dt": 0.01}}, "sampling"),
        ({"drag": {"parallel": 1.0}}, "drag"),
        ({"environment": {"temperature": 0.0}}, "environment.temperature"),
        ({"ensemble": {"noise_sign": -1}}, "ensemble.noise_sign"),
        ({"supports": {"right": {"type": "pinned"}}}, "supports"),
        ({"supports": {"right": {"type": "roller", "force": [0.0, 0.0]}}}, "supports.right.force"),
    ],
)
def test_bad_sampling_scenes_name_the_field(change, field):
    with pytest.raises(SceneError) as refused:
        scene_from_mapping({**BASE, **change})
    assert refused.value.field == field, refused.value


def _run(tmp, out, *extra, ranks=1, env=None, check=True):
    cmd = [str(BIN / "fenics-filament"), "run", "scene.toml", "--out", out, "--no-progress"]
    if ranks > 1:
        cmd = [str(BIN / "mpirun"), "-n", str(ranks), *cmd]
    run = subprocess.run(
        [*cmd, *extra],
        cwd=tmp,
        capture_output=True,
        text=True,
        timeout=600,
        env={**os.environ, **(env or {})},
        check=False,
    )
    if check:
        assert run.returncode == 0, run.stderr
    return run


def _summary(path):
    data = strip_timings(json.loads((Path(path) / "summary.json").read_text()))
    for key in ("merged_from", "slice", "notes", "figures"):
        data.pop(key, None)
    return data


@pytest.fixture(scope="module")
def full(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("equilibrium")
    (tmp / "scene.toml").write_text(SCENE)
    run = _run(tmp, "full")
    return tmp, run


def test_full_run_summary_carries_the_sampler_diagnostics(full):
    tmp, run = full
    summary = json.loads((tmp / "full" / "summary.json").read_text())
    assert summary["mode"] == "equilibrium"
    el = summary["excess_length"]
    assert {"mean", "stderr", "stderr_thermal", "filaments_without_plateau"} <= el.keys()
    assert el["filaments"] == 6 and el["ensemble_samples"] == 3
    for f in summary["filaments"]:
        assert len(f["acceptance"]) == 2 and np.isfinite(f["rhat"])
        assert len(f["swap_acceptance"][0]) == 1  # one neighbour pair of two replicas
    assert 0 < summary["acceptance"]["min"] <= summary["acceptance"]["mean"] <= 1
    assert 0 < summary["swap_acceptance"]["min"] <= 1
    assert (tmp / "full" / "excess_length.png").exists()
    assert result_block(summary, "full") in run.stdout


def test_slices_merge_to_the_full_run(full):
    tmp, _ = full
    _run(tmp, "a", "--systems", "0:2")
    _run(tmp, "b", "--systems", "2:3")
    merge = subprocess.run(
        [str(BIN / "fenics-filament"), "merge", "a", "b", "--out", "merged"],
        cwd=tmp,
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert merge.returncode == 0, merge.stderr
    assert _summary(tmp / "merged") == _summary(tmp / "full")


def test_interrupted_and_resumed_equals_uninterrupted(full):
    """Stopped inside system 1 (the step budget, counted in proposals): system 0 is kept,
    system 1 is sampled again from its start on --resume; the summary is the same."""
    tmp, _ = full
    budget = {"FENICS_FILAMENT_MAX_STEPS": str(PER_SYSTEM + PER_SYSTEM // 2)}
    first = _run(tmp, "resumed", env=budget, check=False)
    assert first.returncode != 0 and "resume" in first.stderr
    state = json.loads((tmp / "resumed" / "incomplete.json").read_text())
    assert state["status"] == "interrupted" and state["finished_systems"] == [0]
    _run(tmp, "resumed", "--resume")
    assert _summary(tmp / "resumed") == _summary(tmp / "full")


@pytest.mark.mpi
def test_one_and_two_ranks_agree(full):
    tmp, _ = full
    _run(tmp, "two", ranks=2)
    two = _summary(tmp / "two")
    assert two == _summary(tmp / "full")
    assert sorted({f["system"] for f in two["filaments"]}) == [0, 1, 2]


def test_console_warns_when_the_chains_have_not_mixed(full):
    tmp, run = full
    summary = json.loads((tmp / "full" / "summary.json").read_text())
    assert "filaments_above_rhat =" not in run.stdout  # this run's chains agree (R̂ ≤ 1.05)
    el = summary["excess_length"]
    el["filaments_above_rhat"], el["filaments_without_plateau"] = 2, 1
    text = result_block(summary, "full")
    assert "WARNING excess_length.filaments_above_rhat = 2 of 6" in text
    assert "WARNING excess_length.filaments_without_plateau = 1 of 6" in text


def test_main_equilibrium_scene_is_the_main_job_sampled():
    """demos/scenes/main_equilibrium.toml: the main job's filaments and loads, [sampling]
    in place of [time] (docs/sampling.md measures it)."""
    from fenics_filament.scene import load_scene, main_scene

    path = Path(__file__).parents[1] / "demos" / "scenes" / "main_equilibrium.toml"
    scene, main = load_scene(path), main_scene()
    assert scene.time is None and scene.sampling.samples == 10000
    same = ("filament", "supports", "environment", "potential")
    assert all(getattr(scene, f) == getattr(main, f) for f in same)
    assert scene.ensemble == main.ensemble


def test_a_hot_scene_keeps_its_reference(tmp_path):
    """The sampler has no time step, so no step-size guard may cost its reference: a
    scene so hot that a Brownian run at the default Δt would be refused (1 µm, 400
    elements, 293 000 K, τ = 100 pN: a tangent turn of ~1.3 rad per step) still gets
    ``theory.chain_gibbs`` and the unresolved-modes correction (it lost both to a
    ``time.dt`` refusal)."""
    import dolfinx_solver  # noqa: F401  (before dolfinx)

    from fenics_filament.ensemble.runner import run_scene

    scene = scene_from_mapping(
        {
            "filament": {"length": 1.0, "elements": 400},
            "supports": {
                "left": {"type": "pinned"},
                "right": {"type": "roller", "force": [100, 0]},
            },
            "environment": {"temperature": 293000.0},
            "sampling": {"samples": 200, "burn_in": 20},
            "output": {"xdmf": False},
        }
    )
    summary = run_scene(scene, tmp_path / "hot")
    theory = summary["theory"]
    assert "error" not in theory and theory["chain_gibbs"] > theory["static"], theory
    assert summary["excess_length"]["mean_with_unresolved_modes"] > summary["excess_length"]["mean"]
