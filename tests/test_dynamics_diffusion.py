r"""Free filament: translational and rotational diffusion of a stiff rod (dynamics.md, (D10)).

Summing the nodal equations removes the internal forces, so the lumped-drag
centre of mass `\bar{\mathbf r} = \sum_i w_i \mathbf r_i / L` of a
straight rod moves per step by an exactly Gaussian increment with
`\langle\Delta\bar r_\parallel^2\rangle = 2 k_BT\,\Delta t/(\zeta_\parallel L)`
along and `2 k_BT\,\Delta t/(\zeta_\perp L)` across the axis. A rigid
rotation φ about the centre moves node i by `(s_i - L/2)\varphi` across
the axis and turns its cross-section by φ, so the rotational drag of the
assembled (trapezoidal) operator is
`\zeta_\perp \sum_i w_i (s_i - L/2)^2 + \zeta_r L
= \zeta_\perp (L^3/12 + L h^2/6) + \zeta_r L` and
`\langle\Delta\varphi^2\rangle = 2 D_r \Delta t` with
`D_r = k_BT / [\zeta_\perp (L^3/12 + L h^2/6) + \zeta_r L]`
(→ 12 k_BT/(ζ_⊥ L³) for h → 0, ζ_r ≪ ζ_⊥ L²).
"""

import dolfinx_solver  # noqa: F401

import numpy as np
import pytest
from conftest import assert_within

from fenics_filament.analysis.statistics import mean_and_error
from fenics_filament.ensemble.tasks import brownian_stepper
from fenics_filament.fe.system import FilamentSystem
from fenics_filament.scene import scene_from_mapping


@pytest.mark.parametrize("scheme", ["implicit_euler", "midpoint", "implicit_euler_gibbs"])
def test_free_rod_diffusion(scheme):
    L, n, dt, steps, seed = 1.0, 10, 1e-3, 3000, 11
    scene = scene_from_mapping(
        {
            # E ×1000: persistence length ~14 mm, a rigid rod on these scales.
            "filament": {"length": L, "elements": n, "youngs_modulus": 1.3e13},
            "supports": {"left": {"type": "free"}, "right": {"type": "free"}},
            "time": {"dt": dt, "steps": steps, "scheme": scheme},
        }
    )
    system = FilamentSystem(scene.filament, scene.supports)
    stepper = brownian_stepper(scene, solver=scene.solver, seed=seed, system=system)
    zeta_par, zeta_perp, zeta_rot = stepper.zeta
    kT, h = stepper.kT, L / n
    V, _ = system.W.sub(0).collapse()
    X = V.tabulate_dof_coordinates()[:, :2]
    w = stepper.node_weight
    a = system.w.x.array

    def centre_and_angle():
        r = X + np.column_stack([a[stepper.ux], a[stepper.uy]])
        com = w @ r / L
        # Angle of the least-squares axis through the nodes, weighted as the drag.
        d = r - com
        phi = 0.5 * np.arctan2(2 * w @ (d[:, 0] * d[:, 1]), w @ (d[:, 0] ** 2 - d[:, 1] ** 2))
        return com, phi

    par, perp, rot = [], [], []
    com, phi = centre_and_angle()
    for k in range(steps):
        stepper.step(k)
        new_com, new_phi = centre_and_angle()
        t = np.array([np.cos(phi), np.sin(phi)])
        d = new_com - com
        par.append((d @ t) ** 2)
        perp.append((d[0] * -t[1] + d[1] * t[0]) ** 2)
        rot.append(((new_phi - phi + np.pi / 2) % np.pi - np.pi / 2) ** 2)  # axis angle mod π
        com, phi = new_com, new_phi

    expected = {
        "parallel": 2 * kT * dt / (zeta_par * L),
        "perpendicular": 2 * kT * dt / (zeta_perp * L),
        "rotation": 2 * dt * kT / (zeta_perp * (L**3 / 12 + L * h**2 / 6) + zeta_rot * L),
    }
    for name, sample in (("parallel", par), ("perpendicular", perp), ("rotation", rot)):
        m = mean_and_error(sample)
        assert m["stderr"] < 0.05 * expected[name]
        assert_within(m, expected[name], what=f"{name} displacement per step")
    # (The continuum rod's 24 kT Δt/(ζ_⊥ L³) is 2h²/L² = 2 % above the trapezoidal value,
    # below this sample's resolution: not asserted.)
