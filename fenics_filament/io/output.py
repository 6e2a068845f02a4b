"""Output: summary.json and XDMF of the beam state.

XDMF files are written by DOLFINx and then put in the layout every common
reader understands (`single_collection_xdmf`): ParaView (either XDMF
reader) and ``meshio.xdmf.TimeSeriesReader``.
"""

import csv
import json
import os
import xml.etree.ElementTree as ET
from io import StringIO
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


def _write_atomically(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` through a temporary file (a crash never leaves half a file)."""
    tmp = path.with_suffix(path.suffix + ".tmp")
    try:
        tmp.write_text(text)
    except BaseException:  # a full disk: no partial file left behind
        tmp.unlink(missing_ok=True)
        raise
    os.replace(tmp, path)


def write_json(path: str | Path, data: dict | list) -> None:
    """Write ``data`` as JSON atomically (a crash never leaves half a file)."""
    _write_atomically(Path(path), json.dumps(_jsonable(data), indent=2) + "\n")


def write_csv(path: str | Path, rows: list[dict]) -> None:
    """Write ``rows`` (dicts with the keys of the first) as CSV with a header, atomically."""
    text = StringIO(newline="")
    writer = csv.DictWriter(text, fieldnames=list(rows[0]))
    writer.writeheader()
    writer.writerows(rows)
    _write_atomically(Path(path), text.getvalue())


def gather_systems(comm, results: list[dict]) -> list[dict] | None:
    """Every rank's per-system results, on rank 0 in system order (None elsewhere).

    Collective: every rank must call it.
    """
    gathered = comm.gather(results, root=0)
    if comm.rank != 0:
        return None
    return sorted((r for part in gathered for r in part), key=lambda r: r["system"])


_XINCLUDE = "https://www.w3.org/2001/XInclude"


def single_collection_xdmf(path: str | Path) -> None:
    """Rewrite a DOLFINx XDMF file (the XML only; the HDF5 data is untouched) so meshio reads it.

    DOLFINx writes the mesh grid, then one temporal collection per function,
    and spells a 1D cell ``PolyLine``. meshio 5.3 knows only the XDMF
    spelling ``Polyline`` (ParaView reads either: its readers compare the
    topology type case-insensitively) and reads one temporal collection
    only. The result: the mesh grid, then ONE temporal collection whose grid
    at each time carries the attributes of every function written then.
    Idempotent; a file with a single collection keeps its attributes.
    """
    path = Path(path)
    ET.register_namespace("xi", _XINCLUDE)
    tree = ET.parse(path)
    domain = tree.getroot().find("Domain")
    for topology in domain.iter("Topology"):
        if topology.get("TopologyType") == "PolyLine":
            topology.set("TopologyType", "Polyline")
    collections = [g for g in domain.findall("Grid") if g.get("CollectionType") == "Temporal"]
    if len(collections) > 1:
        by_time: dict[str, ET.Element] = {}
        for collection in collections:
            for grid in collection.findall("Grid"):
                value = grid.find("Time").get("Value")
                if value not in by_time:
                    grid.set("Name", "functions")
                    by_time[value] = grid
                else:
                    by_time[value].extend(grid.findall("Attribute"))
            domain.remove(collection)
        merged = ET.SubElement(
            domain,
            "Grid",
            {"Name": "functions", "GridType": "Collection", "CollectionType": "Temporal"},
        )
        merged.extend(sorted(by_time.values(), key=lambda g: float(g.find("Time").get("Value"))))
    ET.indent(tree)
    tmp = path.with_suffix(path.suffix + ".tmp")
    tree.write(tmp, encoding="unicode", xml_declaration=True)
    os.replace(tmp, path)


class BeamWriter:
    """XDMF time series of displacement and rotation of one system (one process).

    On `close` the file is put in the single-collection layout of
    `single_collection_xdmf` (ParaView and meshio).
    """

    def __init__(self, system, path: str | Path):
        """``system``: a `FilamentSystem`."""
        self.system = system
        self.path = Path(path)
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
        if self.file is None:
            return
        self.file.close()
        self.file = None
        single_collection_xdmf(self.path)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
