r"""The experiment demos' runs: whole, resumed, one slice of a job array, or merged from slices.

An experiment demo (``demos/excess_length_vs_tension.py``, ``force_controlled_thermal.py``,
``mode_statistics.py``) runs one scene per point (a tension, a parameter set)
into ``--out``/NAME. `add_arguments` gives every such demo the same
options and `ExperimentRuns` carries them out for each of its scenes:

- ``--systems N`` (N systems per point, all run) or ``--systems A:B`` (systems
  A … B−1 of an ensemble of ``--ensemble`` systems, default the demo's preset:
  one slice of a job array, into its own ``--out``; the demo then draws no
  figure);
- ``--resume``: continue what ``--out`` holds (checkpoints, finished systems;
  the run layer refuses another scene's by fingerprint);
- ``--overwrite``: replace it; without either, a folder that holds results is
  refused (the run layer's guard: a demo never replaces runs of another size);
- ``--merge DIR …``: no runs; each point's summary is merged from the same
  point of every slice folder (`fenics_filament.ensemble.merge.merge`,
  the numbers one run of all systems would give) into ``--out``, then the
  figure is drawn;
- ``--replot``: no runs; the summaries already in ``--out`` are read.

A merged or read summary must be of the scene the demo's options make (else
`SceneError` naming the keys that differ): a figure is never drawn from
runs of other settings.
"""

import argparse
import json
from pathlib import Path

from fenics_filament.ensemble.checkpoint import differing_keys, resume_scene
from fenics_filament.ensemble.merge import merge
from fenics_filament.ensemble.runner import parse_systems, run_scene
from fenics_filament.errors import SceneError
from fenics_filament.scene import Scene


def _systems(text: str) -> str:
    """argparse type of ``--systems``: ``N`` (> 0) or ``A:B``."""
    if ":" in text:
        return text
    try:
        if int(text) > 0:
            return text
    except ValueError:
        pass
    raise argparse.ArgumentTypeError(f"expected N > 0 or a slice A:B, got {text!r}")


def add_arguments(parser: argparse.ArgumentParser, what: str = "point") -> None:
    """``--systems``, ``--ensemble``, ``--resume``, ``--overwrite``, ``--merge``, ``--replot``."""
    parser.add_argument(
        "--systems",
        type=_systems,
        help=f"N: systems (potential realisations) per {what}; A:B: only systems A … B-1 "
        "of the ensemble (one slice of a job array)",
    )
    parser.add_argument(
        "--ensemble", type=int, help="systems in the ensemble that --systems A:B slices"
    )
    parser.add_argument("--resume", action="store_true", help="continue the runs in --out")
    parser.add_argument("--overwrite", action="store_true", help="replace the runs in --out")
    parser.add_argument(
        "--merge", nargs="+", metavar="DIR", help="no runs: merge the slices in DIR … into --out"
    )
    parser.add_argument(
        "--replot", action="store_true", help="no runs: read the runs' summaries in --out"
    )


def resolve(parser: argparse.ArgumentParser, args, preset: int) -> None:
    """After ``parse_args``: ``args.systems`` the ensemble size, ``args.slice`` "A:B" or None."""
    text, args.slice = args.systems, None
    if text is not None and ":" not in text:
        if args.ensemble is not None and args.ensemble != int(text):
            parser.error("--ensemble: --systems N already sets the ensemble size")
        args.systems = int(text)
    else:
        args.systems = args.ensemble if args.ensemble is not None else preset
        if args.systems <= 0:
            parser.error(f"--ensemble: must be > 0 (got {args.systems})")
        if text is not None:
            try:
                chosen = parse_systems(text, args.systems)
            except SceneError as exc:
                parser.error(str(exc))
            if len(chosen) < args.systems:
                args.slice = f"{chosen.start}:{chosen.stop}"
    for a, b in (("resume", "overwrite"), ("merge", "replot"), ("resume", "merge"),
                 ("resume", "replot")):  # fmt: skip
        if getattr(args, a) and getattr(args, b):
            parser.error(f"--{a} and --{b} exclude each other")
    if args.slice is not None and (args.merge or args.replot):
        parser.error("--systems A:B runs a slice; --merge and --replot read whole runs")


class ExperimentRuns:
    """Run, resume, slice, merge or read each of a demo's scenes (module docstring).

    ``stop``: polled between steps (e.g. ``cli.StopFlag``: SIGTERM at a job's time
    limit writes checkpoints; continue with ``--resume``).
    """

    def __init__(self, args, comm, stop=None):
        self.args, self.comm, self.out = args, comm, Path(args.out)
        self.stop = stop

    @property
    def is_slice(self) -> bool:
        return self.args.slice is not None

    def summary(self, scene: Scene, name: str) -> dict | None:
        """The summary of ``scene`` in ``--out``/``name`` (rank 0; None elsewhere)."""
        args, folder = self.args, self.out / name
        if not (args.merge or args.replot):
            extra = {} if self.stop is None else {"stop": self.stop}
            return run_scene(
                scene, folder, self.comm, resume=args.resume, overwrite=args.overwrite,
                systems=args.slice, **extra,
            )  # fmt: skip
        if self.comm.rank != 0:
            return None
        flag = "--merge" if args.merge else "--replot"
        sources = [Path(d) / name for d in args.merge] if args.merge else [folder]
        for source in sources:  # first the settings, before anything is written
            path = source / "summary.json"
            if not path.is_file():
                raise SceneError(flag, f"{path} does not exist: run the demo (or slice) first")
            recorded = json.loads(path.read_text())["scene"]
            recorded = {k: v for k, v in recorded.items() if k != "output"}
            keys = differing_keys(resume_scene(scene), recorded)
            if keys:
                raise SceneError(
                    flag,
                    f"{source} holds runs of other settings ({', '.join(keys)} differ): "
                    "give the options the runs were made with",
                )
        if args.merge:
            return merge(sources, folder, args.overwrite)
        return json.loads((folder / "summary.json").read_text())

    def finish_slice(self) -> None:
        """After a slice's runs: say where they are and how to merge them (rank 0)."""
        if self.comm.rank == 0:
            print(
                f"slice {self.args.slice} of {self.args.systems} systems done in {self.out}; "
                "when every slice is done, draw the figure with the same options, "
                "--merge SLICE_DIR ... and a new --out",
                flush=True,
            )


def system_file(summary: dict, folder: Path, relative: str) -> Path:
    """``folder``/``relative``, or where it is in the slices a merged summary came from."""
    candidates = [Path(folder)]
    candidates += [Path(d) for d in summary.get("merged_from", [])]
    for base in candidates:
        if (base / relative).exists():
            return base / relative
    raise FileNotFoundError(f"{relative} in none of {', '.join(map(str, candidates))}")
