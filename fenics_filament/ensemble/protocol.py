r"""What the ensemble runner runs: the task protocol, and the stop a task raises.

A task turns the physics (`fenics_filament.physics`) into per-system results
and an ensemble summary; the runner (`fenics_filament.ensemble.runner`) deals
its systems over MPI ranks, stores each finished system, checkpoints, resumes
and gathers. Every task has

- ``mode``: its name in the summary (``static``, ``athermal``, ``brownian``,
  ``equilibrium``);
- ``systems``: how many systems the run has;
- ``units(k)``: the progress units of system ``k`` (its time steps, proposals, or 1);
- ``run(k, ctx)``: the result of system ``k``, a JSON-ready dict (raises
  `Interrupted` after a checkpoint when the run is asked to stop);
- ``summarise(results)``: on rank 0, the summary's mode-specific part,
  references included.

The tasks: `fenics_filament.ensemble.static_task.StaticTask`,
`fenics_filament.ensemble.athermal_task.AthermalTask`,
`fenics_filament.ensemble.brownian.BrownianTask`,
`fenics_filament.ensemble.equilibrium.EquilibriumTask`; `task_for`
(`fenics_filament.ensemble.tasks`) chooses one.
"""

from typing import Protocol


class Interrupted(Exception):
    """The run was asked to stop (signal or step budget) after a checkpoint."""


class Task(Protocol):
    """One kind of run: ``systems`` systems, each run to a JSON-ready result."""

    mode: str
    systems: int

    def units(self, k: int) -> int: ...

    def run(self, k: int, ctx) -> dict: ...

    def summarise(self, results: list[dict]) -> dict: ...
