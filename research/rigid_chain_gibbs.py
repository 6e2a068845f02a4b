"""Exact Gibbs ⟨ΔL⟩ of the rigid-element discrete chain, by importance sampling.

Standalone numpy; checks that the chain-Gibbs reference (harmonic, linearised) the
Brownian runs are compared with is right for the nonlinear beam.

**Model.** The shear- and axial-stiff limit of the FE filament, pinned at s = 0 and on a
roller at s = L: nodal angles θ_0 … θ_N, element angles φ_e = (θ_e + θ_{e+1})/2, h = L/N,

    U = Σ_e EI (θ_{e+1} − θ_e)² / (2h) + τ Σ_e h (1 − cos φ_e),
    constraint y(L) = Σ_e h sin φ_e = 0,   ΔL = Σ_e h (1 − cos φ_e),

with the flat measure dθ on the constraint surface, which is exactly the marginal of the
stiff-spring FE model (integrating out Γ1, Γ2 at fixed θ is a rotation, Jacobian 1).

**Method.** Draw θ_0 … θ_{N-1} from the harmonic law (U quadratised, constraint
linearised, θ_N from the linear completion), solve the exact constraint for θ_N
(arcsin) and reweight by exp(−(U − U_harm)/kT) / cos φ_{N-1} (coarea factor of the exact
constraint). Self-normalised importance sampling, ESS/S ≈ 1.

With ``metric`` it also weights the same samples by the 'projected' law exp(−U/kT) dσ_C:
the surface measure √det(Jᵀ C J) of the drag metric C on the inextensible manifold, the
stationary law of a C-projected Brownian scheme whose axial/shear modes are frozen (the
Fixman bias; research/fixman_bias.py computes the same with the O(N) √det Z form).

**Parameters** (the paper's filament, the defaults of fenics_filament/scene.py):
EI = 0.0559 pN µm², τ = 1 pN, kT = 4.0453e-3 pN µm (293 K), L = 20 µm;
drag ζ_∥ = 2πη, ζ_⊥ = 4πη [pN s/µm²], ζ_r = 4πη r² = 7.6e-8 pN s (η = 1e-3 pN s/µm²,
r² = A/π, A = 1.9e-5 µm²). ΔL is the thermal part (the static state is straight).

**Run.** ``OPENBLAS_NUM_THREADS=1 .venv/bin/python research/rigid_chain_gibbs.py 50 400000
[metric]`` (elements, samples; samples are drawn in whole batches of min(4000, S/50)). It
prints the harmonic ⟨ΔL_T⟩ (sample mean), the exact Gibbs ⟨ΔL_T⟩ and exact/harmonic − 1
(prototype: +0.068 % ± 0.002 % at 50 elements), the ESS, ⟨u_1²⟩ (sine mode 1) against
harmonic, and with ``metric`` the same for the projected law (+2.11 % at 50 elements).

Context: docs/dynamics.md, "Where it is not exact" (the few-% deviation of
implicit_euler_gibbs on the nonlinear beam); the measurements:
docs/notes/2026-12-frozen-constraint-study.md.
"""

import argparse

import numpy as np

# the paper's filament: EI [pN µm²], τ [pN], kT [pN µm] at 293 K, L [µm]
EI, TAU, KT, L = 0.0559, 1.0, 0.00404530157, 20.0
# drag per unit length: ζ_∥ = 2πη, ζ_⊥ = 4πη [pN s/µm²], ζ_r = 4πη r² [pN s], η = 1e-3
ZPAR, ZPERP, ZROT = 0.006283185307179587, 0.012566370614359173, 7.6e-08


def setup(N):
    """The chain's matrices for N elements.

    Returns h, P (element average θ → φ, N×(N+1)), D (difference θ_{e+1} − θ_e),
    H (Hessian of the harmonic U in θ), A (linear completion x = θ_0..θ_{N-1} → θ) and
    Q = Aᵀ H A / kT (precision of the harmonic law of x).
    """
    h = L / N
    e = np.arange(N)
    P = np.zeros((N, N + 1))
    P[e, e] = 0.5
    P[e, e + 1] = 0.5
    D = np.zeros((N, N + 1))
    D[e, e] = -1
    D[e, e + 1] = 1
    H = EI / h * D.T @ D + TAU * h * P.T @ P
    # linear completion θ_N = 2 φ_{N-1} - θ_{N-1}, φ_{N-1} = -Σ_{e<N-1} φ_e
    A = np.zeros((N + 1, N))
    A[:N] = np.eye(N)
    A[N] = -2 * P[: N - 1, :N].sum(axis=0)
    A[N, N - 1] -= 1
    Q = A.T @ H @ A / KT
    return h, P, D, H, A, Q


def energy(theta, h, D, P):
    """(U, φ) of nodal angles theta (batch, N+1)."""
    phi = theta @ P.T
    bending = EI / (2 * h) * ((theta @ D.T) ** 2).sum(-1)
    return bending + TAU * h * (1 - np.cos(phi)).sum(-1), phi


def complete(x, h):
    """θ_N from the exact constraint Σ sin φ_e = 0.

    Returns θ (batch, N+1), φ_{N-1} and whether the constraint is solvable (|sin| < 1).
    """
    th = np.concatenate([x, np.zeros((x.shape[0], 1))], axis=1)
    phi_inner = 0.5 * (th[:, :-2] + th[:, 1:-1])
    s = -np.sin(phi_inner).sum(-1)
    ok = np.abs(s) < 1
    last = np.arcsin(np.clip(s, -1, 1))
    th[:, -1] = 2 * last - x[:, -1]
    return th, last, ok


def metric_matrix(theta, h, P, N, zpar=ZPAR, zperp=ZPERP):
    """(g, T): the drag metric Jᵀ C J on the manifold in coordinates x = θ_0..θ_{N-1}, and
    T = ∂θ/∂x (θ_N from the constraint's tangent), per sample of theta (batch, N+1).

    J maps δx to the nodal (δu_x, δu_y, δθ) of the inextensible chain, C is the nodal
    drag (trapezoidal weights w_i, ζ_∥ along and ζ_⊥ across the node's tangent
    (cos θ_i, sin θ_i), ζ_r on θ).
    """
    B = theta.shape[0]
    phi = theta @ P.T
    c = np.cos(phi)
    dg = np.zeros((B, N + 1))  # ∂g/∂θ_j / h
    dg[:, :-1] += 0.5 * c
    dg[:, 1:] += 0.5 * c
    T = np.zeros((B, N + 1, N))  # ∂θ/∂x on the constraint surface
    T[:, :N, :] = np.eye(N)
    T[:, N, :] = -dg[:, :N] / dg[:, N : N + 1]
    dphi = np.einsum("ej,bjk->bek", P, T)  # (B, N, N)
    t2 = np.stack([-np.sin(phi), np.cos(phi)], -1)  # (B, N, 2)
    contrib = h * t2[:, :, :, None] * dphi[:, :, None, :]  # (B, e, c, k)
    # nodal displacements: node 0 pinned, u_i = Σ_{e<i} h (cos φ_e, sin φ_e)
    Ju = np.concatenate([np.zeros((B, 1, 2, N)), np.cumsum(contrib, axis=1)], axis=1)
    w = np.full(N + 1, h)
    w[0] = w[-1] = h / 2
    tn = np.stack([np.cos(theta), np.sin(theta)], -1)  # (B, i, 2)
    along = np.einsum("bic,bick->bik", tn, Ju)  # t·J
    tJ = tn[..., None] * along[:, :, None, :]
    Z = np.sqrt(w)[None, :, None, None] * (np.sqrt(zpar) * tJ + np.sqrt(zperp) * (Ju - tJ))
    Z = Z.reshape(B, -1, N)
    g = np.matmul(Z.transpose(0, 2, 1), Z) + ZROT * np.einsum("i,bij,bik->bjk", w, T, T)
    return g, T


def logmetric(theta, h, P, N):
    """log √det(Jᵀ C J) on the manifold, coordinates x = θ_0..θ_{N-1} (`metric_matrix`)."""
    return 0.5 * np.linalg.slogdet(metric_matrix(theta, h, P, N)[0])[1]


def run(N, samples, seed, metric=False, batch=4000):
    """Sample the harmonic law; return per-sample weights and observables.

    Keys: w (exact Gibbs IS weight), dl / dl_h (ΔL exact / harmonic), u1 / u1_h (⟨u_1²⟩
    projection, exact / harmonic), and with metric wm (projected-law weight).
    """
    h, P, D, H, A, Q = setup(N)
    rng = np.random.default_rng(seed)
    Lc = np.linalg.cholesky(np.linalg.inv(Q))
    out = {"w": [], "dl": [], "dl_h": [], "u1": [], "u1_h": [], "wm": []}
    if metric:
        m0 = logmetric(np.zeros((1, N + 1)), h, P, N)[0]
    sgrid = np.arange(1, N) * h
    mode = 2.0 / N * np.sin(np.pi * sgrid / L)  # projection of y on sine mode 1
    for _ in range(samples // batch):
        x = rng.standard_normal((batch, N)) @ Lc.T
        th_lin = x @ A.T
        phi_lin = th_lin @ P.T
        Uh = EI / (2 * h) * ((th_lin @ D.T) ** 2).sum(-1) + TAU * h * 0.5 * (phi_lin**2).sum(-1)
        th, last, ok = complete(x, h)
        U, phi = energy(th, h, D, P)
        logw = -(U - Uh) / KT - np.log(np.cos(last))
        logw[~ok] = -np.inf
        out["w"].append(np.exp(logw))
        out["dl"].append(h * (1 - np.cos(phi)).sum(-1))
        out["dl_h"].append(0.5 * h * (phi_lin**2).sum(-1))
        out["u1"].append((np.cumsum(h * np.sin(phi), -1)[:, :-1] @ mode) ** 2)
        out["u1_h"].append((np.cumsum(h * phi_lin, -1)[:, :-1] @ mode) ** 2)
        if metric:
            lm = logmetric(th, h, P, N)
            out["wm"].append(np.exp(-(U - Uh) / KT + lm - m0))
    return {k: np.concatenate(v) for k, v in out.items() if v}


def ratio(w, f, nb=50):
    """Self-normalised IS mean of f and its error (batch means)."""
    m = np.sum(w * f) / np.sum(w)
    W = w.reshape(nb, -1)
    F = f.reshape(nb, -1)
    ms = (W * F).sum(1) / W.sum(1)
    return m, ms.std(ddof=1) / np.sqrt(nb)


def harmonic_exact(N):
    """Harmonic ⟨ΔL_T⟩ = (h/2) tr(PA Q⁻¹ (PA)ᵀ), without sampling."""
    h, P, D, H, A, Q = setup(N)
    S = np.linalg.inv(Q)
    PA = P @ A
    return 0.5 * h * np.trace(PA @ S @ PA.T)


def ess(w, S):
    """Effective sample size of the weights w, per sample."""
    return w.sum() ** 2 / (w**2).sum() / S


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("elements", type=int, help="number of elements N")
    parser.add_argument("samples", type=int, help="number of harmonic samples")
    parser.add_argument(
        "metric",
        nargs="?",
        choices=["metric"],
        help="also weight by the projected (C-metric surface) law",
    )
    args = parser.parse_args()
    N, S, metric = args.elements, args.samples, args.metric is not None

    r = run(N, S, 1, metric, batch=min(4000, S // 50))
    harm = r["dl_h"].mean()
    print(f"N={N} samples={S} harmonic <ΔL_T> = {harm:.6f} ± {r['dl_h'].std() / np.sqrt(S):.1e}")
    # exact / harmonic, with correlated-sample error (paired)
    m, e = ratio(r["w"], r["dl"])
    d = r["w"] / r["w"].mean() * r["dl"] - r["dl_h"]  # paired difference
    print(
        f"  exact Gibbs <ΔL_T> = {m:.6f} ± {e:.1e}; exact/harmonic - 1 = {m / harm - 1:+.4%} "
        f"(paired SE {d.std() / np.sqrt(S) / harm:.2%}); ESS/S = {ess(r['w'], S):.3f}"
    )
    if metric:
        m2, e2 = ratio(r["wm"], r["dl"])
        print(
            f"  projected (C-metric) law <ΔL_T> = {m2:.6f} ± {e2:.1e}; "
            f"/harmonic - 1 = {m2 / harm - 1:+.4%} (SE {e2 / harm:.2%}), "
            f"ESS/S = {ess(r['wm'], S):.3f}"
        )
        u, ue = ratio(r["wm"], r["u1"])
        uh = r["u1_h"].mean()
        print(f"  projected law <u_1^2>/harmonic = {u / uh:.4f} ± {ue / uh:.4f}")
    u, ue = ratio(r["w"], r["u1"])
    uh = r["u1_h"].mean()
    print(f"  exact Gibbs <u_1^2>/harmonic = {u / uh:.4f} ± {ue / uh:.4f}")


if __name__ == "__main__":
    main()
