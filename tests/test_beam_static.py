"""The static Reissner beam against closed-form beam mechanics.

Each test is deterministic; tolerances follow from the discretisation error
of two-node reduced-integration elements (O(h²)) and say so.
"""

import dolfinx_solver  # noqa: F401  (before dolfinx)

import numpy as np
import pytest
from scipy.integrate import fixed_quad

from fenics_filament.fe.system import FilamentSystem
from fenics_filament.physics.static import solve_static
from fenics_filament.scene import scene_from_mapping
from fenics_filament.theory.elastica import (
    arc_tip_position,
    cantilever_tip_load,
    euler_critical_load,
    pinned_column_postbuckling,
)

L = 20.0
EI = 1.3e10 * 4.3e-12  # the paper's filament


def build(elements, left, right, increments=4, **filament):
    scene = scene_from_mapping(
        {
            "filament": {"elements": elements, **filament},
            "supports": {"left": left, "right": right},
            "solver": {"load_increments": increments},
        }
    )
    return FilamentSystem(scene.filament, scene.supports), scene.solver


def arc_position_error(system, moment):
    """L2 norm over s of r_h(s) − r(s) for the exact arc, relative to L."""
    s, r, _ = system.centreline()
    R = EI / moment
    total = 0.0
    for a, b, ra, rb in zip(s[:-1], s[1:], r[:-1], r[1:], strict=True):

        def sq(t, a=a, b=b, ra=ra, rb=rb):
            xi = (t - a) / (b - a)
            xh = ra[0] + xi * (rb[0] - ra[0])
            yh = ra[1] + xi * (rb[1] - ra[1])
            return (xh - R * np.sin(t / R)) ** 2 + (yh - R * (1 - np.cos(t / R))) ** 2

        total += fixed_quad(sq, a, b, n=6)[0]
    return np.sqrt(total / L) / L


@pytest.mark.parametrize("turns", [0.25, 0.5, 1.0])
def test_end_moment_rolls_cantilever_into_arc(turns):
    """Tip on x = (EI/M) sin(ML/EI), y = (EI/M)(1 − cos(ML/EI)) up to a full circle."""
    moment = 2 * np.pi * turns * EI / L
    x_exact, y_exact = arc_tip_position(moment, L, EI)
    errors = []
    for n in (25, 50, 100):
        system, params = build(n, {"type": "clamped"}, {"type": "free", "moment": moment})
        solve_static(system, params)
        ux, uy, theta = system.end_state(system.right_ends)[0]
        if n == 100:
            tip_error = np.hypot(L + ux - x_exact, uy - y_exact) / L
            assert tip_error < 1e-3
            assert theta == pytest.approx(moment * L / EI, rel=1e-6)
        errors.append(arc_position_error(system, moment))
    # Between the nodes the P1 centreline is a chord of the arc: O(h²).
    rates = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all((rates > 1.9) & (rates < 2.1)), rates


@pytest.mark.parametrize("alpha", [0.5, 2.0, 5.0, 10.0])
def test_cantilever_tip_force_matches_elastica(alpha):
    """Large deflection under a dead transverse tip force, PL²/EI = alpha."""
    P = alpha * EI / L**2
    x_tip, deflection, tip_angle = cantilever_tip_load(alpha, L)
    errors = []
    for n in (50, 100):
        system, params = build(n, {"type": "clamped"}, {"type": "free", "force": [0.0, -P]})
        solve_static(system, params)
        ux, uy, theta = system.end_state(system.right_ends)[0]
        errors.append(max(abs(L + ux - x_tip), abs(-uy - deflection)) / L)
        assert -theta == pytest.approx(tip_angle, rel=2e-3)
    assert errors[1] < 2e-4
    assert errors[0] / errors[1] > 3.5  # O(h²)


@pytest.mark.parametrize("n", [10, 30, 100, 1000])
def test_small_line_load_matches_euler_bernoulli(n):
    """Pinned–roller, uniform load q: midspan 5qL⁴/(384 EI), end shortening 17q²L⁷/(40320 EI²).

    No shear or membrane locking at the paper's slenderness (EA L²/EI ≈ 2·10⁹,
    GA_s L²/EI ≈ 7·10⁸): a locking element would be stiffer by factors of that
    order. What remains is the O(h²) error of two-node reduced-integration
    elements (measured: −1.60 (h/L)² at midspan, −4.1 (h/L)² in the end
    shortening, constant from 10 to 100 elements), plus the geometric
    nonlinearity of a 1e-3 L deflection (~1e-5 relative) that linear theory
    leaves out.
    """
    q = 1e-3 * L * 384 * EI / (5 * L**4)  # midspan deflection 1e-3 L
    system, params = build(n, {"type": "pinned"}, {"type": "roller"}, line_load=[0.0, -q])
    solve_static(system, params)
    s, r, _ = system.centreline()
    midspan = -r[np.argmin(abs(s - L / 2)), 1]
    shortening = system.excess_length()[0]
    h = L / n
    midspan_error = midspan / (5 * q * L**4 / (384 * EI)) - 1
    shortening_error = shortening / (17 * q**2 * L**7 / (40320 * EI**2)) - 1
    assert abs(midspan_error) < 2.0 * (h / L) ** 2 + 1e-5
    assert abs(shortening_error) < 5.0 * (h / L) ** 2 + 2e-5


@pytest.mark.parametrize("ratio", [0.99, 1.01])
def test_euler_buckling_at_critical_load(ratio):
    """Straight below π²EI/L², buckled (elastica amplitude) above it."""
    P = ratio * euler_critical_load(L, EI)
    system, params = build(
        200, {"type": "pinned"}, {"type": "roller", "force": [-P, 0.0]}, increments=1
    )
    # Imperfection: the full load acts on an inextensible first-mode shape,
    # θ = θ0 cos(πs/L), a little beyond the buckled state at 1.01 P_cr.
    X = system.node_coordinates[:, 0]
    order = np.argsort(X)
    s = X[order]
    theta = 0.4 * np.cos(np.pi * s / L)
    x = np.concatenate([[0.0], np.cumsum(np.diff(s) * np.cos(0.5 * (theta[1:] + theta[:-1])))])
    y = np.concatenate([[0.0], np.cumsum(np.diff(s) * np.sin(0.5 * (theta[1:] + theta[:-1])))])
    w = system.w.x.array
    dofs = system.node_dofs[order]
    w[dofs[:, 0]], w[dofs[:, 1]], w[dofs[:, 2]] = x - s, y, theta
    solve_static(system, params)
    s, r, _ = system.centreline()
    deflection = np.max(np.abs(r[:, 1]))
    expected, _ = pinned_column_postbuckling(ratio, L)
    if ratio < 1:
        assert deflection < 1e-8 * L
    else:
        assert deflection == pytest.approx(expected, rel=0.02)


def test_mip_newton_reaches_the_same_equilibrium_in_fewer_iterations():
    """The MIP tangent changes the iteration, not the discrete equations."""
    moment = 2 * np.pi * EI / L
    states, iterations = {}, {}
    for tangent in ("consistent", "mip"):
        scene = scene_from_mapping(
            {
                "filament": {"elements": 100},
                "supports": {
                    "left": {"type": "clamped"},
                    "right": {"type": "free", "moment": moment},
                },
                "solver": {"load_increments": 8, "tangent": tangent},
            }
        )
        system = FilamentSystem(scene.filament, scene.supports)
        iterations[tangent] = solve_static(system, scene.solver).newton_iterations
        states[tangent] = system.w.x.array.copy()
    assert np.max(np.abs(states["mip"] - states["consistent"])) < 1e-12
    assert iterations["mip"] < iterations["consistent"] / 3


def test_virtual_work_is_the_variation_of_the_stored_energy():
    """forms/reissner.py writes δΠ by hand: it must equal UFL's derivative of the energy."""
    import ufl
    from dolfinx import fem

    system, _ = build(7, {"type": "pinned"}, {"type": "roller"})
    rng = np.random.default_rng(1)
    system.w.x.array[:] = 0.3 * rng.standard_normal(system.w.x.array.size)
    by_hand = fem.assemble_vector(fem.form(system.elastic_residual())).array
    variation = ufl.derivative(system.stored_energy(), system.w, ufl.TestFunction(system.W))
    derived = fem.assemble_vector(fem.form(variation)).array
    assert np.max(np.abs(by_hand - derived)) <= 1e-12 * np.max(np.abs(derived))


def test_failed_increments_are_bisected_and_the_load_still_arrives():
    """The full circle in one increment defeats the consistent Newton: halve, then regrow."""
    moment = 2 * np.pi * EI / L
    scene = scene_from_mapping(
        {
            "filament": {"elements": 50},
            "supports": {"left": {"type": "clamped"}, "right": {"type": "free", "moment": moment}},
            "solver": {"load_increments": 1, "tangent": "consistent"},
        }
    )
    system = FilamentSystem(scene.filament, scene.supports)
    stats = solve_static(system, scene.solver)
    assert stats.bisections > 0
    assert system.load_factor.value == 1.0
    ux, uy, theta = system.end_state(system.right_ends)[0]
    assert np.hypot(L + ux, uy) < 1e-9 * L  # the tip is back at the clamp
    assert theta == pytest.approx(2 * np.pi, rel=1e-9)
