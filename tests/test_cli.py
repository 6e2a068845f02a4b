"""The command line end to end: a static scene in serial and under mpirun."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

BIN = Path(sys.executable).parent

SCENE = """
[filament]
length = 5.0
elements = 20

[supports.right]
type = "roller"
force = [2.0, 0.0]
"""


def run_cli(args, cwd, ranks=1):
    cmd = [str(BIN / "fenics-filament"), *args]
    if ranks > 1:
        cmd = [str(BIN / "mpirun"), "-n", str(ranks), *cmd]
    return subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, timeout=600)


def test_static_run_writes_summary_and_xdmf(tmp_path):
    (tmp_path / "scene.toml").write_text(SCENE)
    run = run_cli(["run", "scene.toml", "--out", "out"], tmp_path)
    assert run.returncode == 0, run.stderr
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["mode"] == "static"
    assert summary["scene"]["filament"]["length"] == 5.0
    (filament,) = summary["filaments"]
    # A straight bar under tension τ stretches by τ L / EA exactly.
    EA = 1.3e10 * 1.9e-5
    assert filament["right_end_displacement"][0] == pytest.approx(2.0 * 5.0 / EA, rel=1e-9)
    assert filament["right_end_displacement"][1] == 0.0
    assert (tmp_path / "out" / "beam.xdmf").exists() and (tmp_path / "out" / "beam.h5").exists()


@pytest.mark.mpi
def test_static_run_under_mpirun_matches_serial(tmp_path):
    """A single static system runs on rank 0; the other ranks must neither hang nor
    change the result (ensembles under MPI are tested in test_athermal/test_dynamics_run)."""
    (tmp_path / "scene.toml").write_text(SCENE)
    serial = run_cli(["run", "scene.toml", "--out", "one"], tmp_path)
    parallel = run_cli(["run", "scene.toml", "--out", "two"], tmp_path, ranks=2)
    assert serial.returncode == 0, serial.stderr
    assert parallel.returncode == 0, parallel.stderr
    one = json.loads((tmp_path / "one" / "summary.json").read_text())
    two = json.loads((tmp_path / "two" / "summary.json").read_text())
    assert two["ranks"] == 2
    assert one["filaments"] == two["filaments"]


def test_run_refuses_bad_scene_before_running(tmp_path):
    (tmp_path / "bad.toml").write_text("[time]\ndt = -0.01\n")
    run = run_cli(["run", "bad.toml", "--out", "out"], tmp_path)
    assert run.returncode != 0
    assert "time.dt" in run.stderr
    assert not (tmp_path / "out").exists()


def test_a_solve_that_cannot_converge_is_one_clear_line(tmp_path):
    """No traceback: the CLI names the failed Newton solve, and no stale summary survives."""
    (tmp_path / "scene.toml").write_text(
        SCENE + '\n[solver]\nmax_iterations = 1\nmax_bisections = 0\ntangent = "consistent"\n'
        "rtol = 1e-14\natol = 1e-300\nxtol = 1e-300\n"
    )
    (tmp_path / "out").mkdir()
    (tmp_path / "out" / "summary.json").write_text("{}")
    run = run_cli(["run", "scene.toml", "--out", "out", "--overwrite"], tmp_path)
    assert run.returncode == 1
    assert "did not converge" in run.stderr and "Traceback" not in run.stderr
    assert not (tmp_path / "out" / "summary.json").exists()
