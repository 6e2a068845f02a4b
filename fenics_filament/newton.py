"""PETSc SNES set-up shared by every nonlinear solve, with checked convergence.

Each problem gets a unique ``petsc_options_prefix``; every solve checks the
converged reason, so a failed Newton solve never passes silently (see
DOLFINX-0.11-NOTES.md: a failure is otherwise silent and later solves give
NaN).
"""

import itertools

from petsc4py import PETSc

import dolfinx.fem.petsc

from fenics_filament.scene import Solver

_counter = itertools.count()


class NewtonFailure(RuntimeError):
    """A Newton solve that did not converge."""

    def __init__(self, prefix: str, reason: int, iterations: int, residual: float):
        self.reason = reason
        self.iterations = iterations
        self.residual = residual
        name = _REASONS.get(reason, str(reason))
        super().__init__(
            f"Newton solve {prefix!r} failed: {name} after {iterations} iterations, "
            f"residual norm {residual:.3e}"
        )


_REASONS = {v: k for k, v in vars(PETSc.SNES.ConvergedReason).items() if isinstance(v, int)}


def snes_options(params: Solver) -> dict:
    """Newton with full steps and a direct (LU) linear solve."""
    return {
        "snes_type": "newtonls",
        "snes_linesearch_type": "basic",
        "snes_rtol": params.rtol,
        "snes_atol": params.atol,
        "snes_stol": params.stol,
        "snes_max_it": params.max_iterations,
        "snes_divergence_tolerance": "unlimited",
        "ksp_type": "preonly",
        "pc_type": "lu",
    }


def unique_prefix(name: str) -> str:
    """A fresh PETSc options prefix, e.g. ``ff_static_3_``."""
    return f"ff_{name}_{next(_counter)}_"


def nonlinear_problem(F, w, bcs, params: Solver, name: str, J=None):
    """A :class:`dolfinx.fem.petsc.NonlinearProblem` with the project's SNES options."""
    return dolfinx.fem.petsc.NonlinearProblem(
        F,
        w,
        bcs=bcs,
        J=J,
        petsc_options_prefix=unique_prefix(name),
        petsc_options=snes_options(params),
    )


def solve_checked(problem) -> int:
    """Solve and return the Newton iteration count; raise :class:`NewtonFailure` on failure."""
    problem.solve()
    snes = problem.solver
    reason = snes.getConvergedReason()
    iterations = snes.getIterationNumber()
    if reason <= 0:
        raise NewtonFailure(snes.getOptionsPrefix(), reason, iterations, snes.getFunctionNorm())
    return iterations
