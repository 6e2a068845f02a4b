# # Stored energy per mode and tangent correlations (paper Figs. fig:pinning, fig:freedom)
#
# The paper's section IV A splits the filament's undulations into sine modes
# u_n (z_n = nπ/L0) and asks how much bending energy each stores,
# E_n^bend = (L0/4) κ z_n⁴ ⟨u_n²⟩ (Eq. mode-storage): the long modes are
# *pinned* by the potential (their energy set by the disorder), the short ones
# *free* (k_BT/2 each, equipartition), with a transition at q* where the two
# parts are equal. The tangent correlation G(x1, x2) = ⟨y'(x1) y'(x2)⟩ follows
# from the same modes (Eqs. nonthermal-persistence-length, -2).
#
# Here: the paper's filament (L0 = 20 µm, 400 elements, 293 K, Δt = 0.01 s) in
# the paper's exponential potential (V0 = 0.175 pN, ξ = 1.6 µm, 3096 modes), five
# filaments per system, at a weak and a strong tension; shapes written every 10
# steps (XDMF) and read back; the mode amplitudes from the chord angles of the
# deformed centreline (`analysis.shapes`: exact for the bending energy, where a
# projection of y(s) would understate it by ⟨cos²θ⟩ at weak tension). The theory
# beside each measurement is exact in linear response for the sampled ensemble,
# nothing fitted:
#
#     ⟨u_n²⟩ = 2k_BT / (L0 (κ z_n⁴ + τ z_n²))  +  [f_n²] / (κ z_n⁴ + τ z_n²)²,
#
# the thermal part (Eq. u-n-thermal) and the disorder part with the exact force
# spectrum [f_n²] of the potential on the filament lines (`theory.ensemble`). At
# weak tension linear response fails for the longest modes (the filament follows
# the valleys); the paper's nonthermal persistence length (Eq. -2, valley
# frequencies with k~ = V0/ξ²) is shown there for comparison.
#
#     .venv/bin/python demos/mode_statistics.py                    # quick: ~1.5 min, 1 core
#     .venv/bin/mpirun -n 2 .venv/bin/python demos/mode_statistics.py
#     .venv/bin/mpirun -n 8 .venv/bin/python demos/mode_statistics.py --full   # cluster
#     .venv/bin/mpirun -n 2 .venv/bin/python demos/mode_statistics.py --tensions 0.1 \
#         --systems 4 --correlation-length 0.8          # another ξ, the same V0
#
# Besides the spectra: the e-folding length of G (first Δ with G ≤ G(0)/e) of the
# simulation, of linear response and of the thermal part, beside Eq. -2's ℓ̃_P.
#
# As a job array: ``--systems A:B`` runs systems A … B−1 of each tension (``--ensemble``
# or the preset's size) into its own ``--out``, ``--merge DIR …`` merges the slices
# (the snapshots are read where the slices hold them) and draws the figure,
# ``--resume`` continues an interrupted run (docs/cluster.md).
#
# Writes ``mode_statistics.csv`` / ``.json`` / ``.png`` and the runs' folders.

import argparse
from pathlib import Path

import dolfinx_solver  # noqa: F401  (before dolfinx)
from mpi4py import MPI

import numpy as np

from fenics_filament import theory
from fenics_filament.analysis import shapes
from fenics_filament.analysis.shapes import e_folding_length
from fenics_filament.analysis.statistics import jackknife
from fenics_filament.cli import StopFlag
from fenics_filament.ensemble import experiments
from fenics_filament.io.output import write_csv, write_json
from fenics_filament.io.plots import pyplot, save_figure
from fenics_filament.potentials.parameters import paper_exponential_potential
from fenics_filament.scene import scene_from_mapping
from fenics_filament.theory import ensemble as theory_ensemble
from fenics_filament.units import thermal_energy


def arguments(argv=None):
    parser = argparse.ArgumentParser(description="stored energy per mode, tangent correlations")
    parser.add_argument("--full", action="store_true", help="the paper's sizes (a cluster job)")
    parser.add_argument("--tensions", type=float, nargs="+")
    parser.add_argument("--steps", type=int)
    parser.add_argument("--every", type=int, help="shape snapshots every k steps")
    parser.add_argument("--elements", type=int, default=400)
    parser.add_argument("--modes", type=int, default=80, help="sine modes analysed")
    parser.add_argument("--scheme", default="implicit_euler_gibbs")
    parser.add_argument(
        "--correlation-length", type=float, help="ξ of the potential [µm] (default the paper's 1.6)"
    )
    experiments.add_arguments(parser, "τ")
    parser.add_argument("--out", default="results/mode_statistics")
    args = parser.parse_args(argv)
    if args.tensions is not None and min(args.tensions) <= 0:
        parser.error("--tensions: each τ must be > 0 pN (the mode theory is for a pulled filament)")
    sizes = FULL if args.full else QUICK
    for key, value in sizes.items():
        if key != "systems" and getattr(args, key) is None:
            setattr(args, key, value)
    experiments.resolve(parser, args, sizes["systems"])
    return args


QUICK = {"tensions": [0.1, 5.0], "systems": 2, "steps": 1200, "every": 10}
#: The paper's run length and ensemble size, at four tensions across the crossover.
FULL = {"tensions": [0.03, 0.1, 1.0, 5.0], "systems": 70, "steps": 50_000, "every": 50}


def scene_for(tension, args):
    return scene_from_mapping(
        {
            "filament": {"length": 20.0, "elements": args.elements, "count": 5, "spacing": 10.0},
            "supports": {"right": {"type": "roller", "force": [tension, 0.0]}},
            "potential": paper_exponential_potential(correlation_length=args.correlation_length),
            "time": {
                "dt": 0.01,
                "steps": args.steps,
                "burn_in": min(max(200, args.steps // 10), args.steps // 2),
                "scheme": args.scheme,
            },
            "solver": {"rtol": 1e-6},
            "ensemble": {"systems": args.systems, "seed": 5},
            "output": {"xdmf": True, "every": args.every},
        }
    )


# ## From snapshots to modes
# Per filament: the time mean of u_n² after the burn-in; the ensemble mean over
# filaments and systems, its standard error from the spread of the per-system means
# (filaments of one system share its realisation).


def measure(scene, summary, folder: Path, n_modes: int):
    f = scene.filament
    burn = scene.time.burn_in * scene.time.dt
    per_system, correlations = [], []
    separations = np.linspace(0.0, 0.25 * f.length, 101)  # whole elements, as fine as 400 give
    for k in range(scene.ensemble.systems):
        path = experiments.system_file(summary, folder, f"xdmf/system_{k:04d}.h5")
        t, X, u, _ = shapes.read_snapshots(path)
        keep = t > burn
        squares, corr = [], []
        for i in range(f.count):
            nodes, s = shapes.filament_nodes(X, f.line_y(i), f.origin[0])
            mid, angle = shapes.chord_angles(s, X[nodes] + u[keep][:, nodes])
            a = shapes.sine_mode_amplitudes(mid, angle, f.length, n_modes)
            squares.append(np.mean(a**2, axis=0))
            d, G, x1 = shapes.tangent_correlation(mid, angle, separations)
            corr.append(G)
        per_system.append(np.mean(squares, axis=0))
        correlations.append(np.mean(corr, axis=0))
    per_system, correlations = np.array(per_system), np.array(correlations)
    k = per_system.shape[0]
    return {
        "u2_by_system": per_system,
        "u2": per_system.mean(axis=0),
        "u2_stderr": per_system.std(axis=0, ddof=1) / np.sqrt(k) if k > 1 else np.nan,
        "separation": d,
        "G": correlations.mean(axis=0),
        "G_stderr": correlations.std(axis=0, ddof=1) / np.sqrt(k) if k > 1 else np.nan,
        "G_by_system": correlations,
        "x1": x1,
    }


def predict(scene, n_modes: int, x1, separations):
    f, p = scene.filament, scene.potential
    L0, kappa, tau = f.length, f.bending_stiffness, scene.end_tension
    kT = thermal_energy(scene.environment.temperature)
    # Every mode the mesh carries (the correlation sums them all: the short ones add to
    # G(0)); the energy spectrum shows the first n_modes of them.
    n = np.arange(1, max(n_modes, f.elements) + 1)
    z = n * np.pi / L0
    thermal = theory.thermal_mode_variance(n, L0, kappa, tau, kT)
    lines = [f.line_y(i) for i in range(f.count)]
    force = np.mean(
        [theory_ensemble.force_mode_variance(p, L0, n.size, y, f.origin[0]) for y in lines], axis=0
    )
    disorder = force / (kappa * z**4 + tau * z**2) ** 2
    all_thermal = thermal[: f.elements]
    all_u2 = all_thermal + disorder[: f.elements]
    thermal, disorder, z = thermal[:n_modes], disorder[:n_modes], z[:n_modes]
    crossing = np.flatnonzero(disorder < thermal)
    return {
        "u2_thermal": thermal,
        "u2_disorder": disorder,
        "q_star": float(z[crossing[0]]) if crossing.size else float("nan"),
        "G": shapes.tangent_correlation_from_modes(
            all_u2, L0, x1, separations, element=L0 / f.elements
        ),
        "G_thermal": shapes.tangent_correlation_from_modes(
            all_thermal, L0, x1, separations, element=L0 / f.elements
        ),
        "nonthermal_persistence_length": theory.nonthermal_persistence_length(
            kappa, tau, p.amplitude, p.correlation_length
        ),
    }


# The decay of the tangent correlation, model-free: the e-folding length, the first
# Δ with G(Δ) ≤ G(0)/e (`analysis.shapes.e_folding_length`), of the measured G (its
# error the jackknife over the systems, the independent realisations), of the
# linear-response mode sum and of the thermal part alone, beside the paper's ℓ̃_P.


def decay_lengths(measured, predicted) -> dict:
    d = measured["separation"]
    length, error = jackknife(lambda G: e_folding_length(d, G), measured["G_by_system"])
    return {
        "decay_length": length,
        "decay_length_stderr": error,
        "decay_length_linear_response": e_folding_length(d, predicted["G"]),
        "decay_length_thermal": e_folding_length(d, predicted["G_thermal"]),
    }


def main(argv=None):
    args = arguments(argv)
    comm = MPI.COMM_WORLD
    out = Path(args.out)
    results = []
    with StopFlag() as stop:
        experiment = experiments.ExperimentRuns(args, comm, stop)
        summaries = [experiment.summary(scene_for(t, args), f"tau_{t:g}") for t in args.tensions]
    if experiment.is_slice:
        experiment.finish_slice()
        return None
    for tau, summary in zip(args.tensions, summaries, strict=True):
        scene = scene_for(tau, args)
        folder = out / f"tau_{tau:g}"
        if comm.rank != 0:
            continue
        m = measure(scene, summary, folder, args.modes)
        p = predict(scene, args.modes, m["x1"], m["separation"])
        kappa = scene.filament.bending_stiffness
        L0 = scene.filament.length
        results.append(
            {
                "tension": tau,
                "correlation_length": scene.potential.correlation_length,
                "kappa": kappa,
                "length": L0,
                "E_bend": shapes.bending_energy_per_mode(m["u2"], L0, kappa),
                "E_bend_stderr": shapes.bending_energy_per_mode(m["u2_stderr"], L0, kappa),
                "E_bend_by_system": [
                    shapes.bending_energy_per_mode(u2, L0, kappa) for u2 in m["u2_by_system"]
                ],
                "E_thermal": shapes.bending_energy_per_mode(p["u2_thermal"], L0, kappa),
                "E_disorder": shapes.bending_energy_per_mode(p["u2_disorder"], L0, kappa),
                "q_star": p["q_star"],
                "separation": m["separation"],
                "G": m["G"],
                "G_stderr": m["G_stderr"],
                "G_theory": p["G"],
                "nonthermal_persistence_length": p["nonthermal_persistence_length"],
                **decay_lengths(m, p),
            }
        )
        r = results[-1]
        print(
            f"τ = {tau:g} pN, ξ = {r['correlation_length']:g} µm: q* = {p['q_star']:.3g} µm⁻¹ "
            "(linear response); e-folding "
            f"length of G {r['decay_length']:.3g} ± {r['decay_length_stderr']:.2g} µm "
            f"(linear response {r['decay_length_linear_response']:.3g}, thermal alone "
            f"{r['decay_length_thermal']:.3g}, Eq. -2 ℓ̃_P "
            f"{r['nonthermal_persistence_length']:.3g} µm)",
            flush=True,
        )
    if comm.rank == 0:
        write(results, out)
    return results if comm.rank == 0 else None


def write(results, out: Path) -> None:
    out.mkdir(parents=True, exist_ok=True)
    columns = ("E_bend", "E_bend_stderr", "E_thermal", "E_disorder")
    write_csv(
        out / "mode_statistics.csv",
        [
            {"tension": r["tension"], "n": n, **dict(zip(columns, values, strict=True))}
            for r in results
            for n, values in enumerate(zip(*(r[c] for c in columns), strict=True), start=1)
        ],
    )
    write_json(out / "mode_statistics.json", results)  # arrays as lists, NaN as "nan"
    plot(results, out / "mode_statistics.png")
    for ext in ("csv", "json", "png"):
        print(f"wrote {out / f'mode_statistics.{ext}'}")


def plot(results, path):
    plt = pyplot()
    import matplotlib.ticker

    fig, axes = plt.subplots(2, len(results), figsize=(5 * len(results), 7.5), squeeze=False)
    for j, r in enumerate(results):
        n = np.arange(1, len(r["E_bend"]) + 1)
        q = n * np.pi / r["length"]
        ax = axes[0, j]
        ax.errorbar(q, r["E_bend"], yerr=r["E_bend_stderr"], fmt=".", label="simulation")
        ax.plot(q, r["E_thermal"], "k:", label="thermal (equipartition)")
        ax.plot(q, r["E_disorder"], "C2--", label="disorder, exact linear response")
        ax.plot(q, r["E_thermal"] + r["E_disorder"], "C1-", label="sum")
        if np.isfinite(r["q_star"]):
            ax.axvline(r["q_star"], color="C3", lw=0.8, label=f"q* = {r['q_star']:.2g} µm⁻¹")
        ax.set(xscale="log", yscale="log", xlabel="q_n = nπ/L0 [µm⁻¹]", ylabel="E_n^bend [pN·µm]")
        ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
        ax.set_title(f"τ = {r['tension']:g} pN", fontsize=9)
        ax.legend(fontsize=7)
        ax = axes[1, j]
        ax.errorbar(r["separation"], r["G"], yerr=r["G_stderr"], fmt="o", ms=2, label="simulation")
        ax.plot(r["separation"], r["G_theory"], "C1-", label="mode sum, linear response")
        lp = r["nonthermal_persistence_length"]
        ax.plot(
            r["separation"], r["G"][0] * np.exp(-np.asarray(r["separation"]) / lp), "C2--",
            label=f"e^(−Δ/ℓ̃_P), ℓ̃_P = {lp:.2g} µm (Eq. -2)",
        )  # fmt: skip
        ax.set(xlabel="Δ = x2 − x1 [µm]", ylabel="⟨φ(x1) φ(x2)⟩ ≈ ⟨ẏ(x1) ẏ(x2)⟩")
        ax.legend(fontsize=7)
    save_figure(fig, path, dpi=120)


if __name__ == "__main__":
    main()
