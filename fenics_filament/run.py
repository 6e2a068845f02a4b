"""Run a scene: pick the solver the scene asks for and write its results.

- no ``[time]`` section, no potential: static equilibrium under the end loads
  (:func:`run_static`);
- no ``[time]``, with a potential: athermal ensemble of static equilibria,
  one realisation per system;
- ``[time]``: Brownian dynamics.
"""

import time
from pathlib import Path

from mpi4py import MPI

from fenics_filament.beam import FilamentSystem
from fenics_filament.output import BeamWriter, write_json
from fenics_filament.scene import Scene
from fenics_filament.static import solve_static


def filament_results(system: FilamentSystem) -> list[dict]:
    """Per filament: right-end displacement, rotation, excess lengths.

    ``excess_length`` is SPEC.md's ΔL = −(u_x(L0) − u_x(0)), which includes
    the axial stretch; ``excess_length_geometric`` the contour length minus
    the end-to-end projection (the inextensible theory's ΔL).
    """
    right = system.end_state(system.right_ends)
    excess = system.excess_length()
    geometric = system.geometric_excess_length()
    return [
        {
            "right_end_displacement": [float(ux), float(uy)],
            "right_end_rotation": float(th),
            "excess_length": float(dl),
            "excess_length_geometric": float(dg),
        }
        for (ux, uy, th), dl, dg in zip(right, excess, geometric, strict=True)
    ]


def run_static(scene: Scene, out: Path) -> dict:
    """Static equilibrium of one system under its end loads (rank-local)."""
    start = time.perf_counter()
    system = FilamentSystem(scene.filament, scene.supports)
    stats = solve_static(system, scene.solver)
    if scene.output.xdmf:
        with BeamWriter(system, out / "beam.xdmf") as writer:
            writer.write(0.0)
    return {
        "mode": "static",
        "solver": stats.to_dict(),
        "filaments": filament_results(system),
        "wall_time": time.perf_counter() - start,
    }


def run_scene(
    scene: Scene,
    out: str | Path,
    comm=MPI.COMM_WORLD,
    resume: bool = False,
    progress: bool | None = None,
) -> dict | None:
    """Run ``scene``, write ``out/summary.json``; return the summary on rank 0.

    ``resume`` continues an interrupted run from the checkpoint in ``out``;
    ``progress`` shows a progress bar on rank 0 (None: when stderr is a terminal).
    """
    out = Path(out)
    if comm.rank == 0:
        out.mkdir(parents=True, exist_ok=True)
        # A summary left by an earlier run must not pass for this one's.
        (out / "summary.json").unlink(missing_ok=True)
    comm.barrier()
    start = time.perf_counter()
    if scene.is_static and scene.potential is None:
        summary = run_static(scene, out) if comm.rank == 0 else None
    elif scene.is_static:
        from fenics_filament.athermal import run_athermal

        summary = run_athermal(scene, out, comm)
    else:
        from fenics_filament.brownian import run_brownian

        summary = run_brownian(scene, out, comm, resume=resume, progress=progress)
    if comm.rank != 0:
        return None
    summary = {"scene": scene.to_dict(), **summary, "total_wall_time": time.perf_counter() - start}
    summary["ranks"] = comm.size
    write_json(out / "summary.json", summary)
    return summary
