"""Static equilibrium of a filament system, with adaptive load increments.

The loads (end forces and moments, line load, and whatever extra residual a
caller adds, e.g. a potential) are scaled by ``system.load_factor`` from 0
to 1. The full load is tried in ``solver.load_increments`` steps; an
increment whose Newton solve fails is undone and halved, up to
``solver.max_bisections`` times in a row.
"""

from dataclasses import asdict, dataclass

import numpy as np

from fenics_filament.beam import FilamentSystem
from fenics_filament.newton import NewtonFailure, nonlinear_problem, solve_checked
from fenics_filament.scene import Solver


@dataclass
class StaticResult:
    increments: int = 0  # load increments that converged
    bisections: int = 0  # failed increments that were halved
    newton_iterations: int = 0  # total over all converged increments

    def to_dict(self) -> dict:
        return asdict(self)


def static_residual(system: FilamentSystem, extra=None):
    """Residual of the static problem: internal minus external virtual work (+ extra)."""
    F = system.elastic_residual()
    external = system.external_work()
    if external is not None:
        F = F - external
    if extra is not None:
        F = F + extra
    return F


def solve_static(
    system: FilamentSystem, params: Solver, extra=None, J=None, name: str = "static"
) -> StaticResult:
    """Solve for equilibrium from the current state of ``system.w`` (the initial guess)."""
    problem = nonlinear_problem(
        static_residual(system, extra), system.w, system.bcs, params, name, J=J
    )
    result = StaticResult()
    saved = system.w.x.array.copy()
    reached, step = 0.0, 1.0 / params.load_increments
    failures_in_a_row = 0
    while reached < 1.0:
        target = min(1.0, reached + step)
        system.load_factor.value = target
        try:
            result.newton_iterations += solve_checked(problem)
        except NewtonFailure:
            system.w.x.array[:] = saved
            failures_in_a_row += 1
            result.bisections += 1
            if failures_in_a_row > params.max_bisections:
                system.load_factor.value = reached
                raise
            step /= 2
            continue
        failures_in_a_row = 0
        reached = target
        result.increments += 1
        saved[:] = system.w.x.array
        if not np.all(np.isfinite(saved)):
            raise FloatingPointError("static solve produced a non-finite state")
    return result
