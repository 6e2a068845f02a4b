r"""The Brownian task: a ``[time]`` section — system ``k`` is one Brownian trajectory,
with or without a potential (realisation ``k``): `BrownianTask`.

Also the one builder of its stepper, `brownian_stepper` (benchmarks and tests
step what a run steps), and the athermal twin's Newton settings (`twin_solver`).
The reductions of its results are `fenics_filament.ensemble.brownian_summary`.
"""

import dataclasses
import time

import h5py

from fenics_filament.analysis.references import deviation
from fenics_filament.ensemble.brownian_summary import (
    combine_brownian,
    control_variate_summary,
    local_tension_equipartition,
    record_statistics,
)
from fenics_filament.ensemble.protocol import Interrupted
from fenics_filament.ensemble.references import add_unresolved_modes, thermal_reference
from fenics_filament.fe.coupling import PotentialCoupling
from fenics_filament.fe.system import FilamentSystem, filament_results
from fenics_filament.io.field_output import write_field_outputs
from fenics_filament.io.output import BeamWriter
from fenics_filament.physics.athermal import CoupledStaticSolver, linear_response_excess_lengths
from fenics_filament.physics.overdamped import OverdampedStepper, StepFailure, StepStatistics
from fenics_filament.physics.recorder import BROWNIAN_OBSERVABLES, EXCESS_LENGTH, Recorder
from fenics_filament.physics.static import solve_static
from fenics_filament.physics.trajectory import Trajectory
from fenics_filament.plan import RunPlan, resolve
from fenics_filament.potentials import sample_field
from fenics_filament.scene import Scene, Solver

#: HDF5 time series: units of each dataset (attribute ``units``).
TIMESERIES_UNITS = {o.name: o.units for o in BROWNIAN_OBSERVABLES} | {"time": "s"}


def brownian_stepper(
    plan: RunPlan | Scene,
    potential=None,
    solver=None,
    seed: int | None = None,
    system: FilamentSystem | None = None,
    coupling: PotentialCoupling | None = None,
    **options,
) -> OverdampedStepper:
    """The stepper of a Brownian run, built as `BrownianTask` builds it: the one builder.

    ``plan``: the run's `RunPlan`, or a scene (resolved here without its
    potential, or with ``potential``). Its system (``stepper.system``) at the
    static equilibrium of the end loads; the plan's scheme (and Δt), drag, k_BT
    and Newton settings (``plan.newton``) unless ``solver``; the ensemble's seed
    unless ``seed``; the scene's noise sign and substep depth; with the plan's
    potential (``evaluation`` resolved) a coupling to its realisation 0
    (``stepper.coupling``). ``system``: step this system from its current state
    instead (no static solve); ``coupling``: this coupling instead of realisation
    0's. ``options``: further `OverdampedStepper` keywords (e.g. ``fixman``,
    ``name``). Benchmarks and tests build their steppers here, so that they step
    what a run steps.
    """
    if not isinstance(plan, RunPlan):
        plan = resolve(dataclasses.replace(plan, potential=potential))
    elif potential is not None:
        raise ValueError("brownian_stepper: a plan carries its potential (potential=None)")
    scene = plan.scene
    if system is None:
        system = FilamentSystem(scene.filament, scene.supports)
        solve_static(system, scene.solver, name="brownian_start")
    if coupling is None and plan.potential is not None:
        coupling = PotentialCoupling(system, sample_field(plan.potential, 0))
    return OverdampedStepper(
        system,
        plan.scheme,
        plan.drag,
        plan.kT,
        plan.newton if solver is None else solver,
        coupling=coupling,
        seed=scene.ensemble.seed if seed is None else seed,
        noise_sign=scene.ensemble.noise_sign,
        max_depth=scene.solver.max_substep_depth,
        **options,
    )


#: Residual norm [pN] at which an athermal twin counts as converged, at least. Measured
#: (the paper's filament and potential, 200 elements, mip tangent): at τ = 0.1 and
#: 0.01 pN Newton's residual stalls at 0.9–1.3e-8 pN in some realisations, so the
#: scene's default atol (1e-12) ends the run; at 1e-7 pN they converge. A twin needs
#: no more: any deterministic function of the realisation is an unbiased control.
TWIN_ATOL = 1e-7


def twin_solver(scene: Scene) -> Solver:
    """The Newton settings of an athermal twin: ``solver`` with atol >= `TWIN_ATOL`."""
    return dataclasses.replace(scene.solver, atol=max(scene.solver.atol, TWIN_ATOL))


class BrownianTask:
    """Brownian trajectories: system ``k`` runs ``time.steps`` steps of its own noise.

    One stepper per rank serves all its systems (the compiled forms and the
    SNES are reused; the state, the noise key and the field are swapped).
    A trajectory starts from the static equilibrium of the end loads, or with
    ``ensemble.start = "athermal"`` from its realisation's athermal equilibrium.

    In a potential, system ``k`` may also carry a control (``ensemble.control_variate``,
    docs/variance_reduction.md): its **athermal twin** (``athermal_twin``: the static
    equilibrium at T = 0 in realisation ``k``, solved as `AthermalTask` solves
    system ``k``, in the exact field and with `twin_solver`) or its exact **linear response**
    ΔL (``linear_response``, theory.ensemble). With ``ensemble.athermal_systems`` = M
    the task has M systems: ``k < ensemble.systems`` Brownian with their twins,
    the others twins alone (no dynamics), so that the runner deals, stores,
    resumes and slices them like any system.
    """

    mode = "brownian"

    def __init__(self, plan: RunPlan, out):
        scene = plan.scene
        self.plan, self.scene, self.out = plan, scene, out
        e = scene.ensemble
        #: Systems with a trajectory; k >= this are athermal controls only.
        self.trajectories = e.systems
        self.systems = max(e.systems, e.athermal_systems)
        self._stepper = None
        self._twin = None
        #: The potential of the athermal twins: the scene's, evaluated directly.
        self.twin_potential = (
            dataclasses.replace(scene.potential, evaluation="direct")
            if scene.potential is not None
            else None
        )
        #: The scene's potential, ``evaluation = "auto"`` resolved (the plan's).
        self.potential = plan.potential

    def units(self, k: int) -> int:
        return self.scene.time.steps if k < self.trajectories else 1

    def _build(self):
        self._stepper = brownian_stepper(self.plan)
        self.start = self._stepper.system.w.x.array.copy()
        self.coupling = self._stepper.coupling

    def athermal_twin(self, k: int) -> dict:
        """System ``k``'s athermal twin: ΔL per filament (end and geometric) and the solver's
        statistics; its state stays in ``self._twin.system`` (the athermal start).

        Solved in the realisation's exact field (``evaluation = "direct"``, what an
        athermal run resolves ``auto`` to) with `twin_solver`'s Newton settings.
        """
        field = sample_field(self.twin_potential, k)
        if self._twin is None:
            system = FilamentSystem(self.scene.filament, self.scene.supports)
            self._twin = CoupledStaticSolver(system, field, twin_solver(self.scene), name="twin")
        stats = self._twin.solve(field)
        filaments = filament_results(self._twin.system)
        return {
            "excess_length": [f["excess_length"] for f in filaments],
            "excess_length_geometric": [f["excess_length_geometric"] for f in filaments],
            "solver": stats.to_dict(),
        }

    def _controls(self, k: int) -> dict:
        """The controls system ``k`` carries (and the twin's state, for the athermal start)."""
        e, out = self.scene.ensemble, {}
        if e.control_variate == "athermal_twin" or e.start == "athermal":
            out["athermal_twin"] = self.athermal_twin(k)
        if e.control_variate == "linear_response":
            field = sample_field(self.twin_potential, k)  # its amplitudes, no table
            out["linear_response"] = linear_response_excess_lengths(field, self.scene)
        return out

    def run(self, k: int, ctx) -> dict:
        """Advance system ``k`` to the end (or raise Interrupted/StepFailure after a checkpoint)."""
        if k >= self.trajectories:
            result = {"system": k, "athermal_only": True, **self._controls(k)}
            ctx.progress(1)
            return result
        if self._stepper is None:
            self._build()
        scene, stepper = self.scene, self._stepper
        system = stepper.system
        paths = ctx.paths(k)
        controls = self._controls(k) if self.scene.potential is not None else {}
        start = self.start
        if scene.ensemble.start == "athermal":
            start = self._twin.system.w.x.array.copy()
        if self.coupling is not None:
            self.coupling.set_field(sample_field(self.potential, k))
        start_wall = time.perf_counter()
        trajectory = Trajectory(
            stepper, k, scene.time.steps, start, BROWNIAN_OBSERVABLES, scene.time.burn_in
        )
        snap = ctx.checkpoint(k)
        if snap is not None:
            trajectory.restore(snap)
            ctx.progress(trajectory.step)
        first = trajectory.step
        writer = None
        every = scene.output.every if scene.output.xdmf else 0
        if every > 0:
            paths["xdmf"].parent.mkdir(parents=True, exist_ok=True)
            name = (
                paths["xdmf"] if first == 0 else paths["xdmf"].with_stem(f"system_{k:04d}_{first}")
            )
            writer = BeamWriter(system, name)

        def on_step(done):
            ctx.step_done()
            ctx.progress(1)
            if writer is not None and done % every == 0:
                writer.write(done * self.plan.dt)

        try:
            while not trajectory.done:
                reason = ctx.stop_reason()
                if reason is not None:
                    ctx.save_checkpoint(k, trajectory.snapshot())
                    raise Interrupted(f"system {k} stopped at step {trajectory.step} ({reason})")
                until = (trajectory.step // ctx.checkpoint_every + 1) * ctx.checkpoint_every
                try:
                    trajectory.advance(
                        until, should_stop=lambda: ctx.stop_reason() is not None, on_step=on_step
                    )
                except StepFailure:
                    ctx.save_checkpoint(k, trajectory.snapshot())
                    raise
                if not trajectory.done and trajectory.step % ctx.checkpoint_every == 0:
                    ctx.save_checkpoint(k, trajectory.snapshot())
        finally:
            if writer is not None:
                writer.close()
        result = self._finish(k, paths, trajectory.recorder, stepper.statistics, start_wall)
        return result | controls

    def _finish(self, k, paths, recorder: Recorder, stats: StepStatistics, start_wall) -> dict:
        """System ``k``'s result and files: every record written and reduced per name."""
        scene, system = self.scene, self._stepper.system
        dt, burn = self.plan.dt, scene.time.burn_in
        series = recorder.series(EXCESS_LENGTH.name)
        paths["timeseries"].parent.mkdir(parents=True, exist_ok=True)
        with h5py.File(paths["timeseries"], "w") as h5:
            recorder.write(h5, dt)
            h5.attrs.update(
                {
                    "system": k,
                    "seed": scene.ensemble.seed,
                    "dt": dt,
                    "burn_in": burn,
                    "dt_units": "s",
                }
            )
        if scene.output.xdmf and scene.output.every == 0:
            paths["xdmf"].parent.mkdir(parents=True, exist_ok=True)
            with BeamWriter(system, paths["xdmf"]) as writer:
                writer.write(len(series) * dt)
        if scene.output.xdmf and self.coupling is not None and k == 0:
            # The paper's Fig. 1 view of system 0 at the end of its run.
            (self.out / "field").mkdir(parents=True, exist_ok=True)
            write_field_outputs(self.coupling, self.out / "field")
        observables = record_statistics(k, recorder, burn)
        newton = stats.to_dict()
        newton["backend"] = self._stepper.backend
        if self._stepper.backend_note is not None:
            newton["backend_note"] = self._stepper.backend_note
        return {
            "system": k,
            "filaments": observables.pop(EXCESS_LENGTH.name),
            "observables": observables,
            "final_excess_length": series[-1].tolist(),
            "newton": newton,
            "wall_time": time.perf_counter() - start_wall,
        }

    def summarise(self, results: list[dict]) -> dict:
        controls_only = [r for r in results if r.get("athermal_only")]
        results = [r for r in results if not r.get("athermal_only")]
        if not results:  # a slice of extra twins (systems >= ensemble.systems) alone
            systems = sorted(r["system"] for r in controls_only)
            return {
                "mode": "brownian",
                "athermal_twins_only": systems,
                "note": f"this slice holds only the athermal twins of systems {systems} (no "
                "Brownian system, so no <dL>): merge it with the slices of the Brownian "
                "systems (fenics-filament merge) for the control-variate estimate",
            }
        summary = combine_brownian(results, self.scene)
        if self.scene.ensemble.control_variate != "none":
            summary["control_variate"] = control_variate_summary(results, controls_only, self.scene)
        summary["newton"]["xtol"] = self.plan.newton.xtol
        for key in ("backend", "backend_note"):  # the Newton backend used, and why not compiled
            values = sorted({r["newton"][key] for r in results if key in r["newton"]})
            if values:
                summary["newton"][key] = values[0] if len(values) == 1 else values
        if self.potential is not None:
            summary["potential_evaluation"] = self.potential.evaluation
        try:  # after the whole run: a failing reference must never cost the summary
            equipartition = local_tension_equipartition(results, self.scene, self.plan.kT)
        except Exception as exc:  # noqa: BLE001
            equipartition = {"error": f"local_tension_equipartition failed: {exc!r}"}
        if equipartition is not None:
            summary["equipartition"] = equipartition
        try:
            reference = thermal_reference(self.plan)
        except Exception as exc:  # noqa: BLE001
            reference = {"error": f"thermal_reference failed: {exc!r}"}
        if reference is not None and "chain_scheme" in reference:
            el = summary["excess_length"]
            reference["deviation_in_stderr"] = deviation(
                el["mean"], reference["chain_scheme"], el["stderr_thermal"]
            )
            reference["note"] += (
                "; deviation_in_stderr = (mean - chain_scheme) / stderr_thermal (block "
                "averaging of every filament's series: better determined than the spread of a "
                "few filament means, and without a potential the only error)"
            )
        if reference is not None:
            summary["theory"] = reference
        return add_unresolved_modes(summary, self.plan, reference)
