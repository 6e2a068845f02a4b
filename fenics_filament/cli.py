"""The ``fenics-filament`` command line.

``fenics-filament run [SCENE] --out DIR`` runs a scene (the built-in main
job, :data:`fenics_filament.scene.MAIN_SCENE`, when SCENE is omitted);
``fenics-filament check SCENE`` only validates one.
"""

import argparse
import json
import sys

from fenics_filament.errors import SceneError


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="fenics-filament", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    run = sub.add_parser("run", help="run a scene and write DIR/summary.json (+ XDMF)")
    run.add_argument(
        "scene", nargs="?", help="scene TOML file (default: the built-in main job, see README)"
    )
    run.add_argument("--out", default="results/default", help="output directory")
    run.add_argument(
        "--resume", action="store_true", help="continue an interrupted run from DIR's checkpoint"
    )
    bar = run.add_mutually_exclusive_group()
    bar.add_argument("--progress", dest="progress", action="store_true", default=None)
    bar.add_argument("--no-progress", dest="progress", action="store_false")
    check = sub.add_parser("check", help="validate a scene file and print it resolved")
    check.add_argument("scene", help="scene TOML file")
    return parser


def main(argv=None) -> int:
    args = _parser().parse_args(argv)
    # Validation first: no dolfinx import (and no JIT) before the scene is known good.
    from fenics_filament.scene import load_scene, main_scene

    try:
        scene = load_scene(args.scene) if args.scene else main_scene()
    except SceneError as exc:
        print(f"fenics-filament: invalid scene: {exc}", file=sys.stderr)
        return 2
    if args.command == "check":
        print(json.dumps(scene.to_dict(), indent=2, default=str))
        return 0

    import dolfinx_solver  # noqa: F401  (must precede dolfinx)

    from fenics_filament.newton import NewtonFailure
    from fenics_filament.run import run_scene

    try:
        summary = run_scene(scene, args.out, resume=args.resume, progress=args.progress)
    except SceneError as exc:
        print(f"fenics-filament: {exc}", file=sys.stderr)
        return 2
    except NewtonFailure as exc:
        print(f"fenics-filament: the solve did not converge: {exc}", file=sys.stderr)
        return 1
    if summary is not None:
        print(f"fenics-filament: wrote {args.out}/summary.json")
    return 0


if __name__ == "__main__":
    sys.exit(main())
