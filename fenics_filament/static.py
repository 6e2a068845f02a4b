"""Static equilibrium of a filament system, with adaptive load increments.

Loads are applied in two stages, because the order matters for Newton:

1. the end loads (forces, moments; ``system.load_factor`` from 0 to 1) on
   their own, so that a tension is in the tangent stiffness before any
   transverse load acts: the unloaded straight beam's tangent has no
   geometric stiffness, and its linear response to a transverse load can be
   orders of magnitude too large;
2. the body loads (line load: ``system.body_factor`` from 0 to 1) together
   with any ``extra`` residual term (e.g. a potential, which enters at full
   strength).

Each stage is tried in ``solver.load_increments`` steps; an increment whose
Newton solve fails is undone and halved, up to ``solver.max_bisections``
times in a row.
"""

from dataclasses import asdict, dataclass

import numpy as np
import ufl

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


def static_residual(system: FilamentSystem, extra=None, end_loads=True, body_loads=True):
    """Residual of the static problem: internal minus external virtual work (+ extra)."""
    F = system.elastic_residual()
    for on, work in ((end_loads, system.end_load_work()), (body_loads, system.body_load_work())):
        if on and work is not None:
            F = F - work
    if extra is not None:
        F = F + extra
    return F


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


def static_problem(
    system: FilamentSystem,
    params: Solver,
    name,
    extra=None,
    extra_jacobian=None,
    end_loads=True,
    body_loads=True,
):
    """The nonlinear problem of the static equilibrium.

    The loads are dead, so the tangent is the beam's (``params.tangent``:
    the MIP tangent :meth:`FilamentSystem.elastic_jacobian`, or UFL's
    derivative of the residual) plus that of ``extra``: ``extra_jacobian``
    when given (for terms whose state dependence UFL cannot see), else UFL's
    derivative of ``extra``.
    """
    F = static_residual(system, extra, end_loads=end_loads, body_loads=body_loads)
    if params.tangent == "consistent":
        J = ufl.derivative(system.elastic_residual(), system.w, ufl.TrialFunction(system.W))
    else:
        J = system.elastic_jacobian()
    if extra_jacobian is not None:
        J = J + extra_jacobian
    elif extra is not None:
        J = J + ufl.derivative(extra, system.w, ufl.TrialFunction(system.W))
    problem = nonlinear_problem(F, system.w, system.bcs, params, name, J=J)
    if params.tangent == "mip":
        system.attach_section_force_update(problem)
    return problem


class StaticSolver:
    """Static equilibrium of ``system``, compiled once, solvable many times.

    ``extra``/``extra_jacobian``: an additional residual term and its tangent
    (e.g. a potential); ``extra_scale``: a Constant that multiplies ``extra``
    and is ramped with the body loads (None: ``extra`` acts at full strength);
    ``configure(problem)``: called once on the stage-2 problem (e.g. to attach
    a potential coupling to its SNES).

    Every :meth:`solve` starts from the same state: the equilibrium under the
    end loads alone (stage 1, computed once from the state ``system.w`` holds
    at the first solve), or that initial state itself when there is no
    stage 1. So repeated solves (one per potential realisation, say) do not
    depend on each other.
    """

    def __init__(
        self,
        system: FilamentSystem,
        params: Solver,
        extra=None,
        extra_jacobian=None,
        extra_scale=None,
        configure=None,
        name: str = "static",
    ):
        self.system = system
        self.params = params
        has_end = system.end_load_work() is not None
        has_body = system.body_load_work() is not None or extra is not None
        self.stage1 = (
            static_problem(system, params, f"{name}_ends", body_loads=False)
            if has_end and has_body
            else None
        )
        self.problem = static_problem(system, params, name, extra, extra_jacobian)
        if configure is not None:
            configure(self.problem)
        if has_body:
            self.factors = [system.body_factor] + ([extra_scale] if extra_scale is not None else [])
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
    extra=None,
    extra_jacobian=None,
    name: str = "static",
) -> StaticResult:
    """Solve for equilibrium once, starting from the current ``system.w`` (the initial guess).

    See :class:`StaticSolver`; the statistics include both stages.
    """
    solver = StaticSolver(system, params, extra, extra_jacobian, name=name)
    solver.prestate()
    result = solver.solve()
    for field in ("increments", "bisections", "newton_iterations"):
        setattr(result, field, getattr(result, field) + getattr(solver.prestate_result, field))
    return result
