"""Every demo runs, in serial and under mpirun, with small settings."""

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent

# demo script -> extra arguments that keep it small
DEMOS = {
    "athermal_ensemble.py": ["--systems", "4"],
    "brownian_filament.py": [],
    "elastica.py": ["--elements", "40"],
    "theory_figures.py": [],
}


@pytest.mark.parametrize("ranks", [1, pytest.param(2, marks=pytest.mark.mpi)])
@pytest.mark.parametrize("demo", sorted(DEMOS))
def test_demo_runs(demo, ranks, tmp_path):
    cmd = [sys.executable, str(ROOT / "demos" / demo), "--out", str(tmp_path), *DEMOS[demo]]
    if ranks > 1:
        cmd = [str(BIN / "mpirun"), "-n", str(ranks), *cmd]
    run = subprocess.run(cmd, capture_output=True, text=True, timeout=900, cwd=tmp_path)
    assert run.returncode == 0, run.stdout[-2000:] + run.stderr[-4000:]
    assert any(tmp_path.iterdir()), "the demo wrote nothing"


def test_every_demo_is_listed():
    assert {p.name for p in (ROOT / "demos").glob("*.py")} == set(DEMOS)
