"""Thermal reference: continuum equipartition and the discrete FE chain."""

import numpy as np
import pytest
from scipy import linalg

from fenics_filament.theory import (
    chain_gibbs_covariance,
    chain_gibbs_mean_quadratic,
    implicit_euler_lyapunov_covariance,
    implicit_euler_mean_quadratic,
    implicit_euler_stationary_covariance,
    mode_wavenumber,
    thermal_excess_length,
    thermal_excess_length_long,
    thermal_mode_variance,
)
from fenics_filament.units import thermal_energy

KT = thermal_energy(293.0)


@pytest.mark.parametrize("kappa,tau", [(0.0559, 0.0), (0.0559, 1e-6), (0.0559, 0.01), (1.0, 50.0)])
def test_closed_form_vs_sum(kappa, tau):
    L = 5.0
    exact = thermal_excess_length(L, kappa, tau, KT)
    brute = thermal_excess_length(L, kappa, tau, KT, n_max=400_000)
    n = 400_000
    tail = KT * L**2 / (2 * kappa * np.pi**2 * n)  # sum_{m>n} 1/m^2 < 1/n
    assert brute <= exact <= brute + tail


def test_thermal_limits():
    kappa, tau = 0.0559, 1.0
    # long filament
    for L, tol in [(100.0, 0.02), (10_000.0, 2e-4)]:
        r = thermal_excess_length(L, kappa, tau, KT) / thermal_excess_length_long(L, kappa, tau, KT)
        assert abs(r - 1) < tol
    # tau -> 0 is the T L^2 /(12 kappa) result
    assert thermal_excess_length(5.0, kappa, 1e-12, KT) == pytest.approx(
        KT * 25 / (12 * kappa), rel=1e-9
    )
    with pytest.raises(ValueError):
        thermal_excess_length(5.0, 0.0, 1.0, KT)


def test_mode_variance_sums_to_length():
    L, kappa, tau = 5.0, 0.0559, 0.3
    n = np.arange(1, 50001)
    z = mode_wavenumber(n, L)
    s = np.sum(0.25 * L * z**2 * thermal_mode_variance(n, L, kappa, tau, KT))
    assert s == pytest.approx(thermal_excess_length(L, kappa, tau, KT, n_max=50000), rel=1e-12)


def random_spd(rng, n, cond=50.0):
    q, _ = np.linalg.qr(rng.normal(size=(n, n)))
    return (q * np.geomspace(1, cond, n)) @ q.T


def test_implicit_euler_covariance_vs_lyapunov():
    rng = np.random.default_rng(7)
    n = 6
    K = random_spd(rng, n, 200.0)
    C = random_spd(rng, n, 5.0)
    for dt in (1e-3, 0.1, 3.0):
        S = implicit_euler_stationary_covariance(K, C, KT, dt)
        S_ref = implicit_euler_lyapunov_covariance(K, C, KT, dt)
        assert np.allclose(S, S_ref, rtol=1e-9, atol=1e-12 * np.abs(S_ref).max())
        # fixed point of the recursion as stated
        M = C + dt * K
        A = linalg.solve(M, C)
        B = linalg.inv(M)
        assert np.allclose(S, A @ S @ A.T + 2 * KT * dt * B @ C @ B.T, atol=1e-12 * np.abs(S).max())
    # dt -> 0 gives the Gibbs covariance, and large dt under-samples
    S0 = implicit_euler_stationary_covariance(K, C, KT, 1e-9)
    assert np.allclose(S0, chain_gibbs_covariance(K, KT), rtol=1e-6)
    G = random_spd(rng, n)
    assert implicit_euler_mean_quadratic(K, C, G, KT, 1.0) < chain_gibbs_mean_quadratic(K, G, KT)
    S1 = implicit_euler_stationary_covariance(K, C, KT, 1.0)
    assert implicit_euler_mean_quadratic(K, C, G, KT, 1.0) == pytest.approx(
        0.5 * np.trace(G @ S1), rel=1e-10
    )


def hermite_beam(L, n_el, kappa, tau):
    """Cubic Hermite Euler-Bernoulli beam, pinned ends: stiffness K, geometric G (free dofs)."""
    h = L / n_el
    kb = (
        kappa
        / h**3
        * np.array(
            [
                [12, 6 * h, -12, 6 * h],
                [6 * h, 4 * h**2, -6 * h, 2 * h**2],
                [-12, -6 * h, 12, -6 * h],
                [6 * h, 2 * h**2, -6 * h, 4 * h**2],
            ]
        )
    )
    kg = (
        1
        / (30 * h)
        * np.array(
            [
                [36, 3 * h, -36, 3 * h],
                [3 * h, 4 * h**2, -3 * h, -(h**2)],
                [-36, -3 * h, 36, -3 * h],
                [3 * h, -(h**2), -3 * h, 4 * h**2],
            ]
        )
    )
    N = 2 * (n_el + 1)
    Kb = np.zeros((N, N))
    Kg = np.zeros((N, N))
    for e in range(n_el):
        idx = slice(2 * e, 2 * e + 4)
        Kb[idx, idx] += kb
        Kg[idx, idx] += kg
    free = [i for i in range(N) if i not in (0, N - 2)]  # w(0) = w(L) = 0, rotations free
    Kb, Kg = Kb[np.ix_(free, free)], Kg[np.ix_(free, free)]
    return Kb + tau * Kg, Kg


def test_fe_chain_converges_to_continuum():
    """(1/2) T tr(G K^-1) of a Hermite beam -> sum_n T / (2 (kappa z^2 + tau)), like 1/N."""
    L, kappa, tau = 5.0, 0.0559, 0.05
    cont = thermal_excess_length(L, kappa, tau, KT)
    errs = []
    for n_el in (4, 8, 16, 32):
        K, G = hermite_beam(L, n_el, kappa, tau)
        errs.append(abs(chain_gibbs_mean_quadratic(K, G, KT) / cont - 1))
    # a chain of N elements misses the modes n >~ N, each worth ~1/n^2: error ~ 1/N
    assert errs[-1] < 0.03
    ratios = np.array(errs[1:]) / np.array(errs[:-1])
    assert np.allclose(ratios, 0.5, atol=0.03)


def test_sparse_means_equal_the_dense_ones():
    """Banded-Cholesky traces (large chains) against the dense eigen-decomposition."""
    from scipy import sparse

    from fenics_filament.theory import thermal

    rng = np.random.default_rng(4)
    n = 60
    # A banded SPD stiffness (a chain with next-nearest couplings), a block-diagonal drag
    # and a banded observable, in a scrambled numbering (the RCM reordering must undo it).
    main = 4.0 + rng.random(n)
    K = sparse.diags([main, -np.ones(n - 1), -0.3 * np.ones(n - 2)], [0, 1, 2])
    K = (K + K.T) / 2 + sparse.identity(n) * 2.0
    blocks = [np.array([[2.0, 0.3], [0.3, 1.0]]) * (1 + rng.random()) for _ in range(n // 2)]
    C = sparse.csr_matrix(linalg.block_diag(*blocks))
    G = sparse.diags([rng.random(n), 0.1 * np.ones(n - 1)], [0, 1])
    G = (G + G.T) / 2
    p = rng.permutation(n)
    K, C, G = (M.tocsr()[p][:, p] for M in (K, C, G))
    kT, dt = 4e-3, 0.3
    Kd, Cd, Gd = K.toarray(), C.toarray(), G.toarray()
    assert thermal.chain_gibbs_mean_quadratic_sparse(K, G, kT) == pytest.approx(
        thermal.chain_gibbs_mean_quadratic(Kd, Gd, kT), rel=1e-10
    )
    assert thermal.implicit_euler_mean_quadratic_sparse(K, C, G, kT, dt) == pytest.approx(
        thermal.implicit_euler_mean_quadratic(Kd, Cd, Gd, kT, dt), rel=1e-10
    )
    with pytest.raises(np.linalg.LinAlgError):
        thermal.trace_inverse_product(K - 10 * sparse.identity(n), G)


def test_tangent_step_limits():
    """rms tangent turn per step: for Δt → ∞ each mode decorrelates, ⟨Δθ²⟩ = 2⟨θ²⟩ =
    4 ΔL_T/L0 (ΔL = ½∫θ²); for Δt → 0 it is the free diffusion Σ 2kT z_n² Δt/(L0 ζ⊥);
    buckled modes (κz² + τ ≤ 0) are left out."""
    from fenics_filament.theory.thermal import tangent_angle_step_rms

    L0, kappa, tau, kT, zeta, n = 5.0, 0.0559, 1.0, 0.004045, 0.0126, 50
    far = tangent_angle_step_rms(L0, kappa, tau, kT, zeta, 1e12, n)
    assert far**2 == pytest.approx(4 * thermal_excess_length(L0, kappa, tau, kT, n_max=n) / L0)
    dt = 1e-14
    z = np.pi * np.arange(1, n + 1) / L0
    small = np.sum(2 * kT * z**2 * dt / (L0 * zeta))
    assert tangent_angle_step_rms(L0, kappa, tau, kT, zeta, dt, n) ** 2 == pytest.approx(small)
    euler = kappa * (np.pi / L0) ** 2
    buckled = tangent_angle_step_rms(L0, kappa, -2 * euler, kT, zeta, 1e12, n)
    k = kappa * z[1:] ** 2 - 2 * euler  # n = 1 is buckled, n ≥ 2 stable
    assert buckled**2 == pytest.approx(np.sum(2 * kT / (L0 * k)))


@pytest.mark.parametrize("dt", [1e-2, 1e-16])
def test_tangent_step_tail_beyond_the_exact_modes(dt):
    """Past EXACT_TANGENT_MODES the sum's tail is an integral: the same value as the
    term-by-term sum (to 1e-10; leaving the tail out would be off by > 1e-7 here), and
    10¹² modes cost no memory (the memory guard, not this sum, refuses such a mesh)."""
    from fenics_filament.theory.thermal import EXACT_TANGENT_MODES, tangent_angle_step_rms

    L0, kappa, tau, kT, zeta = 20.0, 0.0559, 1.0, 0.004045, 0.0126
    n = 4 * EXACT_TANGENT_MODES
    z = np.pi * np.arange(1, n + 1) / L0
    k = kappa * z**2 + tau
    terms = 2 * kT * -np.expm1(-(z**2) * k / zeta * dt) / (L0 * k)
    exact = np.sqrt(np.sum(terms))
    assert tangent_angle_step_rms(L0, kappa, tau, kT, zeta, dt, n) == pytest.approx(
        exact, rel=1e-10
    )
    truncated = np.sqrt(np.sum(terms[:EXACT_TANGENT_MODES]))
    assert abs(truncated / exact - 1) > 1e-7  # the tail matters at this tolerance
    huge = tangent_angle_step_rms(L0, kappa, tau, kT, zeta, dt, 10**12)
    assert np.isfinite(huge) and huge > exact  # more modes turn the tangent more
