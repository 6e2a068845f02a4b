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
    # Every "wrote PATH" line names a file that exists, once: under mpirun the
    # figures and the summary come from rank 0 alone.
    wrote = [line.split(" ", 1)[1] for line in run.stdout.splitlines() if line.startswith("wrote ")]
    assert wrote, "the demo reports no file written:\n" + run.stdout[-2000:]
    assert len(wrote) == len(set(wrote)), f"files reported more than once: {wrote}"
    files = [
        Path(w) if Path(w).is_absolute() else tmp_path / w for w in wrote if " files in " not in w
    ]
    for path in files:
        assert path.is_file() and path.stat().st_size > 0, f"{path} reported but not written"
    assert any(p.suffix == ".png" for p in files), f"no figure among {wrote}"


def test_every_demo_is_listed():
    assert {p.name for p in (ROOT / "demos").glob("*.py")} == set(DEMOS)
