"""``./run.sh``'s install step: quiet, without setuptools' editable-install notice.

The install line's warning filter is read from run.sh itself and applied to the build
backend's editable build of this checkout (what pip runs for ``pip install -e``, with
the environment passed on), into a throw-away folder: nothing is installed. Without
the filter the notice appears, so the test sees what the filter removes.
"""

import os
import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
NOTICE = "Editable installation"


def _editable_build_stderr(out: Path, env: dict) -> str:
    out.mkdir()
    done = subprocess.run(
        [
            sys.executable,
            "-c",
            f"from setuptools import build_meta; build_meta.build_editable({str(out)!r})",
        ],
        capture_output=True,
        text=True,
        cwd=ROOT,
        env=env,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr[-2000:]
    assert list(out.glob("*.whl")), "no editable wheel built"
    return done.stderr


def test_run_sh_installs_without_the_editable_notice(tmp_path):
    script = (ROOT / "run.sh").read_text()
    install = [line for line in script.splitlines() if "pip install" in line and " -e " in line]
    assert len(install) == 1, install
    match = re.search(r'PYTHONWARNINGS="([^"]+)"', install[0])
    assert match, f"run.sh's install line sets no warning filter: {install[0]}"
    env = {k: v for k, v in os.environ.items() if k != "PYTHONWARNINGS"}
    assert NOTICE in _editable_build_stderr(tmp_path / "plain", env)
    filtered = {**env, "PYTHONWARNINGS": match.group(1)}
    assert NOTICE not in _editable_build_stderr(tmp_path / "filtered", filtered)
