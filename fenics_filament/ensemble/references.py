r"""The references a run's summary carries, for the ensemble's tasks.

- `thermal_reference`, `unresolved_modes`: the Brownian references of a run plan
  (`fenics_filament.analysis.references`);
- `add_unresolved_modes`: a summary with the unresolved modes' correction, as the
  Brownian and the equilibrium tasks add it.
"""

from fenics_filament.analysis.references import thermal_reference, unresolved_modes
from fenics_filament.io.scene import Scene
from fenics_filament.plan import RunPlan

__all__ = ["add_unresolved_modes", "thermal_reference", "unresolved_modes"]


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
