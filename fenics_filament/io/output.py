"""Output: summary.json and XDMF of the beam state."""

import json
import os
from pathlib import Path

from mpi4py import MPI

import numpy as np
from dolfinx import io


def _jsonable(value):
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return _jsonable(value.tolist())
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, float) and not np.isfinite(value):
        return str(value)
    return value


def write_json(path: str | Path, data: dict) -> None:
    """Write ``data`` as JSON atomically (a crash never leaves half a file)."""
    path = Path(path)
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_text(json.dumps(_jsonable(data), indent=2) + "\n")
    os.replace(tmp, path)


def gather_systems(comm, results: list[dict]) -> list[dict] | None:
    """Every rank's per-system results, on rank 0 in system order (None elsewhere).

    Collective: every rank must call it.
    """
    gathered = comm.gather(results, root=0)
    if comm.rank != 0:
        return None
    return sorted((r for part in gathered for r in part), key=lambda r: r["system"])


class BeamWriter:
    """XDMF time series of displacement and rotation of one system (one process)."""

    def __init__(self, system, path: str | Path):
        """``system``: a :class:`~fenics_filament.fe.system.FilamentSystem`."""
        self.system = system
        self.file = io.XDMFFile(MPI.COMM_SELF, str(path), "w")
        self.file.write_mesh(system.mesh)
        self.u, self.theta = system.output_functions()

    def write(self, t: float) -> None:
        u, theta = self.system.output_functions()
        self.u.x.array[:] = u.x.array
        self.theta.x.array[:] = theta.x.array
        self.file.write_function(self.u, t)
        self.file.write_function(self.theta, t)
        self.file.flush()

    def close(self) -> None:
        self.file.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
