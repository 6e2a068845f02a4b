"""Sampled spectra against the exact ensemble sums of fenics_filament.theory.ensemble.

Tolerances: |sample mean - exact| < 4 standard errors of the sample mean (fixed seeds).
Settles the box-edge versus bulk factor 1/2 (docs/conventions.md): the force variance
on a bulk line of the sine box, and
along any line of the stationary (periodic) field, is half the box-edge value that
Eq. force-variance gives.
"""

import numpy as np
import pytest

from fenics_filament.potentials import KINDS, PotentialParameters, sample_field
from fenics_filament.potentials.spectra import periodic_amplitude_variance, sine_amplitude_variance
from fenics_filament.theory import ensemble

L0 = 5.0
XI = 1.0
N_MODES = 4
SAMPLES = 1500


def make(kind, boundary="sine", box=(L0, 12.0), modes=(16, 48), origin=(0.0, 0.0), seed=3):
    return PotentialParameters(
        kind=kind,
        amplitude=0.5,
        correlation_length=XI,
        box=list(box),
        modes=list(modes),
        seed=seed,
        boundary=boundary,
        origin=list(origin),
    )


def gauss_line(line_y, x_start=0.0, count=160):
    nodes, weights = np.polynomial.legendre.leggauss(count)
    s = 0.5 * L0 * (nodes + 1)
    return s, 0.5 * L0 * weights, np.stack([x_start + s, np.full(count, line_y)], 1)


def sampled_force_modes(params, line_ys, samples=SAMPLES, x_start=0.0):
    """f_n by Gauss quadrature of -∂_y V from the field's own evaluation, per sample."""
    lines = [gauss_line(y, x_start) for y in line_ys]
    z = ensemble.filament_wavenumbers(L0, N_MODES)
    out = np.empty((len(line_ys), samples, N_MODES))
    for r in range(samples):
        field = sample_field(params, r)
        for i, (s, w, pts) in enumerate(lines):
            force = -field.gradient(pts)[:, 1]
            out[i, r] = (2 / L0) * (force * w) @ np.sin(np.outer(s, z))
    return out


def assert_mean_matches(samples, exact, k=4.0):
    """Each column's mean within k standard errors of exact."""
    mean = samples.mean(axis=0)
    se = samples.std(axis=0, ddof=1) / np.sqrt(samples.shape[0])
    assert np.all(np.abs(mean - exact) <= k * se), (mean, exact, se)


# ---------------------------------------------------------------- normalisation
def weight_functional(field, kind, count=64):
    """(1/V0²) ∫_box [(∇V)² + ξ⁻² V²] or [ξ² (∇²V)² + (∇V)²] by Gauss quadrature."""
    p = field.params
    nodes, weights = np.polynomial.legendre.leggauss(count)
    x = p.origin[0] + 0.5 * p.box[0] * (nodes + 1)
    y = p.origin[1] + 0.5 * p.box[1] * (nodes + 1)
    w = np.outer(weights, weights).ravel() * p.box[0] * p.box[1] / 4
    xx, yy = np.meshgrid(x, y, indexing="ij")
    value, grad, hess = field.evaluate(np.stack([xx.ravel(), yy.ravel()], 1))
    g2 = np.sum(grad**2, 1)
    if kind == "energy_controlled":  # Eq. potential-distribution-1
        density = g2 + value**2 / XI**2
    else:  # Eq. Force-Distribution
        density = XI**2 * (hess[:, 0, 0] + hess[:, 1, 1]) ** 2 + g2
    return np.sum(w * density) / p.amplitude**2


@pytest.mark.parametrize("boundary", ["sine", "periodic"])
@pytest.mark.parametrize("kind", ["energy_controlled", "force_controlled"])
def test_amplitude_variances_reproduce_the_continuum_weight(kind, boundary):
    """(1/2V0²)∫ of the weight equals Σ A²/(2[A²]) for a sample: the normalisation."""
    params = make(kind, boundary, box=(5.0, 7.0), modes=(10, 14))
    field = sample_field(params, 4)
    if boundary == "sine":
        quadratic = np.sum(field.amplitudes**2 / sine_amplitude_variance(params))
    else:
        var = periodic_amplitude_variance(params)
        keep = var > 0
        quadratic = np.sum(np.abs(field.amplitudes[keep]) ** 2 / var[keep])
    assert weight_functional(field, kind) == pytest.approx(quadratic, rel=1e-10)


def test_exponential_weight_is_eq_exponential_suppression():
    """[V_k²] = 4V0²ξ² exp(-ξ²k²)/(LxLy): the width of Eq. Exponential-suppression."""
    params = make("exponential")
    lx, ly = params.box
    kx = np.pi * np.arange(1, 17) / lx
    ky = np.pi * np.arange(1, 49) / ly
    k2 = kx[:, None] ** 2 + ky[None, :] ** 2
    a = lx * ly / XI**2 * np.exp(XI**2 * k2) / (8 * params.amplitude**2)  # P ∝ exp(-a V²)
    np.testing.assert_allclose(sine_amplitude_variance(params), 1 / (2 * a), rtol=1e-14)


def test_exponential_stationary_variance_continuum():
    """Periodic box large against ξ: [V²] → V0²/(4π) (∫d²k/(2π)² V0²ξ² exp(-ξ²k²))."""
    params = make("exponential", "periodic", box=(40.0, 40.0), modes=(40, 40))
    exact = ensemble.potential_variance(params, [[1.0, 2.0]])[0]
    assert exact == pytest.approx(params.amplitude**2 / (4 * np.pi), rel=1e-6)
    bulk = ensemble.potential_variance(
        make("exponential", "sine", (40.0, 40.0), (80, 80)), [[20, 20]]
    )
    assert bulk[0] == pytest.approx(exact, rel=1e-3)


# ---------------------------------------------------------------- sampled pointwise spectra
@pytest.mark.parametrize("boundary", ["sine", "periodic"])
@pytest.mark.parametrize("kind", KINDS)
def test_pointwise_variance_of_v_and_gradient(kind, boundary):
    params = make(kind, boundary)
    pts = np.array([[1.3, 0.0], [2.5, 0.9], [3.1, 6.0], [0.7, 11.2]])
    values = np.empty((SAMPLES, len(pts)))
    grads = np.empty((SAMPLES, len(pts), 2))
    for r in range(SAMPLES):
        field = sample_field(params, r)
        values[r], grads[r] = field.value(pts), field.gradient(pts)
    exact_v = ensemble.potential_variance(params, pts)
    exact_g = ensemble.gradient_variance(params, pts)
    if boundary == "sine":
        assert exact_v[0] == 0.0 and np.all(values[:, 0] == 0.0)  # V = 0 on the edge
        keep = slice(1, None)
    else:
        keep = slice(None)
        assert np.ptp(exact_v) == 0.0  # stationary
    assert_mean_matches(values[:, keep] ** 2, exact_v[keep])
    assert_mean_matches(grads[:, :, 0] ** 2, exact_g[:, 0])
    assert_mean_matches(grads[:, :, 1] ** 2, exact_g[:, 1])


# ---------------------------------------------------------------- force modes f_n
@pytest.mark.parametrize("kind", KINDS)
def test_force_modes_edge_and_bulk_of_the_sine_box(kind):
    """[f_n²] on the edge y = 0 and on the mid line; bulk / edge = 1/2."""
    params = make(kind)
    edge, bulk = sampled_force_modes(params, [0.0, 6.0])
    exact_edge = ensemble.force_mode_variance(params, L0, N_MODES, line_y=0.0)
    exact_bulk = ensemble.force_mode_variance(params, L0, N_MODES, line_y=6.0)
    assert_mean_matches(edge**2, exact_edge)
    assert_mean_matches(bulk**2, exact_bulk)
    np.testing.assert_allclose(exact_bulk / exact_edge, 0.5, rtol=0.02)
    # the sampled ratio, with its standard error (edge and bulk nearly independent)
    m_e, m_b = (edge**2).mean(0), (bulk**2).mean(0)
    se_e = (edge**2).std(0, ddof=1) / np.sqrt(SAMPLES)
    se_b = (bulk**2).std(0, ddof=1) / np.sqrt(SAMPLES)
    ratio = m_b / m_e
    se_ratio = ratio * np.hypot(se_e / m_e, se_b / m_b)
    assert np.all(np.abs(ratio - 0.5) < 4 * se_ratio + 0.01), (ratio, se_ratio)
    assert np.all(ratio + 4 * se_ratio < 0.75)  # clearly not the edge value


def test_force_modes_sine_edge_are_independent_and_eq_force_from_the_pot():
    """Lx = L0, edge: [f_n f_m] diagonal, f_n = -Σ_ky k_y V_{z_n, k_y}."""
    params = make("force_controlled")
    cov = ensemble.force_mode_covariance(params, L0, 6)
    np.testing.assert_allclose(cov - np.diag(np.diag(cov)), 0.0, atol=1e-14 * cov.max())
    field = sample_field(params, 9)
    ky = np.pi * np.arange(1, 49) / params.box[1]
    np.testing.assert_allclose(
        ensemble.force_modes(field, L0, 6), -(field.amplitudes[:6] @ ky), rtol=1e-12
    )


@pytest.mark.parametrize("kind", ["force_controlled", "exponential"])
def test_force_modes_periodic_box_full_covariance(kind):
    """Periodic box, Lx = L0: the projection couples modes; the sample sees it."""
    params = make(kind, "periodic", box=(L0, 12.0), modes=(8, 24))
    (f,) = sampled_force_modes(params, [2.0])
    cov = ensemble.force_mode_covariance(params, L0, N_MODES, line_y=2.0)
    assert abs(cov[0, 2]) > 0.1 * np.sqrt(cov[0, 0] * cov[2, 2])  # odd modes leak
    pairs = [(i, j) for i in range(N_MODES) for j in range(i, N_MODES)]
    products = np.stack([f[:, i] * f[:, j] for i, j in pairs], 1)
    assert_mean_matches(products, np.array([cov[i, j] for i, j in pairs]))
    # realisation by realisation, the exact projection equals the quadrature
    field = sample_field(params, 0)
    np.testing.assert_allclose(ensemble.force_modes(field, L0, N_MODES, 2.0), f[0], atol=1e-12)


def test_stationary_bulk_is_half_the_paper_edge_value():
    """Periodic box Lx >> L0: [f_n²] → half of Eq. force-variance as L0/ξ grows.

    Sampled against the exact sum at L0/ξ = 5 (the paper's force controlled set), where
    the finite segment's leakage moves the ratio to 0.56 … 0.46 for n = 1 … 4; the exact
    sum at L0/ξ = 20 is within 1.5 % of 1/2.
    """
    params = make("force_controlled", "periodic", box=(30.0, 30.0), modes=(64, 64), seed=5)
    exact = ensemble.force_mode_variance(params, L0, N_MODES, line_y=3.0, x_start=7.0)
    (f,) = sampled_force_modes(params, [3.0], samples=800, x_start=7.0)
    assert_mean_matches(f**2, exact)
    z = ensemble.filament_wavenumbers(L0, N_MODES)
    ratio = exact / ensemble.paper_force_variance(params.amplitude, XI, L0, z)
    assert np.all(np.abs(ratio - 0.5) < 0.08), ratio  # 0.56, 0.52, 0.50, 0.46 at this cut-off
    xi = 0.25
    fine = PotentialParameters(
        kind="force_controlled",
        amplitude=0.5,
        correlation_length=xi,
        box=[40.0, 20.0],
        modes=[600, 300],
        boundary="periodic",
    )
    exact = ensemble.force_mode_variance(fine, L0, 6, line_y=3.0, x_start=7.0)
    paper = ensemble.paper_force_variance(0.5, xi, L0, ensemble.filament_wavenumbers(L0, 6))
    np.testing.assert_allclose(exact / paper, 0.5, rtol=0.015)


# ---------------------------------------------------------------- continuum limits (exact)
def test_exact_edge_sum_approaches_eq_force_variance():
    """Force controlled, sine edge, Lx = L0: the finite sum → Eq. force-variance as Ly, My → ∞.

    The cut-off tail is Σ_{k_y > K} 4V0²/(Lx Ly ξ² k_y²) ≈ 4V0²/(π Lx ξ² K): subtract it.
    """
    params = make("force_controlled", box=(L0, 400.0), modes=(8, 40000))
    z = ensemble.filament_wavenumbers(L0, 8)
    exact = ensemble.force_mode_variance(params, L0, 8)
    k_max = np.pi * params.modes[1] / params.box[1]
    tail = 4 * params.amplitude**2 / (np.pi * L0 * XI**2 * k_max)
    paper = ensemble.paper_force_variance(params.amplitude, XI, L0, z)
    np.testing.assert_allclose(exact + tail, paper, rtol=2e-3)
    continuum = ensemble.continuum_force_variance("force_controlled", params.amplitude, XI, L0, z)
    np.testing.assert_allclose(continuum, paper, rtol=1e-8)


def test_mean_excess_length_is_the_paper_sum_in_the_continuum():
    """ΔL = (L0/4) Σ z² [f_n²]/(κz⁴+τz²)² with Eq. force-variance is the paper's ΔL sum."""
    v0, kappa, tau = 1 / 256**2, 0.0125, 0.006
    z = ensemble.filament_wavenumbers(L0, 200)
    f2 = ensemble.paper_force_variance(v0, XI, L0, z)
    ours = ensemble.linear_response_excess_length(f2, L0, kappa, tau)
    root = np.sqrt(z**2 + XI**-2) + z
    paper = np.sum(v0**2 / (2 * (kappa * z**2 + tau) ** 2 * z**2 * XI**2 * root))
    assert ours == pytest.approx(paper, rel=1e-12)
