"""What a run leaves on disk: the figure, the HDF5 units, XDMF that meshio reads.

Three tiny runs in-process (one rank): Brownian (with an XDMF time series),
athermal (three realisations) and static (a cantilever under a tip force).
"""

import json
from pathlib import Path

import dolfinx_solver  # noqa: F401  (before dolfinx)
from mpi4py import MPI

import h5py
import meshio
import numpy as np
import pytest

from fenics_filament.ensemble.runner import run_scene
from fenics_filament.io.plots import write_run_figures
from fenics_filament.scene import scene_from_mapping

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"

SCENES = {
    "brownian": {
        "filament": {"length": 2.0, "elements": 12, "count": 2},
        "supports": {"right": {"type": "roller", "force": [1.0, 0.0]}},
        "time": {"dt": 0.002, "steps": 40, "burn_in": 10},
        "ensemble": {"systems": 2, "seed": 3},
        "output": {"every": 20},
    },
    "athermal": {
        "filament": {"length": 5.0, "elements": 20},
        "supports": {"right": {"type": "roller", "force": [0.006, 0.0]}},
        "potential": {
            "kind": "force_controlled",
            "amplitude": 1.52587890625e-05,
            "correlation_length": 1.0,
            "box": [5.0, 20.0],
            "modes": [10, 40],
            "seed": 5,
        },
        "ensemble": {"systems": 3},
    },
    "static": {
        "filament": {"length": 20.0, "elements": 20},
        "supports": {"left": {"type": "clamped"}, "right": {"type": "free", "force": [0, -0.01]}},
    },
}


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    out = {}
    for mode, table in SCENES.items():
        folder = tmp_path_factory.mktemp(mode)
        summary = run_scene(scene_from_mapping(table), folder, comm=MPI.COMM_SELF)
        assert summary["mode"] == mode
        out[mode] = (folder, summary)
    return out


@pytest.mark.parametrize(
    "mode, name",
    [("brownian", "excess_length.png"), ("athermal", "excess_length.png"), ("static", "shape.png")],
)
def test_every_run_writes_its_figure(runs, mode, name):
    folder, summary = runs[mode]
    on_disk = json.loads((folder / "summary.json").read_text())
    assert summary["figures"] == on_disk["figures"] == [name]
    data = (folder / name).read_bytes()
    assert data[:8] == PNG_MAGIC
    assert len(data) > 15_000, f"{name}: {len(data)} bytes, an empty figure?"


def test_figures_never_raise(tmp_path):
    assert write_run_figures({"mode": "brownian", "systems": [{"system": 0}]}, tmp_path) == []
    assert write_run_figures({"mode": "static"}, tmp_path) == []
    assert write_run_figures({"mode": "athermal", "systems": "garbage"}, tmp_path) == []
    assert write_run_figures({}, tmp_path) == []
    assert not list(tmp_path.iterdir())


def test_timeseries_carry_units(runs):
    folder, summary = runs["brownian"]
    for k in (0, 1):
        with h5py.File(folder / "timeseries" / f"system_{k:04d}.h5") as h5:
            assert h5["excess_length"].attrs["units"] == "um"
            assert h5["time"].attrs["units"] == "s"
            assert h5.attrs["dt_units"] == "s"
            assert h5["excess_length"].shape == (40, 2)
            np.testing.assert_allclose(h5["time"][...], 0.002 * np.arange(1, 41))


def _end_values(points, displacement, x0, x1):
    """Per filament (ordered by y): u_x at the right end minus u_x at the left end."""
    left = np.flatnonzero(np.isclose(points[:, 0], x0))
    right = np.flatnonzero(np.isclose(points[:, 0], x1))
    left, right = left[np.argsort(points[left, 1])], right[np.argsort(points[right, 1])]
    return displacement[right, 0] - displacement[left, 0]


def test_meshio_reads_the_brownian_time_series(runs):
    folder, _ = runs["brownian"]
    result = json.loads((folder / "systems" / "system_0001.json").read_text())
    with meshio.xdmf.TimeSeriesReader(folder / "xdmf" / "system_0001.xdmf") as reader:
        points, cells = reader.read_points_cells()
        assert [c.type for c in cells] == ["line"] and cells[0].data.shape == (24, 2)
        assert points.shape == (26, 2)
        times = []
        for step in range(reader.num_steps):
            t, point_data, _ = reader.read_data(step)
            times.append(t)
            assert point_data["displacement"].shape == (26, 3)
            assert point_data["rotation"].shape == (26, 1)
    assert times == pytest.approx([0.04, 0.08])  # every 20 steps of 0.002 s
    # The last snapshot is the final state: its ΔL is the time series' last value.
    dl = -_end_values(points, point_data["displacement"], 0.0, 2.0)
    np.testing.assert_allclose(dl, result["final_excess_length"], rtol=1e-10, atol=1e-15)


@pytest.mark.parametrize("mode, name", [("static", "beam.xdmf"), ("athermal", "field.xdmf")])
def test_meshio_reads_the_single_state(runs, mode, name):
    folder, summary = runs[mode]
    with meshio.xdmf.TimeSeriesReader(folder / name) as reader:
        points, cells = reader.read_points_cells()
        assert reader.num_steps == 1
        _, point_data, _ = reader.read_data(0)
    if mode == "static":
        assert [c.type for c in cells] == ["line"]
        tip = np.flatnonzero(np.isclose(points[:, 0], 20.0))
        np.testing.assert_allclose(
            point_data["displacement"][tip, :2].ravel(),
            summary["filaments"][0]["right_end_displacement"],
            rtol=1e-12,
        )
    else:
        assert [c.type for c in cells] == ["triangle"]
        assert set(point_data) == {"V", "force"}
        assert np.ptp(point_data["V"]) > 0


def test_xdmf_rewrite_is_idempotent(runs):
    from fenics_filament.io.output import single_collection_xdmf

    path = Path(runs["static"][0]) / "beam.xdmf"
    before = path.read_text()
    single_collection_xdmf(path)
    assert path.read_text() == before
    assert "Polyline" in before and "PolyLine" not in before
    assert before.count('CollectionType="Temporal"') == 1
