"""Brownian runs through the CLI: rank-count independence, interrupt/resume bit-for-bit.

Subprocesses use the venv's ``mpirun`` and ``fenics-filament``. Summaries are
compared exactly (floats from JSON) after removing wall times and the rank count.
"""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import h5py
import numpy as np
import pytest

BIN = Path(sys.executable).parent
CLI = str(BIN / "fenics-filament")
MPIRUN = str(BIN / "mpirun")

SCENE = """
[filament]
length = 2.0
elements = 12
count = 2
[supports]
left = {{ type = "pinned" }}
right = {{ type = "roller", force = [1.0, 0.0] }}
[time]
dt = 0.002
steps = {steps}
burn_in = 10
[ensemble]
systems = 3
seed = 7
[output]
xdmf = false
"""


def _scene(tmp_path, steps=120):
    path = tmp_path / "scene.toml"
    path.write_text(SCENE.format(steps=steps))
    return str(path)


def _run(scene, out, ranks=1, resume=False, env=None, check=True):
    cmd = [CLI, "run", scene, "--out", str(out), "--no-progress"]
    if resume:
        cmd.append("--resume")
    if ranks > 1:
        cmd = [MPIRUN, "-n", str(ranks), *cmd]
    full_env = {**os.environ, **(env or {})}
    result = subprocess.run(cmd, capture_output=True, text=True, env=full_env, timeout=300)
    if check:
        assert result.returncode == 0, result.stderr
    return result


def _strip(d):
    if isinstance(d, dict):
        return {k: _strip(v) for k, v in d.items() if "wall_time" not in k and k != "ranks"}
    if isinstance(d, list):
        return [_strip(v) for v in d]
    return d


def _summary(out):
    return _strip(json.loads((Path(out) / "summary.json").read_text()))


def _series(out, k):
    with h5py.File(Path(out) / "timeseries" / f"system_{k:04d}.h5") as h5:
        return h5["excess_length"][...]


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("reference")
    scene = _scene(tmp)
    _run(scene, tmp / "out")
    return scene, tmp / "out"


@pytest.mark.mpi
def test_one_and_two_ranks_agree(reference, tmp_path):
    scene, out1 = reference
    _run(scene, tmp_path / "out2", ranks=2)
    a, b = _summary(out1), _summary(tmp_path / "out2")
    assert a == b
    assert a["newton"]["steps"] == 3 * 120
    assert len(a["filaments"]) == 6
    for k in range(3):
        assert np.array_equal(_series(out1, k), _series(tmp_path / "out2", k))


@pytest.mark.mpi
def test_interrupted_and_resumed_equals_uninterrupted(reference, tmp_path):
    scene, out1 = reference
    out = tmp_path / "out"
    budget = {"FENICS_FILAMENT_MAX_STEPS": "100"}
    first = _run(scene, out, ranks=2, env=budget, check=False)
    assert first.returncode != 0 and "resume" in first.stderr
    state = json.loads((out / "incomplete.json").read_text())
    assert state["status"] == "interrupted"
    assert not (out / "summary.json").exists()
    assert list((out / "checkpoint").glob("*.npz"))
    # Resume on a different number of ranks, again in pieces.
    second = _run(scene, out, ranks=1, resume=True, env=budget, check=False)
    assert second.returncode != 0
    _run(scene, out, ranks=2, resume=True)
    assert _summary(out) == _summary(out1)
    assert not list((out / "checkpoint").glob("*.npz"))
    assert not (out / "incomplete.json").exists()


@pytest.mark.mpi
def test_sigterm_checkpoints_and_resume_is_exact(tmp_path):
    scene = _scene(tmp_path, steps=3000)
    _run(scene, tmp_path / "full")
    out = tmp_path / "out"
    proc = subprocess.Popen(
        [CLI, "run", scene, "--out", str(out), "--progress"],
        stderr=subprocess.PIPE,
        text=True,
    )
    # Wait until stepping has begun (the progress bar prints), then terminate.
    deadline = time.monotonic() + 120
    proc.stderr.read(1)
    assert time.monotonic() < deadline
    time.sleep(0.5)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode != 0, err
    assert "SIGTERM" in (out / "incomplete.json").read_text()
    _run(scene, out, resume=True)
    assert _summary(out) == _summary(tmp_path / "full")


POTENTIAL = """
[potential]
kind = "exponential"
amplitude = 0.175
correlation_length = 0.5
box = [2.0, 2.0]
modes = [8, 8]
seed = 5
"""


@pytest.mark.mpi
def test_with_potential_ranks_agree_and_field_is_written(tmp_path):
    """A quenched potential in the dynamics: -n 1 ≡ -n 2, and the Fig. 1 view of system 0."""
    path = tmp_path / "scene.toml"
    text = SCENE.format(steps=60).replace("xdmf = false", "xdmf = true") + POTENTIAL
    path.write_text(text.replace("count = 2", "count = 2\nspacing = 1.0"))
    _run(str(path), tmp_path / "one")
    _run(str(path), tmp_path / "two", ranks=2)
    one, two = _summary(tmp_path / "one"), _summary(tmp_path / "two")
    assert one == two
    for name in ("field.xdmf", "beam.xdmf", "field.png"):
        assert (tmp_path / "one" / "field" / name).stat().st_size > 0
    # The potential acts: the same noise without it gives other trajectories.
    path.write_text(text.replace(POTENTIAL, "").replace("count = 2", "count = 2\nspacing = 1.0"))
    _run(str(path), tmp_path / "free")
    assert not np.allclose(_series(tmp_path / "one", 0), _series(tmp_path / "free", 0))
