"""Every demo runs, in serial and under mpirun, with small settings."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import assert_apart, assert_within

ROOT = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent

# demo script -> extra arguments that keep it small
DEMOS = {
    "athermal_ensemble.py": ["--systems", "4"],
    "beam_from_pieces.py": ["--elements", "40"],
    "brownian_filament.py": [],
    "elastica.py": ["--elements", "40"],
    "equilibrium_sampler.py": ["--samples", "300", "--replicas", "2"],
    "excess_length_vs_tension.py": [
        *("--tensions", "1", "10", "--systems", "2", "--steps", "250", "--elements", "60"),
        *("--grid", "4"),
    ],
    "force_controlled_thermal.py": [
        *("--sets", "b", "--systems", "2", "--steps", "300", "--burn-in", "100", "--antithetic"),
    ],
    "mode_statistics.py": [
        *("--tensions", "5", "--systems", "2", "--steps", "120", "--every", "10"),
        *("--elements", "60", "--modes", "20"),
    ],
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


def test_excess_length_at_strong_tension_is_the_exact_sum(tmp_path):
    """demos/excess_length_vs_tension.py at τ = 5 pN, 4 realisations × 5 filaments of the
    exponential potential: ⟨ΔL⟩ (with the unresolved modes) within 4 SE of the
    strong-tension theory (thermal + the exact linear-response disorder sum of the sampled
    ensemble; SE from the 4 system means, 3 dof), and the disorder part is resolved (the
    thermal part alone is > 4 SE away). The paper's implicit Euler at the same Δt fails the
    same test: its bias (~0.6 of ΔL) is measured at > 4 SE — the test has the power to fail.
    ``--equilibrium``: the exact sampler in the same 4 realisations (the same fields) gives
    the same quantity within 4 combined SE of the Brownian value, its chains mixed, and
    the paired difference (per realisation, 3 dof) within 4 of its SE, which pairing makes
    > 4× smaller than the combined one; the default scheme's frozen-mode bias (+0.5…1.3 %
    at 400 elements, docs/dynamics.md) is at most ~0.5 paired SE here (measured
    −0.1 ± 0.2 % of ΔL at 100 elements). (With 4 systems, 3 dof, a 4-SE bound is exceeded
    by chance with probability 0.028, Student t; the seed is fixed.)"""
    from fenics_filament.potentials import brownian_evaluation, sample_field

    sys.path.insert(0, str(ROOT / "demos"))
    try:
        import excess_length_vs_tension as demo
    finally:
        sys.path.pop(0)
    args = ["--tensions", "5", "--systems", "4", "--steps", "400", "--elements", "100"]
    sampler = ["--equilibrium", "--samples", "1000", "--burn-in", "300"]
    rows, report = demo.main([*args, *sampler, "--compare", "--grid", "3", "--out", str(tmp_path)])
    by = {r["scheme"]: r for r in rows}
    gibbs, euler = by["implicit_euler_gibbs"], by["implicit_euler"]
    assert gibbs["systems"] == 4 and gibbs["filaments"] == 20
    dl, se = gibbs["mean_with_unresolved_modes"], gibbs["stderr"]
    assert_within((dl, se), gibbs["strong_tension"], what="<dL> at 5 pN")
    assert dl > gibbs["thermal_continuum"]
    assert_apart((dl, se), gibbs["thermal_continuum"], 4, what="the disorder part")
    euler_dl = (euler["mean_with_unresolved_modes"], euler["stderr"])
    assert_apart(euler_dl, euler["strong_tension"], 4, what="implicit Euler's bias")
    assert report["implicit_euler_bias"][0]["ratio"] < 0.8
    assert (tmp_path / "excess_length_vs_tension.csv").is_file()
    parsed = demo.arguments([*args, *sampler])
    fields = [
        brownian_evaluation(scene.potential)
        for scene in (
            demo.scene_for(5.0, parsed, parsed.scheme),
            demo.equilibrium_scene_for(5.0, parsed),
        )
    ]
    for k in range(4):  # realisation k of both runs is the same field
        assert np.array_equal(*(sample_field(p, k).amplitudes for p in fields))
    assert gibbs["equilibrium_systems"] == 4 and gibbs["paired_systems"] == 4
    assert gibbs["equilibrium_mixed"] and gibbs["equilibrium_filaments_above_rhat"] == 0
    combined = np.hypot(se, gibbs["equilibrium_stderr"])
    assert_within((gibbs["equilibrium_mean"], combined), dl, what="equilibrium against Brownian")
    paired, paired_se = gibbs["paired_difference"], gibbs["paired_difference_stderr"]
    assert_within((paired, paired_se), 0.0, what="paired difference")
    assert paired_se < 0.25 * combined, (paired, paired_se)


def test_common_random_numbers_reduce_the_error_of_the_disorder_part(tmp_path):
    """demos/force_controlled_thermal.py, set (b) (τ = 0, κ = 0.0125 pN·µm², 293 K), 6
    realisations: the thermal part is the filament's (continuum 0.674 µm, within 4 of
    the systems' SE), and running each system with and without its potential on the same
    thermal noise cuts the error of the disorder part at least tenfold against the
    unpaired estimate of the same runs (with independent noise the ratio would be ~1).
    That the disorder part itself (6·10⁻⁶ µm) stays far below either error is the
    demo's finding (docs/results.md), not something a fast test can resolve."""
    sys.path.insert(0, str(ROOT / "demos"))
    try:
        import force_controlled_thermal as demo
    finally:
        sys.path.pop(0)
    args = ["--sets", "b", "--systems", "6", "--steps", "1500", "--burn-in", "500"]
    (row,) = demo.main([*args, "--out", str(tmp_path)])
    assert row["systems"] == 6
    thermal, thermal_se = row["thermal_excess_length"], row["thermal_excess_length_stderr"]
    assert_within((thermal, thermal_se), row["thermal_continuum"], what="thermal part")
    assert row["paired_stderr"] < 0.1 * row["unpaired_stderr"], row


def test_long_modes_are_pinned_short_modes_free(tmp_path):
    """demos/mode_statistics.py at τ = 5 pN, 3 realisations × 5 filaments: the bending
    energy stored in modes 10–30 (free) is within 4 SE of equipartition plus the exact
    linear-response disorder part (SE of the 3 per-system sums over those modes: the
    modes of a system share its noise and potential); the two longest modes store > 4 SE
    more than equipartition (pinned by the potential); the measured tangent correlation
    at Δ = 0 is within 4 SE of the mode sum. With 3 systems (2 dof) a 4-SE bound is
    exceeded by chance with probability 0.057 (Student t); the seed is fixed."""
    sys.path.insert(0, str(ROOT / "demos"))
    try:
        import mode_statistics as demo
    finally:
        sys.path.pop(0)
    args = ["--tensions", "5", "--systems", "3", "--steps", "400", "--every", "5"]
    (r,) = demo.main([*args, "--elements", "100", "--modes", "40", "--out", str(tmp_path)])
    E, se = np.array(r["E_bend"]), np.array(r["E_bend_stderr"])
    theory = np.array(r["E_thermal"]) + np.array(r["E_disorder"])
    free = slice(9, 30)
    sums = np.array(r["E_bend_by_system"])[:, free].sum(axis=1)
    sums_se = np.std(sums, ddof=1) / np.sqrt(sums.size)
    assert_within((sums.mean(), sums_se), theory[free].sum(), what="energy in modes 10-30")
    for n in (0, 1):
        assert E[n] > r["E_thermal"][n]
        assert_apart((E[n], se[n]), r["E_thermal"][n], 4, what=f"mode {n + 1} pinned")
    assert_within((r["G"][0], r["G_stderr"][0]), r["G_theory"][0], what="G(0)")


def test_slices_merge_to_the_whole_run_and_no_run_is_replaced(tmp_path):
    """demos/excess_length_vs_tension.py as a job array: systems 0:1 and 1:2 of a 2-system
    ensemble, merged with --merge, give the whole run's ⟨ΔL⟩ and SE bit for bit; a second
    run into a folder that holds runs is refused without --resume/--overwrite, --resume
    refuses runs of another size (ensemble.systems), and --merge refuses slices run with
    other options (time.steps)."""
    from fenics_filament.errors import SceneError

    sys.path.insert(0, str(ROOT / "demos"))
    try:
        import excess_length_vs_tension as demo
    finally:
        sys.path.pop(0)
    small = ["--tensions", "10", "--steps", "60", "--elements", "30", "--grid", "3"]
    rows, _ = demo.main([*small, "--systems", "2", "--out", str(tmp_path / "whole")])
    for part in ("0:1", "1:2"):
        out = str(tmp_path / f"slice_{part[0]}")
        assert demo.main([*small, "--systems", part, "--ensemble", "2", "--out", out]) is None
    slices = [str(tmp_path / "slice_0"), str(tmp_path / "slice_1")]
    merged, _ = demo.main([*small, "--systems", "2", "--merge", *slices, "--out", str(tmp_path)])
    for key in ("mean", "stderr", "mean_with_unresolved_modes", "filaments"):
        assert merged[0][key] == rows[0][key], key
    with pytest.raises(SceneError, match="already holds results"):
        demo.main([*small, "--systems", "2", "--out", str(tmp_path / "whole")])
    with pytest.raises(SceneError, match="ensemble.systems"):
        demo.main([*small, "--systems", "3", "--resume", "--out", str(tmp_path / "whole")])
    other = ["--steps", "80", "--systems", "2", "--overwrite", "--merge", *slices]
    with pytest.raises(SceneError, match="time.steps"):
        demo.main([*small, *other, "--out", str(tmp_path / "other")])


def test_beam_from_pieces_is_the_exact_arc_and_the_library_state(tmp_path):
    """demos/beam_from_pieces.py: the hand-built DOLFINx problem rolls the cantilever to
    θ(L) = ML/EI (to 1e-6), its nodes converge to the exact arc as h² (40 → 80 elements:
    a ratio 4 within 10 %), and its state is the library's solve_static state to
    Newton's tolerance (1e-6 in µm and rad)."""
    sys.path.insert(0, str(ROOT / "demos"))
    try:
        import beam_from_pieces as demo
    finally:
        sys.path.pop(0)
    coarse, fine = (
        demo.main(["--elements", str(n), "--out", str(tmp_path / str(n))]) for n in (40, 80)
    )
    assert [r["turns"] for r in coarse] == list(demo.TURNS)
    for c, f in zip(coarse, fine, strict=True):
        for r in (c, f):
            assert r["end_rotation"] == pytest.approx(r["end_rotation_exact"], rel=1e-6)
            assert r["library_difference"] < 1e-6
        assert c["max_node_error"] / f["max_node_error"] == pytest.approx(4.0, rel=0.1)
