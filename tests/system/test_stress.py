"""Numerical stability under stress: the guards that stop a run cleanly, and the quick
stress table (``tests/system/stress.py --quick``; the full table is docs/stress.md).

The step-size guard of the exact schemes is tested in tests/test_scene.py, the
rotation limit of Newton in tests/test_dynamics_relax.py.
"""

import errno
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from fenics_filament import cli
from fenics_filament.ensemble.checkpoint import load_checkpoint, save_checkpoint
from fenics_filament.physics.overdamped import StepStatistics
from fenics_filament.physics.trajectory import Snapshot
from fenics_filament.scene import scene_from_mapping

ROOT = Path(__file__).resolve().parents[2]


def test_a_full_disk_keeps_the_previous_checkpoint(tmp_path, monkeypatch):
    """A checkpoint write that fails half-way (ENOSPC) leaves no partial file, and the
    checkpoint written before it still loads, unchanged."""
    scene = scene_from_mapping({"time": {"dt": 0.01, "steps": 10}})
    path = tmp_path / "checkpoint" / "system_0000.npz"
    first = Snapshot(np.arange(6.0), 3, [np.ones(1)] * 3, StepStatistics(steps=3))
    save_checkpoint(path, first, 0, scene)

    def full_disk(f, **_):
        f.write(b"x" * 100)  # part of the file reaches the disk, then it is full
        raise OSError(errno.ENOSPC, "No space left on device", str(f.name))

    monkeypatch.setattr(np, "savez", full_disk)
    second = Snapshot(np.zeros(6), 5, [np.ones(1)] * 5, StepStatistics(steps=5))
    with pytest.raises(OSError):
        save_checkpoint(path, second, 0, scene)
    assert sorted(p.name for p in path.parent.iterdir()) == ["system_0000.npz"]
    monkeypatch.undo()
    back = load_checkpoint(path)
    assert back.step == 3 and np.array_equal(back.state, first.state)


@pytest.mark.parametrize("code", [errno.ENOSPC, errno.EDQUOT])
def test_a_full_disk_is_one_line_naming_resume(monkeypatch, capsys, code):
    def run(args):
        raise OSError(code, "no room", "/data/out/timeseries/system_0003.h5")

    monkeypatch.setattr(cli, "_run", run)
    assert cli.main(["run", "--out", "/data/out"]) == cli.EXIT_FAILED
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "disk is full" in err[0]
    assert "system_0003.h5" in err[0] and "/data/out" in err[0] and "--resume" in err[0]
    # Any other OSError stays an unexpected error (one line, exit 1).
    monkeypatch.setattr(cli, "_run", lambda args: (_ for _ in ()).throw(OSError(5, "I/O")))
    assert cli.main(["run"]) == cli.EXIT_FAILED
    assert "unexpected error: OSError" in capsys.readouterr().err


def test_quick_stress_table(tmp_path):
    """``tests/system/stress.py --quick``: Δt = 1 s, 100× room temperature under both
    schemes (refused with the guard's message / run by implicit Euler), 10 elements, and
    the T = 0 release of a rolled-up filament with its energy balance — every row as
    expected, with the invariants it checks."""
    rows_file = tmp_path / "rows.json"
    done = subprocess.run(
        [
            sys.executable,
            str(ROOT / "tests" / "system" / "stress.py"),
            "--quick",
            "--json",
            rows_file,
        ],
        capture_output=True,
        text=True,
        timeout=600,
        cwd=ROOT,
    )
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    rows = {r["case"]: r for r in json.loads(rows_file.read_text())}
    assert len(rows) == 5
    refused = rows["IE-Gibbs, 100× room T, L = 1 µm"]
    assert refused["exit_code"] == 2 and "time.dt" in refused["message"]
    hot = rows["IE, 100× room T, L = 1 µm"]
    assert hot["finished"] and hot["limited"] > 0 and hot["invariants"]["bc"]
    release = rows["IE, full circle released, 0 K"]
    assert release["invariants"]["energy"] and release["rolled_tip_gap_um"] < 1e-6
    for row in rows.values():
        assert all(v is not False for v in row["invariants"].values()), row
