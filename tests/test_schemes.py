"""The time schemes as objects: each one's exact reference is the one its linearised step samples.

For every scheme of `fenics_filament.schemes`, on the linearised FE chain the
stepper assembles (20 elements of 4 µm under τ = 1 pN, λΔt ~ 1e-2 … 1e9 at
Δt = 0.1 s): the stationary ⟨ΔL⟩ of the scheme's own linearised step (a discrete
Lyapunov solve, `TimeScheme.lyapunov_covariance`, from `theory.thermal`) equals
the reference the run layer compares a run with (`TimeScheme.chain_reference`,
the ``chain_scheme`` of `analysis.references.thermal_reference`) to 1e-4, and
differs from the other schemes' references by far more (≥ 3 %): a scheme paired
with the wrong reference fails.
"""

import dolfinx_solver  # noqa: F401  (before dolfinx)

import numpy as np
import pytest
import scipy.sparse

from fenics_filament.ensemble.tasks import brownian_stepper
from fenics_filament.errors import SceneError
from fenics_filament.fe.linearisation import excess_length_hessian
from fenics_filament.plan import resolve
from fenics_filament.scene import scene_from_mapping
from fenics_filament.schemes import SCHEME_CLASSES, time_scheme

DT = 0.1


def _plan(scheme):
    return resolve(
        scene_from_mapping(
            {
                "filament": {"length": 4.0, "elements": 20},
                "supports": {"right": {"type": "roller", "force": [1.0, 0.0]}},
                "time": {"dt": DT, "steps": 10, "scheme": scheme},
                "solver": {"rtol": 1e-8},
            }
        )
    )


def test_every_scheme_is_one_class_and_an_unknown_one_is_refused_by_name():
    """The classes are the vocabulary of ``time.scheme``; each owns its Δt. A scene
    naming another scheme parses and is refused on ``time.scheme`` by `resolve`,
    with the names it could have, before anything is built."""
    for name in SCHEME_CLASSES:
        scheme = time_scheme(name, 0.25)
        assert scheme.name == name and scheme.dt == 0.25
    assert [time_scheme(n, 1.0).step_guard for n in SCHEME_CLASSES] == [
        n != "implicit_euler" for n in SCHEME_CLASSES
    ]
    typo = scene_from_mapping(
        {
            "filament": {"length": 2.0, "elements": 8},
            "supports": {"right": {"type": "roller", "force": [1.0, 0.0]}},
            "time": {"dt": 0.01, "steps": 2, "scheme": "implicit_euler_gibs"},
        }
    )
    with pytest.raises(SceneError, match=r"^time\.scheme: must be one of implicit_euler_gibbs"):
        resolve(typo)


@pytest.mark.parametrize("name", list(SCHEME_CLASSES))
def test_each_schemes_reference_is_what_its_linearised_step_samples(name):
    plan = _plan(name)
    stepper = brownian_stepper(plan, solver=plan.scene.solver)
    scheme = stepper.time_scheme
    assert scheme is plan.scheme and scheme.name == name
    K_end, K_mid, C, free = stepper.linearisation_split()
    K = K_end + K_mid
    K = 0.5 * (K + K.T)
    G = excess_length_hessian(stepper.system, free)
    kT = stepper.kT
    K_noise = stepper.noise_stiffness() if scheme.stiffness_noise_loads else None
    S = scheme.lyapunov_covariance(K_end, K_mid, C, kT, K_noise=K_noise)
    sampled = 0.5 * float(np.sum(G * S))
    sparse = [scipy.sparse.csr_matrix(M) for M in (K, C, G)]
    reference = scheme.chain_reference(*sparse, kT)
    assert sampled == pytest.approx(reference, rel=1e-4)
    for other in SCHEME_CLASSES:  # the other references are not what this scheme samples
        value = time_scheme(other, DT).chain_reference(*sparse, kT)
        if time_scheme(other, DT).reference_name != scheme.reference_name:
            assert abs(value / sampled - 1) > 0.03, (other, value, sampled)
