"""``./run.sh``'s install step: quiet, without setuptools' editable-install notice.

The install command's warning filter is read from run.sh itself and applied to the same
kind of install (editable, this checkout) into a throw-away prefix; without the filter
the notice appears, so the test sees what the filter removes.
"""

import os
import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
NOTICE = "Editable installation"


def _editable_install(prefix: Path, env: dict) -> str:
    done = subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "install",
            "--quiet",
            "--no-deps",
            "--no-build-isolation",
            "--no-index",
            "--prefix",
            str(prefix),
            "-e",
            str(ROOT),
        ],
        capture_output=True,
        text=True,
        env=env,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr[-2000:]
    return done.stdout + done.stderr


def test_run_sh_installs_without_the_editable_notice(tmp_path):
    script = (ROOT / "run.sh").read_text()
    install = [line for line in script.splitlines() if "pip install" in line and "-e" in line]
    assert len(install) == 1, install
    match = re.search(r'PYTHONWARNINGS="([^"]+)"', install[0])
    assert match, f"run.sh's install line sets no warning filter: {install[0]}"
    env = {k: v for k, v in os.environ.items() if k != "PYTHONWARNINGS"}
    assert NOTICE in _editable_install(tmp_path / "plain", env)
    quiet = _editable_install(tmp_path / "filtered", {**env, "PYTHONWARNINGS": match.group(1)})
    assert quiet.strip() == "", quiet
