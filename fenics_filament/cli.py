"""The fenics-filament command line.

fenics-filament run [SCENE] --out DIR runs a scene (the built-in main job
when SCENE is omitted); fenics-filament check SCENE validates one, prints it
resolved and estimates its memory and time, compiling nothing (check
--references adds the analytic references of a thermal scene: it builds the FE
chain); fenics-filament merge DIR ... --out
DIR combines the slices of a job array (run --systems A:B) into the summary
one run of every system would have written.

The command line owns what only a terminal needs: the progress bar (the
systems of every rank), the result block at the end of a run
(fenics_filament.io.console), the memory guard (fenics_filament.estimate)
and the SIGINT/SIGTERM handling (a signal finishes the current step, writes
checkpoints and stops; --resume continues). Every error is one line on
stderr: exit code 2 for a problem with the input (scene, paths, flags,
memory), 1 for a run that failed or stopped; FENICS_FILAMENT_DEBUG=1 shows
the traceback of an unexpected error instead.
"""

import argparse
import errno
import os
import signal
import sys

from fenics_filament.errors import RunIncomplete, SceneError
from fenics_filament.estimate import available_memory, estimate, memory_problem
from fenics_filament.io.console import NOTHING_TO_COMPUTE, reference_block, result_block
from fenics_filament.plan import resolve
from fenics_filament.scene import load_scene, main_scene, scene_json

EXIT_OK, EXIT_FAILED, EXIT_USAGE = 0, 1, 2

#: What ``check`` of a thermal Brownian scene says instead of its references.
REFERENCES_HINT = (
    "theory: check --references prints the analytic references of this run "
    "(it builds the linearised FE chain: dolfinx, JIT)"
)

#: Environment variable: set to 1 to re-raise unexpected errors (with their traceback).
DEBUG_ENV = "FENICS_FILAMENT_DEBUG"
#: Write errors that mean "no room": the disk or the quota is full, or a file-size limit.
DISK_FULL = {errno.ENOSPC, errno.EDQUOT, errno.EFBIG}


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="fenics-filament",
        description=__doc__.split("\n\n")[1].replace("\n", " "),
        epilog="fenics-filament COMMAND --help describes a command.",
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    run = sub.add_parser(
        "run",
        help="run a scene and write DIR/summary.json (+ XDMF)",
        description="Run a scene; write DIR/summary.json, per-system results and checkpoints. "
        "Under mpirun the systems are dealt to the ranks.",
    )
    run.add_argument(
        "scene", nargs="?", help="scene TOML file (default: the built-in main job, see README)"
    )
    run.add_argument("--out", default="results/default", help="output directory")
    again = run.add_mutually_exclusive_group()
    again.add_argument(
        "--resume", action="store_true", help="continue an interrupted run from DIR's checkpoints"
    )
    again.add_argument(
        "--overwrite", action="store_true", help="replace the results already in DIR"
    )
    run.add_argument(
        "--systems",
        metavar="A:B",
        help="run only systems A … B-1 of the ensemble (one job of a job array; "
        "combine the slices with fenics-filament merge)",
    )
    bar = run.add_mutually_exclusive_group()
    bar.add_argument(
        "--progress",
        dest="progress",
        action="store_true",
        default=None,
        help="show a progress bar (default: when stderr is a terminal)",
    )
    bar.add_argument("--no-progress", dest="progress", action="store_false", help="no progress bar")
    check = sub.add_parser(
        "check",
        help="validate a scene file, print it resolved, estimate memory and time",
        description="Validate a scene file; print it resolved (JSON, stdout) and a rough "
        "memory and time estimate (stderr).",
    )
    check.add_argument("scene", help="scene TOML file")
    check.add_argument(
        "--ranks", type=int, default=1, help="MPI ranks to estimate the time for (default 1)"
    )
    check.add_argument(
        "--references",
        action="store_true",
        help="also print the analytic references a thermal Brownian run is compared with "
        "(builds and solves the linearised FE chain: dolfinx, JIT)",
    )
    merge = sub.add_parser(
        "merge",
        help="combine the slices of a job array into one summary.json",
        description="Combine result folders of run --systems A:B (same scene, no gaps, no "
        "overlaps) into OUT/summary.json, the summary one run of every system writes.",
    )
    merge.add_argument("dirs", nargs="+", metavar="DIR", help="result folders of the slices")
    merge.add_argument("--out", required=True, help="folder for the merged summary.json")
    merge.add_argument(
        "--overwrite", action="store_true", help="replace a summary.json already in OUT"
    )
    merge.add_argument(
        "--scene", help="the scene TOML file (default: the scene in the slices' summary.json)"
    )
    return parser


class StopFlag:
    """SIGINT/SIGTERM set a flag; the run polls it between steps (``flag()``)."""

    def __init__(self):
        self.signal = None
        self._previous = {}

    def __call__(self):
        return self.signal

    def __enter__(self):
        for sig in (signal.SIGINT, signal.SIGTERM):
            self._previous[sig] = signal.signal(sig, self._handle)
        return self

    def _handle(self, signum, frame):
        self.signal = signal.Signals(signum).name

    def __exit__(self, *exc):
        for sig, handler in self._previous.items():
            signal.signal(sig, handler)


def progress_bar(total: int, unit: str, enabled: bool):
    """A tqdm bar on stderr (rate and ETA); disabled: a no-op with the same methods."""
    from tqdm import tqdm

    return tqdm(
        total=total,
        unit=unit,
        disable=not enabled,
        file=sys.stderr,
        mininterval=0.5,
        smoothing=0.05,
        dynamic_ncols=True,
    )


class _Exit(Exception):
    """Stop with this exit code after one line on stderr."""

    def __init__(self, code: int, message: str):
        self.code, self.message = code, message
        super().__init__(message)


def _error(text: str) -> None:
    print(f"fenics-filament: {text}", file=sys.stderr, flush=True)


def main(argv=None) -> int:
    args = _parser().parse_args(argv)
    try:
        return {"check": _check, "run": _run, "merge": _merge}[args.command](args)
    except _Exit as exc:
        _error(exc.message)
        return exc.code
    except SceneError as exc:
        _error(str(exc))
        return EXIT_USAGE
    except OSError as exc:
        if exc.errno not in DISK_FULL or os.environ.get(DEBUG_ENV, "") not in ("", "0"):
            return _unexpected(exc)
        where = getattr(args, "out", None)
        again = (
            ": free space, or choose another --out, and continue with --resume"
            if args.command == "run"
            else ": free space and run it again"
        )
        _error(
            f"the disk is full ({os.strerror(exc.errno)}) while writing "
            f"{exc.filename or 'the results'}; what was written before is kept"
            + (f" in {where}" if where else "")
            + again
        )
        return EXIT_FAILED
    except Exception as exc:  # noqa: BLE001  (one line, never a traceback)
        return _unexpected(exc)


def _unexpected(exc: Exception) -> int:
    """One line for an error nobody foresaw (``FENICS_FILAMENT_DEBUG=1``: the traceback)."""
    if os.environ.get(DEBUG_ENV, "") not in ("", "0"):
        raise exc
    _error(
        f"unexpected error: {type(exc).__name__}: {exc} (set {DEBUG_ENV}=1 to see the traceback)"
    )
    return EXIT_FAILED


def _load(args):
    """The scene of ``args``, resolved once (`fenics_filament.plan.resolve`): its plan.

    Validation first: no dolfinx import (and no JIT) before the scene is known good
    and resolved (the step-size guard included); only the functions that run a
    scene import the dolfinx layers, when they run.
    """
    try:
        return resolve(load_scene(args.scene) if args.scene else main_scene())
    except SceneError as exc:
        raise _Exit(EXIT_USAGE, f"invalid scene: {exc}") from None


def _check(args) -> int:
    plan = _load(args)
    scene = plan.scene
    print(scene_json(scene))
    cost = estimate(plan, ranks=max(args.ranks, 1))
    print(cost.describe(available_memory()), file=sys.stderr)
    if cost.nothing_to_compute:
        print(NOTHING_TO_COMPUTE, file=sys.stderr)
    if scene.time is not None:
        _print_brownian_settings(plan)
    thermal = scene.time is not None and scene.environment.temperature > 0
    if thermal and not args.references:
        print(REFERENCES_HINT, file=sys.stderr)
    if thermal and args.references:
        # The references the run will be compared with (builds the FE chain: dolfinx).
        import dolfinx_solver  # noqa: F401  (must precede dolfinx)

        from fenics_filament.ensemble.references import thermal_reference, unresolved_modes

        try:
            reference = thermal_reference(plan)
            unresolved = unresolved_modes(plan, reference if scene.potential is None else None)
        except Exception as exc:  # noqa: BLE001  (a reference never fails a check)
            print(f"theory: no reference ({exc!r})", file=sys.stderr)
        else:
            print(reference_block(plan, reference, unresolved), file=sys.stderr)
    elif args.references:
        print("theory: no thermal reference (a static or T = 0 scene)", file=sys.stderr)
    return EXIT_OK


def _print_brownian_settings(plan) -> None:
    """What a Brownian run resolves from its scene: the Newton step test and the field method."""
    scene = plan.scene
    xtol = plan.newton.xtol
    how = (
        f" = solver.xtol_thermal {scene.solver.xtol_thermal} × the rms thermal tangent turn"
        if xtol > scene.solver.xtol
        else " = solver.xtol"
    )
    print(f"run: newton.xtol = {xtol:.2e}{how}", file=sys.stderr)
    if scene.potential is not None:
        resolved = plan.potential.evaluation
        print(
            f"run: potential_evaluation = {resolved} (potential.evaluation = "
            f'"{scene.potential.evaluation}")',
            file=sys.stderr,
        )


def _memory_guard(plan, comm) -> None:
    """Refuse (every rank alike) a scene whose estimate exceeds this node's free memory."""
    from mpi4py import MPI

    try:
        node = comm.Split_type(MPI.COMM_TYPE_SHARED)
        ranks_here = node.size
        node.Free()
    except Exception:  # noqa: BLE001  (an MPI without shared-memory split: assume one node)
        ranks_here = comm.size
    problem = memory_problem(estimate(plan, ranks=comm.size), ranks_here, available_memory())
    problems = comm.allgather(problem)
    first = next((p for p in problems if p), None)
    if first:
        raise SceneError("memory", first)


def _run(args) -> int:
    plan = _load(args)  # resolved once: the guard, the task and the run take the plan
    import dolfinx_solver  # noqa: F401  (must precede dolfinx)
    from mpi4py import MPI

    comm = MPI.COMM_WORLD
    _memory_guard(plan, comm)  # before any dolfinx object is built

    from fenics_filament.ensemble.runner import parse_systems, run_scene
    from fenics_filament.ensemble.tasks import task_for

    show = args.progress if args.progress is not None else sys.stderr.isatty()
    task = task_for(plan, args.out)
    chosen = parse_systems(args.systems, task.systems)
    total = sum(task.units(k) for k in chosen)
    unit = {"brownian": "step", "equilibrium": "proposal"}.get(task.mode, "system")
    bar = progress_bar(total, unit, show and comm.rank == 0)

    def notify(text):
        bar.clear()
        _error(text)

    try:
        with StopFlag() as stop:
            summary = run_scene(
                plan,
                args.out,
                comm,
                resume=args.resume,
                overwrite=args.overwrite,
                systems=args.systems,
                stop=stop,
                progress=bar.update,
                notify=notify,
            )
    except RunIncomplete as exc:
        bar.close()  # before the message, so that it starts on a line of its own
        _error(str(exc))
        return EXIT_FAILED
    finally:
        bar.close()
    if summary is not None:
        print(result_block(summary, args.out), flush=True)
    return EXIT_OK


def _merge(args) -> int:
    import dolfinx_solver  # noqa: F401  (must precede dolfinx)

    from fenics_filament.ensemble.merge import merge

    summary = merge(args.dirs, args.out, overwrite=args.overwrite, scene_file=args.scene)
    print(result_block(summary, args.out), flush=True)
    return EXIT_OK


if __name__ == "__main__":
    sys.exit(main())
