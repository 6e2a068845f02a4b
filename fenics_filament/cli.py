"""The fenics-filament command line.

fenics-filament run [SCENE] --out DIR runs a scene (the built-in main job
when SCENE is omitted); fenics-filament check SCENE validates one and
prints it resolved. The command line owns what only a terminal needs: the
progress bar and the SIGINT/SIGTERM handling (a signal finishes the current
step, writes checkpoints and stops; --resume continues).
"""

import argparse
import signal
import sys
import time

from fenics_filament.errors import RunIncomplete, SceneError

EXIT_OK, EXIT_FAILED, EXIT_USAGE = 0, 1, 2


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="fenics-filament", description=__doc__.split("\n\n")[0])
    sub = parser.add_subparsers(dest="command", required=True)
    run = sub.add_parser("run", help="run a scene and write DIR/summary.json (+ XDMF)")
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
        help="run only systems A … B-1 of the ensemble (one job of a job array)",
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
    check = sub.add_parser("check", help="validate a scene file and print it resolved")
    check.add_argument("scene", help="scene TOML file")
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


class ProgressBar:
    """A one-line progress bar with ETA on stderr."""

    def __init__(self, total: int, enabled: bool):
        self.total, self.enabled = max(total, 1), enabled
        self.done, self.start, self.last = 0, time.perf_counter(), 0.0

    def __call__(self, n: int) -> None:
        self.done += n
        if not self.enabled:
            return
        now = time.perf_counter()
        if now - self.last < 0.2 and self.done < self.total:
            return
        self.last = now
        rate = self.done / (now - self.start) if now > self.start else 0.0
        eta = (self.total - self.done) / rate if rate > 0 else float("nan")
        frac = min(self.done / self.total, 1.0)
        bar = "#" * int(30 * frac) + "." * (30 - int(30 * frac))
        eta_text = time.strftime("%H:%M:%S", time.gmtime(eta)) if eta == eta else "--:--:--"
        sys.stderr.write(f"\r[{bar}] {100 * frac:5.1f}%  ETA {eta_text}")
        sys.stderr.flush()

    def close(self) -> None:
        if self.enabled:
            sys.stderr.write("\n")
            sys.stderr.flush()


def _error(text: str) -> None:
    print(f"fenics-filament: {text}", file=sys.stderr)


def main(argv=None) -> int:
    args = _parser().parse_args(argv)
    # Validation first: no dolfinx import (and no JIT) before the scene is known good.
    from fenics_filament.io.scene import load_scene, main_scene, scene_json

    try:
        scene = load_scene(args.scene) if args.scene else main_scene()
    except SceneError as exc:
        _error(f"invalid scene: {exc}")
        return EXIT_USAGE
    if args.command == "check":
        print(scene_json(scene))
        return EXIT_OK

    import dolfinx_solver  # noqa: F401  (must precede dolfinx)
    from mpi4py import MPI

    from fenics_filament.ensemble.runner import run_scene
    from fenics_filament.ensemble.tasks import task_for

    comm = MPI.COMM_WORLD
    show = args.progress if args.progress is not None else sys.stderr.isatty()
    task = task_for(scene, args.out)
    total = sum(task.units(k) for k in range(task.systems))
    bar = ProgressBar(total // comm.size, show and comm.rank == 0)
    try:
        with StopFlag() as stop:
            summary = run_scene(
                scene,
                args.out,
                comm,
                resume=args.resume,
                overwrite=args.overwrite,
                systems=args.systems,
                stop=stop,
                progress=bar,
            )
    except SceneError as exc:
        bar.close()
        _error(str(exc))
        return EXIT_USAGE
    except RunIncomplete as exc:
        bar.close()
        _error(str(exc))
        return EXIT_FAILED
    bar.close()
    if summary is not None:
        print(f"fenics-filament: wrote {args.out}/summary.json")
    return EXIT_OK


if __name__ == "__main__":
    sys.exit(main())
