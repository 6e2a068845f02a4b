"""Which sine modes carry implicit_euler_gibbs's stationary bias? (docs/dynamics.md)

    OPENBLAS_NUM_THREADS=1 .venv/bin/python benchmarks/mode_bias.py \\
        --dt 0.01 --seeds 1 2 3 4 --steps 20000

The main job's filament (L0 = 20 µm, τ = 1 pN, 293 K, pinned–roller), one filament
per run, from the static state. After every step past the burn-in, the sine-mode
amplitudes a_n of y(x) (``fe.linearisation.sine_mode_functionals``, n = 1 … elements);
per mode ⟨a_n²⟩ with its block-averaging error, the seeds averaged, against the
chain's harmonic Gibbs variance (``theory.thermal.chain_gibbs_covariance`` of the
linearised stiffness). Per band of modes: the band's share of the quadratic ΔL
Σ (L0/4) z_n² ⟨a_n²⟩ and its bias relative to that share, with λΔt of the band's
ends (continuum rates (κz⁴ + τz²)/ζ⊥). The seeds run one after the other; run
several processes with different ``--seeds`` and ``--save``/``--load`` to use more
cores.
"""

import argparse

import dolfinx_solver  # noqa: F401  (MPI before dolfinx)

import numpy as np

from fenics_filament.analysis.statistics import mean_and_error
from fenics_filament.ensemble.tasks import brownian_stepper
from fenics_filament.fe.linearisation import sine_mode_functionals
from fenics_filament.io.scene import drag_coefficients, scene_from_mapping
from fenics_filament.theory import thermal

L0, TAU = 20.0, 1.0
BANDS = ((1, 2), (3, 7), (8, 20), (21, 60), (61, 150), (151, 300), (301, None))


def scene_for(elements: int, dt: float, steps: int, isotropic: bool = False):
    table = {
        "filament": {"length": L0, "elements": elements},
        "supports": {
            "left": {"type": "pinned"},
            "right": {"type": "roller", "force": [TAU, 0.0]},
        },
        "time": {"dt": dt, "steps": steps},
        "solver": {"rtol": 1e-6},
    }
    if isotropic:  # ζ_∥ = ζ_⊥ = 4πη (η = 1e-3 pN s/µm²): a Gibbs law would not change
        table["drag"] = {"parallel": 4e-3 * np.pi}
    return scene_from_mapping(table)


def mode_variances(scene, seed: int, burn: int):
    """(⟨a_n²⟩, its error, Gibbs variance) per sine mode, one run of ``seed``."""
    stepper = brownian_stepper(scene, seed=seed)
    system = stepper.system
    static = system.w.x.array.copy()
    K, _, free = stepper.linearisation()
    A = sine_mode_functionals(system, free, np.arange(1, scene.filament.elements + 1))
    gibbs = np.einsum("ni,ij,nj->n", A, thermal.chain_gibbs_covariance(K, stepper.kT), A)
    squares = []
    for k in range(scene.time.steps):
        stepper.step(k)
        if k >= burn:
            squares.append((A @ (system.w.x.array - static)[free]) ** 2)
    squares = np.array(squares)
    errors = np.array([mean_and_error(squares[:, i])["stderr"] for i in range(squares.shape[1])])
    return squares.mean(axis=0), errors, gibbs


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--elements", type=int, default=400)
    parser.add_argument("--dt", type=float, default=0.01)
    parser.add_argument("--steps", type=int, default=20000)
    parser.add_argument("--burn", type=int, default=300)
    parser.add_argument("--seeds", type=int, nargs="*", default=[1, 2, 3, 4])
    parser.add_argument("--save", help="write the per-seed variances to this .npz")
    parser.add_argument("--load", nargs="*", default=[], help="add saved .npz runs")
    parser.add_argument("--isotropic", action="store_true", help="ζ_∥ = ζ_⊥ (4πη)")
    args = parser.parse_args()
    scene = scene_for(args.elements, args.dt, args.steps, args.isotropic)
    runs = [mode_variances(scene, seed, args.burn) for seed in args.seeds]
    if args.save:
        np.savez(args.save, runs=np.array(runs))
    for path in args.load:
        runs += list(np.load(path)["runs"])
    means = np.mean([r[0] for r in runs], axis=0)
    errors = np.sqrt(np.sum([r[1] ** 2 for r in runs], axis=0)) / len(runs)
    gibbs = runs[0][2]
    n = np.arange(1, len(gibbs) + 1)
    z = n * np.pi / L0
    weight = L0 / 4 * z**2
    total = np.sum(weight * gibbs)
    f = scene.filament
    zeta_perp = drag_coefficients(scene.drag, scene.environment, f)[1]
    rate = (f.bending_stiffness * z**4 + TAU * z**2) / zeta_perp
    drag = ", isotropic drag" if args.isotropic else ""
    runs_text = f"{len(runs)} runs × {args.steps} steps, {args.elements} elements"
    print(f"{runs_text}, Δt = {args.dt:g} s{drag}")
    print("| modes n | share of ΔL | λΔt | bias in band |")
    print("|---|---:|---|---:|")
    for first, last in BANDS:
        last = len(gibbs) if last is None else min(last, len(gibbs))
        if first > last:
            break
        band = slice(first - 1, last)
        share = np.sum(weight[band] * gibbs[band]) / total
        bias = np.sum(weight[band] * (means[band] - gibbs[band])) / total
        error = np.sqrt(np.sum((weight[band] * errors[band]) ** 2)) / total
        lam = rate[[first - 1, last - 1]] * args.dt
        print(
            f"| {first}–{last} | {100 * share:.1f} % | {lam[0]:.3g}–{lam[1]:.3g} "
            f"| {100 * bias / share:+.2f} % ± {100 * error / share:.2f} |"
        )
    bias = np.sum(weight * (means - gibbs)) / total
    error = np.sqrt(np.sum((weight * errors) ** 2)) / total
    print(f"| all | 100 % | | {100 * bias:+.2f} % ± {100 * error:.2f} |")


if __name__ == "__main__":
    main()
