"""Which sine modes carry implicit_euler_gibbs's stationary bias? (docs/notes/, 2026-12)

    OPENBLAS_NUM_THREADS=1 .venv/bin/python research/mode_bias.py \\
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

``--parallel-scale F``: ζ_∥ = F × 2πη (the axial FDT loads, and with them the noise of
the step's axial force, scale by √F; docs/notes/2026-12-frozen-constraint-study.md).

``--reweight X [X ...]`` (measurement of a model, docs/notes/2026-12-frozen-constraint-study.md,
"What a finite step does to the law"): each step past the burn-in is also weighted by
1/√det G_slow(θ), G_slow the drag metric of the slow bending modes (the cosine modes of
θ with λ_n Δt ≤ X, restricted to the roller constraint), relative to the static state;
printed per band beside the plain bias, with the paired shift and its error from
block means (10 blocks per seed).
"""

import argparse

import dolfinx_solver  # noqa: F401  (MPI before dolfinx)

import numpy as np

from fenics_filament.analysis.statistics import mean_and_error
from fenics_filament.ensemble.tasks import brownian_stepper
from fenics_filament.fe.linearisation import sine_mode_functionals
from fenics_filament.scene import drag_coefficients, scene_from_mapping
from fenics_filament.theory import thermal
from fenics_filament.theory.strong_tension import mode_stiffness

L0, TAU = 20.0, 1.0
BANDS = ((1, 2), (3, 7), (8, 20), (21, 60), (61, 150), (151, 300), (301, None))


def scene_for(
    elements: int, dt: float, steps: int, isotropic: bool = False, parallel_scale: float = 1.0
):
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
    elif parallel_scale != 1.0:  # ζ_∥ = scale × 2πη: the axial FDT loads scale by √scale
        table["drag"] = {"parallel": parallel_scale * 2e-3 * np.pi}
    return scene_from_mapping(table)


def mode_rates(elements: int, bending_stiffness: float, zeta_perp: float) -> np.ndarray:
    """Continuum relaxation rates λ_n = (κ z_n⁴ + τ z_n²)/ζ_⊥ of the sine modes n = 1 … N."""
    z = np.arange(1, elements + 1) * np.pi / L0
    return mode_stiffness(z, bending_stiffness, TAU) / zeta_perp


def quadratic_weights(count: int) -> np.ndarray:
    """(L0/4) z_n², n = 1 … count: ⟨ΔL⟩ to second order is Σ (L0/4) z_n² ⟨a_n²⟩."""
    return L0 / 4 * (np.arange(1, count + 1) * np.pi / L0) ** 2


def slow_metric_bases(elements: int, dt: float, rate_limits, bending_stiffness, zeta_perp):
    """Per limit X, the normalised cosine modes n = 0 … n_X of the nodal θ, λ_n Δt ≤ X."""
    rate = mode_rates(elements, bending_stiffness, zeta_perp)
    nodes = np.arange(elements + 1)
    bases = []
    for limit in rate_limits:
        slow = int(np.sum(rate * dt <= limit))
        basis = np.cos(np.pi * np.outer(nodes, np.arange(slow + 1)) / elements)
        bases.append(basis / np.linalg.norm(basis, axis=0))
    return bases


def slow_metric_logdet(theta, basis, h, zeta):
    """ln det of the drag metric of the slow modes ``basis`` at nodal rotations theta.

    The pinned–roller chain on its inextensible, shear-rigid manifold: element angles
    φ_e = (θ_e + θ_{e+1})/2, node displacements δx_i = Σ_{e<i} h t2(φ_e) δφ_e; the slow
    directions are the combinations of ``basis`` that keep the roller at y = 0; the
    metric Σ_i w_i δx_iᵀ ζ(θ_i) δx_i + ζ_r Σ_i w_i δθ_i² (Eq. D3).
    """
    elements = len(theta) - 1
    zpar, zperp, zrot = zeta
    phi = 0.5 * (theta[:-1] + theta[1:])
    height = np.zeros(elements + 1)  # ∂y_N/∂θ_i / h
    height[:-1] += 0.5 * np.cos(phi)
    height[1:] += 0.5 * np.cos(phi)
    q, _ = np.linalg.qr((height @ basis)[:, None], mode="complete")
    S = basis @ q[:, 1:]
    dphi = 0.5 * (S[:-1] + S[1:])
    zero = np.zeros((1, S.shape[1]))
    dx = np.vstack([zero, np.cumsum(-h * np.sin(phi)[:, None] * dphi, axis=0)])
    dy = np.vstack([zero, np.cumsum(h * np.cos(phi)[:, None] * dphi, axis=0)])
    w = np.full(elements + 1, h)
    w[0] = w[-1] = h / 2
    along = np.cos(theta)[:, None] * dx + np.sin(theta)[:, None] * dy
    metric = (
        (along * (w * (zpar - zperp))[:, None]).T @ along
        + zperp * ((dx * w[:, None]).T @ dx + (dy * w[:, None]).T @ dy)
        + zrot * (S * w[:, None]).T @ S
    )
    return np.linalg.slogdet(metric)[1]


def mode_variances(scene, seed: int, burn: int, rate_limits=()):
    """(⟨a_n²⟩, its error, Gibbs variance) per sine mode, one run of ``seed``.

    With ``rate_limits`` also the squares per step and, per limit, the slow-metric
    log-determinant per step relative to the static state (`slow_metric_logdet`).
    """
    stepper = brownian_stepper(scene, seed=seed)
    system = stepper.system
    static = system.w.x.array.copy()
    K, _, free = stepper.linearisation()
    A = sine_mode_functionals(system, free, np.arange(1, scene.filament.elements + 1))
    gibbs = np.einsum("ni,ij,nj->n", A, thermal.chain_gibbs_covariance(K, stepper.kT), A)
    f, N = scene.filament, scene.filament.elements
    theta_dofs = stepper.th[np.argsort(system.node_coordinates[:, 0])]
    bases = slow_metric_bases(N, scene.time.dt, rate_limits, f.bending_stiffness, stepper.zeta[1])
    h = L0 / N
    reference = [slow_metric_logdet(np.zeros(N + 1), b, h, stepper.zeta) for b in bases]
    squares, logdets = [], []
    for k in range(scene.time.steps):
        stepper.step(k)
        if k >= burn:
            x = system.w.x.array
            squares.append((A @ (x - static)[free]) ** 2)
            if bases:
                theta = x[theta_dofs]
                logdets.append(
                    [
                        slow_metric_logdet(theta, b, h, stepper.zeta) - r
                        for b, r in zip(bases, reference, strict=True)
                    ]
                )
    squares = np.array(squares)
    errors = np.array([mean_and_error(squares[:, i])["stderr"] for i in range(squares.shape[1])])
    if rate_limits:
        return squares.mean(axis=0), errors, gibbs, squares, np.array(logdets)
    return squares.mean(axis=0), errors, gibbs


def reweighted_bands(runs, weight, gibbs, blocks=10):
    """Per band: plain bias and, per limit, the reweighted bias and paired shift (± errors).

    ``runs``: (squares, logdets) per seed; each seed cut into ``blocks`` blocks, the
    errors the spread of the block values.
    """

    def bias(sq, wts, band):
        mean = (wts[:, None] * sq[:, band]).sum(axis=0) / wts.sum()
        return np.sum(weight[band] * mean) / np.sum(weight[band] * gibbs[band]) - 1

    rows = []
    for first, last in (*BANDS, (1, None)):
        last = len(gibbs) if last is None else min(last, len(gibbs))
        if first > last:
            continue
        band = slice(first - 1, last)
        values = []
        for squares, logdets in runs:
            for block in np.array_split(np.arange(len(squares)), blocks):
                row = [bias(squares[block], np.ones(len(block)), band)]
                for j in range(logdets.shape[1]):
                    lw = -0.5 * logdets[block, j]
                    row.append(bias(squares[block], np.exp(lw - lw.max()), band))
                values.append(row)
        values = np.array(values)
        error = values.std(axis=0, ddof=1) / np.sqrt(len(values))
        shift = values[:, 1:] - values[:, :1]
        shift_error = shift.std(axis=0, ddof=1) / np.sqrt(len(values))
        rows.append((first, last, values.mean(axis=0), error, shift.mean(axis=0), shift_error))
    return rows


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
    parser.add_argument(
        "--parallel-scale", type=float, default=1.0, metavar="F", help="ζ_∥ = F × 2πη"
    )
    parser.add_argument(
        "--reweight",
        type=float,
        nargs="+",
        default=(),
        metavar="X",
        help="also reweight by the slow modes' metric, slow = λΔt ≤ X (not with --save/--load)",
    )
    args = parser.parse_args()
    if args.reweight and (args.save or args.load):
        parser.error("--reweight keeps every step in memory: not with --save/--load")
    scene = scene_for(args.elements, args.dt, args.steps, args.isotropic, args.parallel_scale)
    runs = [mode_variances(scene, seed, args.burn, args.reweight) for seed in args.seeds]
    if args.reweight:
        gibbs = runs[0][2]
        rows = reweighted_bands([r[3:] for r in runs], quadratic_weights(len(gibbs)), gibbs)
        drag = ", isotropic drag" if args.isotropic else ""
        runs_text = f"{len(runs)} runs × {args.steps} steps, {args.elements} elements"
        print(f"{runs_text}, Δt = {args.dt:g} s{drag}")
        head = " | ".join(f"reweighted, λΔt ≤ {x:g} (shift)" for x in args.reweight)
        print(f"| modes n | bias in band | {head} |")
        print("|---|---:|" + "---:|" * len(args.reweight))
        for first, last, value, error, shift, shift_error in rows:
            cells = " | ".join(
                f"{100 * v:+.2f} % ({100 * d:+.2f} ± {100 * e:.2f})"
                for v, d, e in zip(value[1:], shift, shift_error, strict=True)
            )
            print(f"| {first}–{last} | {100 * value[0]:+.2f} % ± {100 * error[0]:.2f} | {cells} |")
        return
    runs = [r[:3] for r in runs]
    if args.save:
        np.savez(args.save, runs=np.array(runs))
    for path in args.load:
        runs += list(np.load(path)["runs"])
    means = np.mean([r[0] for r in runs], axis=0)
    errors = np.sqrt(np.sum([r[1] ** 2 for r in runs], axis=0)) / len(runs)
    gibbs = runs[0][2]
    weight = quadratic_weights(len(gibbs))
    total = np.sum(weight * gibbs)
    f = scene.filament
    zeta_perp = drag_coefficients(scene.drag, scene.environment, f)[1]
    rate = mode_rates(len(gibbs), f.bending_stiffness, zeta_perp)
    drag = ", isotropic drag" if args.isotropic else ""
    if args.parallel_scale != 1.0:
        drag = f", ζ_∥ × {args.parallel_scale:g}"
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
