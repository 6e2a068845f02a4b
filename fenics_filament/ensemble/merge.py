r"""Merge the slices of a job array into the summary one run of every system writes.

``fenics-filament run SCENE --systems A:B --out DIR_i`` runs one slice;
``fenics-filament merge DIR_1 … DIR_n --out DIR`` reads every finished system
of the slices (``DIR_i/systems/system_KKKK.json``), checks that

- they were all written by one scene (the scene fingerprint of
  `fenics_filament.ensemble.checkpoint`; the ``output`` section may
  differ),
- no system is in two slices (``system 7 in both DIR_a and DIR_b``),
- every system of ``ensemble.systems`` is there (``systems 10–19 missing``),

and writes ``DIR/summary.json`` with the task's own
`summarise` over the results sorted by system — the numbers are
bit-identical to those of one run of all systems (a result does not depend
on the rank or the slice that computed it). Only ``summary.json`` (and the
run's figure, drawn from the slices' files) are written: the per-system
files stay in the slices, nothing is copied or linked; ``merged_from``
lists the slices, ``wall_time`` is the sum of their wall times and
``ranks`` the most any slice used.

The scene is rebuilt from the ``scene`` recorded in a slice's
``summary.json`` (or read from ``scene``, a TOML file) and must have the
systems' fingerprint.
"""

import json
import re
import tempfile
from pathlib import Path

from fenics_filament.ensemble import checkpoint as store
from fenics_filament.ensemble.runner import write_summary
from fenics_filament.ensemble.tasks import task_for
from fenics_filament.errors import SceneError
from fenics_filament.plan import resolve
from fenics_filament.scene import Scene, load_scene, scene_from_mapping

_SYSTEM_FILE = re.compile(r"system_(\d{4,})\.json$")


def scene_from_summary(recorded: dict) -> Scene:
    """The scene of a ``summary.json``'s ``scene`` (as resolved) back as a `Scene`."""
    data = {k: v for k, v in recorded.items() if v is not None}
    data["filament"] = {k: v for k, v in data["filament"].items() if k != "shear_factor"}
    if "time" not in data:
        data.pop("drag", None)  # resolved drag values; drag acts only in a Brownian run
    return scene_from_mapping(data)


def _ranges(numbers: list[int]) -> str:
    """[3, 4, 5, 9] → "3–5, 9"."""
    parts, start = [], None
    for i, k in enumerate(numbers):
        if start is None:
            start = k
        if i + 1 == len(numbers) or numbers[i + 1] != k + 1:
            parts.append(f"{start}" if start == k else f"{start}–{k}")
            start = None
    return ", ".join(parts)


def _read_slices(dirs: list[Path]) -> tuple[dict, dict, list]:
    """(system → (dir, result), fingerprint → first dir, summaries found)."""
    found, fingerprints, summaries, first_scene = {}, {}, [], {}
    for d in dirs:
        if not d.is_dir():
            raise SceneError("merge", f"{d} is not a directory")
        if (d / "summary.json").is_file():
            summaries.append((d, json.loads((d / "summary.json").read_text())))
        files = sorted((d / "systems").glob("system_*.json"))
        if not files:
            raise SceneError("merge", f"{d} holds no finished system (no {d}/systems/*.json)")
        for path in files:
            if not _SYSTEM_FILE.search(path.name):
                continue
            result = store.load_result(path)
            k = int(result["system"])
            fingerprint = result.get("scene_fingerprint")
            if not fingerprints:
                fingerprints[fingerprint], first_scene = d, result.get("scene") or {}
            elif fingerprint not in fingerprints:
                keys = store.differing_keys(first_scene, result.get("scene") or {})
                raise SceneError(
                    "merge",
                    f"{d} and {next(iter(fingerprints.values()))} are slices of different "
                    f"scenes ({' or '.join(keys) or 'the scene'} differs, {path.name}); "
                    "merge only slices of one scene",
                )
            if k in found:
                raise SceneError("merge", f"system {k} in both {found[k][0]} and {d}")
            found[k] = (d, result)
    return found, fingerprints, summaries


def merge(dirs, out, overwrite: bool = False, scene_file=None) -> dict:
    """Write ``out/summary.json`` from the slices in ``dirs``; the summary.

    Raises `SceneError` (one line) for slices of different scenes, a
    system in two slices, missing systems, or an ``out/summary.json`` that
    exists without ``overwrite``.
    """
    dirs, out = [Path(d) for d in dirs], Path(out)
    if len({d.resolve() for d in dirs}) != len(dirs):
        raise SceneError("merge", "a folder is named twice")
    found, fingerprints, summaries = _read_slices(dirs)
    (fingerprint,) = fingerprints
    if scene_file is not None:
        scene = load_scene(scene_file)
        recorded = scene.to_dict()
    elif summaries:
        recorded = summaries[0][1]["scene"]
        scene = scene_from_summary(recorded)
    else:
        raise SceneError(
            "merge", "no slice has a summary.json to read the scene from (unfinished slices?)"
        )
    if store.scene_fingerprint(scene) != fingerprint:
        raise SceneError(
            "merge", "the scene does not match the one that wrote the systems (fingerprint)"
        )
    plan = resolve(scene)
    task = task_for(plan, out)
    missing = sorted(set(range(task.systems)) - found.keys())
    if missing:
        raise SceneError(
            "merge",
            f"system{'s' if len(missing) > 1 else ''} {_ranges(missing)} missing "
            f"(ensemble.systems = {task.systems}); run them with --systems A:B and merge again",
        )
    extra = sorted(found.keys() - set(range(task.systems)))
    if extra:
        raise SceneError("merge", f"systems {_ranges(extra)} beyond ensemble.systems")
    if out.resolve() in {d.resolve() for d in dirs}:
        raise SceneError("--out", f"{out} is one of the slices; merge into a new folder")
    if (out / "summary.json").exists() and not overwrite:
        raise SceneError("--out", f"{out}/summary.json exists; replace it with --overwrite")
    if out.exists() and not out.is_dir():
        raise SceneError("--out", f"{out} exists and is not a directory")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise SceneError("--out", f"cannot write to {out}: {exc.strerror}") from None
    results = [store.without_bookkeeping(found[s][1]) for s in sorted(found)]
    summary = {"scene": recorded, "resolved": plan.to_dict(), **task.summarise(results)}
    notes = {}
    for _, s in summaries:
        notes.update({k: v for k, v in (s.get("notes") or {}).items() if k != "figures"})
    if notes:
        summary["notes"] = notes
    summary["merged_from"] = [str(d) for d in dirs]
    summary["wall_time"] = sum(float(s.get("wall_time", 0.0)) for _, s in summaries)
    summary["ranks"] = max((int(s.get("ranks", 1)) for _, s in summaries), default=1)
    # The figures are drawn from the slices' files, seen through symlinks in a
    # temporary folder (removed): nothing of the slices is copied or linked in out.
    with tempfile.TemporaryDirectory(dir=out, prefix=".merge-") as view:
        view = Path(view)
        for k, (d, _) in found.items():
            for sub, suffix in (("systems", ".json"), ("timeseries", ".h5")):
                source = (d / sub / f"system_{k:04d}{suffix}").resolve()
                if source.exists():
                    (view / sub).mkdir(exist_ok=True)
                    (view / sub / source.name).symlink_to(source)
        return write_summary(summary, out, draw_in=view)
