"""Frozen-constraint (Fixman) bias of ⟨ΔL⟩: the projected law vs the spring Gibbs law.

Predicts the Δt → 0 bias of the project's implicit-Euler-type schemes on the nonlinear
beam. Implicit Euler freezes the stiff axial (and shear) modes; when the soft modes are
resolved the step is then a C-projected Euler scheme, whose stationary law is
exp(−U/kT) dσ_C (surface measure of the drag metric C on the inextensible manifold),
not the stiff-spring Gibbs law exp(−U/kT) dσ_C / √det Z with

    Z = ∇Γ1 C⁻¹ ∇Γ1ᵀ

(Fixman 1974; Ciccotti, Lelièvre, Vanden-Eijnden 2008). The Γ2 (shear) block of Z is
dominated by the constant rotational mobility 1/ζ_r and dropped; the Γ1
(inextensibility) block is the bead-rod one, tridiagonal in the elements with entries
t1_e · M_i · t1_{e'} (M_i the nodal mobility), so ln det Z is O(N) per sample.

**Model and sampling.** The rigid-element chain of research/rigid_chain_gibbs.py
(imported from this folder): pinned–roller, nodal angles θ_i, exact constraint
Σ h sin φ_e = 0, flat measure dθ, sampled by self-normalised importance sampling from
its harmonic law. The projected law is the same weights times √det Z (relative to the
straight state). Each mean is compared with the exact harmonic ⟨ΔL_T⟩
(rigid_chain_gibbs.harmonic_exact) through the paired difference with the harmonic
sample, error from 40 batch means.

**Parameters** (the paper's filament, as in rigid_chain_gibbs): EI = 0.0559 pN µm²,
τ = 1 pN, kT = 4.0453e-3 pN µm (293 K), L = 20 µm, ζ_∥ = 2πη, ζ_⊥ = 4πη
(η = 1e-3 pN s/µm²); ``iso`` puts ζ_∥ = ζ_⊥ (a Gibbs law would not change, this one does).

**Run.** ``OPENBLAS_NUM_THREADS=1 .venv/bin/python research/fixman_bias.py 50 200000
[iso]`` (elements, samples; drawn in whole batches of 2000). One line: exact Gibbs /
harmonic − 1, projected (Fixman) law / harmonic − 1 and the same for ⟨u_1²⟩ (sine
mode 1). Prototype values: +0.068 % and +2.09 % at 50 elements (isotropic: +3.10 %),
+1.36 % ± 0.06 % at 400.

**Options.** ``--bands``: per band of sine modes
(docs/notes/2026-12-frozen-constraint-study.md). ``--shear``: the
whole Gram matrix of the (Γ1, Γ2) rows with the rotational mobility, which changes no
band by more than 0.03 %. ``--frozen-rate X --dt Δt``: the model of a finite step,
which also freezes the bending modes with λΔt > X
(docs/notes/2026-12-frozen-constraint-study.md, "What a finite step does to the law";
dense metric, about 6 min per 2000 samples at 400 elements).

Context: docs/dynamics.md, "Where it is not exact" (the few-% deviation of
implicit_euler_gibbs on the nonlinear beam); the measurements:
docs/notes/2026-12-frozen-constraint-study.md.
"""

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
import rigid_chain_gibbs as rg  # noqa: E402


def nodal_mobility(theta, h, N, zpar, zperp):
    """q(i, a, b) = a · M_i · b, the translational mobility of node i (batch of theta).

    M_i = (t t / ζ_∥ + (I − t t) / ζ_⊥) / w_i, t the nodal tangent (cos θ_i, sin θ_i),
    w_i the trapezoidal weight; node 0 is pinned (no mobility), node N a roller (x only:
    e_x e_x / (e_x · C_N e_x)).
    """
    tn = np.stack([np.cos(theta), np.sin(theta)], -1)  # nodal tangents (B, i, 2)
    w = np.full(N + 1, h)
    w[0] = w[-1] = h / 2

    def q(i, a, b):
        if i == 0:
            return 0.0
        if i == N:  # only x free: M = e_x e_x / (ζ_xx w)
            zxx = zpar * tn[:, i, 0] ** 2 + zperp * tn[:, i, 1] ** 2
            return a[:, 0] * b[:, 0] / (zxx * w[i])
        ca = np.einsum("bc,bc->b", tn[:, i], a)
        cb = np.einsum("bc,bc->b", tn[:, i], b)
        dot = np.einsum("bc,bc->b", a, b)
        return (ca * cb / zpar + (dot - ca * cb) / zperp) / w[i]

    return q


def logdetZ(theta, h, P, N, zpar, zperp):
    """ln det Z of the inextensibility block, per sample of nodal angles theta (B, N+1).

    Z_ee' = Σ_i ∇_i Γ1_e · M_i ∇_i Γ1_e' with ∇_i Γ1_e = ±t1_e at the element's two nodes
    and the nodal mobility M_i = (t t / ζ_∥ + (I − t t) / ζ_⊥) / w_i (t the nodal tangent,
    w_i the trapezoidal weight); node 0 is pinned (no mobility), node N is a roller (x only).
    """
    phi = theta @ P.T
    t1 = np.stack([np.cos(phi), np.sin(phi)], -1)  # element tangents (B, e, 2)
    q = nodal_mobility(theta, h, N, zpar, zperp)

    # tridiagonal: diagonal d_e = q(e, t_e, t_e) + q(e+1, t_e, t_e), off-diagonal between
    # elements e-1 and e (shared node e) o_e = -q(e, t_{e-1}, t_e); det by LU pivots
    logdet = 0.0
    piv = None
    for e in range(N):
        d = q(e, t1[:, e], t1[:, e]) + q(e + 1, t1[:, e], t1[:, e])
        if piv is not None:
            o = -q(e, t1[:, e - 1], t1[:, e])
            d = d - o**2 / piv
        piv = d
        logdet = logdet + np.log(d)
    return logdet


def logdetZ_with_shear(theta, h, P, N, zpar, zperp):
    """ln det of the whole constraint Gram matrix, the rows (Γ1_e, Γ2_e) of every element.

    Z = ∇Γ M ∇Γᵀ over the nodal (u, θ) with M the translational mobility of
    `nodal_mobility` and the rotational 1/(ζ_r w_i); on the manifold ∇Γ1_e = ±t1_e/h,
    ∇Γ2_e = ±t2_e/h on the translations and −½ on the rotations of the element's two
    nodes. Block tridiagonal in 2×2 blocks, determinant by block LU. It checks that
    dropping the shear block (as `logdetZ` does) changes nothing.
    """
    B = theta.shape[0]
    phi = theta @ P.T
    t1 = np.stack([np.cos(phi), np.sin(phi)], -1)  # element tangents t1_e, t2_e
    t2 = np.stack([-t1[..., 1], t1[..., 0]], -1)
    q = nodal_mobility(theta, h, N, zpar, zperp)
    w = np.full(N + 1, h)
    w[0] = w[-1] = h / 2
    rotation = 1.0 / (rg.ZROT * w)  # of every node: the ends rotate freely

    def block(i, e, f):
        """[[t1_e·M_i·t1_f, t1_e·M_i·t2_f], [t2_e·M_i·t1_f, t2_e·M_i·t2_f]] (B, 2, 2)."""
        rows = [
            [q(i, a, b) * np.ones(B) for b in (t1[:, f], t2[:, f])] for a in (t1[:, e], t2[:, e])
        ]
        return np.stack([np.stack(r, -1) for r in rows], -2)

    logdet = np.zeros(B)
    pivot = None
    for e in range(N):
        d = (block(e, e, e) + block(e + 1, e, e)) / h**2
        d[:, 1, 1] += 0.25 * (rotation[e] + rotation[e + 1])
        if pivot is not None:  # block (e, e−1), through their shared node e
            lower = -block(e, e, e - 1) / h**2
            lower[:, 1, 1] += 0.25 * rotation[e]
            d = d - lower @ np.linalg.solve(pivot, np.swapaxes(lower, -1, -2))
        pivot = d
        logdet += np.log(np.linalg.det(pivot))
    return logdet


def frozen_modes_logdet(N, dt, rate_limit, base=logdetZ):
    """ln det Z of the constraints plus the bending modes one step of Δt freezes (a model).

    The model: an implicit-Euler-type step resolves with its drag only the bending modes
    with λ_n Δt ≤ ``rate_limit`` (λ_n = (κ z_n⁴ + τ z_n²)/ζ_⊥); the faster ones answer
    statically each step and act on the slow ones as further frozen constraints
    f_n(θ) = Σ_i cos(nπ i/N) θ_i. The projected law on what is left carries the
    additional factor √det(F g⁻¹ Fᵀ), g the drag metric of the manifold in the
    coordinates θ_0..θ_{N−1} (``rigid_chain_gibbs.metric_matrix``, dense: O(N³) per
    sample) and F = ∂f/∂x. Returns the function of the samples that
    `weighted_samples` takes as ``logdet``.
    """
    n = np.arange(1, N + 1)
    z = n * np.pi / rg.L
    fast = n[(rg.EI * z**4 + rg.TAU * z**2) / rg.ZPERP * dt > rate_limit]
    cosines = np.cos(np.pi * np.outer(fast, np.arange(N + 1)) / N)

    def logdet(theta, h, P, N_, zpar, zperp):
        value = base(theta, h, P, N_, zpar, zperp)
        if len(fast):
            g, T = rg.metric_matrix(theta, h, P, N_, zpar, zperp)
            F = np.einsum("fi,bik->bfk", cosines, T)
            value = value + np.linalg.slogdet(F @ np.linalg.solve(g, np.swapaxes(F, 1, 2)))[1]
        return value

    return logdet, len(fast)


def paired(wt, f, fh, nb=40):
    """(weighted mean of f) − (mean of fh), and its error from nb batch means."""
    m = [
        (a * b).sum() / a.sum() - c.mean()
        for a, b, c in zip(np.split(wt, nb), np.split(f, nb), np.split(fh, nb), strict=True)
    ]
    return (np.sum(wt * f) / np.sum(wt) - fh.mean()), np.std(m, ddof=1) / np.sqrt(nb)


def weighted_samples(N, S, seed=1, iso=False, batch=2000, logdet=logdetZ):
    """Batches of the rigid-element chain by importance sampling from its harmonic law.

    Yields (phi, phi_lin, w, wf) per batch: the element angles of the exact chain and
    of the harmonic sample they were made from, the weights of the exact Gibbs law
    and of the projected (Fixman) law, each relative to the harmonic one.
    """
    h, P, D, H, A, Q = rg.setup(N)
    rng = np.random.default_rng(seed)
    Lc = np.linalg.cholesky(np.linalg.inv(Q))
    zpar, zperp = (rg.ZPERP, rg.ZPERP) if iso else (rg.ZPAR, rg.ZPERP)
    z0 = logdet(np.zeros((1, N + 1)), h, P, N, zpar, zperp)[0]
    for _ in range(S // batch):
        x = rng.standard_normal((batch, N)) @ Lc.T
        th_lin = x @ A.T
        phi_lin = th_lin @ P.T
        bending_h = rg.EI / (2 * h) * ((th_lin @ D.T) ** 2).sum(-1)
        Uh = bending_h + rg.TAU * h * 0.5 * (phi_lin**2).sum(-1)
        th, last, ok = rg.complete(x, h)
        U, phi = rg.energy(th, h, D, P)
        lw = -(U - Uh) / rg.KT - np.log(np.cos(last))
        yield phi, phi_lin, np.exp(lw), np.exp(lw + 0.5 * (logdet(th, h, P, N, zpar, zperp) - z0))


def run(N, S, seed=1, iso=False, batch=2000):
    """Relative deviations from harmonic, each as (value, error).

    Returns exact Gibbs ⟨ΔL⟩, projected-law ⟨ΔL⟩ (both / harmonic_exact − 1) and
    projected-law ⟨u_1²⟩ / harmonic − 1.
    """
    h = rg.L / N
    W, WF, DL, DLH, U1, U1H = [], [], [], [], [], []
    sgrid = np.arange(1, N) * h
    mode = 2.0 / N * np.sin(np.pi * sgrid / rg.L)  # projection of y on sine mode 1
    for phi, phi_lin, w, wf in weighted_samples(N, S, seed, iso, batch):
        W.append(w)
        WF.append(wf)
        DL.append(h * (1 - np.cos(phi)).sum(-1))
        DLH.append(0.5 * h * (phi_lin**2).sum(-1))
        U1.append((np.cumsum(h * np.sin(phi), -1)[:, :-1] @ mode) ** 2)
        U1H.append((np.cumsum(h * phi_lin, -1)[:, :-1] @ mode) ** 2)
    W, WF, DL, DLH, U1, U1H = map(np.concatenate, (W, WF, DL, DLH, U1, U1H))
    harm = rg.harmonic_exact(N)

    g, ge = paired(W, DL, DLH)
    p, pe = paired(WF, DL, DLH)
    u, ue = paired(WF, U1, U1H)
    u1h = U1H.mean()
    return (g / harm, ge / harm), (p / harm, pe / harm), (u / u1h, ue / u1h)


#: Bands of sine modes of research/mode_bias.py (the tables of
#: docs/notes/2026-12-frozen-constraint-study.md).
BANDS = ((1, 2), (3, 7), (8, 20), (21, 60), (61, 150), (151, 300), (301, None))


def run_bands(N, S, seed=1, iso=False, batch=2000, angles=False, logdet=logdetZ):
    """Per band of sine modes of y(s), for Σ (L/4) z_n² ⟨a_n²⟩: exact Gibbs / harmonic − 1
    and projected (Fixman) law / exact Gibbs − 1.

    The first is what the nonlinearity itself does to the modes of y = ∫ sin φ (the
    dynamics, measured against the harmonic reference by ``research/mode_bias.py``,
    should show it); the second the Δt → 0 prediction of the frozen-constraint bias.
    Rows (first, last, share, gibbs, gibbs error, fixman, fixman error), errors from
    the spread of the batch ratios. ``angles``: instead, the bending energies
    κ z_n⁴ ⟨u_n²⟩ of the angle modes u_n = (2/(L z_n)) ∫ φ cos(z_n s) ds of the
    mode-statistics demo (``analysis.shapes.sine_mode_amplitudes``).
    """
    h = rg.L / N
    n = np.arange(1, N + 1)
    z = n * np.pi / rg.L
    if angles:
        middle = (np.arange(N) + 0.5) * h
        project = 2.0 / rg.L * h * np.cos(np.outer(middle, z)) / (z * np.sinc(z * h / (2 * np.pi)))
        weight = z**4

        def amplitudes(phi):
            return phi @ project
    else:
        project = 2.0 / N * np.sin(np.pi * np.outer(np.arange(1, N) * h, n) / rg.L)
        weight = rg.L / 4 * z**2

        def amplitudes(phi):
            return np.cumsum(h * np.sin(phi), -1)[:, :-1] @ project

    def linear_amplitudes(phi):
        return phi @ project if angles else np.cumsum(h * phi, -1)[:, :-1] @ project

    gibbs, fixman, harmonic = [], [], []  # per batch: (Σ w, Σ w a_n²); harmonic ⟨a_n²⟩
    for phi, phi_lin, w, wf in weighted_samples(N, S, seed, iso, batch, logdet):
        a2 = amplitudes(phi) ** 2
        gibbs.append((w.sum(), w @ a2))
        fixman.append((wf.sum(), wf @ a2))
        harmonic.append((linear_amplitudes(phi_lin) ** 2).mean(axis=0))
    mean = sum(b[1] for b in gibbs) / sum(b[0] for b in gibbs)
    total = np.sum(weight * mean)
    rows = []
    for first, last in (*BANDS, (1, None)):
        last = N if last is None else min(last, N)
        if first > last:
            continue
        band = slice(first - 1, last)
        ratios = np.array(
            [
                (
                    np.sum(weight[band] * ga[band]) / g0 / np.sum(weight[band] * hm[band]) - 1,
                    np.sum(weight[band] * fa[band]) / f0 / (np.sum(weight[band] * ga[band]) / g0)
                    - 1,
                )
                for (g0, ga), (f0, fa), hm in zip(gibbs, fixman, harmonic, strict=True)
            ]
        )
        share = np.sum(weight[band] * mean[band]) / total
        value, error = ratios.mean(axis=0), ratios.std(axis=0) / np.sqrt(len(ratios))
        rows.append((first, last, share, value[0], error[0], value[1], error[1]))
    return rows


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("elements", type=int, help="number of elements N")
    parser.add_argument("samples", type=int, help="number of harmonic samples")
    parser.add_argument(
        "iso", nargs="?", choices=["iso"], help="isotropic drag ζ_∥ = ζ_⊥ in the metric"
    )
    parser.add_argument("--bands", action="store_true", help="per band of sine modes")
    parser.add_argument("--angles", action="store_true", help="--bands of the angle modes")
    parser.add_argument("--tension", type=float, default=None, help="τ [pN] (default 1)")
    parser.add_argument(
        "--shear", action="store_true", help="--bands with the whole (Γ1, Γ2) Gram matrix"
    )
    parser.add_argument(
        "--frozen-rate",
        type=float,
        default=None,
        metavar="X",
        help="--bands with the bending modes of λΔt > X frozen too (needs --dt)",
    )
    parser.add_argument("--dt", type=float, default=None, help="Δt [s] of --frozen-rate")
    args = parser.parse_args()
    N, S, iso = args.elements, args.samples, args.iso is not None
    if args.tension is not None:
        rg.TAU = args.tension
    logdet, batch, model = logdetZ, 2000, "Fixman law"
    if args.shear:
        logdet, model = logdetZ_with_shear, "Fixman law with the shear rows"
    if args.frozen_rate is not None:
        if args.dt is None or args.dt <= 0:
            parser.error("--frozen-rate needs --dt > 0")
        logdet, frozen = frozen_modes_logdet(N, args.dt, args.frozen_rate, logdet)
        batch = 250  # the dense metric: (batch, 2N+2, N) arrays
        model = f"{model}, {frozen} modes of λΔt > {args.frozen_rate:g} frozen (Δt = {args.dt:g} s)"
    if args.bands or args.angles or args.shear or args.frozen_rate is not None:
        which = "angle modes (bending energy)" if args.angles else "sine modes of y"
        print(f"N={N} iso={iso} S={S} τ={rg.TAU} pN, per band of {which}:")
        print(f"| modes | share | exact Gibbs / harmonic − 1 | {model} / exact Gibbs − 1 |")
        rows = run_bands(N, S, iso=iso, batch=batch, angles=args.angles, logdet=logdet)
        for first, last, share, g, ge, f, fe in rows:
            print(f"| {first}–{last} | {share:.1%} | {g:+.2%} ± {ge:.2%} | {f:+.2%} ± {fe:.2%} |")
        return

    (g, ge), (p, pe), (u, ue) = run(N, S, iso=iso)
    print(
        f"N={N} iso={iso} S={S}: exact Gibbs/harmonic-1 = {g:+.3%} ± {ge:.3%}; "
        f"projected(Fixman) law/harmonic-1 = {p:+.3%} ± {pe:.3%}; "
        f"u1 projected/harm-1 = {u:+.2%} ± {ue:.2%}",
        flush=True,
    )


if __name__ == "__main__":
    main()
