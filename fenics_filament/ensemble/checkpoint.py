"""Checkpoints and results on disk: what a run may continue, and the scene fingerprint.

Layout of a results folder ``out/`` (one per run, or per slice of systems):

- ``systems/system_KKKK.json``: the finished system's result, with the
  fingerprint of the scene that made it (``--resume`` skips it);
- ``checkpoint/system_KKKK.npz``: an unfinished Brownian system (state, next
  step, the records of its observables so far, Newton statistics, fingerprint),
  written atomically: ``series`` the ΔL series, ``record_NAME`` every other
  record (`fenics_filament.physics.recorder`), ``records`` their names;
- ``incomplete.json``: why a run stopped and which systems are finished;
- ``summary.json``: only for a complete run.

The fingerprint is the sha256 of the scene as resolved without its
``output`` section (which may change between an interrupted run and its
resumption). Every file write here is atomic: a temporary file, flushed to
disk, then renamed, so a crash never leaves half a file.

A checkpoint of an older fenics-filament that lacks a record the run keeps
(e.g. ``axial_force``, whose time average would miss the steps before it) is
refused by `check_resumable` with the cause named, before anything runs.
"""

import hashlib
import json
import os
from pathlib import Path

import numpy as np

from fenics_filament.errors import SceneError
from fenics_filament.io.output import write_json
from fenics_filament.physics.overdamped import StepStatistics
from fenics_filament.physics.recorder import BROWNIAN_OBSERVABLES, EXCESS_LENGTH
from fenics_filament.physics.trajectory import Snapshot
from fenics_filament.scene import Scene

#: Files of a results folder that a new run would replace (globs relative to ``out``).
RESULT_FILES = (
    "summary.json",
    "incomplete.json",
    "systems/system_*.json",
    "checkpoint/system_*.npz",
    "timeseries/system_*.h5",
    "xdmf/*",
    "field/*",
    "beam.xdmf",
    "beam.h5",
    "field.xdmf",
    "field.h5",
    "field.png",
    "*.png",
)


def existing_results(out: Path) -> list[Path]:
    """Files in ``out`` that a run writes (a non-empty list: ``out`` holds results)."""
    out = Path(out)
    if not out.is_dir():
        return []
    found = set()
    for pattern in RESULT_FILES:
        found.update(p for p in out.glob(pattern) if p.is_file())
    return sorted(found)


def system_paths(out: Path, k: int) -> dict:
    name = f"system_{k:04d}"
    return {
        "result": out / "systems" / f"{name}.json",
        "checkpoint": out / "checkpoint" / f"{name}.npz",
        "timeseries": out / "timeseries" / f"{name}.h5",
        "xdmf": out / "xdmf" / f"{name}.xdmf",
    }


def resume_scene(scene: Scene) -> dict:
    """What a checkpoint must agree on to be continued: the scene without ``output``."""
    resolved = {k: v for k, v in scene.to_dict().items() if k != "output"}
    return json.loads(json.dumps(resolved, sort_keys=True, default=str))


def scene_fingerprint(scene: Scene) -> str:
    """sha256 of the scene as resolved, minus the ``output`` section (which may change)."""
    text = json.dumps(resume_scene(scene), sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()


def _flatten(d, prefix="") -> dict:
    if not isinstance(d, dict):
        return {prefix: d}
    out = {}
    for k, v in d.items():
        out.update(_flatten(v, f"{prefix}.{k}" if prefix else str(k)))
    return out


def differing_keys(a: dict, b: dict) -> list[str]:
    """The dotted keys in which two recorded scenes (``resume_scene`` dicts) differ."""
    a, b = _flatten(a), _flatten(b)
    return sorted(k for k in a.keys() | b.keys() if a.get(k, None) != b.get(k, None))


def _changed_keys(stored: dict | None, scene: Scene) -> str:
    if stored is None:
        return "no scene fingerprint: an older fenics-filament"
    keys = differing_keys(stored, resume_scene(scene))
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


def check_resumable(scene: Scene, out: Path, observables=BROWNIAN_OBSERVABLES) -> None:
    """Raise SceneError unless every checkpoint and system result in ``out`` is ``scene``'s.

    A checkpoint must also hold the record of every one of ``observables``.
    """
    fingerprint = scene_fingerprint(scene)
    out = Path(out)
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
        if path.suffix == ".npz":
            missing = [o.name for o in observables if o.name not in _stored_records(path)]
            if missing:
                raise SceneError(
                    "--resume",
                    f"checkpoint {path.name} in {path.parent} has no record of "
                    f"{', '.join(missing)} (written by an older fenics-filament, which did not "
                    "record it): its time average would miss the steps already taken; start "
                    "a new --out or rerun without --resume",
                )


def _record_key(name: str) -> str:
    """The npz key of a record: ``series`` for ΔL (as older checkpoints), else ``record_NAME``."""
    return "series" if name == EXCESS_LENGTH.name else f"record_{name}"


def _stored_records(path: Path) -> list[str]:
    """The names of the records a checkpoint holds (an older one: ΔL only)."""
    with np.load(path) as data:
        if "records" in data.files:
            return json.loads(str(data["records"]))
        return [EXCESS_LENGTH.name] if "series" in data.files else []


def save_checkpoint(path: Path, snap: Snapshot, k: int, scene: Scene) -> None:
    """Write the checkpoint of system ``k`` atomically: a temporary file, fsync'd, renamed.

    If the write fails (a full disk), the partial temporary file is removed and
    the previous checkpoint is left as it was.
    """
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.stem + ".tmp.npz")
    try:
        _write_checkpoint(tmp, snap, k, scene)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    os.replace(tmp, path)


def _write_checkpoint(tmp: Path, snap: Snapshot, k: int, scene: Scene) -> None:
    stats = snap.statistics.to_dict()
    records = {_record_key(name): np.asarray(value) for name, value in snap.records.items()}
    with open(tmp, "wb") as f:
        np.savez(
            f,
            state=snap.state,
            step=snap.step,
            **records,
            records=json.dumps(list(snap.records)),
            stats=np.array([stats[name] for name in StepStatistics.counters()], dtype=np.int64),
            system=k,
            fingerprint=scene_fingerprint(scene),
            scene=json.dumps(resume_scene(scene), sort_keys=True),
        )
        f.flush()
        os.fsync(f.fileno())


def load_checkpoint(path: Path) -> Snapshot:
    """The snapshot stored by `save_checkpoint` (an older checkpoint: with its ΔL record only)."""
    names = _stored_records(path)
    with np.load(path) as data:
        counters = StepStatistics.counters()
        stats = StepStatistics.from_dict(dict(zip(counters, data["stats"], strict=True)))
        records = {name: data[_record_key(name)].copy() for name in names}
        return Snapshot(data["state"].copy(), int(data["step"]), records, stats)


def save_result(path: Path, result: dict, scene: Scene) -> None:
    """A finished system's result, with the fingerprint of its scene (atomic)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    write_json(
        path,
        {**result, "scene_fingerprint": scene_fingerprint(scene), "scene": resume_scene(scene)},
    )


def load_result(path: Path) -> dict:
    """A stored system result as written by `save_result` (with its scene)."""
    return json.loads(Path(path).read_text())


def without_bookkeeping(result: dict) -> dict:
    """A system result without the scene and fingerprint that `save_result` adds."""
    return {k: v for k, v in result.items() if k not in ("scene", "scene_fingerprint")}
