r"""The references a run's summary carries: the linearised FE chain evaluated in numpy.

`thermal_reference` and `unresolved_modes` of a run plan join the two halves of
a Brownian reference: the chain the stepper solves, linearised about the static
state (`fenics_filament.physics.linearised_chain`, dolfinx), and the numpy
evaluation of its exact statistics (`fenics_filament.analysis.references`).
`add_unresolved_modes` adds the unresolved modes' correction to a summary, as
the Brownian and the equilibrium tasks do.
"""

from fenics_filament.analysis import references
from fenics_filament.physics.linearised_chain import linearised_chain
from fenics_filament.plan import RunPlan
from fenics_filament.scene import Scene


def thermal_reference(plan: RunPlan | Scene) -> dict | None:
    """`fenics_filament.analysis.references.thermal_reference` of ``plan`` (or a scene,
    resolved here) on its linearised FE chain (`linearised_chain`)."""
    return references.thermal_reference(plan, linearised_chain)


def unresolved_modes(plan: RunPlan | Scene, reference: dict | None = None) -> dict | None:
    """`fenics_filament.analysis.references.unresolved_modes` of ``plan``; without
    ``reference``, the `thermal_reference` of the plan without its potential is made."""
    return references.unresolved_modes(plan, reference, linearise=linearised_chain)


def add_unresolved_modes(summary: dict, plan: RunPlan | Scene, reference: dict | None) -> dict:
    """``summary`` with ``theory.unresolved_modes``, ``excess_length.mean_with_unresolved_modes``.

    Where `unresolved_modes` has a correction for ``plan`` (a plan or a scene; ``reference``: its
    `thermal_reference` without a potential, if made); never raises (a failure is
    recorded as ``{"error": …}`` and nothing is added).
    """
    try:
        scene = plan.scene if isinstance(plan, RunPlan) else plan
        unresolved = unresolved_modes(
            plan, reference if scene.potential is None and reference else None
        )
    except Exception as exc:  # noqa: BLE001
        unresolved = {"error": f"unresolved_modes failed: {exc!r}"}
    if unresolved is not None and "correction" in unresolved:
        summary.setdefault("theory", {})["unresolved_modes"] = unresolved
        el = summary["excess_length"]
        el["mean_with_unresolved_modes"] = el["mean"] + unresolved["correction"]
    return summary
