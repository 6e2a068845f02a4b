"""The athermal task: no ``[time]``, a potential — system ``k`` is the static
equilibrium in realisation ``k`` (T = 0, "thermal part absent"): `AthermalTask`."""

from fenics_filament.analysis.references import athermal_reference, deviation
from fenics_filament.analysis.statistics import ensemble_statistics
from fenics_filament.fe.system import FilamentSystem
from fenics_filament.io.field_output import write_field_outputs
from fenics_filament.physics.athermal import CoupledStaticSolver, system_result
from fenics_filament.potentials import sample_field
from fenics_filament.scene import Scene


class AthermalTask:
    """Athermal ensemble: the equilibrium of system ``k`` in realisation ``k`` of the potential.

    **Seed rule**: the fields depend only on ``potential.seed`` and the system
    index; ``ensemble.seed`` (thermal noise) does not enter. One solver per
    rank, built on first use, reused for every realisation (the forms compile
    once); each solve starts from the same stage-1 state, so a system's
    result depends neither on the rank nor on what the rank solved before.
    """

    mode = "athermal"

    def __init__(self, scene: Scene, out):
        self.scene, self.out, self.systems = scene, out, scene.ensemble.systems
        self.solver = None

    def units(self, k: int) -> int:
        return 1

    def run(self, k: int, ctx) -> dict:
        scene = self.scene
        field = sample_field(scene.potential, k)
        if self.solver is None:
            system = FilamentSystem(scene.filament, scene.supports)
            self.solver = CoupledStaticSolver(system, field, scene.solver)
        stats = self.solver.solve(field)
        result = system_result(k, self.solver, scene, stats)
        result["prestate_solver"] = self.solver.prestate_result.to_dict()
        if k == 0 and scene.output.xdmf:
            write_field_outputs(self.solver.coupling, self.out)
        ctx.progress(1)
        return result

    def summarise(self, systems: list[dict]) -> dict:
        scene = self.scene
        geometric = [[f["excess_length_geometric"] for f in s["filaments"]] for s in systems]
        end = [[f["excess_length"] for f in s["filaments"]] for s in systems]
        summary = {
            "mode": "athermal",
            "note": "static equilibrium in each realisation (T = 0): environment.temperature "
            "is not used; fields from SeedSequence([potential.seed, system]); "
            "ensemble.seed (thermal noise) is not used",
            "potential_seed": scene.potential.seed,
            "ensemble_seed_unused": scene.ensemble.seed,
            "excess_length_definition": {
                "excess_length": "-u_x(L0) + u_x(0), includes axial stretch",
                "excess_length_geometric": "contour length - end-to-end x projection "
                "(inextensible theory's ΔL); used for the statistics",
            },
            "ensemble": ensemble_statistics(geometric),
            "ensemble_end_displacement": ensemble_statistics(end),
            "theory": athermal_reference(scene),
            "solver": {
                "newton_iterations": int(sum(s["solver"]["newton_iterations"] for s in systems)),
                "increments": int(sum(s["solver"]["increments"] for s in systems)),
                "bisections": int(sum(s["solver"]["bisections"] for s in systems)),
                "max_newton_iterations_per_system": int(
                    max(s["solver"]["newton_iterations"] for s in systems)
                ),
            },
            "prestate_solver": systems[0].get("prestate_solver"),
            "systems": systems,
        }
        t = summary["theory"].get("mean_excess_length")
        if t is not None and len(systems) > 1:
            e = summary["ensemble"]
            e["deviation_from_theory_in_se"] = deviation(e["mean"], t, e["standard_error"])
        return summary
