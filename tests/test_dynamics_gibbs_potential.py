"""``implicit_euler_gibbs`` about a non-uniform state: a pinned filament in a potential.

The linearised step (C + ΔtK) y' = C y + ξ, ⟨ξξᵀ⟩ = 2kTΔt C + kTΔt² K_soft, has the
stationary covariance kT K⁻¹ − D with, in the C-orthonormal modes of K,
D_ii λ_i/kT = Δt h_ii/(2 + Δtλ_i), h = Φᵀ(K − K_soft)Φ (docs/dynamics.md, Eq. (D15)).
About the static state in a fixed potential realisation, K carries the local axial
force N* of that state and the potential's curvature. The discrete Lyapunov solve
of the scheme's linearisation (``theory.thermal``, independent of the formula) is
compared mode by mode with kT/λ_i, for three noises: the default K_soft of Eq. (D19)
(quasi-static N*, the transverse curvature), the same without the curvature, and
the uniform end tension of the start state (the noise before Eq. (D19)).
Deterministic linear algebra: no statistics.
"""

import dolfinx_solver  # noqa: F401  (before dolfinx)

import numpy as np
import pytest
import scipy.linalg

from fenics_filament.ensemble.tasks import brownian_evaluation, brownian_stepper
from fenics_filament.physics.overdamped import NoiseCovarianceRefused
from fenics_filament.physics.static import StaticSolver
from fenics_filament.scene import scene_from_mapping
from fenics_filament.theory import thermal

ELEMENTS, DT = 40, 0.01
SOFT = ELEMENTS // 2  # the bending modes n = 1 … 20 (the zig-zags above carry shear)
#: Accuracy of the discrete Lyapunov solve (Bartels–Stewart on the bilinear
#: transform, λΔt up to ~1e10): its modal errors against (D15) are ≤ 8e-5 here.
LYAPUNOV = 1e-4


def _pinned_state(tau, amplitude):
    scene = scene_from_mapping(
        {
            "filament": {"length": 20.0, "elements": ELEMENTS},
            "supports": {
                "left": {"type": "pinned"},
                "right": {"type": "roller", "force": [tau, 0.0]},
            },
            "time": {"dt": DT, "steps": 10},
            "solver": {"rtol": 1e-10},
            "potential": {
                "kind": "exponential",
                "amplitude": amplitude,
                "correlation_length": 1.6,
                "box": [30.0, 60.0],
                "modes": [32, 32],
                "seed": 5,
                "origin": [-5.0, -5.0],
                "evaluation": "direct",
            },
        }
    )
    stepper = brownian_stepper(scene, brownian_evaluation(scene.potential), seed=3)
    StaticSolver(stepper.system, scene.solver, stepper.coupling).solve()
    stepper.set_reference_tension()
    return stepper


def _soft_mode_errors(K, C, K_noise, kT):
    """Per C-orthonormal mode of K: the Lyapunov variance / (kT/λ) − 1 and (D15)'s value."""
    lam, Phi = scipy.linalg.eigh(K, C)
    S = thermal.implicit_euler_lyapunov_covariance(K, C, kT, DT, K_noise=K_noise)
    relative = np.diag(Phi.T @ C @ S @ C @ Phi) * lam / kT - 1
    h = np.diag(Phi.T @ (K - K_noise) @ Phi)
    return relative[:SOFT], (-DT * h / (2 + DT * lam))[:SOFT], lam


@pytest.mark.parametrize(("tau", "amplitude"), [(1.0, 0.175), (0.1, 0.05)])
def test_noise_about_the_pinned_state_is_gibbs_on_the_soft_modes(tau, amplitude):
    """τ = 1 pN in the paper's V0 = 0.175 pN, and τ = 0.1 pN in V0 = 0.05 pN (where the
    paper's V0 pins the filament in a saddle at 40 elements: K not positive).

    1. The quasi-static axial force of the pinned shape (Eq. (D19)) is EAΓ1 of that
       static state: the balance is the state's own (to 1e-8 pN; measured ≤ 6e-11).
    2. For every noise the Lyapunov solve agrees with (D15)'s diagonal, and with the
       default noise each soft mode is Gibbs to (D15)'s bound from its own h_ii.
    3. The uniform-τ noise misses N* − τ and the curvature: its worst soft mode is
       more than 10 × the default's bound off (measured 44 × and 18 ×).
    """
    stepper = _pinned_state(tau, amplitude)
    system = stepper.system
    quasi_static = stepper.reference_tension.x.array.copy()
    system.mip_base.x.array[:] = system.w.x.array
    system.mip_step.x.array[:] = 0.0
    system.update_section_forces()
    tension = system.section_forces.x.array.reshape(-1, 2)[:, 0]
    assert np.abs(quasi_static - tension).max() < 1e-8
    assert np.ptp(tension) > 0.02  # pN: the state is not uniform (measured 0.086, 0.028)

    K, C, _ = stepper.linearisation()
    kT = stepper.kT
    default = stepper.noise_stiffness()
    curvature = stepper.transverse_curvature.x.array.copy()
    stepper.transverse_curvature.x.array[:] = 0.0
    without_curvature = stepper.noise_stiffness()
    stepper.reference_tension.x.array[:] = tau
    uniform = stepper.noise_stiffness()
    stepper.transverse_curvature.x.array[:] = curvature
    stepper.reference_tension.x.array[:] = quasi_static

    errors = {}
    for name, K_noise in (("default", default), ("no curvature", without_curvature),
                          ("uniform", uniform)):  # fmt: skip
        relative, predicted, lam = _soft_mode_errors(K, C, K_noise, kT)
        assert lam[0] > 0  # a stable state: the stationary law exists
        np.testing.assert_allclose(relative, predicted, rtol=0, atol=LYAPUNOV, err_msg=name)
        errors[name] = (np.abs(relative).max(), np.abs(predicted).max())
    worst, bound = errors["default"]
    assert worst <= bound + LYAPUNOV
    assert errors["uniform"][0] > 10 * bound, errors
    assert errors["no curvature"][0] > errors["default"][0], errors


def test_banded_impulse_covariance_and_its_refusal():
    """The banded form of C + ½Δt K_soft is the dense C + ½Δt K_soft of the linear
    analysis (to round-off), and a compressed filament, whose string stiffness is
    negative, is refused by name at Δt = 0.01 s with a Δt that passes."""
    stepper = _pinned_state(1.0, 0.175)
    _, C, free = stepper.linearisation()
    dense = C + 0.5 * DT * stepper.noise_stiffness()
    ab = stepper._banded_covariance(DT)
    band = stepper._band_index[free]
    rebuilt = np.zeros_like(dense)
    for k in range(ab.shape[0]):
        i = np.arange(ab.shape[1] - k)
        rebuilt[i + k, i] = rebuilt[i, i + k] = ab[k, : len(i)]
    np.testing.assert_allclose(rebuilt[np.ix_(band, band)], dense, atol=1e-12 * np.abs(dense).max())
    impulse = stepper._banded_impulse(stepper.noise.stiffness_normals(0, (), 2 * ELEMENTS), 0, DT)
    assert impulse.shape == (len(free),) and np.all(np.isfinite(impulse))

    compressed = brownian_stepper(
        scene_from_mapping(
            {
                "filament": {"length": 4.0, "elements": 20},
                "supports": {
                    "left": {"type": "pinned"},
                    "right": {"type": "roller", "force": [-1.0, 0.0]},
                },
                "time": {"dt": DT, "steps": 10},
            }
        ),
        seed=3,
    )
    assert compressed.banded_noise and compressed.compressed_elements == 20
    with pytest.raises(NoiseCovarianceRefused, match=r"time\.dt") as refused:
        compressed.step(0)
    stable = refused.value.largest_step
    assert 0 < stable < DT
    _, C, _ = compressed.linearisation()
    K_soft = compressed.noise_stiffness()
    np.linalg.cholesky(C + 0.5 * 0.99 * stable * K_soft)  # positive just below it
    with pytest.raises(np.linalg.LinAlgError):
        np.linalg.cholesky(C + 0.5 * 1.01 * stable * K_soft)  # and not just above


@pytest.mark.parametrize(
    "supports",
    [
        {"left": {"type": "clamped"}, "right": {"type": "free", "force": [1.0, 0.4]}},
        {
            "left": {"type": "pinned", "moment": 0.05},
            "right": {"type": "roller", "force": [0.5, 0]},
        },
    ],
)
def test_quasi_static_axial_force_is_the_static_states_own(supports):
    """Without a potential, under a line load and end loads that bend the filament
    (a cantilever with a tip load; pinned–roller with an end moment): the balance of
    Eq. (D19) gives EAΓ1 of the static state (to 1e-8 pN, against N varying by > 0.1 pN)."""
    scene = scene_from_mapping(
        {
            "filament": {"length": 10.0, "elements": 40, "line_load": [0.02, -0.03]},
            "supports": supports,
            "time": {"dt": DT, "steps": 10},
            "solver": {"rtol": 1e-10},
        }
    )
    stepper = brownian_stepper(scene, seed=3)
    system = stepper.system
    system.mip_base.x.array[:] = system.w.x.array
    system.mip_step.x.array[:] = 0.0
    system.update_section_forces()
    tension = system.section_forces.x.array.reshape(-1, 2)[:, 0]
    assert np.ptp(tension) > 0.1
    assert np.abs(stepper.reference_tension.x.array - tension).max() < 1e-8
