"""The command line end to end: a static scene in serial and under mpirun."""

import json
import os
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


def _one_line_error(run, *names):
    assert run.returncode == 2, run.stderr
    assert "Traceback" not in run.stderr and len(run.stderr.strip().splitlines()) == 1
    for name in names:
        assert name in run.stderr


def test_bad_paths_are_one_line_errors(tmp_path):
    (tmp_path / "scene.toml").write_text(SCENE)
    (tmp_path / "folder").mkdir()
    (tmp_path / "file").write_text("")
    _one_line_error(run_cli(["run", "folder", "--out", "out"], tmp_path), "folder is a directory")
    _one_line_error(
        run_cli(["run", "scene.toml", "--out", "file/out"], tmp_path), "file is not a directory"
    )
    _one_line_error(run_cli(["check", "folder"], tmp_path), "folder is a directory")
    assert not (tmp_path / "out").exists()


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into a read-only folder anyway")
def test_unwritable_out_is_one_line_error(tmp_path):
    (tmp_path / "scene.toml").write_text(SCENE)
    (tmp_path / "locked").mkdir(mode=0o500)
    try:
        run = run_cli(["run", "scene.toml", "--out", "locked/out"], tmp_path)
    finally:
        (tmp_path / "locked").chmod(0o700)
    _one_line_error(run, "locked is not writable")


def test_memory_guard_refuses_a_huge_scene_and_check_estimates_it(tmp_path):
    from fenics_filament.estimate import BYTES_PER_ELEMENT

    (tmp_path / "huge.toml").write_text(SCENE.replace("elements = 20", "elements = 100000000"))
    need = f"{BYTES_PER_ELEMENT * 1e8 / 1024**3:.3g} GB"  # the system dominates
    check = run_cli(["check", "huge.toml"], tmp_path)
    assert check.returncode == 0, check.stderr
    assert f"peak memory ≈ {need} per rank" in check.stderr and "wall time ≈" in check.stderr
    run = run_cli(["run", "huge.toml", "--out", "out"], tmp_path)
    _one_line_error(run, f"memory: the scene needs ≈ {need}", "available (MemAvailable)")
    assert not (tmp_path / "out").exists()


def test_memory_guard_refuses_a_brownian_scene_of_a_trillion_elements(tmp_path):
    """The scene's checks before the guard (the step-size guard's mode sum) allocate
    nothing per element: the guard refuses it by name, no MemoryError."""
    scene = SCENE.replace("elements = 20", "elements = 1000000000000")
    (tmp_path / "huge.toml").write_text(scene + "\n[time]\ndt = 0.01\nsteps = 10\n")
    run = run_cli(["run", "huge.toml", "--out", "out"], tmp_path)
    _one_line_error(run, "memory: the scene needs ≈", "filament.elements")
    assert "MemoryError" not in run.stderr
    assert not (tmp_path / "out").exists()


def test_help_is_plain_text():
    for args in (["--help"], ["run", "--help"], ["merge", "--help"]):
        text = run_cli(args, ".").stdout
        assert "usage: fenics-filament" in text
        assert "``" not in text and ":func:" not in text and ":mod:" not in text
    assert "--no-progress" in run_cli(["run", "--help"], ".").stdout


def test_check_prints_the_references_of_a_thermal_scene(tmp_path):
    """Before a run, on request: the exact mean of the scheme, Gibbs, continuum and the
    unresolved modes."""
    (tmp_path / "scene.toml").write_text(SCENE + "\n[time]\ndt = 0.01\nsteps = 10\n")
    run = run_cli(["check", "--references", "scene.toml"], tmp_path)
    assert run.returncode == 0, run.stderr
    assert json.loads(run.stdout)["time"]["scheme"] == "implicit_euler_gibbs"
    for text in ("chain_scheme =", "chain_gibbs =", "continuum =", "unresolved modes (n > 20)"):
        assert text in run.stderr, run.stderr
    assert "run: newton.xtol = " in run.stderr and "xtol_thermal 0.01" in run.stderr
    assert "known_bias: implicit_euler_gibbs" in run.stderr  # the frozen-mode metric effect, said


def test_plain_check_of_a_thermal_scene_imports_no_dolfinx(tmp_path):
    """Without ``--references``, ``check`` of a T > 0 Brownian scene resolves it, prints
    what the run will use and compiles nothing: no dolfinx, no references, a hint."""
    path = tmp_path / "scene.toml"
    path.write_text(SCENE + "\n[time]\ndt = 0.01\nsteps = 10\n")
    code = (
        "import sys; from fenics_filament.cli import main; "
        f"code = main(['check', {str(path)!r}]); print(code, 'dolfinx' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split()[-2:] == ["0", "False"], out.stderr
    assert "run: newton.xtol = " in out.stderr
    assert "chain_scheme =" not in out.stderr and "check --references" in out.stderr
