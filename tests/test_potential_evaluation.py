"""Evaluation of a sampled field: V, ∇V, ∇∇V against the series and finite differences."""

import numpy as np
import pytest

from fenics_filament.errors import SceneError
from fenics_filament.potentials import (
    EVALUATIONS,
    PotentialParameters,
    brownian_evaluation,
    sample_field,
)
from fenics_filament.potentials.spectra import periodic_wavenumbers, sine_wavenumbers
from fenics_filament.scene import scene_from_mapping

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


TOLERANCES = {  # max error relative to max |V|, |∇V|, |∇∇V|, default grids (16 points/wavelength)
    "grid_fd_bilinear": (2e-2, 1e-1, 2e-1),
    "hermite_table": (1e-6, 1e-6, 1e-4),  # automatic grid: target 1e-6 in ∇V
}


@pytest.mark.parametrize("method", [m for m in EVALUATIONS if m not in ("direct", "auto")])
@pytest.mark.parametrize(("boundary", "kind"), CASES)
def test_gridded_methods_against_direct(method, boundary, kind):
    field = sample_field(params_for(boundary, kind), realisation=1)
    pts = points()
    exact = field.evaluate(pts, method="direct")
    approx = field.evaluate(pts, method=method)
    for tol, a, e in zip(TOLERANCES[method], approx, exact, strict=True):
        assert np.abs(a - e).max() <= tol * np.abs(e).max()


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
    gridded = PotentialParameters(**{**params.__dict__, "evaluation": "hermite_table"})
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


# ---------------------------------------------------------------- hermite_table
PAPER_EXPONENTIAL = dict(  # V0 = 0.175 pN, ξ = 1.6 µm, 43 × 72 = 3096 sine modes
    kind="exponential", amplitude=0.175, correlation_length=1.6, box=[21.5, 36.0], modes=[43, 72]
)


def relative_errors(approx, exact):
    return [np.abs(a - e).max() / np.abs(e).max() for a, e in zip(approx, exact, strict=True)]


def fd_jacobian_of_gradient(field, pts, h=1e-6):
    """Central differences of the returned gradient: [:, i, j] = ∂_j (∇V)_i."""
    out = np.empty((len(pts), 2, 2))
    for axis in range(2):
        step = np.zeros(2)
        step[axis] = h
        out[:, :, axis] = (field.gradient(pts + step) - field.gradient(pts - step)) / (2 * h)
    return out


def test_hermite_table_meets_target_on_the_paper_exponential_field():
    params = PotentialParameters(seed=4, evaluation="hermite_table", **PAPER_EXPONENTIAL)
    field = sample_field(params, realisation=3)
    pts = np.random.default_rng(5).uniform([-5.0, -5.0], [26.5, 41.0], (3000, 2))
    approx = field.evaluate(pts)
    err_v, err_grad, err_hess = relative_errors(approx, field.evaluate(pts, method="direct"))
    assert err_v < 1e-6 and err_grad < 1e-6 and err_hess < 1e-4
    assert field.hermite_table.nbytes < 32e6  # ≈ 21 MB at (179, 299) cells
    hess = approx[2]
    fd = fd_jacobian_of_gradient(field, pts[:500])
    np.testing.assert_allclose(fd, hess[:500], rtol=0, atol=1e-7 * np.abs(hess).max())
    # the compiled kernel and the numpy fallback compute the same arithmetic
    reference = field.hermite_table.evaluate_numpy(pts)
    for a, r in zip(approx, reference, strict=True):
        np.testing.assert_allclose(a, r, rtol=0, atol=1e-13 * np.abs(r).max())


@pytest.mark.parametrize("boundary", ["sine", "periodic"])
def test_hermite_table_hessian_is_jacobian_of_its_gradient_and_converges(boundary):
    """On a coarse explicit grid (interpolation error ≈ 1e-3, far above the FD error)."""
    coarse, fine = (
        sample_field(params_for(boundary, "force_controlled", evaluation="hermite_table", grid=g))
        for g in ([40, 64], [80, 128])
    )
    pts = points(400)  # inside and outside the box: reflections / periods, cell edges
    _, grad, hess = coarse.evaluate(pts)
    fd = fd_jacobian_of_gradient(coarse, pts)
    np.testing.assert_allclose(fd, hess, rtol=0, atol=1e-7 * np.abs(hess).max())
    exact = coarse.evaluate(pts, method="direct")
    assert np.abs(hess - exact[2]).max() > 1e3 * np.abs(fd - hess).max()  # discriminating
    err_coarse = np.abs(grad - exact[1]).max()
    err_fine = np.abs(fine.gradient(pts) - exact[1]).max()
    assert err_fine < err_coarse / 10  # fourth order: 2x finer grid, error ~ 1/16


def test_hermite_table_boundaries_sine_odd_and_periodic():
    sine = sample_field(params_for("sine", "exponential", evaluation="hermite_table"))
    (x0, y0), (lx, ly) = sine.params.origin, sine.params.box
    s = np.linspace(0, 1, 11)
    edges = np.concatenate(
        [np.stack([x0 + lx * s, np.full(11, e)], 1) for e in (y0, y0 + ly)]
        + [np.stack([np.full(11, e), y0 + ly * s], 1) for e in (x0, x0 + lx)]
    )
    pts = points(200)
    assert np.abs(sine.value(edges)).max() < 1e-14 * np.abs(sine.value(pts)).max()
    mirror = np.stack([2 * x0 - pts[:, 0], pts[:, 1]], 1)  # odd in x about the edge x0
    v_m, grad_m, hess_m = sine.evaluate(mirror)
    v_p, grad_p, hess_p = sine.evaluate(pts)
    scale = np.abs(v_p).max(), np.abs(grad_p).max(), np.abs(hess_p).max()
    np.testing.assert_allclose(v_m, -v_p, atol=1e-13 * scale[0])
    np.testing.assert_allclose(grad_m, grad_p * [1, -1], atol=1e-13 * scale[1])
    np.testing.assert_allclose(hess_m, hess_p * [[-1, 1], [1, -1]], atol=1e-12 * scale[2])
    periodic = sample_field(params_for("periodic", "exponential", evaluation="hermite_table"))
    shifted = pts + np.array(periodic.params.box) * [3, -2]
    for a, b in zip(periodic.evaluate(shifted), periodic.evaluate(pts), strict=True):
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-12 * np.abs(b).max())


def test_auto_evaluation_is_the_exact_series_and_brownian_runs_resolve_it():
    """``auto`` (the default) evaluates the exact series; a Brownian run takes the table
    where it meets its 1e-6 ∇V target (the paper's exponential field) and keeps the
    series where the memory cap stops it short (the paper's force-controlled set,
    whose ∇V spectrum falls only like 1/k)."""
    paper = PotentialParameters(seed=4, **PAPER_EXPONENTIAL)
    assert paper.evaluation == "auto"
    field = sample_field(paper, realisation=1)
    pts = np.random.default_rng(2).uniform([-5.0, -5.0], [26.5, 41.0], (200, 2))
    for a, e in zip(field.evaluate(pts), field.evaluate(pts, method="direct"), strict=True):
        np.testing.assert_array_equal(a, e)
    assert brownian_evaluation(paper).evaluation == "hermite_table"
    force = PotentialParameters(
        kind="force_controlled", amplitude=1 / 256**2, correlation_length=1.0,
        box=[5.0, 20.0], modes=[32, 128], seed=1,
    )  # fmt: skip
    assert brownian_evaluation(force).evaluation == "direct"
    chosen = PotentialParameters(seed=4, evaluation="direct", **PAPER_EXPONENTIAL)
    assert brownian_evaluation(chosen) is chosen


def test_a_scene_asking_for_the_removed_spectral_hermite_is_refused_by_name():
    """The method was removed in favour of ``hermite_table``: the scene is refused
    before anything runs, naming the field, the methods it can have and the
    replacement; the same scene with ``hermite_table`` loads."""
    potential = dict(
        kind="exponential", amplitude=0.1, correlation_length=1.0, box=[21.5, 36.0],
        modes=[8, 8], origin=[-0.75, -18.0],
    )  # fmt: skip
    with pytest.raises(SceneError) as info:
        scene_from_mapping({"potential": {**potential, "evaluation": "spectral_hermite"}})
    message = str(info.value)
    assert info.value.field == "potential.evaluation", message
    assert "'hermite_table' replaces it" in message, message
    assert all(method in message for method in EVALUATIONS), message
    scene = scene_from_mapping({"potential": {**potential, "evaluation": "hermite_table"}})
    assert scene.potential.evaluation == "hermite_table"
