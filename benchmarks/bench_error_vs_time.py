"""Error against CPU time: the thermal ⟨ΔL⟩ and ⟨u_1²⟩ of the paper's filament, both schemes.

For each time scheme, time step Δt and mesh (elements per filament), one run of
five of the paper's filaments (L0 = 20 µm, 293 K, pinned–roller, τ = 1 pN,
``solver.rtol`` = 1e-6) for a fixed CPU budget, from the static equilibrium of
the end tension, the first ``BURN`` relaxation times of mode 1 discarded (at most the first
third of the steps the budget allowed). It
reports, against CPU seconds of the time loop:

- ⟨ΔL⟩ with its block-averaged standard error and its error against the exact
  continuum value ΔL_T = Σ k_BT/(2(κ z_n² + τ)), after adding the exact
  equilibrium contribution of the modes the mesh does not carry
  (``analysis.references.unresolved_modes``: continuum − chain Gibbs);
- ⟨u_1²⟩ of the first sine mode against its exact chain Gibbs value.

The error of a point is |measured − exact| with the standard error beside it:
a point is accurate when both are small. Usage (about 20 min with the defaults)::

    OPENBLAS_NUM_THREADS=1 .venv/bin/python benchmarks/bench_error_vs_time.py \\
        --budget 20 --out docs/figures/error_vs_time

writes ``error_vs_time.json``, ``error_vs_time.png`` (the Pareto plot) and prints
the markdown table of docs/benchmarks.md.
"""

import argparse
import json
import time
from pathlib import Path

import dolfinx_solver  # noqa: F401  (before dolfinx)

import numpy as np

from fenics_filament.analysis.statistics import mean_and_error
from fenics_filament.ensemble.references import thermal_reference, unresolved_modes
from fenics_filament.ensemble.tasks import brownian_stepper
from fenics_filament.fe.linearisation import sine_mode_functionals
from fenics_filament.fe.system import FilamentSystem
from fenics_filament.physics.static import solve_static
from fenics_filament.scene import scene_from_mapping
from fenics_filament.theory import thermal

#: Burn-in in relaxation times of mode 1 (1/λ_1 ≈ 0.5 s for the paper's filament at 1 pN).
BURN = 3.0
FILAMENTS = 5


def scene_for(elements: int, dt: float, scheme: str, filaments: int = FILAMENTS):
    return scene_from_mapping(
        {
            "filament": {"elements": elements, "count": filaments, "spacing": 10.0},
            "supports": {
                "left": {"type": "pinned"},
                "right": {"type": "roller", "force": [1.0, 0.0]},
            },
            "time": {"dt": dt, "steps": 1, "scheme": scheme},
            "solver": {"rtol": 1e-6},
            "ensemble": {"seed": 7},
        }
    )


def exact_mode_variance(scene) -> float:
    """Chain Gibbs ⟨u_1²⟩ of one filament of ``scene`` (linearised about the static state)."""
    single = scene_for(scene.filament.elements, scene.time.dt, scene.time.scheme, 1)
    system = FilamentSystem(single.filament, single.supports)
    solve_static(system, single.solver)
    stepper = brownian_stepper(single, solver=single.solver, system=system, name="exact")
    K, _, free = stepper.linearisation()
    a = sine_mode_functionals(system, free, (1,))[0]
    return float(a @ thermal.chain_gibbs_covariance(K, stepper.kT) @ a)


def run_point(elements: int, dt: float, scheme: str, budget: float) -> dict:
    scene = scene_for(elements, dt, scheme)
    reference = thermal_reference(scene)
    correction = unresolved_modes(scene)["correction"]
    u1_exact = exact_mode_variance(scene)
    system = FilamentSystem(scene.filament, scene.supports)
    solve_static(system, scene.solver)
    static = system.w.x.array.copy()
    stepper = brownian_stepper(scene, solver=scene.solver, seed=7, system=system)
    # u_1 of every filament: the sine functional restricted to each filament's nodes.
    rows = []
    for i in range(scene.filament.count):
        s, _, _ = system.centreline(i)
        X = system.node_coordinates
        mine = np.flatnonzero(np.isclose(X[:, 1], scene.filament.line_y(i)))
        mine = mine[np.argsort(X[mine, 0])]
        rows.append((system.node_dofs[mine, 1], 2.0 / elements * np.sin(np.pi * s / 20.0)))
    lam1 = (scene.filament.bending_stiffness * (np.pi / 20) ** 4 + (np.pi / 20) ** 2) / (
        4 * np.pi * 1e-3
    )
    burn_wanted = int(np.ceil(BURN / (lam1 * dt)))
    states = []
    start = time.process_time()
    k = 0
    while time.process_time() - start < budget or k < 64:
        stepper.step(k)
        k += 1
        x = system.w.x.array - static
        states.append((system.excess_length(), [float(w @ x[d]) for d, w in rows]))
    # Burn-in: BURN relaxation times of mode 1, but at most a third of what the budget
    # allowed (a small Δt cannot equilibrate within the budget: its error shows it).
    burn = min(burn_wanted, k // 3)
    dl = [s_[0] for s_ in states[burn:]]
    u1 = [s_[1] for s_ in states[burn:]]
    cpu = time.process_time() - start
    dl, u1 = np.array(dl), np.array(u1) ** 2
    est = [mean_and_error(dl[:, i]) for i in range(dl.shape[1])]
    means = np.array([e["mean"] for e in est])
    mean = float(np.mean(means))
    se = float(np.sqrt(sum(e["stderr"] ** 2 for e in est)) / len(est))
    spread = float(np.std(means, ddof=1) / np.sqrt(len(means)))
    u_est = [mean_and_error(u1[:, i]) for i in range(u1.shape[1])]
    u_mean = float(np.mean([e["mean"] for e in u_est]))
    u_se = float(np.sqrt(sum(e["stderr"] ** 2 for e in u_est)) / len(u_est))
    continuum = reference["continuum"]
    return {
        "scheme": scheme,
        "elements": elements,
        "dt": dt,
        "steps": k,
        "burn_in": burn,
        "burn_in_wanted": burn_wanted,
        "cpu_seconds": cpu,
        "filament_steps_per_second": k * scene.filament.count / cpu,
        "iterations_per_step": stepper.statistics.to_dict()["iterations_per_step"],
        "mean": mean,
        "stderr": se,
        "spread": spread,
        "plateau": all(e["plateau"] for e in est),
        "chain_gibbs": reference["chain_gibbs"],
        "chain_scheme": reference["chain_scheme"],
        "continuum": continuum,
        "corrected": mean + correction,
        "error_continuum": abs(mean + correction - continuum) / continuum,
        "error_chain": abs(mean - reference["chain_gibbs"]) / reference["chain_gibbs"],
        "stderr_relative": max(se, spread) / reference["chain_gibbs"],
        "u1": u_mean,
        "u1_stderr": u_se,
        "u1_exact": u1_exact,
        "u1_error": abs(u_mean - u1_exact) / u1_exact,
    }


def plot(points: list[dict], path: Path, budget: float) -> None:
    """Error against Δt at equal CPU cost: one line per scheme and mesh."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11, 4.5))
    markers = {50: "o", 100: "s", 200: "^", 400: "D"}
    colours = {"implicit_euler_gibbs": "C2", "midpoint": "C0", "implicit_euler": "C3"}
    for ax, key, title in (
        (axes[0], "error_continuum", "⟨ΔL⟩ + unresolved modes vs continuum"),
        (axes[1], "u1_error", "⟨u_1²⟩ vs chain Gibbs"),
    ):
        for scheme, colour in colours.items():
            for elements, marker in markers.items():
                line = sorted(
                    (p for p in points if p["scheme"] == scheme and p["elements"] == elements),
                    key=lambda p: p["dt"],
                )
                if not line:
                    continue
                x = [p["dt"] for p in line]
                y = [max(p[key], 1e-5) for p in line]
                ax.plot(x, y, marker=marker, color=colour, alpha=0.8, lw=1)
                if key == "error_continuum":
                    se = [p["stderr_relative"] for p in line]
                    ax.errorbar(x, y, yerr=se, color=colour, lw=0.5, ls="none")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("Δt [s]")
        ax.set_ylabel("relative error")
        ax.set_title(f"{title}, {budget:g} CPU-s per point", fontsize=9)
    for scheme, c in colours.items():
        axes[0].plot([], [], color=c, label=scheme)
    for n, m in markers.items():
        axes[0].plot([], [], marker=m, color="k", ls="none", label=f"{n} elements")
    axes[0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def table(points: list[dict]) -> str:
    lines = [
        "| scheme | elements | Δt [s] | steps | CPU [s] | it/step | ⟨ΔL⟩ [µm] | SE (spread) | "
        "chain Gibbs | err vs chain | ⟨ΔL⟩ + unresolved | err vs continuum | "
        "⟨u_1²⟩/exact |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for p in points:
        lines.append(
            f"| {p['scheme']} | {p['elements']} | {p['dt']:g} | {p['steps']} | "
            f"{p['cpu_seconds']:.1f} | {p['iterations_per_step']:.2f} | {p['mean']:.5f} | "
            f"{p['stderr']:.1e} ({p['spread']:.1e}){'' if p['plateau'] else ' *'} | "
            f"{p['chain_gibbs']:.5f} | {100 * p['error_chain']:.2f} % | "
            f"{p['corrected']:.5f} | {100 * p['error_continuum']:.2f} % | "
            f"{p['u1'] / p['u1_exact']:.3f} ± {p['u1_stderr'] / p['u1_exact']:.3f} |"
        )
    return "\n".join(lines)


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--budget", type=float, default=20.0, help="CPU seconds per point")
    parser.add_argument("--elements", type=int, nargs="+", default=[50, 100, 400])
    parser.add_argument("--dts", type=float, nargs="+", default=[1e-4, 1e-3, 1e-2, 1e-1, 1.0])
    parser.add_argument(
        "--schemes", nargs="+", default=["implicit_euler_gibbs", "midpoint", "implicit_euler"]
    )
    parser.add_argument("--out", default="results/error_vs_time")
    parser.add_argument("--replot", action="store_true", help="only redraw OUT's JSON")
    args = parser.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    if args.replot:
        good = [p for p in json.loads((out / "error_vs_time.json").read_text()) if "error" not in p]
        plot(good, out / "error_vs_time.png", args.budget)
        print(table(good))
        return
    points = []
    for scheme in args.schemes:
        for elements in args.elements:
            for dt in args.dts:
                try:
                    p = run_point(elements, dt, scheme, args.budget)
                except Exception as exc:  # noqa: BLE001  (a diverged point is a result too)
                    p = {"scheme": scheme, "elements": elements, "dt": dt, "error": repr(exc)}
                    print(f"{scheme} {elements} {dt:g}: {exc}", flush=True)
                    continue
                finally:
                    points.append(p)
                print(
                    f"{scheme:15s} {elements:4d} dt={dt:<7g} {p['steps']:7d} steps "
                    f"{p['cpu_seconds']:6.1f} s  ΔL/chain = {p['mean'] / p['chain_gibbs']:.4f} "
                    f"± {p['stderr'] / p['chain_gibbs']:.4f}  u1/exact = "
                    f"{p['u1'] / p['u1_exact']:.3f}",
                    flush=True,
                )
    (out / "error_vs_time.json").write_text(json.dumps(points, indent=1))
    good = [p for p in points if "error" not in p]
    plot(good, out / "error_vs_time.png", args.budget)
    print(table(good))
    print("(* a filament's block-averaging error had not plateaued: its SE is too small)")
    print(f"wrote {out / 'error_vs_time.json'}, {out / 'error_vs_time.png'}")


if __name__ == "__main__":
    main()
