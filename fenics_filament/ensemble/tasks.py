r"""What the ensemble runner runs: one task per kind of scene, one result per system.

A task turns the physics (`fenics_filament.physics`) into per-system
results and an ensemble summary; the runner (`fenics_filament.ensemble.runner`)
deals its systems over MPI ranks, stores each finished system, checkpoints,
resumes and gathers. Four tasks, chosen by `task_for`:

- `StaticTask`: no ``[time]``, no potential — one static equilibrium;
- `AthermalTask`: no ``[time]``, a potential — system ``k`` is the
  static equilibrium in realisation ``k`` (T = 0, "thermal part absent");
- `BrownianTask`: a ``[time]`` section — system ``k`` is one Brownian
  trajectory, with or without a potential (realisation ``k``).
- `EquilibriumTask`: a ``[sampling]``
  section — system ``k`` sampled exactly from the FE Gibbs law (realisation ``k``).

Every task has ``systems`` (how many), ``units(k)`` (progress units of one
system: its time steps, or 1), ``run(k, ctx)`` (the result of system ``k``,
a JSON-ready dict) and ``summarise(results)`` (rank 0, the summary's
mode-specific part, references included).
"""

import dataclasses
import time

import h5py
import numpy as np

from fenics_filament.analysis.control_variates import control_variate_mean
from fenics_filament.analysis.references import (
    athermal_reference,
    deviation,
    thermal_reference,
    unresolved_modes,
)
from fenics_filament.analysis.statistics import (
    ensemble_statistics,
    filament_ensemble,
    mean_and_error,
)
from fenics_filament.fe.coupling import PotentialCoupling
from fenics_filament.fe.system import FilamentSystem, filament_results
from fenics_filament.io.field_output import write_field_outputs
from fenics_filament.io.output import BeamWriter
from fenics_filament.io.scene import Scene, Solver
from fenics_filament.physics.athermal import (
    CoupledStaticSolver,
    linear_response_excess_lengths,
    system_result,
)
from fenics_filament.physics.overdamped import OverdampedStepper, StepFailure, StepStatistics
from fenics_filament.physics.recorder import BROWNIAN_OBSERVABLES, EXCESS_LENGTH, Recorder
from fenics_filament.physics.static import solve_static
from fenics_filament.physics.trajectory import Trajectory
from fenics_filament.plan import RunPlan, as_plan, resolve
from fenics_filament.potentials import brownian_evaluation, sample_field  # noqa: F401
from fenics_filament.theory import local_tension
from fenics_filament.units import thermal_energy


class Interrupted(Exception):
    """The run was asked to stop (signal or step budget) after a checkpoint."""


def task_for(plan: RunPlan | Scene, out):
    """The task a run plan (or a scene, resolved here) asks for."""
    plan = as_plan(plan)
    scene = plan.scene
    if scene.sampling is not None:
        from fenics_filament.ensemble.equilibrium import EquilibriumTask  # imports this module

        # The potential's evaluation is the plan's: resolved once, not searched again.
        return EquilibriumTask(plan.scene_for_run(), out)
    if scene.is_static and scene.potential is None:
        return StaticTask(scene, out)
    if scene.is_static:
        return AthermalTask(scene, out)
    return BrownianTask(plan, out)


# ---------------------------------------------------------------- static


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


# ---------------------------------------------------------------- athermal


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


# ---------------------------------------------------------------- Brownian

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
                writer.write(done * scene.time.dt)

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
        dt, burn = scene.time.dt, scene.time.burn_in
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
            equipartition = local_tension_equipartition(results, self.scene)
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


def add_unresolved_modes(summary: dict, plan: RunPlan | Scene, reference: dict | None) -> dict:
    """``summary`` with ``theory.unresolved_modes``, ``excess_length.mean_with_unresolved_modes``.

    Where `unresolved_modes` has a correction for ``plan`` (a plan or a scene; ``reference``: its
    `thermal_reference` without a potential, if made); never raises (a failure is
    recorded as ``{"error": …}`` and nothing is added).
    """
    try:
        scene = plan.scene if isinstance(plan, RunPlan) else plan
        unresolved = unresolved_modes(
            plan, reference if scene.potential is None and reference else None
        )
    except Exception as exc:  # noqa: BLE001
        unresolved = {"error": f"unresolved_modes failed: {exc!r}"}
    if unresolved is not None and "correction" in unresolved:
        summary.setdefault("theory", {})["unresolved_modes"] = unresolved
        el = summary["excess_length"]
        el["mean_with_unresolved_modes"] = el["mean"] + unresolved["correction"]
    return summary


def control_variate_summary(results: list[dict], controls_only: list[dict], scene: Scene) -> dict:
    r"""⟨ΔL⟩ with the run's control variate (analysis.control_variates), beside the plain mean.

    The samples are the systems: y_k the mean over system k's filaments of their
    ⟨ΔL⟩ after burn-in (the plain estimate's samples in a potential), x_k the
    mean over its filaments of the control: the athermal twin's end-displacement
    ΔL (μ̂ the mean over the M systems' twins, ``controls_only`` the M − n
    without dynamics) or the exact linear-response ΔL (μ the exact ensemble mean
    of ``athermal_reference``, the same mode sum averaged over the sampled
    ensemble: ⟨⟨ΔL⟩⟩_CV = ȳ − β(x̄ − μ)). Raises nothing: an estimate that cannot
    be made says why in ``error``.
    """
    kind = scene.ensemble.control_variate
    key = "athermal_twin" if kind == "athermal_twin" else "linear_response"

    def value(r):
        entry = r[key]
        return float(np.mean(entry["excess_length"] if key == "athermal_twin" else entry))

    y = [np.mean([f["mean"] for f in r["filaments"]]) for r in results]
    x = [value(r) for r in results]
    out = {"kind": kind}
    try:
        if kind == "athermal_twin":
            out |= control_variate_mean(y, x, extra=[value(r) for r in controls_only])
        else:
            out |= control_variate_mean(y, x, mean=athermal_reference(scene)["mean_excess_length"])
    except (ValueError, KeyError) as exc:
        out["error"] = str(exc)
    out["note"] = (
        "mean = plain_mean - beta (mean of the pairs' controls - control_mean); stderr by "
        "the regression formula (beta's and control_mean's errors included); "
        "variance_reduction = (plain_stderr / stderr)^2; samples: the systems' filament-"
        "averaged <dL> and their controls (docs/variance_reduction.md)"
    )
    return out


def record_statistics(k: int, recorder: Recorder, burn: int) -> dict:
    """System ``k``'s records reduced per observable and filament (a JSON-ready dict).

    A series: its mean after the first ``burn`` steps with the block-averaging
    error (`mean_and_error`); a profile: its time average (``profile``, per
    element), the arclength mean, min and max of it, and ``averaged_steps``.
    """
    out = {}
    for o in recorder.observables:
        if o.averaged:
            mean = recorder.average(o.name)
            rows = [None] * recorder.filaments if mean is None else mean
            out[o.name] = [
                {
                    "system": k,
                    "filament": i,
                    "mean": float("nan") if row is None else float(np.mean(row)),
                    "min": float("nan") if row is None else float(np.min(row)),
                    "max": float("nan") if row is None else float(np.max(row)),
                    "averaged_steps": recorder.averaged_steps,
                    "profile": None if row is None else row.tolist(),
                }
                for i, row in enumerate(rows)
            ]
        else:
            series = recorder.series(o.name)
            out[o.name] = [
                {"system": k, "filament": i, **mean_and_error(series[burn:, i])}
                for i in range(series.shape[1])
            ]
    return out


def combine_record(name: str, results: list[dict], scene: Scene) -> dict:
    """The ensemble of the observable ``name`` over the systems' results (rank 0).

    A series as ΔL (`filament_ensemble`); a profile: the ensemble mean and error of
    the filaments' arclength means, and the smallest and largest value of any
    filament's time-averaged profile. ``{"error": …}`` if a result has no record
    of it (a system finished by an older fenics-filament).
    """
    observable = {o.name: o for o in BROWNIAN_OBSERVABLES}[name]
    missing = [r["system"] for r in results if name not in r.get("observables", {})]
    if missing:
        return {
            "error": f"systems {missing} have no {name} record (finished by an older "
            "fenics-filament, which did not record it): rerun them for this entry",
        }
    by_system = [r["observables"][name] for r in results]
    stats = filament_ensemble(by_system, scene.potential is not None)
    spread = stats.pop("spread")
    out = {"units": observable.units, "description": observable.description}
    if observable.averaged:
        filaments = [f for system in by_system for f in system]
        out |= {
            "mean": stats["mean"],
            "stderr": stats["stderr_ensemble"],
            "ensemble_samples": stats["ensemble_samples"],
            "min": float(np.min([f["min"] for f in filaments])),
            "max": float(np.max([f["max"] for f in filaments])),
            "averaged_steps": filaments[0]["averaged_steps"],
            "note": "mean: of the filaments' arclength-mean time averages (after burn-in); "
            f"stderr: {spread}; min, max: of any filament's time-averaged profile "
            "(systems/system_KKKK.json observables, timeseries/system_KKKK.h5)",
        }
    else:
        out |= stats | {"note": f"after burn-in, as excess_length; stderr_ensemble: {spread}"}
    return out


#: Bands of sine modes n in which `local_tension_equipartition` sums the bending
#: energy: those of theory.known_bias (the frozen-mode metric effect's bands).
EQUIPARTITION_BANDS = ((1, 7), (8, 20), (21, 60), (61, None))


def local_tension_equipartition(results: list[dict], scene: Scene) -> dict | None:
    r"""The bending energy of the sine-mode bands at the recorded N(s), beside uniform τ.

    Per filament, from its time-averaged axial force profile N(s) (the
    ``axial_force`` record), the sine-mode bending energies of the harmonic
    pinned filament, ``local_tension`` (κ∂⁴ − ∂(N∂),
    `fenics_filament.theory.local_tension.tension_operator_equipartition`), and
    their slowly-varying approximation ``local_average`` = Σ (kT/2)⟨κz²/(κz² + N(s))⟩,
    summed per band (`EQUIPARTITION_BANDS`, up to the mesh's elements − 1) and
    averaged over the ensemble (stderr: the spread of the independent samples);
    ``uniform_tension`` = Σ (kT/2) κz²/(κz² + τ). None without a record or at
    T = 0; a note for supports other than pinned–roller (no sine modes) or a
    profile under which the filament buckles.
    """
    if scene.environment.temperature == 0 or not results:
        return None
    name = "axial_force"
    if any(name not in r.get("observables", {}) for r in results):
        return None
    left, right = scene.supports.left, scene.supports.right
    if not (left.type == "pinned" and right.type == "roller"):
        return {"note": f"sine modes need pinned ends: none for {left.type}–{right.type}"}
    f = scene.filament
    kT = thermal_energy(scene.environment.temperature)
    top = f.elements - 1
    bands = [(a, min(b or top, top)) for a, b in EQUIPARTITION_BANDS if a <= top]
    modes = np.arange(1, top + 1)
    per_band = {"local_tension": [], "local_average": []}
    try:
        for r in results:
            rows = {key: [] for key in per_band}
            for filament in r["observables"][name]:
                N = np.asarray(filament["profile"], dtype=float)
                energies = {
                    "local_tension": local_tension.tension_operator_equipartition(
                        N, modes, f.length, f.bending_stiffness, kT
                    ),
                    "local_average": local_tension.local_average_equipartition(
                        N, modes, f.length, f.bending_stiffness, kT
                    ),
                }
                for key, e in energies.items():
                    rows[key].append([float(np.sum(e[a - 1 : b])) for a, b in bands])
            for key in per_band:
                per_band[key].append(np.array(rows[key]))
    except (ValueError, TypeError) as exc:
        return {"note": f"no local-tension equipartition: {exc}"}
    out = {"bands": [list(b) for b in bands], "units": "pN um"}
    tau = scene.end_tension
    if tau is not None and tau > 0:
        uniform = local_tension.uniform_tension_equipartition(
            modes, f.length, f.bending_stiffness, tau, kT
        )
        out["uniform_tension"] = [float(np.sum(uniform[a - 1 : b])) for a, b in bands]
    for key, values in per_band.items():
        columns = [
            filament_ensemble(
                [[{"mean": v[i], "stderr": float("nan")} for v in system] for system in values],
                scene.potential is not None,
            )
            for i in range(len(bands))
        ]
        out[key] = {
            "mean": [c["mean"] for c in columns],
            "stderr": [c["stderr_ensemble"] for c in columns],
        }
    if "uniform_tension" in out:
        out["local_tension_ratio"] = [
            m / u for m, u in zip(out["local_tension"]["mean"], out["uniform_tension"], strict=True)
        ]
    out["note"] = (
        "bending energy summed over the sine modes n of each band [a, b]: local_tension the "
        "harmonic pinned filament in each filament's time-averaged axial force N(s) "
        "(observables.axial_force: modes of kappa d^4 - d(N d)), local_average its "
        "slowly-varying limit sum (kT/2) <kappa z^2 / (kappa z^2 + N(s))>_s, uniform_tension "
        "sum (kT/2) kappa z^2 / (kappa z^2 + tau); means over the ensemble, stderr the spread "
        "of the independent samples; the potential's own curvature is not in them "
        "(docs/output.md)"
    )
    return out


def combine_brownian(results: list[dict], scene: Scene) -> dict:
    """Ensemble summary from the per-system results of a Brownian run (rank 0).

    Without a potential every filament is an independent sample, so the
    ensemble error is the spread of the filament means. With one, the
    filaments of a system share its realisation of the potential, so the
    independent samples are the systems: the spread of the per-system means
    (each the mean over that system's filaments). Every recorded observable
    besides ΔL is combined by name into ``observables`` (`combine_record`).
    """
    el = filament_ensemble([r["filaments"] for r in results], scene.potential is not None)
    spread = el.pop("spread")
    total = StepStatistics()
    for r in results:
        total.add(StepStatistics.from_dict(r["newton"]))
    return {
        "mode": "brownian",
        "excess_length": el
        | {
            "averaged_steps": scene.time.steps - scene.time.burn_in,
            "note": "after burn-in; stderr_thermal: block averaging of each filament's series "
            f"(time correlation), combined; stderr_ensemble: {spread}, over "
            "ensemble_samples; stderr = stderr_ensemble if ensemble_samples > 1, else "
            "stderr_thermal; filaments_without_plateau: filaments whose block-averaging error "
            "had not plateaued (correlation time not short against the run: their stderr "
            "is too small)",
        },
        "observables": {
            o.name: combine_record(o.name, results, scene)
            for o in BROWNIAN_OBSERVABLES
            if o is not EXCESS_LENGTH
        },
        "filaments": [f for r in results for f in r["filaments"]],
        "newton": total.to_dict(),
        "systems": [
            {"system": r["system"], "newton": r["newton"], "wall_time": r["wall_time"]}
            for r in results
        ],
    }
