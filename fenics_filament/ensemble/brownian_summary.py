r"""The reductions of Brownian results: per system, over the ensemble, and the references
computed from the records (the control-variate mean, the local-tension equipartition).

- `record_statistics`: one system's records reduced per observable and filament;
- `combine_record`, `combine_brownian`: the ensemble summary on rank 0;
- `control_variate_summary`: ⟨ΔL⟩ with the run's control variate;
- `local_tension_equipartition`: the sine-mode bending energy at the recorded N(s).
"""

import numpy as np

from fenics_filament.analysis.control_variates import control_variate_mean
from fenics_filament.analysis.references import athermal_reference
from fenics_filament.analysis.statistics import filament_ensemble, mean_and_error
from fenics_filament.physics.overdamped import StepStatistics
from fenics_filament.physics.recorder import BROWNIAN_OBSERVABLES, EXCESS_LENGTH, Recorder
from fenics_filament.scene import Scene
from fenics_filament.theory import local_tension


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


#: Elements above which `local_tension_equipartition` is not computed: its dense operator
#: sum costs about 0.05 s per filament at 400 elements, 1.6 s at 2000 and 18 s at 5000
#: (a 0.4 GB sine table), after the run, on rank 0.
MAX_EQUIPARTITION_ELEMENTS = 1000


def local_tension_equipartition(results: list[dict], scene: Scene, kT: float) -> dict | None:
    r"""The bending energy of the sine-mode bands at the recorded N(s), beside uniform τ.

    Per filament, from its time-averaged axial force profile N(s) (the
    ``axial_force`` record), the sine-mode bending energies of the harmonic
    pinned filament, ``local_tension`` (κ∂⁴ − ∂(N∂),
    `fenics_filament.theory.local_tension.tension_operator_equipartition`), and
    their slowly-varying approximation ``local_average`` = Σ (kT/2)⟨κz²/(κz² + N(s))⟩,
    summed per band (`EQUIPARTITION_BANDS`, up to the mesh's elements − 1) and
    averaged over the ensemble (stderr: the spread of the independent samples), at the
    run's ``kT`` (the plan's);
    ``uniform_tension`` = Σ (kT/2) κz²/(κz² + τ). None without a record or at
    T = 0; a note for supports other than pinned–roller (no sine modes), a profile
    under which the filament buckles, or more than `MAX_EQUIPARTITION_ELEMENTS`.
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
    if f.elements > MAX_EQUIPARTITION_ELEMENTS:
        return {
            "note": f"not computed: {f.elements} elements exceed {MAX_EQUIPARTITION_ELEMENTS} "
            "(the exact operator sum is dense, O(elements^3) per filament at summary time)"
        }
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
