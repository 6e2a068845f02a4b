"""The equilibrium sampler (fenics_filament.sampling): its law is the FE model's Gibbs law.

1. The sampler's energy U at (θ, Γ) equals the UFL energy of ``forms/`` (beam,
   end loads, line load, potential by every evaluation method) at the FE state
   it maps to, to round-off.
2. No potential: ⟨ΔL⟩ and sine-mode variances against the FE chain's exact
   Gibbs values (the linearised chain of ``analysis.references``), two supports ×
   two tensions, within 4 of the sampler's own block-averaged errors.
3. The independence proposal is accepted > 95 % at the main job's filament.
"""

import dataclasses

import dolfinx_solver  # noqa: F401  (before dolfinx)

import numpy as np
import pytest
from conftest import assert_within
from dolfinx import fem

from fenics_filament.ensemble.references import thermal_reference
from fenics_filament.ensemble.tasks import brownian_stepper
from fenics_filament.errors import SceneError
from fenics_filament.fe.coupling import PotentialCoupling
from fenics_filament.fe.linearisation import sine_mode_functionals
from fenics_filament.fe.system import LEFT, RIGHT, FilamentSystem
from fenics_filament.forms import reissner
from fenics_filament.potentials import EVALUATIONS, sample_field
from fenics_filament.potentials.parameters import paper_exponential_potential
from fenics_filament.sampling import (
    GaussianReference,
    PCNLChain,
    ReissnerChain,
    chain_statistics,
)
from fenics_filament.scene import main_scene, scene_from_mapping
from fenics_filament.theory import thermal
from fenics_filament.units import thermal_energy


def _scene(left, right, tension=1.0, temperature=293.0, force_y=0.0, moment=0.0, **extra):
    """4 µm, 20 elements (unless ``filament`` says otherwise); ``left_moment``, ``potential``."""
    left_table = {"type": left}
    if extra.get("left_moment"):
        left_table["moment"] = extra["left_moment"]
    table = {
        "filament": {"length": 4.0, "elements": 20, **extra.get("filament", {})},
        "supports": {
            "left": left_table,
            "right": {"type": right, "force": [tension, force_y], "moment": moment},
        },
        "environment": {"temperature": temperature},
        "time": {"dt": 0.01, "steps": 10},
        "output": {"xdmf": False},
    }
    if "potential" in extra:
        table["potential"] = extra["potential"]
    return scene_from_mapping(table)


def _set_state(system, index, nodal):
    """Write one filament's nodal (u_x, u_y, θ) (arclength order) into ``system.w``."""
    X = system.node_coordinates
    mine = np.flatnonzero(np.isclose(X[:, 1], system.filament.line_y(index)))
    mine = mine[np.argsort(X[mine, 0])]
    system.w.x.array[system.node_dofs[mine]] = nodal


def _ufl_energy(system, coupling):
    """Elastic − end-load work − line-load work (+ ∫V ds) of ``system.w``, from ``forms/``."""
    u, theta = system.split()
    work = reissner.end_load_work(system.left_load, u, theta, system.ds(LEFT))
    work += reissner.end_load_work(system.right_load, u, theta, system.ds(RIGHT))
    work += reissner.line_load_work(system.line_load, u, system.dx_nodal)
    total = fem.assemble_scalar(fem.form(system.stored_energy()))
    total -= fem.assemble_scalar(fem.form(work))
    return float(total) + (coupling.energy() if coupling is not None else 0.0)


SUPPORT_CASES = {
    "pinned-roller": dict(left="pinned", right="roller", moment=0.02, left_moment=-0.01),
    "pinned-free": dict(left="pinned", right="free", force_y=0.05),
    "clamped-free": dict(left="clamped", right="free", force_y=0.05, moment=0.03),
}


@pytest.mark.parametrize("evaluation", [None, *[e for e in EVALUATIONS if e != "auto"]])
@pytest.mark.parametrize("case", list(SUPPORT_CASES))
def test_energy_is_the_ufl_energy_of_the_fe_state(case, evaluation):
    """Two filaments in one system, hot random states (3× the thermal amplitudes, large
    shear and stretch), every load term: Σ of the sampler's U over the filaments equals
    the assembled UFL energy to 1e-12 of its largest part."""
    potential = None
    if evaluation is not None:
        table = paper_exponential_potential(length=4.0, count=2, spacing=3.0, seed=4)
        potential = {**table, "evaluation": evaluation}
    scene = _scene(
        tension=0.5,
        filament={"count": 2, "spacing": 3.0, "line_load": [0.01, -0.02]},
        **({"potential": potential} if potential else {}),
        **SUPPORT_CASES[case],
    )
    kT = thermal_energy(scene.environment.temperature)
    field = sample_field(scene.potential, 0) if potential else None
    system = FilamentSystem(scene.filament, scene.supports)
    coupling = PotentialCoupling(system, field) if field is not None else None
    rng = np.random.default_rng(3)
    total, scale = 0.0, 0.0
    for i in range(scene.filament.count):
        chain = ReissnerChain(scene.filament, scene.supports, kT, index=i, field=field)
        reference = GaussianReference(*chain.harmonic_reference())
        x = reference.mean + 3.0 * reference.sample(rng)
        z, _ = chain.constrain(x)
        mech, pot = chain.energy(z)
        _set_state(system, i, chain.fe_state(z))
        total += mech + pot
        scale = max(scale, abs(mech), abs(pot))
        assert np.allclose(chain.from_fe_state(chain.fe_state(z)), x, rtol=0, atol=1e-12)
        if chain.constraint == "rotation":
            assert abs(chain.fe_state(z)[-1, 1]) < 1e-14  # the roller met
    assert abs(_ufl_energy(system, coupling) - total) < 1e-12 * scale


def _run(chain, samples, burn_in, seed, modes=()):
    """pCNL from the reference mean, δ adapted in burn-in: (sampler, ΔL, u_n per sample)."""
    reference = GaussianReference(*chain.harmonic_reference())
    sampler = PCNLChain(reference, chain, reference.mean, np.random.default_rng(seed))
    states = []
    for k in range(burn_in + samples):
        accepted = sampler.propose()
        if k < burn_in:
            sampler.adapt(accepted, k)
        else:
            states.append(sampler.evaluation.z)
    states = np.array(states)
    dl = np.array([chain.excess_length(z) for z in states])
    s = np.linspace(0.0, chain.filament.length, chain.elements + 1)
    basis = 2.0 / chain.elements * np.sin(np.outer(modes, s) * np.pi / chain.filament.length)
    uy = np.array([chain.positions(z)[:, 1] for z in states]) - chain.origin[1]
    return sampler, dl, uy @ basis.T


@pytest.mark.parametrize("tension", [1.0, 10.0])
@pytest.mark.parametrize("supports", [("pinned", "roller"), ("clamped", "free")])
def test_no_potential_matches_the_chains_exact_gibbs_law(supports, tension):
    """⟨ΔL⟩ and ⟨u_n²⟩ (n = 1, 2, 5, 10) of 4 µm, 20 elements, against the FE chain's
    Gibbs values (K⁻¹ of ``thermal_reference``'s linearisation), each within 4 of the
    sampler's own block-averaged standard errors (20 000 proposals, fixed seed).

    Bias budget: the references are the harmonic chain's; the nonlinear corrections
    are of relative order ⟨φ²⟩ ≈ 2ΔL/L0. At 29.3 K this is < 1e-3, below 0.2 of the
    errors here (≈ 0.5 % of ⟨ΔL⟩); at room temperature it would be 1 %, about 2 of them.
    """
    modes = np.array([1, 2, 5, 10])
    scene = _scene(*supports, tension=tension, temperature=29.3)
    reference = thermal_reference(scene)
    stepper = brownian_stepper(scene, solver=scene.solver)
    K, _, free = stepper.linearisation()
    A = sine_mode_functionals(stepper.system, free, modes)
    gibbs_modes = np.einsum("ni,ij,nj->n", A, thermal.chain_gibbs_covariance(K, stepper.kT), A)
    chain = ReissnerChain(scene.filament, scene.supports, stepper.kT)
    sampler, dl, amplitudes = _run(chain, 20_000, 2_000, seed=11, modes=modes)
    est = chain_statistics([dl])
    assert_within(est, reference["chain_gibbs"], what="<dL>")
    assert est["stderr"] < 0.02 * reference["chain_gibbs"]  # sharp enough to mean something
    for i, n in enumerate(modes):
        mode = chain_statistics([amplitudes[:, i] ** 2])
        assert_within(mode, gibbs_modes[i], what=f"<u_{n}^2>")
    assert sampler.acceptance > 0.9


def test_independence_proposal_is_accepted_at_the_main_job_filament():
    """pCN at ρ = 0 (proposals drawn from the harmonic reference alone), the main job's
    filament (400 elements, τ = 1 pN, 293 K): accepted > 95 % of 2000 proposals (the
    binomial error of the rate is < 0.5 %)."""
    scene = main_scene()
    kT = thermal_energy(scene.environment.temperature)
    chain = ReissnerChain(scene.filament, scene.supports, kT)
    reference = GaussianReference(*chain.harmonic_reference())
    sampler = PCNLChain(
        reference, chain, reference.mean, np.random.default_rng(5), step=4.0, langevin=False
    )
    for _ in range(2000):
        sampler.propose()
    assert sampler.acceptance > 0.95


def test_refused_supports_name_the_field():
    kT = thermal_energy(293.0)
    pinned = _scene("pinned", "pinned", tension=0.0)
    with pytest.raises(SceneError, match="^supports: .*no closed form"):
        ReissnerChain(pinned.filament, pinned.supports, kT)
    slack = _scene("pinned", "roller", tension=1e-3)
    with pytest.raises(SceneError, match=r"^supports\.right\.force"):
        ReissnerChain(slack.filament, slack.supports, kT)
    fine = dataclasses.replace(slack.supports.right, force=(1.0, 0.0))
    ReissnerChain(slack.filament, dataclasses.replace(slack.supports, right=fine), kT)


def test_athermal_start_is_a_stationary_point_of_the_samplers_energy(tmp_path):
    """The second chain's start, the FE athermal equilibrium in realisation 0 (Newton's
    static solve), mapped to (θ, Γ): the gradient of the sampler's U along the roller's
    slice vanishes there to 1e-6 of the potential's gradient alone (measured 1e-8)."""
    from fenics_filament.ensemble.equilibrium import EquilibriumTask

    potential = paper_exponential_potential(length=4.0, count=2, spacing=3.0, seed=4)
    table = {
        "filament": {"length": 4.0, "elements": 20, "count": 2, "spacing": 3.0},
        "supports": {"right": {"type": "roller", "force": [0.5, 0.0]}},
        "potential": potential,
        "sampling": {"samples": 10, "chains": 2},
    }
    scene = scene_from_mapping(table)
    task = EquilibriumTask(scene, tmp_path)
    field = sample_field(task.potential, 0)
    for i, nodal in enumerate(task.athermal_states(field)):
        chain = task.filament_chain(i, field)
        z, R = chain.constrain(chain.from_fe_state(nodal))
        assert np.allclose(chain.fe_state(z), nodal, rtol=0, atol=1e-12)
        _, _, g_mech, g_pot, _, g_y = chain.energy_gradient(z)
        g = g_mech + g_pot
        along_slice = g - (g @ chain.angles) * g_y / R
        assert np.max(np.abs(along_slice)) < 1e-6 * np.max(np.abs(g_pot)), i
