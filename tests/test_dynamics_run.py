"""Brownian runs through the CLI: rank-count independence, interrupt/resume bit-for-bit.

Subprocesses use the venv's ``mpirun`` and ``fenics-filament``. Summaries are
compared exactly (floats from JSON) after removing wall times and the rank count.
Every wait on a subprocess has a timeout; a run still alive at the end of a
test is killed.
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
from conftest import BROWNIAN_SCENE, SMALL_POTENTIAL_TOML, strip_timings

BIN = Path(sys.executable).parent
CLI = str(BIN / "fenics-filament")
MPIRUN = str(BIN / "mpirun")

SCENE = BROWNIAN_SCENE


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


def _summary(out):
    return strip_timings(json.loads((Path(out) / "summary.json").read_text()))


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
    # A finished run leaves no empty checkpoint folder, resumed or not.
    assert not (out / "checkpoint").exists() and not (out1 / "checkpoint").exists()


#: Periodic checkpoints every 50 steps in the signal tests (runner.CHECKPOINT_EVERY_ENV).
EVERY = {"FENICS_FILAMENT_CHECKPOINT_EVERY": "50"}
LONG = 600  # steps per system: 3 × 600 steps, about 2 s, ≫ the 50 steps to the first checkpoint


@pytest.fixture(scope="module")
def long_reference(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("long")
    scene = _scene(tmp, steps=LONG)
    _run(scene, tmp / "full", env=EVERY)
    return scene, tmp / "full"


def _start(scene, out, tmp_path):
    """Start a run in the background with periodic checkpoints; stderr to a file."""
    log = open(tmp_path / "stderr.txt", "w")  # a file, not a pipe: never blocks the run
    proc = subprocess.Popen(
        [CLI, "run", scene, "--out", str(out), "--no-progress"],
        stdout=subprocess.DEVNULL,
        stderr=log,
        env={**os.environ, **EVERY},
    )
    log.close()
    return proc


def _wait_for_checkpoint(proc, out, timeout=120.0):
    """Poll until a periodic checkpoint exists (the run is stepping); its step."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        assert proc.poll() is None, "the run ended before its first checkpoint"
        for path in (out / "checkpoint").glob("system_[0-9][0-9][0-9][0-9].npz"):
            try:
                with np.load(path) as data:
                    return int(data["step"])
            except (OSError, ValueError, KeyError):
                pass  # replaced under our feet: try again
        time.sleep(0.01)
    raise AssertionError(f"no checkpoint in {out} after {timeout} s")


def _stop(proc, sig, tmp_path):
    """Send ``sig`` to a run that must still be going; wait (bounded) for it to end."""
    try:
        assert proc.poll() is None, "the run finished before it could be interrupted"
        proc.send_signal(sig)
        proc.wait(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(timeout=30)
    return (tmp_path / "stderr.txt").read_text()


@pytest.mark.mpi
def test_sigterm_checkpoints_and_resume_is_exact(long_reference, tmp_path):
    scene, full = long_reference
    out = tmp_path / "out"
    proc = _start(scene, out, tmp_path)
    assert _wait_for_checkpoint(proc, out) > 0
    err = _stop(proc, signal.SIGTERM, tmp_path)
    assert proc.returncode == 1, err
    assert "SIGTERM" in (out / "incomplete.json").read_text()
    assert not (out / "summary.json").exists()
    _run(scene, out, resume=True)
    assert _summary(out) == _summary(full)


@pytest.mark.mpi
def test_sigkill_after_a_periodic_checkpoint_resumes_exactly(long_reference, tmp_path):
    """No handler runs on SIGKILL: only the periodic checkpoint survives, and suffices."""
    scene, full = long_reference
    out = tmp_path / "out"
    proc = _start(scene, out, tmp_path)
    step = _wait_for_checkpoint(proc, out)
    assert step > 0 and step % 50 == 0
    _stop(proc, signal.SIGKILL, tmp_path)
    assert proc.returncode == -signal.SIGKILL
    assert not (out / "summary.json").exists()
    assert not (out / "incomplete.json").exists()  # nothing ran after the kill
    _run(scene, out, resume=True)
    assert _summary(out) == _summary(full)
    for k in range(3):
        assert np.array_equal(_series(out, k), _series(full, k))


@pytest.mark.mpi
def test_resume_refuses_a_checkpoint_of_another_scene(reference, tmp_path):
    scene, _ = reference
    out = tmp_path / "out"
    first = _run(scene, out, env={"FENICS_FILAMENT_MAX_STEPS": "100"}, check=False)
    assert first.returncode == 1 and list((out / "checkpoint").glob("*.npz"))
    other = tmp_path / "other.toml"
    other.write_text(Path(scene).read_text().replace("dt = 0.002", "dt = 0.001"))
    refused = _run(str(other), out, resume=True, check=False)
    assert refused.returncode == 2, refused.stderr
    assert "was written by a different scene (time.dt changed)" in refused.stderr
    assert "start a new --out or rerun without --resume" in refused.stderr
    # Nothing was stepped or overwritten; the output section alone may change.
    assert not (out / "summary.json").exists()
    same = tmp_path / "same.toml"
    same.write_text(Path(scene).read_text().replace("xdmf = false", "xdmf = true"))
    _run(str(same), out, resume=True)
    resumed, uninterrupted = _summary(out), _summary(reference[1])
    assert resumed.pop("scene")["output"]["xdmf"] is True
    uninterrupted.pop("scene")
    assert resumed == uninterrupted


@pytest.mark.mpi
def test_resume_refuses_finished_systems_of_another_scene(reference, tmp_path):
    scene, _ = reference
    out = tmp_path / "out"
    _run(scene, out, env={"FENICS_FILAMENT_MAX_STEPS": "240"}, check=False)
    assert (out / "systems" / "system_0000.json").exists()
    for ckpt in (out / "checkpoint").glob("*.npz"):
        ckpt.unlink()  # only finished systems left
    other = tmp_path / "other.toml"
    other.write_text(Path(scene).read_text().replace("seed = 7", "seed = 8"))
    refused = _run(str(other), out, resume=True, check=False)
    assert refused.returncode == 2
    assert "result in" in refused.stderr and "(ensemble.seed changed)" in refused.stderr


POTENTIAL = SMALL_POTENTIAL_TOML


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
