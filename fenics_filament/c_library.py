"""The package's C libraries, compiled once per machine into a cache.

Two pieces of the package are C source held in Python strings: the Hermite table's
evaluation kernel (`fenics_filament.potentials.patches`) and the compiled Newton
step (`fenics_filament.fe.compiled_source`). `shared_library` compiles one
with the system C compiler at first use and loads it with ctypes. A library is
keyed by the hash of its source, its flags and the platform, compiled into a
temporary file and renamed into place, so concurrent MPI ranks and the nodes of a
heterogeneous cluster sharing one cache are safe (no ``-march=native`` is used).
"""

import ctypes
import hashlib
import os
import platform
import subprocess
import tempfile
from collections.abc import Sequence
from pathlib import Path


class CompileError(RuntimeError):
    """No cache folder could build or load the library (the message says why, per folder)."""


def cache_dirs() -> list[Path]:
    """Where compiled libraries are kept: ``$FENICS_FILAMENT_CACHE``, else
    ``$XDG_CACHE_HOME/fenics-filament`` (``~/.cache``), then the system temp dir."""
    root = os.environ.get("FENICS_FILAMENT_CACHE")
    if root:
        return [Path(root)]
    xdg = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return [Path(xdg) / "fenics-filament", Path(tempfile.gettempdir()) / "fenics-filament"]


def _built(directory: Path, name: str, source: str, flags: Sequence[str], key: str) -> Path:
    directory.mkdir(parents=True, exist_ok=True)
    target = directory / f"{name}_{key}.so"
    if not target.exists():
        with tempfile.TemporaryDirectory(dir=directory) as tmp:
            path = Path(tmp) / f"{name}.c"
            path.write_text(source)
            built = Path(tmp) / f"{name}.so"
            subprocess.run(
                ["cc", *flags, str(path), "-o", str(built), "-lm"],
                check=True,
                capture_output=True,
                timeout=120,
            )
            os.replace(built, target)  # atomic: concurrent ranks see one whole file
    return target


def shared_library(name: str, source: str, flags: Sequence[str]) -> ctypes.CDLL:
    """The C library ``name`` compiled from ``source`` with ``cc *flags``, loaded.

    Tries each of `cache_dirs` in turn; raises `CompileError` if none
    can build or load it.
    """
    key = hashlib.sha256(
        "\n".join((source, *flags, platform.machine(), platform.system())).encode()
    ).hexdigest()[:16]
    errors = []
    for directory in cache_dirs():
        try:
            return ctypes.CDLL(str(_built(directory, name, source, flags, key)))
        except (OSError, subprocess.SubprocessError) as error:
            errors.append(f"{directory}: {error}")
    raise CompileError("; ".join(errors))
