# # Excess length against tension in the quenched potential (paper Fig. fig:arclength)
#
# The paper's main experiment (section VI.C.1): the paper's filament (L0 = 20 µm,
# ℓ_P ≈ 14 µm, 400 elements) in water at 293 K, pinned left, pulled by a tension τ
# at the right roller, in the potential with exponential suppression of high
# wavenumbers (Eq. Exponential-suppression: V0 = 0.175 pN, ξ = 1.6 µm, 43 × 72 =
# 3096 Fourier modes), five filaments per system far apart in y (10 µm ≫ ξ).
# For each τ the mean excess length ΔL over the systems (independent realisations
# of the potential) is set beside three theories, none fitted:
#
# - the **thermal part alone**, ΔL_T = Σ_n k_BT / (2(κ z_n² + τ)) (continuum,
#   Eq. u-n-thermal);
# - the **strong-tension sum**: ΔL_T plus the exact linear-response disorder part
#   of the sampled ensemble, Σ_n (L0/4) z_n² [f_n²] / (κ z_n⁴ + τ z_n²)²
#   (`theory.ensemble`, the box and cut-off of the run; valid while the filament
#   does not follow the valleys);
# - the **valley approximation** at weak tension (section III B, energy-controlled
#   valleys with the potential's V0 and ξ as they are: the paper instead "freely
#   adjusted the curvature and correlation length of the valley to obtain the fit").
#
# The simulated means, ⟨−u_x(L0)⟩, lose the elastic stretch of the end load and gain
# the equilibrium ΔL of the bending modes the 400-element mesh does not carry
# (`mean_with_unresolved_modes`), so that they compare with the inextensible
# continuum theories. Two power laws ΔL − c ∝ τ^a are fitted, one
# per regime. With ``--compare`` the paper's own scheme (implicit Euler at the same
# Δt) runs at three tensions: its bias, measured, is in the table.
#
#     .venv/bin/python demos/excess_length_vs_tension.py              # quick: ~6 min, 1 core
#     .venv/bin/mpirun -n 2 .venv/bin/python demos/excess_length_vs_tension.py
#     .venv/bin/mpirun -n 8 .venv/bin/python demos/excess_length_vs_tension.py --full
#
# ``--full`` is the paper's experiment: 10 tensions from 10⁻² to 50 pN, 70 systems
# of 5 filaments, 5·10⁴ steps each (≈ 1.7·10⁸ filament-steps: a cluster job), run
# as slices of a job array (docs/cluster.md) and merged:
#
#     .venv/bin/python demos/excess_length_vs_tension.py --full --systems 0:35 --out run/s0
#     .venv/bin/python demos/excess_length_vs_tension.py --full --systems 35:70 --out run/s35
#     .venv/bin/python demos/excess_length_vs_tension.py --full --merge run/s0 run/s35 --out run/all
#
# ``--control-variate athermal_twin --controls M`` (or ``linear_response``) runs
# every system with its control (docs/variance_reduction.md): the rows then give
# the reduced estimate, with the plain one, ρ and the variance-reduction factor
# beside it; ``--start athermal`` starts each trajectory from its realisation's
# athermal equilibrium.
#
# ``--equilibrium [τ …]`` also samples the FE model's exact Gibbs law (the sampler of
# docs/sampling.md) at those tensions (all of the run's if none are given), in the
# **same realisations** (the field of system k is drawn from ``potential.seed`` and k
# in both modes): ``--equilibrium-systems`` of them (default ``--systems``; the first
# ones are the Brownian run's), ``--samples`` recorded proposals per chain (one value,
# or one per ``--equilibrium`` τ: the weak tensions' chains are slower) after
# ``--burn-in``, two chains per filament (the straight and the athermal start) for
# R̂, and ``--replicas`` replicas in the potential amplitude below
# ``--tempered-below`` pN. The rows then carry the equilibrium ⟨ΔL⟩ (the same
# quantity as the Brownian column), its SE, the mixing diagnostics and the paired
# difference equilibrium − Brownian on the shared realisations (its SE over the
# realisations, and from the filaments' own block errors, with the τ_int and spread
# that size a run: docs/results.md, section 1); a point whose
# chains fail R̂ (or, in more than a quarter of its filaments, the block-averaging
# plateau) is flagged, not plotted as an equilibrium value.
#
# ``--resume`` continues an interrupted run (or slice) from its checkpoints;
# without ``--resume`` or ``--overwrite`` a folder that holds runs is refused.
# Writes ``excess_length_vs_tension.csv``, ``excess_length_vs_tension.png`` and,
# per tension, the run's folder (summary.json, time series, XDMF final states).

import argparse
import time
from pathlib import Path

import dolfinx_solver  # noqa: F401  (before dolfinx)
from mpi4py import MPI

import numpy as np

from fenics_filament import theory
from fenics_filament.analysis.fits import power_law_fit
from fenics_filament.analysis.references import athermal_reference
from fenics_filament.cli import StopFlag
from fenics_filament.ensemble import experiments
from fenics_filament.io.output import write_csv, write_json
from fenics_filament.io.plots import pyplot, save_figure
from fenics_filament.potentials.parameters import paper_exponential_potential
from fenics_filament.scene import CONTROL_VARIATES, STARTS, scene_from_mapping
from fenics_filament.units import thermal_energy

QUICK = {"tensions": [0.01, 0.03, 0.1, 1.0, 5.0, 50.0], "systems": 2, "steps": 1200}
FULL = {
    "tensions": [0.01, 0.02, 0.05, 0.1, 0.3, 1.0, 3.0, 10.0, 20.0, 50.0],
    "systems": 70,
    "steps": 50_000,
}

#: The fraction of a point's filaments that may lack a block-averaging plateau (the
#: check's chance failures) for the point still to count as mixed (with every R̂ ≤ 1.05).
PLATEAU_FAILURES_ALLOWED = 0.25


def arguments(argv=None):
    parser = argparse.ArgumentParser(description="ΔL against tension (paper Fig. arclength)")
    parser.add_argument("--full", action="store_true", help="the paper's sizes")
    parser.add_argument("--tensions", type=float, nargs="+", help="τ values [pN]")
    parser.add_argument("--steps", type=int, help="time steps per system")
    parser.add_argument("--elements", type=int, default=400)
    parser.add_argument("--scheme", default="implicit_euler_gibbs")
    parser.add_argument(
        "--compare", action="store_true", help="also run implicit Euler at three tensions"
    )
    parser.add_argument("--grid", type=int, default=25, help="tensions of the theory curves")
    parser.add_argument(
        "--control-variate", default="none", choices=CONTROL_VARIATES,
        help="ensemble.control_variate: the rows give this estimate, the plain one beside",
    )  # fmt: skip
    parser.add_argument(
        "--controls", type=int, default=0, help="ensemble.athermal_systems (athermal_twin)"
    )
    parser.add_argument("--start", default="end_load", choices=STARTS, help="ensemble.start")
    parser.add_argument(
        "--equilibrium", type=float, nargs="*", metavar="TAU",
        help="also sample the exact equilibrium at these τ [pN] (none given: every τ)",
    )  # fmt: skip
    parser.add_argument(
        "--equilibrium-systems", type=int, help="realisations sampled (default --systems)"
    )
    parser.add_argument(
        "--samples", type=int, nargs="+", default=[2000],
        help="sampling.samples per chain: one value, or one per --equilibrium τ",
    )  # fmt: skip
    parser.add_argument("--burn-in", type=int, default=500, help="sampling.burn_in")
    parser.add_argument("--replicas", type=int, default=6, help="sampling.replicas when tempered")
    parser.add_argument(
        "--tempered-below", type=float, default=0.1, help="τ [pN] below which --replicas apply"
    )
    experiments.add_arguments(parser, "τ")
    parser.add_argument("--out", default="results/excess_length_vs_tension")
    args = parser.parse_args(argv)
    if args.tensions is not None and min(args.tensions) <= 0:
        parser.error("--tensions: each τ must be > 0 pN (the theories compared need a pull)")
    sizes = FULL if args.full else QUICK
    for key in ("tensions", "steps"):
        if getattr(args, key) is None:
            setattr(args, key, sizes[key])
    experiments.resolve(parser, args, sizes["systems"])
    if args.equilibrium is not None:
        if not args.equilibrium:
            args.equilibrium = list(args.tensions)
        missing = sorted(set(args.equilibrium) - set(args.tensions))
        if missing:
            parser.error(f"--equilibrium: {missing} not among --tensions {args.tensions}")
        if len(args.samples) not in (1, len(args.equilibrium)):
            parser.error("--samples: one value or one per --equilibrium τ")
        if len(args.samples) == 1:
            args.samples = args.samples * len(args.equilibrium)
        args.samples = dict(zip(args.equilibrium, args.samples, strict=True))
        if args.equilibrium_systems is None:
            args.equilibrium_systems = args.systems
        if args.slice is not None:
            parser.error("--equilibrium: not with a slice --systems A:B (run it whole)")
    return args


# ## The scene
# One scene per tension; only the roller force changes. The sine box covers the five
# filament lines with margins; the Hermite tables of the field are built once per
# realisation and meet 1e-6 in ∇V (docs/field_evaluation.md).


def scene_for(tension, args, scheme):
    return scene_from_mapping(scene_table(tension, args, scheme))


def scene_table(tension, args, scheme) -> dict:
    steps = args.steps
    return {
        "filament": {"length": 20.0, "elements": args.elements, "count": 5, "spacing": 10.0},
        "supports": {
            "left": {"type": "pinned"},
            "right": {"type": "roller", "force": [tension, 0.0]},
        },
        "potential": paper_exponential_potential(),
        "time": {
            "dt": 0.01,
            "steps": steps,
            "burn_in": min(max(200, steps // 10), steps // 2),
            "scheme": scheme,
        },
        "solver": {"rtol": 1e-6},
        "ensemble": {
            "systems": args.systems,
            "seed": 5,
            "control_variate": args.control_variate,
            "athermal_systems": args.controls,
            "start": args.start,
        },
        "output": {"xdmf": True},
    }


# ## The equilibrium scene, per tension
# The same filaments, supports and potential (so the same realisations: system k's
# field comes from ``potential.seed`` and k in both modes), ``[sampling]`` in place of
# ``[time]``; the chains' noise from ``ensemble.seed``.


def equilibrium_scene_for(tension, args):
    brownian = scene_table(tension, args, args.scheme)
    return scene_from_mapping(
        {
            "filament": brownian["filament"],
            "supports": brownian["supports"],
            "potential": brownian["potential"],
            "sampling": {
                "samples": args.samples[tension],
                "burn_in": args.burn_in,
                "chains": 2,
                "replicas": args.replicas if tension < args.tempered_below else 1,
            },
            "solver": brownian["solver"],
            "ensemble": {"systems": args.equilibrium_systems, "seed": 5},
            "output": {"xdmf": False},
        }
    )


# ## The theories, per tension (rank 0)


def theories(scene) -> dict:
    f, p = scene.filament, scene.potential
    L0, kappa, tau = f.length, f.bending_stiffness, scene.end_tension
    kT = thermal_energy(scene.environment.temperature)
    thermal = theory.thermal_excess_length(L0, kappa, tau, kT)
    disorder = athermal_reference(scene)["mean_excess_length"]
    return {
        "thermal_continuum": thermal,
        "disorder_linear_response": disorder,
        "strong_tension": thermal + disorder,
        "valley": float(
            theory.excess_length_semiflexible(L0, kappa, tau, p.amplitude, p.correlation_length, kT)
        ),
    }


def simulated(summary) -> dict:
    """The measured ⟨ΔL⟩ = ⟨−u_x(L0)⟩, and the same made comparable with the
    inextensible continuum: minus the elastic stretch of the static state of the end
    load (τL0/EA, 0.004 µm at 50 pN), plus the equilibrium ΔL of the bending modes
    n > N the mesh does not carry, at V0 = 0 (their pinning is negligible:
    κ z_{N+1}⁴ ≫ the potential's curvature). Both come with the run's summary
    (``theory.unresolved_modes``); without them (no chain reference) they are NaN."""
    el = summary["excess_length"]
    unresolved = (summary.get("theory") or {}).get("unresolved_modes") or {}
    static = unresolved.get("static", float("nan"))
    shift = el.get("mean_with_unresolved_modes", float("nan")) - el["mean"] - static
    row = {
        "estimator": "plain",
        "mean": el["mean"],
        "stderr": el["stderr"],
        "plain_mean": el["mean"],
        "plain_stderr": el["stderr"],
        "static_stretch": -static,
        "mean_with_unresolved_modes": el["mean"] + shift,
        "systems": summary["scene"]["ensemble"]["systems"],
        "filaments": el["filaments"],
        "wall_time": summary["wall_time"],
    }
    cv = summary.get("control_variate")
    if cv is not None and "error" not in cv:  # the reduced estimate heads the row
        row |= {
            "estimator": cv["kind"],
            "mean": cv["mean"],
            "stderr": cv["stderr"],
            "mean_with_unresolved_modes": cv["mean"] + shift,
            "correlation": cv["correlation"],
            "variance_reduction": cv["variance_reduction"],
        }
    return row


def main(argv=None):
    args = arguments(argv)
    comm = MPI.COMM_WORLD
    out = Path(args.out)
    rows = []
    runs = [(tau, args.scheme) for tau in args.tensions]
    if args.compare:
        picks = sorted(
            {args.tensions[0], args.tensions[len(args.tensions) // 2], args.tensions[-1]}
        )
        runs += [(tau, "implicit_euler") for tau in picks]
    start = time.perf_counter()
    with StopFlag() as stop:
        experiment = experiments.ExperimentRuns(args, comm, stop)
        summaries = [
            experiment.summary(scene_for(tau, args, scheme), f"{scheme}_tau_{tau:g}")
            for tau, scheme in runs
        ]
        sampled = {
            tau: experiment.summary(equilibrium_scene_for(tau, args), f"equilibrium_tau_{tau:g}")
            for tau in args.equilibrium or []
        }
    if experiment.is_slice:
        experiment.finish_slice()
        return None
    for (tau, scheme), summary in zip(runs, summaries, strict=True):
        scene = scene_for(tau, args, scheme)
        if comm.rank == 0:
            row = {"tension": tau, "scheme": scheme, **simulated(summary), **theories(scene)}
            if args.equilibrium is not None and scheme == args.scheme:
                row |= equilibrium_columns(sampled.get(tau), summary)
            rows.append(row)
            print(
                f"τ = {tau:g} pN ({scheme}, {row['estimator']}): ΔL = "
                f"{row['mean_with_unresolved_modes']:.4g} ± "
                f"{row['stderr']:.2g} µm; thermal {row['thermal_continuum']:.4g}, strong-tension "
                f"{row['strong_tension']:.4g}, valley {row['valley']:.4g} µm",
                flush=True,
            )
            if row.get("equilibrium_systems"):
                print(
                    f"    equilibrium ΔL = {row['equilibrium_mean']:.4g} ± "
                    f"{row['equilibrium_stderr']:.2g} µm ({row['equilibrium_systems']} systems, "
                    f"mixed: {row['equilibrium_mixed']}); paired equilibrium − Brownian "
                    f"{row['paired_difference']:.3g} ± {row['paired_difference_stderr']:.2g} µm "
                    f"on {row['paired_systems']} realisations",
                    flush=True,
                )
    if comm.rank != 0:
        return None
    report = analyse(rows, args)
    report["wall_time"] = time.perf_counter() - start
    grid = np.geomspace(min(args.tensions) / 2, max(args.tensions) * 2, args.grid)
    curves = [theories(scene_for(t, args, args.scheme)) for t in grid]
    report["theory_curves"] = {"tension": grid.tolist()} | {
        k: [c[k] for c in curves] for k in curves[0]
    }
    write(rows, report, out)
    return rows, report


# ## The equilibrium beside the Brownian value
# The same quantity as the Brownian column (``simulated``: ⟨−u_x(L0)⟩ without the end
# load's stretch, with the unresolved modes). A point is *mixed* when every filament's
# two chains (from the straight and from the athermal state) pass split R̂ ≤ 1.05 and
# at most a quarter of its filaments lack a block-averaging plateau: the plateau check
# (a one-σ test between the two top levels) also fails by chance on well-mixed chains
# (2 of 20 filaments at 5 pN with τ_int ≤ 0.8 proposals), so one failure is no
# verdict, a majority is. The
# paired difference is taken per realisation (the mean over a system's filaments; the
# systems are the independent samples) on the realisations both runs share; the
# constant shifts of ``simulated`` cancel in it.


def system_means(summary) -> dict[int, float]:
    """The mean ΔL of each system's filaments, by system (realisation) index."""
    by = {}
    for f in summary["filaments"]:
        by.setdefault(f["system"], []).append(f["mean"])
    return {k: float(np.mean(v)) for k, v in by.items()}


def equilibrium_columns(sampled, brownian) -> dict:
    """The equilibrium columns of a row (NaN where ``sampled`` is None: not sampled).

    ``equilibrium_wall_time``: the sum of the systems' sampling times (kept by a resumed
    or re-read run, unlike the summary's own ``wall_time``)."""
    keys = ("mean", "stderr", "systems", "samples", "replicas", "rhat_max")
    keys += ("filaments_above_rhat", "filaments_without_plateau", "mixed", "wall_time")
    row = {f"equilibrium_{k}": float("nan") for k in keys}
    row |= {"paired_systems": 0, "paired_difference": float("nan")}
    row["paired_filaments_beyond_4se"] = 0
    row["paired_difference_stderr"] = float("nan")
    for key in ("paired_difference_stderr_thermal", "brownian_tau_int", "equilibrium_tau_int"):
        row[key] = float("nan")
    row["brownian_spread"] = float("nan")
    if sampled is None:
        return row
    el, values = sampled["excess_length"], simulated(sampled)
    mixed = el["filaments_above_rhat"] == 0 and (
        el["filaments_without_plateau"] <= PLATEAU_FAILURES_ALLOWED * el["filaments"]
    )
    row |= {
        "equilibrium_mean": values["mean_with_unresolved_modes"],
        "equilibrium_stderr": values["stderr"],
        "equilibrium_systems": values["systems"],
        "equilibrium_samples": el["averaged_samples"],
        "equilibrium_replicas": sampled["replicas"],
        "equilibrium_rhat_max": sampled["rhat"]["max"],
        "equilibrium_filaments_above_rhat": el["filaments_above_rhat"],
        "equilibrium_filaments_without_plateau": el["filaments_without_plateau"],
        "equilibrium_mixed": mixed,
        "equilibrium_wall_time": sum(r["wall_time"] for r in sampled["systems"]),
    }
    eq, bd = system_means(sampled), system_means(brownian)
    shared = sorted(set(eq) & set(bd))
    differences = np.array([eq[k] - bd[k] for k in shared])
    row["paired_systems"] = len(shared)
    # Filament by filament: the Brownian time mean against the filament's equilibrium
    # mean, in their combined error (the Brownian one a lower bound without a plateau).
    by = {(f["system"], f["filament"]): f for f in sampled["filaments"]}
    gaps = [
        (f["mean"] - by[key]["mean"]) / np.hypot(f["stderr"], by[key]["stderr"])
        for f in brownian["filaments"]
        if (key := (f["system"], f["filament"])) in by
    ]
    row["paired_filaments_beyond_4se"] = int(np.sum(np.abs(gaps) > 4))
    # The same mean from the filaments' own errors: a filament and its equilibrium share
    # the realisation, so their difference has no disorder part, only the two time
    # series' (block-averaging) errors; the system spread above also carries any
    # realisation dependence of the difference, with systems − 1 degrees of freedom.
    pairs = [(f, by[(f["system"], f["filament"])]) for f in brownian["filaments"]]
    pairs = [(b, e) for b, e in pairs if b["system"] in shared]
    row["paired_difference_stderr_thermal"] = float(
        np.sqrt(sum(b["stderr"] ** 2 + e["stderr"] ** 2 for b, e in pairs)) / max(len(pairs), 1)
    )
    row["brownian_tau_int"] = float(np.mean([b["tau_int_samples"] for b, _ in pairs]))
    row["equilibrium_tau_int"] = float(np.mean([e["tau_int_samples"] for _, e in pairs]))
    row["brownian_spread"] = float(
        np.sqrt(np.mean([b["naive_stderr"] ** 2 * b["samples"] for b, _ in pairs]))
    )
    if len(shared) > 1:
        row["paired_difference"] = float(np.mean(differences))
        row["paired_difference_stderr"] = float(np.std(differences, ddof=1) / np.sqrt(len(shared)))
    return row


# ## Two regimes, two power laws
# Each regime is fitted as a plain power law ΔL ∝ τ^a on its own tensions
# (weak: τ ≤ 0.1 pN, strong: τ ≥ 1 pN), by weighted least squares on the log–log
# scale; the exponents carry their standard errors (scaled by the reduced χ² when it
# exceeds 1). The paper's "+ const" of the weak regime is not fitted: with three to
# four points per regime it is not determined.


def analyse(rows, args) -> dict:
    main_rows = [r for r in rows if r["scheme"] == args.scheme]
    report = {"scheme": args.scheme, "fits": {}}
    for name, select in (("weak", lambda t: t <= 0.1), ("strong", lambda t: t >= 1.0)):
        chosen = [r for r in main_rows if select(r["tension"])]
        if len(chosen) >= 3:
            report["fits"][name] = power_law_fit(
                [r["tension"] for r in chosen],
                [r["mean_with_unresolved_modes"] for r in chosen],
                [r["stderr"] for r in chosen],
            )
            report["fits"][name]["tensions"] = [r["tension"] for r in chosen]
    # The paper's scheme beside the exact-at-any-Δt one, at the same tensions.
    by = {(r["tension"], r["scheme"]): r for r in rows}
    report["implicit_euler_bias"] = [
        {
            "tension": tau,
            "ratio": by[(tau, "implicit_euler")]["mean_with_unresolved_modes"]
            / by[(tau, args.scheme)]["mean_with_unresolved_modes"],
            "difference_in_stderr": (
                by[(tau, "implicit_euler")]["mean"] - by[(tau, args.scheme)]["mean"]
            )
            / np.hypot(by[(tau, "implicit_euler")]["stderr"], by[(tau, args.scheme)]["stderr"]),
        }
        for (tau, scheme) in by
        if scheme == "implicit_euler" and (tau, args.scheme) in by
    ]
    return report


def write(rows, report, out: Path) -> None:
    out.mkdir(parents=True, exist_ok=True)
    write_csv(out / "excess_length_vs_tension.csv", rows)
    write_json(out / "excess_length_vs_tension.json", report)
    plot(rows, report, out / "excess_length_vs_tension.png")
    for name in ("csv", "json", "png"):
        print(f"wrote {out / f'excess_length_vs_tension.{name}'}")


def plot(rows, report, path):
    plt = pyplot()
    main_rows = [r for r in rows if r["scheme"] == report["scheme"]]
    tau = np.array([r["tension"] for r in main_rows])
    fig, ax = plt.subplots(figsize=(6.4, 4.6))
    curves = report["theory_curves"]
    for name, label, style in (
        ("thermal_continuum", "thermal part alone", "k:"),
        ("strong_tension", "strong tension: thermal + exact disorder sum", "C1-"),
        ("valley", "valley approximation (V0, ξ as set)", "C2--"),
    ):
        ax.plot(curves["tension"], curves[name], style, label=label)
    ax.errorbar(
        tau,
        [r["mean_with_unresolved_modes"] for r in main_rows],
        yerr=[r["stderr"] for r in main_rows],
        fmt="o",
        color="C0",
        label=f"simulation ({report['scheme']})",
    )
    sampled = [r for r in main_rows if r.get("equilibrium_systems", 0) > 0]
    # Drawn at 1.15 τ, beside the Brownian point of the same tension.
    for mixed, style in (
        (True, {"fmt": "D", "color": "C4", "mfc": "none"}),
        (False, {"fmt": "x", "color": "0.5"}),
    ):
        chosen = [r for r in sampled if bool(r["equilibrium_mixed"]) is mixed]
        if chosen:
            ax.errorbar(
                [1.15 * r["tension"] for r in chosen],
                [r["equilibrium_mean"] for r in chosen],
                yerr=[r["equilibrium_stderr"] for r in chosen] if mixed else None,
                label="exact equilibrium (sampler), same realisations (drawn at 1.15 τ)"
                if mixed
                else "sampler, not mixed (R̂ or plateau failed): no equilibrium value",
                **style,
            )
    ie = [r for r in rows if r["scheme"] == "implicit_euler"]
    if ie:
        ax.errorbar(
            [r["tension"] for r in ie],
            [r["mean_with_unresolved_modes"] for r in ie],
            yerr=[r["stderr"] for r in ie],
            fmt="s",
            mfc="none",
            color="C3",
            label="implicit Euler (the paper's scheme), same Δt",
        )
    ax.set(xscale="log", yscale="log", xlabel="tension τ [pN]", ylabel="excess length ΔL [µm]")
    values = [r["mean_with_unresolved_modes"] for r in rows] + list(curves["thermal_continuum"])
    ax.set_ylim(0.5 * min(values), 5 * max(values))  # the strong-tension sum diverges at τ → 0
    fits = ", ".join(
        f"{k}: a = {v['exponent']:.2f} ± {v['exponent_stderr']:.2f}"
        for k, v in report["fits"].items()
    )
    ax.set_title(f"paper's filament, exponential potential; power laws {fits}", fontsize=8)
    ax.legend(fontsize=8)
    save_figure(fig, path, dpi=130)


if __name__ == "__main__":
    main()
