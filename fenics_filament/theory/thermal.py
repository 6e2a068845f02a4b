"""Thermal reference: equipartition for the continuum filament and for a discrete FE chain.

Continuum (docs/conventions.md; paper Eq. u-n-thermal): each pinned sine mode has
``<u_n^2> = 2T / (L0 (kappa z_n^4 + tau z_n^2))`` (first term of Eq. u-n-thermal)
and ``Delta L_T = sum_n T / (2 (kappa z_n^2 + tau))``, summed in closed form by
``sum_{n>=1} 1/(n^2 + a^2) = (pi a coth(pi a) - 1)/(2 a^2)``.

Discrete chain: a linearised FE model with free-dof stiffness ``K`` (SPD),
drag ``C`` (SPD) and an observable quadratic form ``Delta L ~ (1/2) y^T G y``.
Its exact Gibbs mean is ``(1/2) T tr(G K^-1)``; implicit Euler with time step
``dt`` and thermal impulse covariance ``2 T dt C`` samples instead the
stationary covariance of ``y_{k+1} = A y_k + (C + dt K)^-1 xi_k``,
``A = (C + dt K)^-1 C``, which in the C-orthonormal modes ``K phi = lambda C phi``
is ``T / (lambda (1 + lambda dt / 2))`` per mode.
"""

from __future__ import annotations

import numpy as np
from scipy import integrate, linalg, sparse
from scipy.sparse import csgraph

from .sums import mode_wavenumber

__all__ = [
    "thermal_mode_variance",
    "thermal_excess_length",
    "thermal_excess_length_long",
    "tangent_angle_step_rms",
    "chain_gibbs_covariance",
    "chain_gibbs_mean_quadratic",
    "implicit_euler_mode_variances",
    "implicit_euler_stationary_covariance",
    "implicit_euler_lyapunov_covariance",
    "implicit_euler_mean_quadratic",
    "split_midpoint_lyapunov_covariance",
    "trace_inverse_product",
    "chain_gibbs_mean_quadratic_sparse",
    "implicit_euler_mean_quadratic_sparse",
]


def thermal_mode_variance(n, L0, kappa, tau, kT):
    """Equipartition ``<u_n^2> = 2T / (L0 (kappa z_n^4 + tau z_n^2))`` (Eq. u-n-thermal, first
    term), µm²."""
    z = mode_wavenumber(n, L0)
    return 2.0 * kT / (L0 * (kappa * z**4 + tau * z**2))


def thermal_excess_length(L0, kappa, tau, kT, n_max=None):
    """``Delta L_T = sum_n T / (2 (kappa z_n^2 + tau))`` for a free pinned filament, µm.

    ``n_max=None``: exact infinite sum,
    ``T (a L0 coth(a L0) - 1) / (4 tau)`` with ``a = sqrt(tau/kappa)``, which is
    ``T L0^2 / (12 kappa)`` at ``tau = 0``; needs ``kappa > 0`` (the string,
    ``kappa = 0``, diverges).  ``n_max``: finite sum over ``n = 1..n_max``.
    """
    if n_max is not None:
        z = mode_wavenumber(np.arange(1, n_max + 1), L0)
        return float(np.sum(kT / (2 * (kappa * z**2 + tau))))
    if kappa <= 0:
        raise ValueError("kappa: the infinite thermal sum needs kappa > 0 (string diverges)")
    if tau == 0:
        return kT * L0**2 / (12 * kappa)
    x = np.sqrt(tau / kappa) * L0
    if x < 1e-3:
        xc = x**2 / 3 - x**4 / 45 + 2 * x**6 / 945
    else:
        xc = x / np.tanh(x) - 1.0
    return float(kT * xc / (4 * tau))


def thermal_excess_length_long(L0, kappa, tau, kT):
    """Long filament ``Delta L_T = T L0 / (4 sqrt(kappa tau))`` (Eq. arclength-k=0, leading term).

    The paper's subleading ``-T/(2 tau)`` (``-1/2m``) comes from periodic
    paths; pinned ends give ``-T/(4 tau)`` (see `thermal_excess_length`).
    """
    return kT * L0 / (4 * np.sqrt(kappa * tau))


#: Modes `tangent_angle_step_rms` sums one by one; the tail of a longer sum is
#: its Euler–Maclaurin integral (a mesh of 10¹² elements is refused by the memory
#: guard, not by an array of one entry per mode).
EXACT_TANGENT_MODES = 100_000


def tangent_angle_step_rms(L0, kappa, tau, kT, zeta_perp, dt, n_max):
    r"""rms change of the tangent angle in one time step of the exact dynamics, rad.

    For the linearised pinned filament each sine mode is an Ornstein–Uhlenbeck
    process of rate `\lambda_n = (\kappa z_n^4 + \tau z_n^2)/\zeta_\perp`
    and variance `\langle u_n^2\rangle` (first term of Eq. u-n-thermal), so
    over a step `\langle (\Delta u_n)^2\rangle = 2\langle u_n^2\rangle
    (1 - e^{-\lambda_n\Delta t})`. With `\theta = u'` averaged over s,

    .. math:: \langle \Delta\theta^2\rangle = \sum_{n=1}^{n_{max}}
       \frac{2 k_BT\,(1 - e^{-\lambda_n \Delta t})}{L_0(\kappa z_n^2 + \tau)} .

    It is what any scheme exact at this Δt must resolve per step (implicit
    Euler damps the fast modes and turns less). Modes with
    `\kappa z_n^2 + \tau \le 0` (buckled under compression) have no
    thermal variance and are left out. ``n_max``: the modes the mesh carries
    (its element count). The first `EXACT_TANGENT_MODES` terms are summed
    exactly; beyond, the smooth ~1/n² tail Σ_{n=a+1}^{b} f(n) is
    ∫_{a+1}^{b} f dn + (f(a+1) + f(b))/2 (Euler–Maclaurin), in O(1) memory.
    """
    n_max = int(n_max)
    z = mode_wavenumber(np.arange(1, min(n_max, EXACT_TANGENT_MODES) + 1), L0)
    k = kappa * z**2 + tau
    stable = k > 0
    z, k = z[stable], k[stable]
    rate = z**2 * k / zeta_perp
    total = np.sum(2.0 * kT * -np.expm1(-rate * dt) / (L0 * k))
    if n_max > EXACT_TANGENT_MODES:
        total += _tangent_step_tail(L0, kappa, tau, kT, zeta_perp, dt, n_max)
    return float(np.sqrt(total))


def _tangent_step_tail(L0, kappa, tau, kT, zeta_perp, dt, n_max):
    """Σ of the terms of `tangent_angle_step_rms` for n = EXACT_TANGENT_MODES + 1 … n_max."""

    def term(n):
        z = np.pi * n / L0
        k = kappa * z**2 + tau
        if k <= 0:
            return 0.0
        return 2.0 * kT * -np.expm1(-(z**2) * k / zeta_perp * dt) / (L0 * k)

    a, b = EXACT_TANGENT_MODES + 1, n_max
    integral, _ = integrate.quad(
        lambda t: term(np.exp(t)) * np.exp(t), np.log(a), np.log(b), epsrel=1e-12, limit=200
    )
    return integral + 0.5 * (term(a) + term(b))


def chain_gibbs_covariance(K, kT):
    """Exact Gibbs covariance ``T K^-1`` of a linear chain with SPD stiffness ``K``."""
    return kT * linalg.cho_solve(linalg.cho_factor(K), np.eye(K.shape[0]))


def chain_gibbs_mean_quadratic(K, G, kT):
    """Exact Gaussian mean of ``(1/2) y^T G y``: ``(1/2) T tr(G K^-1)``."""
    X = linalg.cho_solve(linalg.cho_factor(K), np.asarray(G, dtype=float))
    return 0.5 * kT * float(np.trace(X))


def implicit_euler_mode_variances(K, C, kT, dt):
    """C-orthonormal modes of ``K phi = lambda C phi`` and their implicit-Euler variances.

    Returns ``(lambda, Phi, v)`` with ``Phi^T C Phi = I`` and
    ``v_i = T / (lambda_i (1 + lambda_i dt / 2))``; ``dt -> 0`` gives ``T/lambda_i``.
    """
    lam, Phi = linalg.eigh(K, C)
    v = kT / (lam * (1.0 + 0.5 * lam * dt))
    return lam, Phi, v


def implicit_euler_stationary_covariance(K, C, kT, dt):
    """Stationary covariance of implicit Euler ``(C + dt K) y' = C y + xi``,
    ``<xi xi^T> = 2 T dt C``.

    Solves ``S = A S A^T + 2 T dt (C + dt K)^-1 C (C + dt K)^-T``,
    ``A = (C + dt K)^-1 C``, through the generalized eigenproblem:
    ``S = Phi diag(T / (lambda (1 + lambda dt/2))) Phi^T``.
    """
    _, Phi, v = implicit_euler_mode_variances(K, C, kT, dt)
    return (Phi * v) @ Phi.T


def implicit_euler_lyapunov_covariance(K, C, kT, dt, K_noise=None):
    """The same covariance by a direct discrete Lyapunov solve (small systems; reference/check).

    ``K_noise``: thermal impulses of covariance ``2 T dt C + T dt^2 K_noise``
    (``implicit_euler_gibbs``, docs/dynamics.md Eq. (D14)) instead of ``2 T dt C``;
    with ``K_noise = K`` the stationary covariance is the Gibbs ``T K^-1`` at any dt.
    """
    M = C + dt * K
    A = linalg.solve(M, C)
    B = linalg.solve(M, np.eye(K.shape[0]))
    noise = 2 * kT * dt * C
    if K_noise is not None:
        noise = noise + kT * dt**2 * K_noise
    Q = B @ noise @ B.T
    S = linalg.solve_discrete_lyapunov(A, 0.5 * (Q + Q.T))
    return 0.5 * (S + S.T)


def implicit_euler_mean_quadratic(K, C, G, kT, dt):
    """Stationary implicit-Euler mean of ``(1/2) y^T G y``: ``(1/2) tr(G S)``.

    ``= (1/2) sum_i (phi_i^T G phi_i) T / (lambda_i (1 + lambda_i dt/2))``; the
    ``dt -> 0`` limit is `chain_gibbs_mean_quadratic`.
    """
    _, Phi, v = implicit_euler_mode_variances(K, C, kT, dt)
    Gm = np.einsum("ij,ik,kj->j", Phi, np.asarray(G, dtype=float), Phi)
    return 0.5 * float(np.sum(Gm * v))


def split_midpoint_lyapunov_covariance(K_end, K_mid, C, kT, dt):
    r"""Stationary covariance of the linearised split midpoint step (docs/dynamics.md Eq. (D12)).

    ``(C + dt K_end + dt/2 K_mid) y' = (C - dt/2 K_mid) y + xi``,
    ``<xi xi^T> = 2 T dt C``: the stiffness ``K_end`` (stiff section forces) is
    taken at the end of the step, ``K_mid`` (bending and the tension's
    geometric stiffness) at the midpoint. With ``K_end = 0`` this is the
    θ = ½ scheme, whose stationary covariance is the Gibbs ``T K^-1`` at any
    ``dt``; ``K_mid = 0`` is implicit Euler. By a direct discrete Lyapunov
    solve (dense: small chains, tests and docs).
    """
    M = C + dt * K_end + 0.5 * dt * K_mid
    A = linalg.solve(M, C - 0.5 * dt * K_mid)
    B = linalg.inv(M)
    Q = 2 * kT * dt * B @ C @ B.T
    S = linalg.solve_discrete_lyapunov(A, 0.5 * (Q + Q.T))
    return 0.5 * (S + S.T)


# ---------------------------------------------------------------- sparse chains
#
# The same means for chains too large for dense matrices: K, C and G are sparse
# and banded (one filament, nodal drag), so both means reduce to tr(A⁻¹ G) with a
# banded SPD A, by a banded Cholesky factor (reverse Cuthill–McKee ordering) and
# solves for blocks of G's columns: O(n b) memory, O(n² b) time.


#: Largest chain (unknowns of one filament) for which the run layer computes the sparse
#: references: their O(n² b) time is 0.17 s at 1 203 unknowns, 14 s at 12 003.
MAX_CHAIN_DOFS = 15_000


def _banded_cholesky(A):
    """Upper banded Cholesky factor of the sparse SPD ``A`` in RCM order: (factor, order).

    Raises `numpy.linalg.LinAlgError` when ``A`` is not positive definite.
    """
    A = sparse.csr_matrix(A)
    order = csgraph.reverse_cuthill_mckee(A, symmetric_mode=True)
    Ap = A[order][:, order].tocoo()
    upper = Ap.row <= Ap.col
    rows, cols, vals = Ap.row[upper], Ap.col[upper], Ap.data[upper]
    band = int(np.max(cols - rows)) if cols.size else 0
    ab = np.zeros((band + 1, A.shape[0]))
    ab[band + rows - cols, cols] = vals
    return linalg.cholesky_banded(ab, lower=False), order


def trace_inverse_product(A, G, block: int = 512) -> float:
    """``tr(A⁻¹ G)`` for a sparse SPD ``A`` and a sparse ``G`` of the same size."""
    factor, order = _banded_cholesky(A)
    Gp = sparse.csc_matrix(G)[order][:, order]
    n = A.shape[0]
    total = 0.0
    for j0 in range(0, n, block):
        j1 = min(n, j0 + block)
        X = linalg.cho_solve_banded((factor, False), Gp[:, j0:j1].toarray())
        total += float(np.trace(X[j0:j1, :]))
    return total


def chain_gibbs_mean_quadratic_sparse(K, G, kT) -> float:
    """`chain_gibbs_mean_quadratic` for sparse ``K``, ``G``: ``(1/2) T tr(G K^-1)``."""
    return 0.5 * kT * trace_inverse_product(K, G)


def implicit_euler_mean_quadratic_sparse(K, C, G, kT, dt, block: int = 512) -> float:
    """`implicit_euler_mean_quadratic` for sparse (banded) ``K``, ``C``, ``G``.

    In the C-orthonormal modes the implicit-Euler covariance is
    ``Phi diag(T/(lambda(1 + lambda dt/2))) Phi^T = T (K + (dt/2) K C^-1 K)^-1
    = T (C + (dt/2) K)^-1 C K^-1``; the last form needs no ``C^-1`` (whose
    rotational entries, 1/ζ_r, would make the first one ill-conditioned), only
    two banded Cholesky factors: ``tr(G S) = T Σ_j [G M^-1 C K^-1]_jj`` with
    ``M = C + (dt/2) K``, by solves for blocks of unit vectors.
    """
    K = sparse.csr_matrix(K)
    C = sparse.csr_matrix(C)
    M = C + 0.5 * dt * K
    fk, ok = _banded_cholesky(K)
    fm, om = _banded_cholesky(0.5 * (M + M.T))
    n = K.shape[0]
    inverse_k, inverse_m = np.argsort(ok), np.argsort(om)
    G = sparse.csr_matrix(G)
    total = 0.0
    for j0 in range(0, n, block):
        j1 = min(n, j0 + block)
        E = np.zeros((n, j1 - j0))
        E[np.arange(j0, j1), np.arange(j1 - j0)] = 1.0
        Y = linalg.cho_solve_banded((fk, False), E[ok])[inverse_k]  # K^-1 E
        Z = C @ Y
        U = linalg.cho_solve_banded((fm, False), Z[om])[inverse_m]  # M^-1 C K^-1 E
        total += float(np.sum((G[j0:j1] @ U)[np.arange(j1 - j0), np.arange(j1 - j0)]))
    return 0.5 * kT * total
