"""The static task: no ``[time]``, no potential — one static equilibrium (`StaticTask`)."""

from fenics_filament.fe.system import FilamentSystem, filament_results
from fenics_filament.io.output import BeamWriter
from fenics_filament.physics.static import solve_static
from fenics_filament.scene import Scene


class StaticTask:
    """Static equilibrium of one system under its end and body loads."""

    mode = "static"

    def __init__(self, scene: Scene, out):
        self.scene, self.out, self.systems = scene, out, 1

    def units(self, k: int) -> int:
        return 1

    def run(self, k: int, ctx) -> dict:
        scene = self.scene
        system = FilamentSystem(scene.filament, scene.supports)
        stats = solve_static(system, scene.solver)
        if scene.output.xdmf:
            with BeamWriter(system, self.out / "beam.xdmf") as writer:
                writer.write(0.0)
        ctx.progress(1)
        return {
            "system": k,
            "solver": stats.to_dict(),
            "filaments": filament_results(system),
            "centrelines": [line.tolist() for line in system.centrelines()],  # for shape.png
        }

    def summarise(self, results: list[dict]) -> dict:
        (result,) = results
        return {"mode": "static", "solver": result["solver"], "filaments": result["filaments"]}
