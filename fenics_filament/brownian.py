r"""Brownian dynamics runs: ensembles over MPI that lose nothing (paper, section VI).

``fenics-filament run SCENE`` with a ``[time]`` section lands here
(:func:`run_brownian`). Systems ``k = 0 … ensemble.systems − 1`` are dealt
round-robin to the ranks of ``comm``; each lives on ``COMM_SELF`` and uses
realisation ``k`` of the potential (as :mod:`fenics_filament.athermal`) and
the thermal streams keyed by ``(ensemble.seed, k, step)``
(:mod:`fenics_filament.noise`). One :class:`~fenics_filament.dynamics.BrownianStepper`
per rank serves all its systems: the compiled forms and the SNES are reused,
the state and the field are swapped.

Files in ``out/`` (docs/dynamics.md, "Output"):

- ``timeseries/system_KKKK.h5``: ΔL per filament at every step (h5py);
- ``systems/system_KKKK.json``: the finished system's result (kept across
  interruptions; ``--resume`` skips it);
- ``checkpoint/system_KKKK.npz``: state, step, ΔL so far, Newton
  statistics and the scene fingerprint of an unfinished system, written
  atomically every :data:`CHECKPOINT_EVERY` steps (so a SIGKILL, OOM kill or
  node failure loses at most that many steps), on SIGINT/SIGTERM, on a step
  that cannot be solved, and when the per-invocation step budget of the
  ``FENICS_FILAMENT_MAX_STEPS`` environment variable — a test hook — runs out;
- ``field/``: with a potential, system 0's field (``field.xdmf``: V and −∇V on
  the box), its final state (``beam.xdmf``) and ``field.png``;
- ``xdmf/system_KKKK.xdmf``: final state, and every ``output.every`` steps
  when asked;
- ``summary.json`` (by :mod:`fenics_filament.run`), only for a complete run;
  an incomplete one writes ``incomplete.json`` and exits non-zero.
"""

import hashlib
import json
import os
import signal
import sys
import time
from pathlib import Path

from mpi4py import MPI

import h5py
import numpy as np

from fenics_filament.beam import FilamentSystem
from fenics_filament.chain import thermal_reference
from fenics_filament.dynamics import BrownianStepper, StepFailure, StepStatistics
from fenics_filament.errors import SceneError
from fenics_filament.noise import wiener_increment
from fenics_filament.output import BeamWriter, gather_systems, write_json
from fenics_filament.scene import Scene
from fenics_filament.statistics import mean_and_error

#: Environment variable: at most this many time steps per rank and invocation (test hook).
MAX_STEPS_ENV = "FENICS_FILAMENT_MAX_STEPS"

#: A system's checkpoint is rewritten every this many steps (a constant, not a scene key).
CHECKPOINT_EVERY = 1000

#: Environment variable overriding :data:`CHECKPOINT_EVERY` (test hook).
CHECKPOINT_EVERY_ENV = "FENICS_FILAMENT_CHECKPOINT_EVERY"


def _resume_scene(scene: Scene) -> dict:
    """What a checkpoint must agree on to be continued: the scene without ``output``."""
    resolved = {k: v for k, v in scene.to_dict().items() if k != "output"}
    return json.loads(json.dumps(resolved, sort_keys=True, default=str))


def scene_fingerprint(scene: Scene) -> str:
    """sha256 of the scene as resolved, minus the ``output`` section (which may change)."""
    text = json.dumps(_resume_scene(scene), sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()


def _flatten(d, prefix="") -> dict:
    if not isinstance(d, dict):
        return {prefix: d}
    out = {}
    for k, v in d.items():
        out.update(_flatten(v, f"{prefix}.{k}" if prefix else str(k)))
    return out


def _changed_keys(stored: dict | None, scene: Scene) -> str:
    if stored is None:
        return "no scene fingerprint: an older fenics-filament"
    a, b = _flatten(stored), _flatten(_resume_scene(scene))
    keys = sorted(k for k in a.keys() | b.keys() if a.get(k, None) != b.get(k, None))
    return f"{' or '.join(keys) if keys else 'the scene'} changed"


def _stored_scene(path: Path):
    """(fingerprint, scene dict) recorded in a checkpoint or a system result, or (None, None)."""
    if path.suffix == ".npz":
        with np.load(path) as data:
            if "fingerprint" not in data.files:
                return None, None
            return str(data["fingerprint"]), json.loads(str(data["scene"]))
    result = json.loads(path.read_text())
    return result.get("scene_fingerprint"), result.get("scene")


def check_resumable(scene: Scene, out: Path) -> None:
    """Raise SceneError unless every checkpoint and system result in ``out`` is ``scene``'s."""
    fingerprint = scene_fingerprint(scene)
    files = sorted((out / "checkpoint").glob("system_[0-9][0-9][0-9][0-9].npz")) + sorted(
        (out / "systems").glob("system_[0-9][0-9][0-9][0-9].json")
    )
    for path in files:
        stored, stored_scene = _stored_scene(path)
        if stored != fingerprint:
            what = "checkpoint" if path.suffix == ".npz" else "result"
            raise SceneError(
                "--resume",
                f"{what} in {path.parent} ({path.name}) was written by a different scene "
                f"({_changed_keys(stored_scene, scene)}); start a new --out or rerun "
                "without --resume",
            )


class Interrupted(Exception):
    """The run was asked to stop (signal or step budget) after a checkpoint."""


class _StopFlag:
    """SIGINT/SIGTERM set a flag; the current step finishes, then a checkpoint is written."""

    def __init__(self):
        self.signal = None
        self._previous = {}

    def __enter__(self):
        for sig in (signal.SIGINT, signal.SIGTERM):
            self._previous[sig] = signal.signal(sig, self._handle)
        return self

    def _handle(self, signum, frame):
        self.signal = signal.Signals(signum).name

    def __exit__(self, *exc):
        for sig, handler in self._previous.items():
            signal.signal(sig, handler)


class _Progress:
    """A one-line progress bar with ETA on stderr (rank 0), no dependencies."""

    def __init__(self, total: int, enabled: bool):
        self.total, self.enabled = max(total, 1), enabled
        self.done, self.start, self.last = 0, time.perf_counter(), 0.0
        self.first = None

    def update(self, k: int, step: int, counted: bool = True) -> None:
        if counted:
            self.done += 1
        if not self.enabled:
            return
        now = time.perf_counter()
        if now - self.last < 0.2 and self.done < self.total:
            return
        self.last = now
        if self.first is None:
            self.first = (now, self.done)
        t0, d0 = self.first
        rate = (self.done - d0) / (now - t0) if now > t0 else 0.0
        eta = (self.total - self.done) / rate if rate > 0 else float("nan")
        frac = self.done / self.total
        bar = "#" * int(30 * frac) + "." * (30 - int(30 * frac))
        eta_text = time.strftime("%H:%M:%S", time.gmtime(eta)) if np.isfinite(eta) else "--:--:--"
        sys.stderr.write(
            f"\r[{bar}] {100 * frac:5.1f}%  system {k} step {step + 1}  ETA {eta_text}"
        )
        sys.stderr.flush()

    def close(self) -> None:
        if self.enabled:
            sys.stderr.write("\n")
            sys.stderr.flush()


def _paths(out: Path, k: int) -> dict:
    name = f"system_{k:04d}"
    return {
        "result": out / "systems" / f"{name}.json",
        "checkpoint": out / "checkpoint" / f"{name}.npz",
        "timeseries": out / "timeseries" / f"{name}.h5",
        "xdmf": out / "xdmf" / f"{name}.xdmf",
    }


def _save_checkpoint(
    path: Path, w, step: int, series, stats: StepStatistics, k: int, scene: Scene
) -> None:
    """Write the checkpoint atomically: a temporary file, flushed to disk, then renamed."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.stem + ".tmp.npz")
    with open(tmp, "wb") as f:
        np.savez(
            f,
            state=w,
            step=step,
            series=np.asarray(series),
            stats=np.array([stats.to_dict()[f] for f in _STAT_FIELDS], dtype=np.int64),
            system=k,
            fingerprint=scene_fingerprint(scene),
            scene=json.dumps(_resume_scene(scene), sort_keys=True),
        )
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


_STAT_FIELDS = tuple(StepStatistics().to_dict().keys() - {"iterations_per_step"})
_STAT_FIELDS = tuple(sorted(_STAT_FIELDS))


def _load_checkpoint(path: Path):
    with np.load(path) as data:
        stats = StepStatistics.from_dict(dict(zip(_STAT_FIELDS, data["stats"], strict=True)))
        return data["state"].copy(), int(data["step"]), list(data["series"]), stats


class _Runner:
    """Everything one rank needs to advance its systems."""

    def __init__(self, scene: Scene, out: Path, resume: bool, stop: _StopFlag, progress):
        self.scene, self.out, self.resume, self.stop, self.progress = (
            scene,
            out,
            resume,
            stop,
            progress,
        )
        budget = os.environ.get(MAX_STEPS_ENV)
        self.budget = int(budget) if budget else None
        self.checkpoint_every = int(os.environ.get(CHECKPOINT_EVERY_ENV) or CHECKPOINT_EVERY)
        self.system = FilamentSystem(scene.filament, scene.supports)
        self.coupling = None
        if scene.potential is not None:
            from fenics_filament.potential_coupling import PotentialCoupling
            from fenics_filament.potentials import sample_field

            self.coupling = PotentialCoupling(self.system, sample_field(scene.potential, 0))
        self.stepper = BrownianStepper(
            self.system,
            scene.environment,
            scene.drag,
            scene.time.dt,
            scene.solver,
            coupling=self.coupling,
            seed=scene.ensemble.seed,
            max_depth=scene.solver.max_substep_depth,
        )

    def run(self, k: int) -> dict:
        """Advance system ``k`` to the end (or raise Interrupted/StepFailure after a checkpoint)."""
        scene, system, stepper = self.scene, self.system, self.stepper
        paths = _paths(self.out, k)
        steps, dt, seed = scene.time.steps, scene.time.dt, scene.ensemble.seed
        if self.coupling is not None:
            from fenics_filament.potentials import sample_field

            self.coupling.set_field(sample_field(scene.potential, k))
        stepper.system_index = k
        start_wall = time.perf_counter()
        if self.resume and paths["checkpoint"].exists():
            state, first, series, stats = _load_checkpoint(paths["checkpoint"])
            system.w.x.array[:] = state
        else:
            system.w.x.array[:] = 0.0  # straight, stress-free (paper, Fig. sim_setup)
            first, series, stats = 0, [], StepStatistics()
        system.w.x.scatter_forward()
        stepper.statistics = stats
        writer = None
        if scene.output.xdmf and scene.output.every > 0:
            paths["xdmf"].parent.mkdir(parents=True, exist_ok=True)
            name = (
                paths["xdmf"] if first == 0 else paths["xdmf"].with_stem(f"system_{k:04d}_{first}")
            )
            writer = BeamWriter(system, name)
        thermal = stepper.thermal is not None
        try:
            for step in range(first, steps):
                if self.stop.signal is not None or self.budget == 0:
                    _save_checkpoint(
                        paths["checkpoint"], system.w.x.array, step, series, stats, k, scene
                    )
                    reason = self.stop.signal or f"{MAX_STEPS_ENV} budget"
                    raise Interrupted(f"system {k} stopped at step {step} ({reason})")
                saved = system.w.x.array.copy()
                dW = wiener_increment(seed, k, step, stepper.size, dt) if thermal else None
                try:
                    stepper.step(step, dW)
                except StepFailure:
                    _save_checkpoint(paths["checkpoint"], saved, step, series, stats, k, scene)
                    raise
                series.append(system.excess_length())
                done = step + 1
                if done % self.checkpoint_every == 0 and done < steps:
                    _save_checkpoint(
                        paths["checkpoint"], system.w.x.array, done, series, stats, k, scene
                    )
                if self.budget is not None:
                    self.budget -= 1
                if writer is not None and (step + 1) % scene.output.every == 0:
                    writer.write((step + 1) * dt)
                self.progress.update(k, step)
        finally:
            if writer is not None:
                writer.close()
        return self._finish(k, paths, np.array(series), stats, time.perf_counter() - start_wall)

    def _finish(self, k, paths, series, stats, wall) -> dict:
        scene, system = self.scene, self.system
        dt, burn = scene.time.dt, scene.time.burn_in
        paths["timeseries"].parent.mkdir(parents=True, exist_ok=True)
        with h5py.File(paths["timeseries"], "w") as h5:
            h5.create_dataset("excess_length", data=series)
            h5.create_dataset("time", data=dt * np.arange(1, len(series) + 1))
            h5.attrs.update({"system": k, "seed": scene.ensemble.seed, "dt": dt, "burn_in": burn})
        if scene.output.xdmf and scene.output.every == 0:
            paths["xdmf"].parent.mkdir(parents=True, exist_ok=True)
            with BeamWriter(system, paths["xdmf"]) as writer:
                writer.write(len(series) * dt)
        if scene.output.xdmf and self.coupling is not None and k == 0:
            # The paper's Fig. 1 view of system 0 at the end of its run.
            from fenics_filament.potential_output import write_field_outputs

            (self.out / "field").mkdir(parents=True, exist_ok=True)
            write_field_outputs(self.coupling, self.out / "field")
        filaments = [
            {"system": k, "filament": i, **mean_and_error(series[burn:, i])}
            for i in range(series.shape[1])
        ]
        result = {
            "system": k,
            "filaments": filaments,
            "final_excess_length": series[-1].tolist(),
            "newton": stats.to_dict(),
            "wall_time": wall,
            "scene_fingerprint": scene_fingerprint(scene),
            "scene": _resume_scene(scene),
        }
        paths["result"].parent.mkdir(parents=True, exist_ok=True)
        write_json(paths["result"], result)
        paths["checkpoint"].unlink(missing_ok=True)
        return result


def _combine(results: list[dict], scene: Scene) -> dict:
    """Ensemble summary from the per-system results (rank 0).

    Without a potential every filament is an independent sample, so the
    ensemble error is the spread of the filament means. With one, the
    filaments of a system share its realisation of the potential, so the
    independent samples are the systems: the spread of the per-system means
    (each the mean over that system's filaments).
    """
    filaments = [f for r in results for f in r["filaments"]]
    means = np.array([f["mean"] for f in filaments])
    thermal = np.sqrt(np.sum(np.array([f["stderr"] for f in filaments]) ** 2)) / len(means)
    if scene.potential is not None:
        samples = np.array([np.mean([f["mean"] for f in r["filaments"]]) for r in results])
        spread = "spread of the per-system means (mean over a system's filaments, which share "
        spread += "its potential realisation): thermal + disorder"
    else:
        samples = means
        spread = "spread of the filament means (independent without a potential)"
    n = len(samples)
    ensemble = np.std(samples, ddof=1) / np.sqrt(n) if n > 1 else float("nan")
    total = StepStatistics()
    for r in results:
        s = StepStatistics.from_dict(r["newton"])
        for f in _STAT_FIELDS:
            if f.startswith("max_"):
                setattr(total, f, max(getattr(total, f), getattr(s, f)))
            else:
                setattr(total, f, getattr(total, f) + getattr(s, f))
    return {
        "mode": "brownian",
        "excess_length": {
            "mean": float(np.mean(means)),
            "stderr": float(ensemble if n > 1 else thermal),
            "stderr_thermal": float(thermal),
            "stderr_ensemble": float(ensemble),
            "filaments": len(means),
            "ensemble_samples": n,
            "filaments_without_plateau": sum(not f.get("plateau", False) for f in filaments),
            "averaged_steps": scene.time.steps - scene.time.burn_in,
            "note": "after burn-in; stderr_thermal: block averaging of each filament's series "
            f"(time correlation), combined; stderr_ensemble: {spread}, over "
            "ensemble_samples; stderr = stderr_ensemble if ensemble_samples > 1, else "
            "stderr_thermal; filaments_without_plateau: filaments whose block-averaging error "
            "had not plateaued (correlation time not short against the run: their stderr "
            "is too small)",
        },
        "filaments": filaments,
        "newton": total.to_dict(),
        "systems": [
            {"system": r["system"], "newton": r["newton"], "wall_time": r["wall_time"]}
            for r in results
        ],
    }


def run_brownian(
    scene: Scene, out, comm=MPI.COMM_WORLD, resume: bool = False, progress: bool | None = None
) -> dict | None:
    """Run the Brownian ensemble of ``scene``; the summary dict on rank 0, None elsewhere.

    An interrupted or failed run writes its checkpoints and ``incomplete.json``
    and raises :class:`SystemExit` with a message on every rank.
    """
    out = Path(out)
    start = time.perf_counter()
    mine = list(range(comm.rank, scene.ensemble.systems, comm.size))
    if not resume:
        for k in mine:
            for p in _paths(out, k).values():
                p.unlink(missing_ok=True)
    if resume:
        check_resumable(scene, out)  # every rank, before any step
    show = progress if progress is not None else sys.stderr.isatty()
    results, status, message, error = [], 0, "", None
    with _StopFlag() as stop:
        bar = _Progress(len(mine) * scene.time.steps, comm.rank == 0 and show)
        runner = None
        try:
            for k in mine:
                paths = _paths(out, k)
                if resume and paths["result"].exists():
                    results.append(json.loads(paths["result"].read_text()))
                    bar.done += scene.time.steps
                    continue
                if runner is None:
                    runner = _Runner(scene, out, resume, stop, bar)
                if resume and paths["checkpoint"].exists():
                    with np.load(paths["checkpoint"]) as data:
                        bar.done += int(data["step"])
                results.append(runner.run(k))
        except Interrupted as exc:
            status, message = 1, str(exc)
        except StepFailure as exc:
            status, message = 2, str(exc)
        except Exception as exc:  # noqa: BLE001  (report on every rank, then re-raise)
            status, message, error = 3, f"rank {comm.rank}: {exc!r}", exc
        bar.close()
    worst = comm.allreduce(status, op=MPI.MAX)
    messages = [m for m in comm.gather(message, root=0) or [] if m]
    systems = gather_systems(comm, results)
    if worst:
        text = "; ".join(messages) if comm.rank == 0 else ""
        if comm.rank == 0:
            done = [r["system"] for r in systems]
            record = {
                "status": {1: "interrupted", 2: "failed"}.get(worst, "error"),
                "messages": messages,
                "finished_systems": done,
                "resume": "fenics-filament run SCENE --out DIR --resume",
            }
            write_json(out / "incomplete.json", record)
        comm.barrier()
        if error is not None:
            raise error
        raise SystemExit(
            f"fenics-filament: run incomplete ({text or 'see incomplete.json'}); "
            f"checkpoints in {out}/checkpoint, continue with --resume"
        )
    if comm.rank != 0:
        return None
    (out / "incomplete.json").unlink(missing_ok=True)
    summary = _combine(systems, scene)
    try:  # after the whole run: a failing reference must never cost the summary
        reference = thermal_reference(scene)
    except Exception as exc:  # noqa: BLE001
        reference = {"error": f"thermal_reference failed: {exc!r}"}
    if reference is not None and "chain_implicit_euler" in reference:
        mean, err = summary["excess_length"]["mean"], summary["excess_length"]["stderr_thermal"]
        reference["deviation_in_stderr"] = (mean - reference["chain_implicit_euler"]) / err
        reference["note"] += (
            "; deviation_in_stderr = (mean - chain_implicit_euler) / stderr_thermal (block "
            "averaging of every filament's series: better determined than the spread of a "
            "few filament means, and without a potential the only error)"
        )
    if reference is not None:
        summary["theory"] = reference
    summary["wall_time"] = time.perf_counter() - start
    return summary
