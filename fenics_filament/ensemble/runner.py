r"""The ensemble runner: one code path for every scene, over MPI, losing nothing.

`run_scene` runs the task a scene asks for (`fenics_filament.ensemble.tasks`)
for systems ``k`` of a range (all, or a slice ``--systems A:B`` of a job array):

1. **checks first, deletes nothing before they pass**: a folder that holds
   results is refused unless ``resume`` (continue it; every checkpoint and
   stored system must be this scene's, by fingerprint) or ``overwrite``
   (replace it);
2. systems are dealt round-robin to the ranks of ``comm``, each on
   ``COMM_SELF``; a finished system is stored at once
   (``systems/system_KKKK.json``, with the scene fingerprint), so an
   interruption never costs it, and ``resume`` skips it;
3. a Brownian system writes atomic checkpoints every
   `CHECKPOINT_EVERY` steps, on SIGINT/SIGTERM (``stop``), on a step
   that cannot be solved, and when the per-invocation step budget of
   `MAX_STEPS_ENV` (a test hook) runs out;
4. every rank reaches the collectives whatever happened; an incomplete run
   writes ``incomplete.json`` (status, messages, finished systems, how to
   continue) and raises `RunIncomplete`; a complete one writes
   ``summary.json`` (rank 0) with the scene as resolved.

A result depends neither on the number of ranks nor on where a run was
interrupted: each system's noise and field are keyed by its index
(`fenics_filament.physics.noise`), its start state is the same.
"""

import os
import shutil
import threading
import time
from pathlib import Path

from mpi4py import MPI

from fenics_filament.ensemble import checkpoint as store
from fenics_filament.ensemble.protocol import Interrupted
from fenics_filament.ensemble.tasks import task_for
from fenics_filament.errors import RunIncomplete, SceneError
from fenics_filament.fe.newton import NewtonFailure
from fenics_filament.io.console import NOTHING_TO_COMPUTE, nothing_to_compute
from fenics_filament.io.output import gather_systems, write_json
from fenics_filament.io.plots import write_run_figures
from fenics_filament.physics.overdamped import StepFailure
from fenics_filament.plan import RunPlan, as_plan
from fenics_filament.scene import Scene

#: Environment variable: at most this many time steps per rank and invocation (test hook).
MAX_STEPS_ENV = "FENICS_FILAMENT_MAX_STEPS"

#: A system's checkpoint is rewritten every this many steps (a constant, not a scene key).
CHECKPOINT_EVERY = 1000

#: Environment variable overriding `CHECKPOINT_EVERY` (test hook).
CHECKPOINT_EVERY_ENV = "FENICS_FILAMENT_CHECKPOINT_EVERY"


#: Folder of ``out`` where the ranks > 0 post their progress counts (removed after a run).
PROGRESS_DIR = ".progress"

#: Seconds between two progress posts of a rank (and between two reads on rank 0).
PROGRESS_EVERY = 0.5


class SharedProgress:
    """``progress(n)`` of every rank, counted on rank 0 (never hangs, never raises).

    A rank > 0 posts its running total to ``out/.progress/rank_R`` (atomic
    replace, at most every `PROGRESS_EVERY` s, and once more at the
    end); on rank 0 a daemon thread reads the posts every
    `PROGRESS_EVERY` s and forwards the increase, so the bar moves
    even while rank 0 waits for the others. A file that cannot be written or
    read is skipped (the bar is then late, never wrong about results).
    """

    def __init__(self, out: Path, comm, progress):
        self.dir, self.rank, self.size = Path(out) / PROGRESS_DIR, comm.rank, comm.size
        self.progress, self.mine, self.last = progress, 0, 0.0
        self._seen, self._lock = {}, threading.Lock()
        self._done = threading.Event()
        self._thread = None
        if self.size > 1 and self.rank == 0:
            self._thread = threading.Thread(target=self._poll, daemon=True)
            self._thread.start()

    def __call__(self, n: int) -> None:
        self.mine += n
        if self.size == 1 or self.rank == 0:
            self._forward(n)
        elif time.monotonic() - self.last >= PROGRESS_EVERY:
            self._post()

    def _forward(self, n: int) -> None:
        with self._lock:
            try:
                self.progress(n)
            except Exception:  # noqa: BLE001  (a progress bar never costs a run)
                pass

    def _post(self) -> None:
        self.last = time.monotonic()
        try:
            self.dir.mkdir(exist_ok=True)
            tmp = self.dir / f".rank_{self.rank}.tmp"
            tmp.write_text(str(self.mine))
            os.replace(tmp, self.dir / f"rank_{self.rank}")
        except OSError:
            pass

    def _read(self) -> None:
        for rank in range(1, self.size):
            try:
                count = int((self.dir / f"rank_{rank}").read_text())
            except (OSError, ValueError):
                continue
            more = count - self._seen.get(rank, 0)
            if more > 0:
                self._seen[rank] = count
                self._forward(more)

    def _poll(self) -> None:
        while not self._done.wait(PROGRESS_EVERY):
            self._read()

    def flush(self) -> None:
        """A rank's final post (call before the collective that ends the run)."""
        if self.size > 1 and self.rank > 0:
            self._post()

    def close(self) -> None:
        """Rank 0, after every rank flushed: the last counts, then remove the posts."""
        if self._thread is None:
            return
        self._done.set()
        self._thread.join(timeout=5)
        self._read()
        shutil.rmtree(self.dir, ignore_errors=True)


def _never():
    return None


def _ignore(_count):
    return None


class RunContext:
    """What a task sees of the runner: files, checkpoints, the stop request, progress."""

    def __init__(self, scene: Scene, out: Path, resume: bool, stop, progress):
        self.scene, self.out, self.resume = scene, out, resume
        self._stop, self.progress = stop, progress
        budget = os.environ.get(MAX_STEPS_ENV)
        self.budget = int(budget) if budget else None
        self.checkpoint_every = int(os.environ.get(CHECKPOINT_EVERY_ENV) or CHECKPOINT_EVERY)

    def paths(self, k: int) -> dict:
        return store.system_paths(self.out, k)

    def stop_reason(self) -> str | None:
        """Why the run must stop now (a signal's name, the step budget), or None."""
        reason = self._stop()
        if reason is None and self.budget is not None and self.budget <= 0:
            reason = f"{MAX_STEPS_ENV} budget"
        return reason

    def step_done(self) -> None:
        if self.budget is not None:
            self.budget -= 1

    def checkpoint(self, k: int):
        """The checkpoint of system ``k`` to continue from (resume only), or None."""
        path = self.paths(k)["checkpoint"]
        return store.load_checkpoint(path) if self.resume and path.exists() else None

    def save_checkpoint(self, k: int, snap) -> None:
        store.save_checkpoint(self.paths(k)["checkpoint"], snap, k, self.scene)


def parse_systems(text: str | None, total: int) -> range:
    """``"A:B"`` (systems A … B−1; either side may be empty) as a range within ``total``."""
    if text is None:
        return range(total)
    try:
        a, b = text.split(":")
        start = int(a) if a.strip() else 0
        stop = int(b) if b.strip() else total
    except ValueError:
        raise SceneError("--systems", f"expected A:B (e.g. 0:50), got {text!r}") from None
    if not 0 <= start < stop <= total:
        raise SceneError(
            "--systems", f"{text!r} must satisfy 0 <= A < B <= ensemble.systems ({total})"
        )
    return range(start, stop)


def prepare_output(scene: Scene, out: Path, resume: bool, overwrite: bool) -> dict:
    """Check ``out`` before anything is written; only then clear it if ``overwrite``.

    Returns notes for the console and the summary (e.g. a resume with nothing
    to resume). Raises `SceneError` naming the path and the flag.
    """
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise SceneError("--out", f"{out} exists and is not a directory")
    parent = next((p for p in [out, *out.parents] if p.exists()), Path("."))
    if not parent.is_dir():
        raise SceneError("--out", f"{parent} is not a directory, so {out} cannot be made")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise SceneError("--out", f"{parent} is not writable, so {out} cannot be made")
    if resume and overwrite:
        raise SceneError("--resume", "--resume and --overwrite exclude each other")
    found = store.existing_results(out)
    notes = {}
    if resume:
        store.check_resumable(scene, out)  # raises before anything is touched
        pending = list((out / "checkpoint").glob("system_*.npz")) + list(
            (out / "systems").glob("system_*.json")
        )
        if not pending:
            notes["resume"] = (
                f"--resume: no checkpoint or finished system in {out}; started from scratch"
            )
    elif found:
        if not overwrite:
            raise SceneError(
                "--out",
                f"{out} already holds results ({found[0].relative_to(out)} and "
                f"{len(found) - 1} more); continue them with --resume or replace them "
                "with --overwrite",
            )
        for path in found:
            path.unlink(missing_ok=True)
    if nothing_to_compute(scene):
        notes["nothing_to_compute"] = NOTHING_TO_COMPUTE
    return notes


def _make_output(out: Path) -> None:
    """``out``, checked writable, without a stale ``out/.progress``."""
    out.mkdir(parents=True, exist_ok=True)
    probe = out / ".write_test"
    probe.write_text("")
    probe.unlink()
    shutil.rmtree(out / PROGRESS_DIR, ignore_errors=True)


def _remove_if_empty(folder: Path) -> None:
    """Remove ``folder`` if it exists and holds nothing (a finished run's ``checkpoint/``)."""
    if folder.is_dir() and not any(folder.iterdir()):
        folder.rmdir()


def run_scene(
    scene: Scene | RunPlan,
    out,
    comm=MPI.COMM_WORLD,
    resume: bool = False,
    overwrite: bool = False,
    systems: str | None = None,
    stop=_never,
    progress=_ignore,
    notify=_ignore,
) -> dict | None:
    """Run ``scene`` into ``out``; the summary on rank 0 (None elsewhere).

    ``scene``: the run's `RunPlan` (``fenics-filament run`` resolves it once), or
    a scene, resolved here (`fenics_filament.plan.resolve`). The summary holds the
    scene (``"scene"``) and what the run resolved from it (``"resolved"``).

    ``systems``: a slice ``"A:B"`` of the ensemble (default all); ``stop()``
    returns the reason to stop (e.g. a signal's name) or None, polled between
    steps; ``progress(n)`` is told of ``n`` more units done (steps of a
    Brownian system, one static solve; on rank 0 the units of every rank,
    see `SharedProgress`); ``notify(text)`` (rank 0) is told each
    note (e.g. a resume with nothing to resume) as soon as it is known.
    Raises `SceneError` before
    anything runs when ``out`` or ``systems`` is wrong, and
    `RunIncomplete` after an interruption or a failure (with
    checkpoints and ``incomplete.json`` written).
    """
    out = Path(out)
    start = time.perf_counter()
    plan = as_plan(scene)
    scene = plan.scene
    task = task_for(plan, out)
    chosen = parse_systems(systems, task.systems)
    error = None
    if comm.rank == 0:
        try:
            notes = prepare_output(scene, out, resume, overwrite)
            _make_output(out)
        except SceneError as exc:
            error, notes = exc, {}
        except OSError as exc:  # one line naming the path, never a traceback
            error, notes = SceneError("--out", f"cannot write to {out}: {exc.strerror}"), {}
    error = comm.bcast(error, root=0)
    if error is not None:
        raise error
    notes = comm.bcast(notes if comm.rank == 0 else None, root=0)
    if comm.rank == 0:
        for note in notes.values():
            notify(note)

    mine = list(chosen[comm.rank :: comm.size])
    shared = SharedProgress(out, comm, progress)
    progress = shared
    ctx = RunContext(scene, out, resume, stop, progress)
    results, status, message, failure = [], 0, "", None
    try:
        for k in mine:
            paths = ctx.paths(k)
            if resume and paths["result"].exists():
                results.append(store.load_result(paths["result"]))
                progress(task.units(k))
                continue
            reason = ctx.stop_reason()
            if reason is not None:
                raise Interrupted(f"system {k} not started ({reason})")
            begun = time.perf_counter()
            result = task.run(k, ctx)
            result.setdefault("wall_time", time.perf_counter() - begun)
            result["rank"] = comm.rank
            store.save_result(paths["result"], result, scene)
            paths["checkpoint"].unlink(missing_ok=True)
            results.append(result)
    except Interrupted as exc:
        status, message = 1, str(exc)
    except (StepFailure, NewtonFailure) as exc:
        status, message = 2, f"rank {comm.rank}: the solve did not converge: {exc}"
    except Exception as exc:  # noqa: BLE001  (every rank reaches the collectives below)
        status, message, failure = 3, f"rank {comm.rank}: {exc!r}", exc
    shared.flush()
    worst = comm.allreduce(status, op=MPI.MAX)
    shared.close()
    messages = [m for m in comm.gather(message, root=0) or [] if m]
    gathered = gather_systems(comm, [store.without_bookkeeping(r) for r in results])
    if worst:
        note_error = None
        if comm.rank == 0:
            try:  # a full disk must not keep the other ranks waiting at the barrier
                write_json(
                    out / "incomplete.json",
                    {
                        "status": {1: "interrupted", 2: "failed"}.get(worst, "error"),
                        "messages": messages,
                        "finished_systems": [r["system"] for r in gathered],
                        "systems": [chosen.start, chosen.stop],
                        "resume": "fenics-filament run SCENE --out DIR --resume",
                    },
                )
            except OSError as exc:
                note_error = exc
        comm.barrier()
        if note_error is not None:
            raise note_error
        if failure is not None:
            raise failure
        raise RunIncomplete(
            {1: "interrupted", 2: "failed"}.get(worst, "error"),
            "; ".join(messages) if comm.rank == 0 else message,
            out,
        )
    if comm.rank != 0:
        return None
    (out / "incomplete.json").unlink(missing_ok=True)
    _remove_if_empty(out / "checkpoint")
    summary = {"scene": scene.to_dict(), "resolved": plan.to_dict(), **task.summarise(gathered)}
    if len(chosen) != task.systems:
        summary["slice"] = [chosen.start, chosen.stop]
    if notes:
        summary["notes"] = notes
    summary["wall_time"] = time.perf_counter() - start
    summary["ranks"] = comm.size
    return write_summary(summary, out)


def write_summary(summary: dict, out: Path, draw_in: Path | None = None) -> dict:
    """Write ``out/summary.json`` and the run's figures (also what ``merge`` writes).

    ``draw_in``: the folder whose files the figures are drawn from (default
    ``out``); the figures are moved to ``out``.
    """
    write_json(out / "summary.json", summary)
    figures = write_run_figures(summary, out if draw_in is None else draw_in)
    for path in figures:
        if path.parent != out:
            os.replace(path, out / path.name)
    summary["figures"] = [p.name for p in figures]
    if not summary["figures"]:
        summary.setdefault("notes", {})["figures"] = "no figure could be drawn"
    write_json(out / "summary.json", summary)
    return summary
