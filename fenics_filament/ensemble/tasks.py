r"""The task a run plan asks for (`task_for`), and the tasks' public names in one place.

One module per task (the protocol they follow: `fenics_filament.ensemble.protocol`):

- `StaticTask` (`static_task`): no ``[time]``, no potential — one static equilibrium;
- `AthermalTask` (`athermal_task`): no ``[time]``, a potential — system ``k`` is
  the static equilibrium in realisation ``k`` (T = 0, "thermal part absent");
- `BrownianTask` (`brownian`, its reductions in `brownian_summary`): a ``[time]``
  section — system ``k`` is one Brownian trajectory, with or without a potential
  (realisation ``k``);
- `EquilibriumTask` (`equilibrium`): a ``[sampling]`` section — system ``k``
  sampled exactly from the FE Gibbs law (realisation ``k``).

The other names are re-exported for the demos, benchmarks and tests that import
them from here (`brownian_stepper`, `brownian_evaluation`, the summaries).
"""

from fenics_filament.ensemble.athermal_task import AthermalTask
from fenics_filament.ensemble.brownian import (
    TIMESERIES_UNITS,
    TWIN_ATOL,
    BrownianTask,
    brownian_stepper,
    twin_solver,
)
from fenics_filament.ensemble.brownian_summary import (
    EQUIPARTITION_BANDS,
    combine_brownian,
    combine_record,
    control_variate_summary,
    local_tension_equipartition,
    record_statistics,
)
from fenics_filament.ensemble.equilibrium import EquilibriumTask
from fenics_filament.ensemble.protocol import Interrupted
from fenics_filament.ensemble.references import add_unresolved_modes
from fenics_filament.ensemble.static_task import StaticTask
from fenics_filament.plan import RunPlan, as_plan
from fenics_filament.potentials import brownian_evaluation, sample_field
from fenics_filament.scene import Scene

__all__ = [
    "EQUIPARTITION_BANDS",
    "TIMESERIES_UNITS",
    "TWIN_ATOL",
    "AthermalTask",
    "BrownianTask",
    "EquilibriumTask",
    "Interrupted",
    "StaticTask",
    "add_unresolved_modes",
    "brownian_evaluation",
    "brownian_stepper",
    "combine_brownian",
    "combine_record",
    "control_variate_summary",
    "local_tension_equipartition",
    "record_statistics",
    "sample_field",
    "task_for",
    "twin_solver",
]


def task_for(plan: RunPlan | Scene, out):
    """The task a run plan (or a scene, resolved here) asks for."""
    plan = as_plan(plan)
    if plan.mode == "equilibrium":
        # The potential's evaluation is the plan's: resolved once, not searched again.
        return EquilibriumTask(plan.scene_for_run(), out)
    if plan.mode == "static":
        return StaticTask(plan.scene, out)
    if plan.mode == "athermal":
        return AthermalTask(plan.scene, out)
    return BrownianTask(plan, out)
