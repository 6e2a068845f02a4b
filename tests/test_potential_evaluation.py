"""Evaluation of a sampled field: V, ∇V, ∇∇V against the series and finite differences."""

import numpy as np
import pytest

from fenics_filament.potentials import EVALUATIONS, PotentialParameters, sample_field
from fenics_filament.potentials.spectra import periodic_wavenumbers, sine_wavenumbers

CASES = [
    ("sine", "force_controlled"),
    ("sine", "energy_controlled"),
    ("periodic", "exponential"),
    ("periodic", "force_controlled"),
]


def params_for(boundary, kind, **extra):
    return PotentialParameters(
        kind=kind,
        amplitude=0.3,
        correlation_length=1.0,
        box=[5.0, 8.0],
        modes=[12, 20],
        seed=11,
        boundary=boundary,
        origin=[0.4, -3.0],
        **extra,
    )


def naive_series(field, points):
    """V summed term by term with numpy's sin/cos, no factorisation (reference)."""
    p = field.params
    x = points[:, 0] - p.origin[0]
    y = points[:, 1] - p.origin[1]
    if p.boundary == "sine":
        kx, ky = sine_wavenumbers(p)
        return np.einsum(
            "mn,pm,pn->p", field.amplitudes, np.sin(np.outer(x, kx)), np.sin(np.outer(y, ky))
        )
    kx, ky = periodic_wavenumbers(p)
    phase = np.outer(x, kx)[:, :, None] + np.outer(y, ky)[:, None, :]
    return np.einsum("mn,pmn->p", field.amplitudes, np.exp(1j * phase)).real


def points(count=300, seed=0):
    """Inside the box and outside it (odd or periodic continuation)."""
    return np.random.default_rng(seed).uniform([-6.0, -12.0], [12.0, 9.0], (count, 2))


@pytest.mark.parametrize(("boundary", "kind"), CASES)
def test_direct_matches_naive_series_and_finite_differences(boundary, kind):
    field = sample_field(params_for(boundary, kind), realisation=2)
    pts = points()
    value, grad, hess = field.evaluate(pts, method="direct")
    scale = np.abs(value).max()
    np.testing.assert_allclose(value, naive_series(field, pts), rtol=0, atol=1e-13 * scale)
    np.testing.assert_allclose(field.value(pts), value, rtol=0, atol=1e-15 * scale)
    np.testing.assert_allclose(field.gradient(pts), grad, rtol=0, atol=1e-14 * np.abs(grad).max())
    np.testing.assert_allclose(field.hessian(pts), hess, rtol=0, atol=0)
    h = 1e-4  # central differences, error ~ h² |∂³V| / 6
    for axis in range(2):
        step = np.zeros(2)
        step[axis] = h
        fd_grad = (field.value(pts + step) - field.value(pts - step)) / (2 * h)
        fd_hess = (field.gradient(pts + step) - field.gradient(pts - step)) / (2 * h)
        np.testing.assert_allclose(fd_grad, grad[:, axis], atol=1e-6 * np.abs(grad).max())
        np.testing.assert_allclose(fd_hess, hess[:, :, axis], atol=1e-6 * np.abs(hess).max())
    np.testing.assert_array_equal(hess[:, 0, 1], hess[:, 1, 0])


def test_sine_box_vanishes_on_edges_and_is_odd():
    field = sample_field(params_for("sine", "force_controlled"))
    x0, y0 = field.params.origin
    lx, ly = field.params.box
    s = np.linspace(0, 1, 7)
    edges = np.concatenate(
        [
            np.stack([x0 + lx * s, np.full(7, y0)], 1),
            np.stack([x0 + lx * s, np.full(7, y0 + ly)], 1),
            np.stack([np.full(7, x0), y0 + ly * s], 1),
        ]
    )
    assert np.abs(field.value(edges)).max() < 1e-15
    pts = points(50)
    mirrored = np.stack([pts[:, 0], 2 * y0 - pts[:, 1]], 1)
    np.testing.assert_allclose(field.value(mirrored), -field.value(pts), atol=1e-14)


def test_periodic_field_is_periodic():
    field = sample_field(params_for("periodic", "energy_controlled"))
    pts = points(50)
    shifted = pts + np.array(field.params.box) * [2, -1]
    np.testing.assert_allclose(field.value(shifted), field.value(pts), atol=1e-13)


TOLERANCES = {  # max error relative to the field's max |V|, |∇V|, |∇∇V| at 16 points/wavelength
    "spectral_hermite": (1e-4, 1e-3, 1e-2),
    "grid_fd_bilinear": (2e-2, 1e-1, 2e-1),
}


@pytest.mark.parametrize("method", [m for m in EVALUATIONS if m != "direct"])
@pytest.mark.parametrize(("boundary", "kind"), CASES)
def test_gridded_methods_against_direct(method, boundary, kind):
    field = sample_field(params_for(boundary, kind), realisation=1)
    pts = points()
    exact = field.evaluate(pts, method="direct")
    approx = field.evaluate(pts, method=method)
    for tol, a, e in zip(TOLERANCES[method], approx, exact, strict=True):
        assert np.abs(a - e).max() <= tol * np.abs(e).max()


def test_spectral_hermite_hessian_is_jacobian_of_its_gradient_and_converges():
    coarse = sample_field(params_for("sine", "force_controlled", evaluation="spectral_hermite"))
    fine = sample_field(
        params_for("sine", "force_controlled", evaluation="spectral_hermite", grid=[192, 320])
    )
    pts = points(100)
    _, grad, hess = coarse.evaluate(pts)
    h = 1e-6
    for axis in range(2):
        step = np.zeros(2)
        step[axis] = h
        fd = (coarse.gradient(pts + step) - coarse.gradient(pts - step)) / (2 * h)
        np.testing.assert_allclose(fd, hess[:, :, axis], atol=1e-6 * np.abs(hess).max())
    exact = coarse.evaluate(pts, method="direct")
    err_coarse = np.abs(grad - exact[1]).max()
    err_fine = np.abs(fine.gradient(pts) - exact[1]).max()
    assert err_fine < err_coarse / 6  # third order: grid 2x finer, error ~ 1/8


def test_on_grid_matches_pointwise_series():
    field = sample_field(params_for("sine", "exponential"))
    grid = field.on_grid(9, 13)
    assert grid.value.shape == (9, 13) and grid.force.shape == (9, 13, 2)
    xx, yy = np.meshgrid(grid.x, grid.y, indexing="ij")
    pts = np.stack([xx.ravel(), yy.ravel()], 1)
    np.testing.assert_allclose(grid.value.ravel(), field.value(pts), atol=1e-14)
    np.testing.assert_allclose(grid.force.reshape(-1, 2), -field.gradient(pts), atol=1e-13)


def test_determinism_in_seed_and_realisation():
    params = params_for("periodic", "force_controlled")
    a = sample_field(params, 5)
    b = sample_field(params, 5)
    np.testing.assert_array_equal(a.amplitudes, b.amplitudes)
    assert not np.array_equal(a.amplitudes, sample_field(params, 6).amplitudes)
    other_seed = PotentialParameters(**{**params.__dict__, "seed": 12})
    assert not np.array_equal(a.amplitudes, sample_field(other_seed, 5).amplitudes)
    # the evaluation option does not change the draw
    gridded = PotentialParameters(**{**params.__dict__, "evaluation": "spectral_hermite"})
    np.testing.assert_array_equal(sample_field(gridded, 5).amplitudes, a.amplitudes)
    with pytest.raises(ValueError):
        sample_field(params, -1)


def test_field_is_immutable():
    field = sample_field(params_for("sine", "force_controlled"))
    with pytest.raises(ValueError):
        field.amplitudes[0, 0] = 1.0
    with pytest.raises(AttributeError):
        field.params = None


def test_bad_points_shape():
    field = sample_field(params_for("sine", "force_controlled"))
    with pytest.raises(ValueError, match="shape"):
        field.value(np.zeros(3))
