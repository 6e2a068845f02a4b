# # The force-controlled sets at 293 K: a 10⁻⁵ µm disorder part under a 0.1–0.7 µm thermal one
#
# The paper's section VI.C.2: V0 = 1/256² pN, ξ = 1 µm, L0 = 5 µm in the
# force-controlled ensemble (Eq. Force-Distribution), two parameter sets —
# (a) τ = 0.006 pN with the paper's filament, (b) τ = 0 with κ = 0.0125 pN·µm² —
# sixteen realisations each. The paper reports ΔL = (2.0 ± 0.6)·10⁻⁵ µm and
# (2.2 ± 0.4)·10⁻⁵ µm from Brownian runs, against Eqs. Delta-L-large-tension and
# Delta-L-large-bending (1.3 and 1.2 ·10⁻⁵ µm).
#
# At 293 K the thermal excess length of these filaments is 0.13 µm (a) and 0.67 µm
# (b): the disorder part is 10⁻⁴ of it. We separate it with **common random
# numbers**: each system runs twice with the same thermal noise (the noise is keyed
# by seed, system and step, so a scene without its [potential] gets the same
# Wiener increments), with and without its potential, and
#
#     ΔL_disorder = mean over systems of (⟨ΔL⟩_with − ⟨ΔL⟩_without),
#
# with the standard error of the paired differences. The unpaired estimate (the same
# runs, differences of the two ensemble means with independent errors) shows what
# pairing buys, as an error bar per CPU-hour. With ``--antithetic`` every system also
# runs both ways on the negated noise (``ensemble.noise_sign = -1``) and each paired
# difference is averaged with its twin's: that cancels the cross term between the
# thermal and the disorder displacements, in linear response exactly; what is left,
# the realisation's own disorder ΔL, is then reduced further with that
# realisation's exact linear-response ΔL as control variate (its ensemble mean is
# the mode sum; ``antithetic_cv``, docs/variance_reduction.md). Beside them:
# the athermal ensemble (static equilibria, T = 0, the same realisations), the exact
# mode sum for the sampled ensemble (`theory.ensemble`: linear response, which at
# these amplitudes is exact, and independent of the thermal part), the paper's
# printed limits and its simulation values.
#
#     .venv/bin/python demos/force_controlled_thermal.py               # quick: ~14 min, 1 core
#     .venv/bin/mpirun -n 2 .venv/bin/python demos/force_controlled_thermal.py     # ~8 min
#     .venv/bin/mpirun -n 8 .venv/bin/python demos/force_controlled_thermal.py --full
#
# As a job array: ``--systems A:B`` runs systems A … B−1 of every run (``--ensemble``
# or the preset's size) into its own ``--out``, ``--merge DIR …`` merges the slices and
# draws the figure, ``--resume`` continues an interrupted run (docs/cluster.md).
#
# Writes ``force_controlled_thermal.csv`` / ``.json`` / ``.png`` and the runs' folders.

import argparse
import dataclasses
from pathlib import Path

import dolfinx_solver  # noqa: F401  (before dolfinx)
from mpi4py import MPI

import numpy as np

from fenics_filament.analysis.control_variates import control_variate_mean
from fenics_filament.analysis.references import athermal_reference
from fenics_filament.cli import StopFlag
from fenics_filament.ensemble import experiments
from fenics_filament.io.output import write_csv, write_json
from fenics_filament.io.plots import pyplot, save_figure
from fenics_filament.scene import Output, Time, load_scene
from fenics_filament.theory import thermal_excess_length
from fenics_filament.units import thermal_energy

HERE = Path(__file__).parent
SETS = {
    "a": HERE / "scenes" / "force_controlled_tension.toml",
    "b": HERE / "scenes" / "force_controlled_bending.toml",
}
#: The paper's simulated values (section VI.C.2), µm.
PAPER = {"a": (2.0e-5, 0.6e-5), "b": (2.2e-5, 0.4e-5)}
QUICK = {"systems": 16, "steps": 6000, "burn_in": 2000}
FULL = {"systems": 64, "steps": 50_000, "burn_in": 5000}


def arguments(argv=None):
    parser = argparse.ArgumentParser(description="force-controlled sets at 293 K, paired")
    parser.add_argument("--full", action="store_true", help="64 systems, 5·10⁴ steps")
    parser.add_argument("--sets", nargs="+", default=["a", "b"], choices=sorted(SETS))
    parser.add_argument("--steps", type=int)
    parser.add_argument("--burn-in", type=int, dest="burn_in")
    parser.add_argument("--scheme", default="implicit_euler_gibbs")
    parser.add_argument(
        "--antithetic", action="store_true", help="also run every pair on the negated noise"
    )
    experiments.add_arguments(parser, "set")
    parser.add_argument("--out", default="results/force_controlled_thermal")
    args = parser.parse_args(argv)
    sizes = FULL if args.full else QUICK
    for key in ("steps", "burn_in"):
        if getattr(args, key) is None:
            setattr(args, key, sizes[key])
    experiments.resolve(parser, args, sizes["systems"])
    return args


# ## The scenes
# The static scenes of the paper's sets, made Brownian: Δt = 0.01 s (the paper's),
# 293 K (the default environment), Newton to 1e-8 (the signal is 10⁻⁴ of ΔL), the
# field from its Hermite tables (1e-6 in ∇V; `direct` sums the 6400 modes at every
# node and Newton iteration, 14× slower here; for this 5 × 20 µm box the table is
# capped by its memory budget at ~3.5·10⁻⁵ in ∇V, which the run warns about: ~7·10⁻⁵
# of the disorder part, far under its statistical error). The athermal runs keep
# `direct`.
# The burn-in covers the slowest relaxation time (set (b): ζ⊥/(κ z₁⁴) ≈ 6.5 s, 650
# steps) several times over: every run starts straight, and the static response to
# the potential builds up at that rate.


def thermal_scenes(path, args):
    static = load_scene(path)
    ensemble = dataclasses.replace(static.ensemble, systems=args.systems)
    static = dataclasses.replace(static, ensemble=ensemble, output=Output(xdmf=False))
    brownian = dataclasses.replace(
        static,
        potential=dataclasses.replace(static.potential, evaluation="hermite_table"),
        time=Time(dt=0.01, steps=args.steps, burn_in=args.burn_in, scheme=args.scheme),
        solver=dataclasses.replace(static.solver, rtol=1e-8),
    )
    return static, brownian, dataclasses.replace(brownian, potential=None)


def negated(scene):
    """The antithetic twin: the same scene on the negated thermal noise."""
    return dataclasses.replace(
        scene, ensemble=dataclasses.replace(scene.ensemble, noise_sign=-scene.ensemble.noise_sign)
    )


def system_means(summary) -> np.ndarray:
    """⟨ΔL⟩ after burn-in of every system (its filaments averaged), by system index."""
    by = {}
    for f in summary["filaments"]:
        by.setdefault(f["system"], []).append(f["mean"])
    return np.array([np.mean(by[k]) for k in sorted(by)])


def cpu_hours(summary) -> float:
    return summary["wall_time"] * summary.get("ranks", 1) / 3600.0


def main(argv=None):
    args = arguments(argv)
    comm = MPI.COMM_WORLD
    out = Path(args.out)
    rows = []
    with StopFlag() as stop:
        experiment = experiments.ExperimentRuns(args, comm, stop)
        runs = {name: run_set(experiment, name, args) for name in args.sets}
    if experiment.is_slice:
        experiment.finish_slice()
        return None
    for name, (static, athermal, a, b, twins) in runs.items():
        if comm.rank == 0:
            rows.append(compare(name, static, athermal, a, b, twins))
            r = rows[-1]
            print(
                f"set ({name}): paired ΔL_disorder = {r['paired']:.3g} ± {r['paired_stderr']:.2g} "
                f"µm, unpaired ± {r['unpaired_stderr']:.2g}, athermal {r['athermal']:.3g} ± "
                f"{r['athermal_stderr']:.2g}, exact sum {r['exact_sum']:.3g} µm",
                flush=True,
            )
    if comm.rank == 0:
        write(rows, out)
    return rows if comm.rank == 0 else None


def run_set(experiment, name, args):
    """(static scene, and the summaries of its athermal, with, without and negated runs)."""
    static, with_v, without_v = thermal_scenes(SETS[name], args)
    athermal = experiment.summary(static, f"{name}/athermal")
    a = experiment.summary(with_v, f"{name}/thermal_with_potential")
    b = experiment.summary(without_v, f"{name}/thermal_without_potential")
    twins = None
    if args.antithetic:
        twins = [
            experiment.summary(negated(scene), f"{name}/{folder}_negated")
            for scene, folder in (
                (with_v, "thermal_with_potential"),
                (without_v, "thermal_without_potential"),
            )
        ]
    return static, athermal, a, b, twins


# ## Paired and unpaired
# Paired: the differences d_k of the same system's two runs, mean ± std/√K.
# Unpaired: the difference of the two ensemble means with independent errors — what
# runs with independent noise would give. Each error is also given per CPU-hour,
# σ·√(CPU hours of the two runs): the cost of a target error scales with its square.


def compare(name, static, athermal, with_v, without_v, twins=None) -> dict:
    m_with, m_without = system_means(with_v), system_means(without_v)
    d = m_with - m_without
    k = d.size
    hours = cpu_hours(with_v) + cpu_hours(without_v)
    unpaired = np.hypot(np.std(m_with, ddof=1), np.std(m_without, ddof=1)) / np.sqrt(k)
    reference = athermal_reference(static)
    thermal_part = float(np.mean(m_without))
    kT = thermal_energy(static.environment.temperature)
    f = static.filament
    extra = {}
    if twins is not None:
        # Antithetic pairs: in linear response the cross term 2 u_T·u_d between the
        # thermal and the disorder displacement changes sign with the noise and
        # cancels in the mean of a pair; what is left is the disorder part itself.
        d_twin = system_means(twins[0]) - system_means(twins[1])
        anti = 0.5 * (d + d_twin)
        twin_hours = hours + cpu_hours(twins[0]) + cpu_hours(twins[1])
        extra = {
            "antithetic": float(np.mean(anti)),
            "antithetic_stderr": float(np.std(anti, ddof=1) / np.sqrt(k)),
            "antithetic_stderr_per_cpu_hour": float(
                np.std(anti, ddof=1) / np.sqrt(k) * np.sqrt(twin_hours)
            ),
        }
        if k >= 3:
            # The realisation's own linear-response ΔL as control variate of the
            # antithetic difference: its exact ensemble mean is the mode sum.
            x = [
                np.mean([f["excess_length_linear_response"] for f in s["filaments"]])
                for s in sorted(athermal["systems"], key=lambda s: s["system"])
            ]
            cv = control_variate_mean(anti, x, mean=reference["mean_excess_length"])
            extra |= {
                "antithetic_cv": cv["mean"],
                "antithetic_cv_stderr": cv["stderr"],
                "antithetic_cv_correlation": cv["correlation"],
                "antithetic_cv_variance_reduction": cv["variance_reduction"],
                "antithetic_cv_stderr_per_cpu_hour": cv["stderr"] * np.sqrt(twin_hours),
            }
    return extra | {
        "set": name,
        "tension": static.end_tension,
        "bending_stiffness": static.filament.bending_stiffness,
        "systems": k,
        "thermal_excess_length": thermal_part,
        "thermal_excess_length_stderr": float(np.std(m_without, ddof=1) / np.sqrt(k)),
        "thermal_continuum": float(
            thermal_excess_length(f.length, f.bending_stiffness, static.end_tension, kT)
        ),
        "paired": float(np.mean(d)),
        "paired_stderr": float(np.std(d, ddof=1) / np.sqrt(k)),
        "unpaired_stderr": float(unpaired),
        "paired_stderr_per_cpu_hour": float(np.std(d, ddof=1) / np.sqrt(k) * np.sqrt(hours)),
        "unpaired_stderr_per_cpu_hour": float(unpaired * np.sqrt(hours)),
        "cpu_hours": hours,
        "athermal": athermal["ensemble"]["mean"],
        "athermal_stderr": athermal["ensemble"]["standard_error"],
        "exact_sum": reference["mean_excess_length"],
        "paper_limit": reference["paper"]["limit"],
        "paper_equation": reference["paper"]["equation"],
        "paper_exact_sum_continuum": reference["paper"]["exact_sum_continuum"],
        "paper_simulation": PAPER[name][0],
        "paper_simulation_stderr": PAPER[name][1],
    }


def write(rows, out: Path) -> None:
    out.mkdir(parents=True, exist_ok=True)
    write_csv(out / "force_controlled_thermal.csv", rows)
    write_json(out / "force_controlled_thermal.json", rows)
    plot(rows, out / "force_controlled_thermal.png")
    for ext in ("csv", "json", "png"):
        print(f"wrote {out / f'force_controlled_thermal.{ext}'}")


def plot(rows, path):
    plt = pyplot()
    fig, axes = plt.subplots(1, len(rows), figsize=(4.2 * len(rows), 3.8), squeeze=False)
    for ax, r in zip(axes[0], rows, strict=True):
        entries = [
            ("paper: simulation", r["paper_simulation"], r["paper_simulation_stderr"], "C7"),
            (f"paper: Eq. {r['paper_equation']}", r["paper_limit"], 0.0, "C7"),
            ("exact sum, sampled ensemble", r["exact_sum"], 0.0, "C1"),
            ("ours: athermal", r["athermal"], r["athermal_stderr"], "C0"),
            ("ours: 293 K, paired", r["paired"], r["paired_stderr"], "C2"),
            ("ours: 293 K, unpaired", r["paired"], r["unpaired_stderr"], "C3"),
        ]
        if "antithetic_cv" in r:
            entries.append(
                ("ours: 293 K, antithetic + LR control", r["antithetic_cv"],
                 r["antithetic_cv_stderr"], "C4")
            )  # fmt: skip
        for i, (_label, value, err, color) in enumerate(entries):
            ax.errorbar([value * 1e5], [i], xerr=[err * 1e5], fmt="o", color=color, capsize=3)
        ax.set_yticks(range(len(entries)), [e[0] for e in entries], fontsize=8)
        ax.axvline(r["exact_sum"] * 1e5, color="C1", lw=0.8)
        ax.set_xlabel("ΔL disorder part [10⁻⁵ µm]")
        ax.set_title(f"set ({r['set']}): τ = {r['tension']:g} pN, κ = {r['bending_stiffness']:.3g}")
    save_figure(fig, path, dpi=130)


if __name__ == "__main__":
    main()
