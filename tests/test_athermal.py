"""Athermal ensembles (issue 4, item 4): ΔL of static equilibria against the exact theory.

Paper's force-controlled sets (section VI.B): V0 = 1/256² pN, ξ = 1 µm, L0 = 5 µm,
(a) τ = 0.006 pN with the paper's filament, (b) τ = 0 with κ = 0.0125 pN·µm².
Field: sine box [5, 20] µm, modes [40, 160], filament on the edge y = 0 (the
Eq. force-variance convention). The reference is the theory module's exact mode
sum for this ensemble (`mean_excess_length`), a linear response: its error at
these V0 is O(V0²) relative (measured < 2e-3 per realisation, see
test_potential_coupling.py), far below the sampling error.
"""

import json
import os
import subprocess
import sys
from pathlib import Path

import dolfinx_solver  # noqa: F401  (before dolfinx)
from mpi4py import MPI

import numpy as np
import pytest
from conftest import strip_timings

from fenics_filament.cli import main
from fenics_filament.ensemble.runner import run_scene
from fenics_filament.scene import load_scene, scene_from_mapping

ROOT = Path(__file__).resolve().parents[1]
SCENES = ROOT / "demos" / "scenes"
BIN = Path(sys.executable).parent


def scene(name, systems, elements, seed=None, xdmf=False):
    base = load_scene(SCENES / f"force_controlled_{name}.toml")
    data = base.to_dict()
    table = {
        "filament": {
            k: data["filament"][k] for k in ("length", "youngs_modulus", "area", "inertia")
        },
        "supports": {
            "left": {"type": "pinned"},
            "right": {"type": "roller", "force": list(base.supports.right.force)},
        },
        "potential": {
            k: v
            for k, v in data["potential"].items()
            if k in ("kind", "amplitude", "correlation_length", "box", "modes", "seed")
        },
        "ensemble": {"systems": systems},
        "output": {"xdmf": xdmf},
    }
    table["filament"]["elements"] = elements
    if seed is not None:
        table["potential"]["seed"] = seed
    return scene_from_mapping(table)


def check_against_theory(summary, sigmas=3.0):
    e, t = summary["ensemble"], summary["theory"]
    assert t["lines"][0]["convention"] == "edge"
    assert abs(e["mean"] - t["mean_excess_length"]) <= sigmas * e["standard_error"], (e, t)
    # Deterministic: the FE ΔL of each realisation is its own linear response.
    fe = np.array(
        [f["excess_length_geometric"] for s in summary["systems"] for f in s["filaments"]]
    )
    lr = np.array(
        [f["excess_length_linear_response"] for s in summary["systems"] for f in s["filaments"]]
    )
    assert np.max(np.abs(fe / lr - 1)) < 1e-2  # O(h²) at 50 elements
    assert abs(fe.mean() / lr.mean() - 1) < 3e-3


@pytest.mark.parametrize("name", ["tension", "bending"])
def test_ensemble_mean_small(name, tmp_path):
    """CI: 48 realisations, 50 elements; within 3 SE (SE/mean ≈ 0.15-0.2).

    Power: the ensemble check alone only catches a bias above ~50 % of the
    mean; the sharp part is deterministic, every realisation's FE ΔL against
    its own linear response to 1e-2 (check_against_theory). The full-size
    slow test (1024 realisations, SE/mean < 0.06) catches ~15 %.
    """
    summary = run_scene(scene(name, 48, 50), tmp_path, MPI.COMM_SELF)
    check_against_theory(summary)
    assert summary["ensemble"]["count"] == 48
    assert summary["solver"]["bisections"] == 0


@pytest.mark.slow
@pytest.mark.parametrize("name", ["tension", "bending"])
def test_ensemble_mean_full(name, tmp_path):
    """Full size: 1024 realisations, 100 elements (L0/h as the paper's 400 per 20 µm)."""
    summary = run_scene(scene(name, 1024, 100, seed=11), tmp_path, MPI.COMM_SELF)
    check_against_theory(summary)
    e = summary["ensemble"]
    assert e["standard_error"] / e["mean"] < 0.06


def test_summary_contents_and_output(tmp_path):
    summary = run_scene(scene("bending", 2, 20, xdmf=True), tmp_path, MPI.COMM_SELF)
    assert summary["mode"] == "athermal"
    assert "temperature" in summary["note"]
    paper = summary["theory"]["paper"]
    assert paper["equation"] == "Delta-L-large-bending"
    assert paper["limit"] == pytest.approx(1.2e-5, rel=0.05)
    for f in ("field.xdmf", "field.h5", "beam.xdmf", "field.png"):
        assert (tmp_path / f).stat().st_size > 0


@pytest.mark.mpi
def test_mpi_ranks_do_not_change_the_result(tmp_path):
    path = tmp_path / "scene.toml"
    text = (SCENES / "force_controlled_tension.toml").read_text()
    text = text.replace("elements = 100", "elements = 20").replace("systems = 16", "systems = 5")
    path.write_text(text.replace("xdmf = true", "xdmf = false"))
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1")
    summaries = []
    for n in (1, 2):
        out = tmp_path / f"n{n}"
        cmd = [str(BIN / "mpirun"), "-n", str(n), str(BIN / "fenics-filament"), "run", str(path)]
        subprocess.run([*cmd, "--out", str(out)], check=True, env=env, timeout=300)
        summaries.append(json.loads((out / "summary.json").read_text()))
    assert summaries[1]["ranks"] == 2
    assert sorted({s["rank"] for s in summaries[1]["systems"]}) == [0, 1]
    assert strip_timings(summaries[0]) == strip_timings(summaries[1])


BAD = [
    ("amplitude = 1.52587890625e-05", "amplitude = -1.0", "potential.amplitude"),
    ("correlation_length = 1.0", "correlation_length = 0.0", "potential.correlation_length"),
    ("box = [5.0, 20.0]", "box = [4.0, 20.0]", "potential.box"),
    ("seed = 2024", "seed = 2024\ngrid = [20, 200]", "potential.grid"),
]


@pytest.mark.parametrize("old, new, key", BAD)
def test_bad_potential_input_is_named(old, new, key, tmp_path, capsys):
    text = (SCENES / "force_controlled_tension.toml").read_text()
    assert old in text
    path = tmp_path / "bad.toml"
    path.write_text(text.replace(old, new))
    assert main(["check", str(path)]) != 0
    assert key in capsys.readouterr().err


def test_athermal_run_resumes_without_redoing_finished_systems(tmp_path):
    """The one runner serves athermal runs too: finished systems are kept and skipped."""
    s = scene("tension", 3, 20)
    full = run_scene(s, tmp_path, MPI.COMM_SELF)
    (tmp_path / "systems" / "system_0002.json").unlink()
    (tmp_path / "summary.json").unlink()
    before = (tmp_path / "systems" / "system_0000.json").stat().st_mtime_ns
    resumed = run_scene(s, tmp_path, MPI.COMM_SELF, resume=True)
    assert (tmp_path / "systems" / "system_0000.json").stat().st_mtime_ns == before
    assert strip_timings(resumed) == strip_timings(full)
