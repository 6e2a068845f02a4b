"""The recorder of a Brownian trajectory: named observables, checkpointed, combined per name.

1. The axial force it records is the forms' EA Γ1 (tested on a random state).
2. Physics: the time average of the end-of-step EA Γ1 is that of the quasi-static
   axial force N* of the same shapes (docs/dynamics.md, Eq. (D19)), although one
   step's EA Γ1 carries that step's axial noise.
3. A trajectory stopped, checkpointed and resumed records bit for bit what an
   uninterrupted one records; a checkpoint of an older fenics-filament (ΔL only) is
   refused on --resume with the cause named, before anything runs.
4. A run writes the record to its files and quotes the local-tension equipartition.
"""

import json

import dolfinx_solver  # noqa: F401  (before dolfinx)
from mpi4py import MPI

import h5py
import numpy as np
import pytest
from conftest import BROWNIAN_SCENE, pinned_roller_scene
from dolfinx import fem

from fenics_filament.analysis.statistics import mean_and_error
from fenics_filament.ensemble import checkpoint as store
from fenics_filament.ensemble.runner import run_scene
from fenics_filament.ensemble.tasks import (
    brownian_stepper,
    combine_brownian,
    local_tension_equipartition,
)
from fenics_filament.errors import SceneError
from fenics_filament.fe.linearisation import QuasiStaticBalance
from fenics_filament.fe.system import FilamentSystem
from fenics_filament.io.console import result_block
from fenics_filament.physics.overdamped import StepStatistics
from fenics_filament.physics.recorder import (
    AXIAL_FORCE,
    BROWNIAN_OBSERVABLES,
    EXCESS_LENGTH,
    MissingRecord,
    Observable,
)
from fenics_filament.physics.trajectory import Snapshot, Trajectory
from fenics_filament.scene import load_scene
from fenics_filament.theory import local_tension as lt
from fenics_filament.units import thermal_energy

TAU = 1.0  # pN


def _scene(elements=20, length=4.0, count=1, steps=10, burn_in=0):
    return pinned_roller_scene(
        TAU,
        filament={"length": length, "elements": elements, "count": count},
        time={"dt": 0.01, "steps": steps, "burn_in": burn_in},
        solver={"rtol": 1e-6},
        ensemble={"seed": 5},
        output={"xdmf": False},
    )


def test_axial_force_is_the_forms_EA_gamma1():
    """On a random state (rotations ~0.3 rad, strains ~1e-2), per element of 2 filaments."""
    scene = _scene(elements=12, count=2)
    system = FilamentSystem(scene.filament, scene.supports)
    rng = np.random.default_rng(1)
    w = system.w.x.array
    w[:] = 0.01 * rng.standard_normal(w.size)
    w[system.node_dofs[:, 2]] = 0.3 * rng.standard_normal(len(system.node_dofs))
    recorded = AXIAL_FORCE.probe(system)()  # (filaments, elements)
    system.mip_base.x.array[:] = w
    system.mip_step.x.array[:] = 0.0
    system.update_section_forces()  # (EA Γ1, GA_s Γ2) per DG0 cell, from the forms
    forms = system.section_forces.x.array.reshape(-1, 2)[:, 0]
    S = system.section_forces.function_space
    mid = S.tabulate_dof_coordinates()[: len(forms), :2]
    for i in range(2):
        mine = np.flatnonzero(np.isclose(mid[:, 1], scene.filament.line_y(i)))
        mine = mine[np.argsort(mid[mine, 0])]
        np.testing.assert_allclose(recorded[i], forms[mine], rtol=1e-9, atol=1e-9)
    assert np.max(np.abs(recorded)) > 100.0  # the strains really load the elements


def _quasi_static_mean(stepper):
    """An observable defined in one place: the arclength mean of N* (no potential)."""

    def probe(system):
        S = fem.functionspace(system.mesh, ("DG", 0))
        balance = QuasiStaticBalance(system, S, stepper.node_weight)
        return lambda: np.array([np.mean(balance.axial_force(system.w.x.array))])

    return Observable("quasi_static_axial_force", "pN", "arclength mean of N*", probe)


def _mean_axial_force(system):
    measure = AXIAL_FORCE.probe(system)
    return lambda: np.mean(measure(), axis=1)


MEAN_AXIAL_FORCE = Observable(
    "mean_axial_force", "pN", "arclength mean of EA Γ1", _mean_axial_force
)


def test_time_averaged_axial_force_is_the_quasi_static_one():
    """4 µm, 20 elements, τ = 1 pN, Δt = 0.01 s, 4000 steps: the per-step difference of the
    arclength means of EA Γ1 and N* (std 0.08 pN: the step's axial noise, τ_int ≈ 0.5
    step) averages to zero within 4 of its block-averaging SE (1.3e-3 pN; measured
    +1.2 SE): the test's power is a bias of 0.5 % of τ. The recorded profile's time
    average is the mean of the same steps."""
    steps = 4000
    scene = _scene(steps=steps)
    stepper = brownian_stepper(scene, solver=scene.solver, seed=3)
    start = stepper.system.w.x.array.copy()
    observables = (EXCESS_LENGTH, AXIAL_FORCE, MEAN_AXIAL_FORCE, _quasi_static_mean(stepper))
    trajectory = Trajectory(stepper, 0, steps, start, observables, burn_in=0)
    trajectory.advance(steps)
    recorder = trajectory.recorder
    ea = recorder.series("mean_axial_force")[:, 0]
    star = recorder.series("quasi_static_axial_force")[:, 0]
    difference = mean_and_error(ea - star)
    assert difference["plateau"], difference
    assert np.std(ea - star) > 10 * difference["stderr"]  # the noise is there, and averages
    assert abs(difference["mean"]) < 4 * difference["stderr"], difference
    assert np.mean(recorder.average("axial_force")) == pytest.approx(np.mean(ea), rel=1e-12)
    assert abs(np.mean(star) - TAU) < 0.01 * TAU  # N* = τ cos θ + R sin θ: τ to O(θ²)


def test_a_resumed_trajectory_records_what_an_uninterrupted_one_records(tmp_path):
    """30 + 30 steps through a checkpoint file = 60 steps, bit for bit (burn-in 20)."""
    scene = _scene(steps=60, burn_in=20)
    stepper = brownian_stepper(scene, solver=scene.solver, seed=3)
    start = stepper.system.w.x.array.copy()

    def trajectory():
        return Trajectory(stepper, 0, 60, start, BROWNIAN_OBSERVABLES, burn_in=20)

    whole = trajectory()
    whole.advance(60)
    first = trajectory()
    first.advance(30)
    path = tmp_path / "checkpoint" / "system_0000.npz"
    store.save_checkpoint(path, first.snapshot(), 0, scene)
    store.check_resumable(scene, tmp_path)  # every record is there
    second = trajectory()
    second.restore(store.load_checkpoint(path))
    second.advance(60)
    assert np.array_equal(second.series, whole.series) and second.series.shape == (60, 1)
    a, b = second.recorder, whole.recorder
    assert a.averaged_steps == b.averaged_steps == 40
    assert np.array_equal(a.average("axial_force"), b.average("axial_force"))


def test_an_older_checkpoint_is_refused_with_its_cause(tmp_path):
    """A checkpoint with the ΔL series only (what fenics-filament wrote before the
    recorder): it loads, but it cannot continue the axial force's time average."""
    scene = _scene(steps=60)
    path = tmp_path / "checkpoint" / "system_0000.npz"
    path.parent.mkdir()
    with open(path, "wb") as f:  # the older layout, key by key
        np.savez(
            f,
            state=np.zeros(6),
            step=3,
            series=np.ones((3, 1)),
            stats=np.zeros(len(StepStatistics.counters()), dtype=np.int64),
            system=0,
            fingerprint=store.scene_fingerprint(scene),
            scene=json.dumps(store.resume_scene(scene), sort_keys=True),
        )
    snap = store.load_checkpoint(path)
    assert snap.step == 3 and np.array_equal(snap.series, np.ones((3, 1)))
    with pytest.raises(SceneError, match="no record of axial_force.*older fenics-filament"):
        store.check_resumable(scene, tmp_path)
    stepper = brownian_stepper(scene, solver=scene.solver, seed=3)
    trajectory = Trajectory(stepper, 0, 60, stepper.system.w.x.array, BROWNIAN_OBSERVABLES)
    with pytest.raises(MissingRecord, match="axial_force"):
        trajectory.restore(Snapshot(snap.state, snap.step, snap.records, snap.statistics))


def test_a_result_without_the_record_is_named_in_the_summary():
    """Systems finished by an older fenics-filament: ΔL is combined, the axial force
    names them."""
    results = [
        {
            "system": k,
            "filaments": [{"mean": 1.0 + k, "stderr": 0.01, "plateau": True}],
            "newton": StepStatistics().to_dict(),
            "wall_time": 0.0,
        }
        for k in range(2)
    ]
    summary = combine_brownian(results, _scene())
    assert summary["excess_length"]["mean"] == 1.5
    assert "older fenics-filament" in summary["observables"]["axial_force"]["error"]


def test_a_run_records_the_axial_force_and_quotes_the_local_tension_equipartition(tmp_path):
    """The run layer's small ensemble (3 systems × 2 filaments of 12 elements, 2 µm, τ = 1 pN,
    60 steps, 10 of burn-in): the time-averaged axial force is τ within 4 SE of its spread
    over the 6 filaments (N* − τ = O(τθ²) ≈ 1e-3 τ, below that SE); the bending energy at the
    recorded N(s) is the uniform-τ one within 4 SE per band; both reach the files and the
    console."""

    path = tmp_path / "scene.toml"
    path.write_text(BROWNIAN_SCENE.format(steps=60))
    summary = run_scene(load_scene(path), tmp_path / "out", comm=MPI.COMM_SELF)
    force = summary["observables"]["axial_force"]
    assert force["units"] == "pN" and force["ensemble_samples"] == 6
    assert abs(force["mean"] - TAU) < 4 * force["stderr"], force
    e = summary["equipartition"]
    assert e["bands"] == [[1, 7], [8, 11]]
    for local, se, uniform in zip(
        e["local_tension"]["mean"], e["local_tension"]["stderr"], e["uniform_tension"], strict=True
    ):
        assert abs(local - uniform) < 4 * se, e
    with h5py.File(tmp_path / "out" / "timeseries" / "system_0002.h5") as h5:
        assert h5["axial_force"].shape == (2, 12) and h5["axial_force"].attrs["units"] == "pN"
        assert h5["axial_force"].attrs["averaged_steps"] == 50
        np.testing.assert_allclose(h5["element_arclength"][...], (np.arange(12) + 0.5) / 6)
    stored = json.loads((tmp_path / "out" / "systems" / "system_0002.json").read_text())
    profile = stored["observables"]["axial_force"][1]["profile"]
    assert len(profile) == 12 and np.mean(profile) == pytest.approx(
        stored["observables"]["axial_force"][1]["mean"], rel=1e-12
    )
    text = result_block(summary, "out")
    assert "observables.axial_force.mean = " in text
    assert "equipartition.local_tension_ratio" in text and "n = 8–11: " in text


def test_the_equipartition_of_a_potential_run_is_spread_over_systems():
    """Filaments of a system share its realisation: the local-tension sums' samples are
    the system means. Uniform profiles N = τ_k per filament: each band's mean is the mean of
    the closed forms, its stderr the spread of the per-system means."""
    scene = _scene(elements=12)
    with_potential = scene.__class__(**{**scene.__dict__, "potential": object()})
    tensions = [[0.5, 0.6], [1.0, 1.2], [2.0, 2.5]]
    results = [
        {
            "system": k,
            "observables": {
                "axial_force": [{"profile": [tau] * 12} for tau in pair],
            },
        }
        for k, pair in enumerate(tensions)
    ]
    f, kT = scene.filament, thermal_energy(scene.environment.temperature)
    e = local_tension_equipartition(results, with_potential, kT)
    modes = np.arange(1, 12)

    def band(tau, a, b):
        energies = lt.uniform_tension_equipartition(modes, f.length, f.bending_stiffness, tau, kT)
        return np.sum(energies[a - 1 : b])

    for j, (a, b) in enumerate(e["bands"]):
        values = np.array([[band(tau, a, b) for tau in pair] for pair in tensions])
        assert e["local_tension"]["mean"][j] == pytest.approx(values.mean(), rel=1e-10)
        spread = np.std(values.mean(axis=1), ddof=1) / np.sqrt(3)
        assert e["local_tension"]["stderr"][j] == pytest.approx(spread, rel=1e-8)
        assert e["uniform_tension"][j] == pytest.approx(band(TAU, a, b), rel=1e-14)
