r"""The references a run is compared with: analytic ⟨ΔL⟩ and the deviation from them.

One module for every reference the summaries carry, numpy only (no dolfinx):

- `thermal_reference`: a Brownian run without a potential — the exact
  stationary ⟨ΔL⟩ of the time scheme on the linearised FE chain, the chain's
  Gibbs value and continuum equipartition;
- `unresolved_modes`: the equilibrium ⟨ΔL⟩ of the modes the mesh does not carry;
- `athermal_reference`: an athermal ensemble in a quenched potential —
  the theory module's exact mode sum for the sampled ensemble, beside the
  paper's printed limits;
- `deviation`: (measured − reference) in units of an error bar.

Only the theory module (`fenics_filament.theory`) computes. The FE chain the
stepper really solves is assembled where finite elements live
(`fenics_filament.physics.linearised_chain.linearised_chain`) and passed in as
``linearise``; `fenics_filament.ensemble.references` joins the two for a run.
"""

from collections.abc import Callable

import numpy as np

from fenics_filament.plan import as_plan
from fenics_filament.potentials import sample_field
from fenics_filament.scene import Scene, fixes_rigid_motion
from fenics_filament.schemes import ImplicitEulerGibbs
from fenics_filament.theory import ensemble as theory_ensemble
from fenics_filament.theory import strong_tension, thermal
from fenics_filament.theory.ensemble import THEORY_MODES


def deviation(measured: float, reference: float, error: float) -> float:
    """(measured − reference) / error: the deviation in units of the error bar."""
    return (measured - reference) / error if error > 0 else float("nan")


#: What the linearised chain cannot show for implicit_euler_gibbs (its scheme's
#: ``known_bias``, `fenics_filament.schemes.ImplicitEulerGibbs`).
FROZEN_MODE_METRIC_EFFECT = ImplicitEulerGibbs.known_bias


def thermal_reference(plan, linearise: Callable) -> dict | None:
    r"""The analytic ⟨ΔL⟩ a V0 = 0 Brownian run of ``plan`` should reproduce.

    ``plan``: the run's `fenics_filament.plan.RunPlan` (or a scene, resolved here);
    its scheme, Δt, drag and k_BT are the run's. ``linearise``: plan → its
    linearised chain (``static``, ``size``, and scipy ``K``, ``C``, ``G`` or None
    beyond ``MAX_CHAIN_DOFS``:
    `fenics_filament.physics.linearised_chain.linearised_chain`), called only
    when the scene has a reference.

    For filaments with no potential, linearised about their static
    equilibrium (end loads only): ⟨ΔL⟩ per filament from

    - ``chain_scheme``: the exact stationary mean of the scheme that runs
      (``plan.scheme``, its `chain_reference`) on the FE chain the stepper
      assembles — what the run must match within its error bar: ``chain_gibbs``
      for ``implicit_euler_gibbs`` and ``midpoint`` (docs/dynamics.md, Eqs. (D13),
      (D15)), ``chain_implicit_euler`` for ``implicit_euler``;
    - ``chain_implicit_euler``: the exact stationary mean of implicit Euler at
      the scene's Δt for that chain
      (`fenics_filament.theory.thermal.implicit_euler_mean_quadratic`);
    - ``chain_gibbs``: the same chain's Boltzmann mean (Δt → 0);
    - ``continuum``: equipartition, ΔL_T = Σ k_BT / (2(κ z_n² + τ))
      (`fenics_filament.theory.thermal.thermal_excess_length`), for a
      pinned–roller filament under a tension τ = ``scene.end_tension`` > 0;
    - ``known_bias`` (a scheme that has one, ``scheme.known_bias``:
      ``implicit_euler_gibbs``'s frozen-mode metric effect): what the linearised
      chain cannot show, in words.

    Each includes the static ΔL (the axial stretch −τL0/EA). None for a scene
    with a potential or at T = 0. The linearised chain has a stationary
    distribution only if it is stable, so ``{"note": reason}`` (no values)
    when the supports leave a rigid-body motion free (free–free,
    pinned–free, roller–free, …) or the stiffness K about the static state
    is not positive definite (e.g. a roller compressed beyond buckling).
    Sparse and banded throughout (``theory.thermal.*_sparse``): O(n b) memory
    and O(n² b) time for n dofs of one filament and half-bandwidth b (0.2 s at
    400 elements, 14 s at 4000); beyond ``theory.thermal.MAX_CHAIN_DOFS`` dofs
    the reference is skipped with a note.
    """
    plan = as_plan(plan)
    scene = plan.scene
    if scene.potential is not None or scene.environment.temperature == 0 or scene.is_static:
        return None
    left, right = scene.supports.left, scene.supports.right
    if not fixes_rigid_motion(left, right):
        return {
            "note": f"no reference: supports left={left.type}, right={right.type} leave a "
            "rigid-body motion free (no stationary distribution of the linearised chain)"
        }
    chain = linearise(plan)
    static = chain.static
    scheme, kT = plan.scheme, plan.kT
    if chain.K is None:
        return {
            "note": f"no reference: {chain.size} dofs per filament exceed "
            f"{thermal.MAX_CHAIN_DOFS} (the chain's O(n^2) trace would dominate the run)",
            "static": static,
        }
    K, C, G = chain.K, chain.C, chain.G
    try:
        gibbs = static + thermal.chain_gibbs_mean_quadratic_sparse(K, G, kT)
    except np.linalg.LinAlgError:
        return {
            "note": "no reference: the stiffness linearised about the static state is not "
            "positive definite (compressed beyond buckling?)",
            "static": static,
        }
    euler = static + thermal.implicit_euler_mean_quadratic_sparse(K, C, G, kT, scheme.dt)
    values = {"chain_gibbs": gibbs, "chain_implicit_euler": euler}
    out = {
        "scheme": scheme.name,
        "static": static,
        # The exact stationary mean of the scheme that ran: what the run must match
        # (its own reference where it is none of the two above).
        "chain_scheme": values[scheme.reference_name]
        if scheme.reference_name in values
        else static + scheme.chain_reference(K, C, G, kT),
        **values,
        "note": "per filament, V0 = 0, linearised about the static state; chain_scheme: the "
        "exact stationary mean of the time scheme run (implicit_euler_gibbs and midpoint: "
        "the chain's Gibbs value, docs/dynamics.md Eqs. (D13), (D15); implicit_euler: its "
        "finite-dt mean)",
    }
    if scheme.known_bias is not None:
        out["known_bias"] = scheme.known_bias
    tau = scene.end_tension
    if left.type == "pinned" and tau is not None and tau > 0:
        out["continuum"] = static + thermal.thermal_excess_length(
            scene.filament.length, scene.filament.bending_stiffness, tau, kT
        )
    return out


def convention(params, line_y: float) -> str:
    """``edge`` (sine box edge, Eq. force-variance), ``bulk`` (sine interior), ``periodic``."""
    if params.boundary == "periodic":
        return "periodic"
    y0, ly = params.origin[1], params.box[1]
    return "edge" if np.isclose(line_y, y0) or np.isclose(line_y, y0 + ly) else "bulk"


def athermal_reference(scene: Scene) -> dict:
    """Exact mean ΔL of the sampled ensemble per filament line, beside the paper's limits."""
    f, p = scene.filament, scene.potential
    tau = scene.end_tension
    kappa = f.bending_stiffness
    out = {
        "bending_stiffness": kappa,
        "tension": tau,
        "modes": THEORY_MODES,
        "method": "theory.ensemble.mean_excess_length: exact finite-mode sum for the "
        "sampled ensemble (box, cut-off), linear response, thermal part absent",
    }
    if tau is None or tau < 0:
        out["note"] = "theory needs a right roller with tension τ >= 0"
        return out
    lines = []
    for y in (f.line_y(i) for i in range(f.count)):
        lines.append(
            {
                "line_y": y,
                "convention": convention(p, y),
                "mean_excess_length": theory_ensemble.mean_excess_length(
                    p, f.length, kappa, tau, THEORY_MODES, line_y=y, x_start=f.origin[0]
                ),
            }
        )
    out["lines"] = lines
    out["mean_excess_length"] = float(np.mean([line["mean_excess_length"] for line in lines]))
    if p.kind == "force_controlled":
        V0, xi, L0 = p.amplitude, p.correlation_length, f.length
        paper = {"convention": "edge (sine box edge, continuum Ly → ∞, no cut-off)"}
        paper["exact_sum_continuum"] = strong_tension.excess_length_strong_tension(
            L0, kappa, tau, V0, xi, convention="box-edge"
        )
        if tau > 0:
            paper["equation"] = "Delta-L-large-tension"
            paper["limit"] = strong_tension.excess_length_large_tension(L0, tau, V0, xi)
        else:
            paper["equation"] = "Delta-L-large-bending"
            paper["limit"] = strong_tension.excess_length_large_bending(L0, kappa, V0, xi)
        out["paper"] = paper
    return out


def unresolved_modes(
    plan, reference: dict | None = None, linearise: Callable | None = None
) -> dict | None:
    r"""The equilibrium ⟨ΔL⟩ of the modes the mesh does not carry, and when it may be added.

    The chain's Gibbs ⟨ΔL⟩ falls short of the continuum because a mesh of N
    elements has no bending modes beyond n ≈ N. In equilibrium the
    unresolved modes are independent of the resolved ones, so their exact
    contribution, ``continuum − chain_gibbs`` of the filament at V0 = 0
    (`thermal_reference`), is added to a measured ⟨ΔL⟩ to estimate the
    continuum answer. With a potential this holds while the potential's
    curvature k is negligible against the bending stiffness of the first
    unresolved mode, κ z_{N+1}⁴ (z_n = nπ/L0): ``validity`` = k / (κ z_{N+1}⁴),
    with k the largest |∂²V/∂y²| of realisation 0 at the filaments' nodes
    (must be ≪ 1). None when no continuum reference exists (T = 0, no
    pinned–roller under tension). ``reference``: the `thermal_reference`
    of the run without its potential, if already computed; else it is made with
    ``linearise`` (as in `thermal_reference`). ``plan``: the run's
    `fenics_filament.plan.RunPlan` (or a scene, resolved here).
    """
    plan = as_plan(plan)
    scene = plan.scene
    if scene.is_static or scene.environment.temperature == 0:
        return None
    ref = reference
    if ref is None:
        if linearise is None:
            raise ValueError("unresolved_modes: without a reference, linearise is needed")
        ref = thermal_reference(plan.without_potential(), linearise)
    if ref is None or "continuum" not in ref or "chain_gibbs" not in ref:
        return None
    f = scene.filament
    out = {
        "correction": ref["continuum"] - ref["chain_gibbs"],
        "static": ref["static"],
        "note": "continuum - chain_gibbs at V0 = 0: the equilibrium <ΔL> of the modes n > N "
        "the mesh does not carry; excess_length.mean_with_unresolved_modes adds it; static: "
        "the ΔL of the static state of the end loads (its elastic stretch), in both",
    }
    if scene.potential is not None:
        z = (f.elements + 1) * np.pi / f.length
        x = f.origin[0] + np.linspace(0.0, f.length, f.elements + 1)
        points = np.concatenate(
            [np.column_stack([x, np.full_like(x, f.line_y(i))]) for i in range(f.count)]
        )
        _, _, hessian = sample_field(scene.potential, 0).evaluate(points)
        curvature = float(np.max(np.abs(hessian[:, 1, 1])))
        out["potential_curvature"] = curvature
        out["validity"] = curvature / (f.bending_stiffness * z**4)
        out["note"] += "; validity = potential curvature / (κ z_{N+1}^4), must be << 1"
    return out
