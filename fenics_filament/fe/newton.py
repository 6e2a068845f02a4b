"""PETSc SNES set-up shared by every nonlinear solve, with checked convergence.

Each problem gets a unique ``petsc_options_prefix``; every solve checks the
converged reason, so a failed Newton solve never passes silently: in DOLFINx
0.11 a failed SNES solve raises nothing unless asked to
(``snes_error_if_not_converged`` or a check of ``getConvergedReason() > 0``),
and after one silent failure later solves quietly give NaN in 0 iterations.
"""

import itertools

from petsc4py import PETSc

import dolfinx.fem.petsc
import numpy as np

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
    """Newton with full steps and a direct (LU) linear solve in the natural ordering, refined once.

    The dofs of a filament are numbered along it, (u_x, u_y, θ) per node, so the
    Newton matrix is banded (half-bandwidth 5) in its own order: LU in the
    natural ordering makes no fill-in, where PETSc's default nested dissection
    adds 64 % more nonzeros (docs/throughput.md).
    """
    return {
        "snes_type": "newtonls",
        "snes_linesearch_type": "basic",
        "snes_rtol": params.rtol,
        "snes_atol": params.atol,
        "snes_stol": 0.0,
        "snes_max_it": params.max_iterations,
        "snes_divergence_tolerance": "unlimited",
        # LU of the block (BAIJ) matrix plus one step of iterative refinement: PETSc's
        # block LU leaves a relative error of ~4e-4 on this matrix (EA, GA_s and EI
        # in one 3 × 3 node block, inverted without pivoting), one refinement brings
        # it to the AIJ LU's ~2e-7, for a residual and a triangular solve.
        "ksp_type": "richardson",
        "ksp_max_it": 2,
        "ksp_norm_type": "none",
        "pc_type": "lu",
        "pc_factor_mat_ordering_type": "natural",
    }


def unique_prefix(name: str) -> str:
    """A fresh PETSc options prefix, e.g. ``ff_static_3_``."""
    return f"ff_{name}_{next(_counter)}_"


def convergence_test(params: Solver):
    """SNES convergence test: residual (absolute or relative) or an absolute step.

    PETSc's own step test is relative to ‖x‖, which is useless about the
    undeformed state (x ≈ 0), and the residual of this beam has a round-off
    floor of about eps·EA·√(dofs) (1e-10 pN and more) that a fixed absolute
    residual tolerance may not reach. A Newton step below ``xtol`` in the
    max norm (µm, rad) is converged: the error after it is of its square.
    """
    Reason = PETSc.SNES.ConvergedReason
    state = {"fnorm0": None}

    def test(snes, iteration, norms):
        _, _, fnorm = norms
        if iteration == 0:
            state["fnorm0"] = fnorm
        if fnorm != fnorm:
            return Reason.DIVERGED_FNORM_NAN
        if fnorm <= params.atol:
            return Reason.CONVERGED_FNORM_ABS
        if iteration > 0 and fnorm <= params.rtol * state["fnorm0"]:
            return Reason.CONVERGED_FNORM_RELATIVE
        if iteration > 0 and snes.getSolutionUpdate().norm(PETSc.NormType.INFINITY) <= params.xtol:
            return Reason.CONVERGED_SNORM_RELATIVE
        if iteration >= params.max_iterations:
            return Reason.DIVERGED_MAX_IT
        return Reason.ITERATING

    return test


class RotationLimit:
    r"""Newton globalisation: shorten a Newton step that turns any rotation dof too far.

    Registered as the line search's pre-check, it scales the whole Newton step
    `\delta w` by `\min(1, \theta_{max}/\max_i|\delta\theta_i|)`
    before it is applied. Near a converged state the steps are small and
    nothing changes (quadratic convergence is kept); far from it, where the
    linearisation of `\cos\theta, \sin\theta` is meaningless
    (a step of more than ~0.5 rad), the iterate walks towards the solution
    instead of jumping to an arbitrary winding and diverging. Measured on a
    5 µm filament at 100× room temperature (docs/stress.md): implicit Euler
    from failure after six substep halvings to 300 of 300 steps.
    `count` is the number of shortened steps (the runs report it).
    """

    def __init__(self, rotation_dofs: np.ndarray, max_step: float):
        self.rotation_dofs = np.asarray(rotation_dofs, dtype=np.int32)
        self.max_step = float(max_step)
        self.count = 0

    def __call__(self, x, y, *args) -> None:
        step = y.array
        largest = np.abs(step[self.rotation_dofs]).max(initial=0.0)
        if largest > self.max_step:
            step *= self.max_step / largest
            self.count += 1


def nonlinear_problem(F, w, bcs, params: Solver, name: str, J=None):
    """A `dolfinx.fem.petsc.NonlinearProblem` with the project's SNES options.

    The Newton matrix is a block AIJ matrix (``baij``) of the (u_x, u_y, θ) node
    blocks: assembly inserts four 3 × 3 blocks per element instead of 36 entries
    (PETSc's AIJ insertion, a search per entry, was most of the Jacobian's cost:
    143 → 79 µs at 400 elements), and PETSc's LU works on the blocks.
    """
    problem = dolfinx.fem.petsc.NonlinearProblem(
        F,
        w,
        bcs=bcs,
        J=J,
        kind="baij",
        petsc_options_prefix=unique_prefix(name),
        petsc_options=snes_options(params),
    )
    problem.solver.setConvergenceTest(convergence_test(params))
    return problem


def solve_checked(problem) -> int:
    """Solve and return the Newton iteration count; raise `NewtonFailure` on failure."""
    problem.solve()
    snes = problem.solver
    reason = snes.getConvergedReason()
    iterations = snes.getIterationNumber()
    if reason <= 0:
        raise NewtonFailure(snes.getOptionsPrefix(), reason, iterations, snes.getFunctionNorm())
    return iterations
