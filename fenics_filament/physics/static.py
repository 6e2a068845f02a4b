"""Static equilibrium of a filament system, with adaptive load increments.

Loads are applied in two stages, because the order matters for Newton:

1. the end loads (forces, moments; ``system.load_factor`` from 0 to 1) on
   their own, so that a tension is in the tangent stiffness before any
   transverse load acts: the unloaded straight beam's tangent has no
   geometric stiffness, and its linear response to a transverse load can be
   orders of magnitude too large;
2. the body loads (line load: ``system.body_factor`` from 0 to 1) together
   with a potential (its ``scale`` ramped alongside).

Each stage is tried in ``solver.load_increments`` steps; an increment whose
Newton solve fails is undone and halved, up to ``solver.max_bisections``
times in a row.
"""

from dataclasses import asdict, dataclass

import numpy as np

from fenics_filament.fe.coupling import PotentialCoupling
from fenics_filament.fe.newton import NewtonFailure, solve_checked
from fenics_filament.fe.problem import static_problem
from fenics_filament.fe.system import FilamentSystem
from fenics_filament.scene import Solver


@dataclass
class StaticResult:
    increments: int = 0  # load increments that converged
    bisections: int = 0  # failed increments that were halved
    newton_iterations: int = 0  # total over all converged increments

    def to_dict(self) -> dict:
        return asdict(self)


def ramp(problem, factors, system: FilamentSystem, params: Solver, result: StaticResult) -> None:
    """Raise the Constants ``factors`` together from 0 to 1 in adaptive increments.

    ``params.load_increments`` steps; a failed increment is undone and halved,
    up to ``params.max_bisections`` times in a row. A halved increment is
    kept for the rest of the ramp: doubling it again after each success cost
    4x the failures of the consistent tangent on the full-circle benchmark
    (8 instead of 2 bisections, twice the time; the MIP tangent never failed).
    """
    saved = system.w.x.array.copy()
    reached, step = 0.0, 1.0 / params.load_increments
    failures_in_a_row = 0
    while reached < 1.0:
        target = min(1.0, reached + step)
        for factor in factors:
            factor.value = target
        try:
            result.newton_iterations += solve_checked(problem)
        except NewtonFailure:
            system.w.x.array[:] = saved
            failures_in_a_row += 1
            result.bisections += 1
            if failures_in_a_row > params.max_bisections:
                for factor in factors:
                    factor.value = reached
                raise
            step /= 2
            continue
        failures_in_a_row = 0
        reached = target
        result.increments += 1
        saved[:] = system.w.x.array
        if not np.all(np.isfinite(saved)):
            raise FloatingPointError("static solve produced a non-finite state")


class StaticSolver:
    """Static equilibrium of ``system``, compiled once, solvable many times.

    ``coupling``: a potential (`PotentialCoupling`)
    whose ``scale`` is ramped with the body loads in stage 2;
    ``potential_hessian``: use the potential's Hessian in the tangent (the
    consistent linearisation; False only to measure what it buys);
    ``monitor(snes, iteration, norm)``: a SNES monitor on the stage-2 problem.

    Every `solve` starts from the same state: the equilibrium under the
    end loads alone (stage 1, computed once from the state ``system.w`` holds
    at the first solve), or that initial state itself when there is no
    stage 1. So repeated solves (one per potential realisation, say) do not
    depend on each other.
    """

    def __init__(
        self,
        system: FilamentSystem,
        params: Solver,
        coupling: PotentialCoupling | None = None,
        potential_hessian: bool = True,
        monitor=None,
        name: str = "static",
    ):
        self.system = system
        self.params = params
        has_end = system.end_load_work() is not None
        has_body = system.body_load_work() is not None or coupling is not None
        self.stage1 = (
            static_problem(system, params, f"{name}_ends", body_loads=False)
            if has_end and has_body
            else None
        )
        self.problem = static_problem(
            system, params, name, coupling, potential_hessian=potential_hessian, monitor=monitor
        )
        if has_body:
            self.factors = [system.body_factor] + ([coupling.scale] if coupling else [])
        else:
            self.factors = [system.load_factor]
        self.prestate_result = StaticResult()
        self._prestate = None

    def prestate(self) -> np.ndarray:
        """The state every solve starts from (stage 1 solved on first use)."""
        if self._prestate is None:
            system = self.system
            if self.stage1 is not None:
                system.body_factor.value = 0.0
                ramp(self.stage1, [system.load_factor], system, self.params, self.prestate_result)
            self._prestate = system.w.x.array.copy()
        return self._prestate

    def solve(self) -> StaticResult:
        """Ramp the loads of stage 2 from the prestate; return the statistics."""
        start = self.prestate()
        self.system.w.x.array[:] = start
        if self.stage1 is not None:
            self.system.load_factor.value = 1.0
        result = StaticResult()
        ramp(self.problem, self.factors, self.system, self.params, result)
        return result


def solve_static(
    system: FilamentSystem,
    params: Solver,
    coupling: PotentialCoupling | None = None,
    name: str = "static",
) -> StaticResult:
    """Solve for equilibrium once, starting from the current ``system.w`` (the initial guess).

    See `StaticSolver`; the statistics include both stages.
    """
    solver = StaticSolver(system, params, coupling, name=name)
    solver.prestate()
    result = solver.solve()
    for field in ("increments", "bisections", "newton_iterations"):
        setattr(result, field, getattr(result, field) + getattr(solver.prestate_result, field))
    return result
