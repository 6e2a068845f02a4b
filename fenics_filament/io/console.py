r"""What a run says on the console: the result block, built from the summary alone.

`result_block` is pure (a summary dict in, text out) so that it is
tested without running anything; the CLI prints it on stdout (rank 0) at the
end of every complete run. It names every number by its key in
``summary.json``, so that the console and the file never disagree on what
an error bar is:

- Brownian: ⟨ΔL⟩ = ``excess_length.mean`` ± ``excess_length.stderr`` (the
  one "SE" of the run; it is ``stderr_ensemble`` when there is more than one
  ensemble sample, else ``stderr_thermal``); the deviation from the
  reference ``theory.chain_scheme`` (older summaries:
  ``theory.chain_implicit_euler``) is ``theory.deviation_in_stderr``, in
  units of ``excess_length.stderr_thermal``, as the summary computes it;
  the recorded axial force (``observables.axial_force``) and the bending
  energy at it against uniform τ per band (``equipartition.local_tension_ratio``);
- equilibrium: the same ⟨ΔL⟩ block (one function for both), against
  ``theory.chain_gibbs``, with the sampler's mixing diagnostics;
- athermal: ``ensemble.mean`` ± ``ensemble.standard_error`` and
  ``ensemble.deviation_from_theory_in_se`` against
  ``theory.mean_excess_length``;
- static: ΔL of each filament (no error bar: one deterministic solve).

**Plateau rule** (`steps_for_plateau`). ``excess_length.filaments_without_plateau``
counts filaments whose block-averaging error had not plateaued (their
``stderr`` is too small). Measured on AR(1) series
(`fenics_filament.analysis.statistics`), the plateau test flags 10 % of
the series at a correlation time τ = n/256 samples and 88 % at n/64; so we
ask for ``n ≥ 256·τ_int`` averaged steps, with τ_int the largest
``tau_int_samples`` among the flagged filaments, and at least twice the
current length (a τ_int estimated before the plateau is itself too small,
and a flag at small τ is a 1.5 % false alarm that a doubled run clears).
"""

import math

#: Averaged steps per integrated autocorrelation time for a reliable plateau (see module doc).
PLATEAU_FACTOR = 256

NOTHING_TO_COMPUTE = (
    "nothing to compute: no load, no potential, no [time] section — the straight "
    "filament is the solution"
)


def nothing_to_compute(scene) -> bool:
    """A static scene without any load or potential: the straight filament is the answer."""
    if not scene.is_static or scene.potential is not None:
        return False
    loads = [getattr(scene.filament, "line_load", (0.0, 0.0))]
    for end in (scene.supports.left, scene.supports.right):
        loads += [end.force, (end.moment,)]
    return all(float(x) == 0.0 for load in loads for x in load)


def _num(x, unit: str = "") -> str:
    if isinstance(x, str):  # non-finite floats are stored as strings ("nan")
        return x
    if x is None:
        return "n/a"
    if not math.isfinite(x):
        return str(x)
    return f"{x:.4g} {unit}".rstrip()


def _dev(x) -> str:
    if isinstance(x, str) or x is None or not math.isfinite(x):
        return "n/a"
    return f"{x:+.2f}"


def steps_for_plateau(filaments: list[dict], averaged_steps: int) -> int | None:
    """Averaged steps after which the flagged filaments should plateau (rule in module doc)."""
    taus = [
        f.get("tau_int_samples")
        for f in filaments
        if not f.get("plateau", False) and isinstance(f.get("tau_int_samples"), int | float)
    ]
    taus = [t for t in taus if math.isfinite(t)]
    if not taus:
        return None
    return int(max(2 * averaged_steps, math.ceil(PLATEAU_FACTOR * max(taus))))


#: The reference theory.deviation_in_stderr is computed against (the first present).
_REFERENCE_KEYS = {"chain_scheme", "chain_implicit_euler"}


def _ensemble_mean(summary: dict) -> list[str]:
    """⟨ΔL⟩ of a Brownian or an equilibrium run: the same statistics, one block.

    Both summaries carry ``excess_length`` from
    `fenics_filament.analysis.statistics.filament_ensemble`; what differs is
    what was averaged (time steps, or a sampler's proposals), the references,
    and the diagnostics (Newton, or the sampler's mixing).
    """
    el = summary["excess_length"]
    brownian = summary.get("mode") == "brownian"
    which = "stderr_ensemble" if el.get("ensemble_samples", 0) > 1 else "stderr_thermal"
    averaged = (
        f"{el.get('averaged_steps')} averaged steps each"
        if brownian
        else f"{el.get('averaged_samples')} recorded proposals each"
    )
    lines = [
        f"  ⟨ΔL⟩ = {_num(el['mean'], 'µm')} ± {_num(el['stderr'], 'µm')}  "
        f"(± is excess_length.stderr = {which}, over {el.get('ensemble_samples')} "
        f"ensemble samples; {el.get('filaments')} filaments, {averaged})",
        f"  excess_length.stderr_thermal = {_num(el.get('stderr_thermal'), 'µm')}, "
        f"excess_length.stderr_ensemble = {_num(el.get('stderr_ensemble'), 'µm')}",
    ]
    if brownian:
        lines += _control_variate(summary.get("control_variate"))
        lines += _brownian_theory(summary.get("theory"))
    else:
        lines += _equilibrium_theory(summary.get("theory") or {})
    theory = summary.get("theory") or {}
    if "mean_with_unresolved_modes" in el:
        compare = (
            f"; compare with theory.continuum = {_num(theory['continuum'], 'µm')}"
            if "continuum" in theory
            else ""
        )
        lines.append(
            "  excess_length.mean_with_unresolved_modes = "
            f"{_num(el['mean_with_unresolved_modes'], 'µm')} (+ the modes the mesh does "
            f"not carry, theory.unresolved_modes{compare})"
        )
    if brownian:
        newton = _newton_line(summary.get("newton") or {})
        if newton:
            lines.append(newton)
        lines += _equipartition_lines(summary)
    else:
        lines.append(_mixing_line(summary))
    if "potential_evaluation" in summary:
        lines.append(f"  potential_evaluation = {summary['potential_evaluation']}")
    if not brownian:
        lines += _rhat_warning(summary)
    bad = el.get("filaments_without_plateau", 0)
    if bad:
        if brownian:
            steps = steps_for_plateau(summary.get("filaments", []), el.get("averaged_steps", 0))
            remedy = (
                f"; run at least ~{steps} averaged steps (time.steps − time.burn_in, now "
                f"{el.get('averaged_steps')}; rough: {PLATEAU_FACTOR}·τ_int) to fix it"
                if steps
                else ""
            )
            same = " (= excess_length.stderr)" if which == "stderr_thermal" else ""
            also = " and theory.deviation_in_stderr are"
        else:
            remedy, same, also = "; raise sampling.samples", "", " is"
        lines.append(
            f"  WARNING excess_length.filaments_without_plateau = {bad} of "
            f"{el.get('filaments')}: their block-averaging error had not plateaued, so "
            f"excess_length.stderr_thermal{same}{also} unreliable (the error bar too "
            f"small){remedy}"
        )
    return lines


def _control_variate(cv: dict | None) -> list[str]:
    if cv is None:
        return []
    return [
        f"  control_variate.mean = {_num(cv['mean'], 'µm')} ± {_num(cv['stderr'], 'µm')} "
        f"({cv['kind']}: ρ = {cv['correlation']:.3f}, variance_reduction = "
        f"{cv['variance_reduction']:.3g}; {cv['pairs']} pairs, controls "
        f"{cv['controls'] or 'exact mean'})"
        if "error" not in cv
        else f"  control_variate: {cv['error']}"
    ]


def _brownian_theory(theory: dict | None) -> list[str]:
    """A Brownian run's references: the scheme's exact chain mean first."""
    if theory is None:
        return ["  theory: none for this scene (a potential, or T = 0)"]
    if not _REFERENCE_KEYS & theory.keys():
        return [f"  theory: {theory.get('note') or theory.get('error') or 'none'}"]
    key = next(k for k in ("chain_scheme", "chain_implicit_euler") if k in theory)
    scheme = f" ({theory['scheme']} scheme)" if "scheme" in theory else ""
    lines = [
        f"  theory.{key} = {_num(theory[key], 'µm')}{scheme}: deviation "
        f"{_dev(theory.get('deviation_in_stderr'))} (theory.deviation_in_stderr, in "
        "units of excess_length.stderr_thermal)"
    ]
    if "known_bias" in theory:
        lines.append(f"  theory.known_bias: {theory['known_bias']}")
    others = [
        f"theory.{k} = {_num(theory[k], 'µm')}"
        for k in ("chain_implicit_euler", "chain_gibbs", "continuum", "static")
        if k in theory and k != key
    ]
    if others:
        lines.append("  " + ", ".join(others))
    return lines


def _equilibrium_theory(theory: dict) -> list[str]:
    if "chain_gibbs" not in theory:
        return []
    return [
        f"  theory.chain_gibbs = {_num(theory['chain_gibbs'], 'µm')}: deviation "
        f"{_dev(theory.get('deviation_in_stderr'))} (theory.deviation_in_stderr, in "
        "units of excess_length.stderr_thermal)"
    ]


def _equipartition_lines(summary: dict) -> list[str]:
    """Every recorded observable but ΔL, and the bending energy at the recorded N(s)."""
    lines = []
    for name, entry in (summary.get("observables") or {}).items():
        if "error" in entry or "mean" not in entry:
            continue
        units = entry.get("units", "")
        stderr = entry.get("stderr", entry.get("stderr_ensemble"))
        line = f"  observables.{name}.mean = {_num(entry['mean'], units)}"
        if stderr is not None:
            line += f" ± {_num(stderr, units)}"
        line += f" ({entry.get('description', name)}"
        if "min" in entry:
            line += f"; min {_num(entry['min'])}, max {_num(entry['max'])} {units} anywhere"
        lines.append(line + ")")
    e = summary.get("equipartition") or {}
    if "local_tension_ratio" in e:
        bands = ", ".join(
            f"n = {a}–{b}: {r:.4f}"
            for (a, b), r in zip(e["bands"], e["local_tension_ratio"], strict=True)
        )
        lines.append(
            "  equipartition.local_tension_ratio (bending energy at the recorded N(s) / at "
            f"uniform τ): {bands}"
        )
    return lines


def _mixing_line(summary: dict) -> str:
    acc, tau, rhat = summary["acceptance"], summary["tau_int"], summary["rhat"]
    line = (
        f"  acceptance.mean = {acc['mean']:.3f} (min {acc['min']:.3f}), tau_int.max = "
        f"{_num(tau['max'])} proposals, rhat.max = {_num(rhat['max'])}"
    )
    swaps = summary.get("swap_acceptance")
    if swaps:
        line += f", swap_acceptance.min = {swaps['min']:.3f} ({summary['replicas']} replicas)"
    return line


def _rhat_warning(summary: dict) -> list[str]:
    el, rhat = summary["excess_length"], summary["rhat"]
    above = el.get("filaments_above_rhat", 0)
    if not above:
        return []
    return [
        f"  WARNING excess_length.filaments_above_rhat = {above} of {el.get('filaments')}: "
        f"split R-hat above {rhat['warning_above']} (chains, or the halves of a chain, "
        "disagree): the chains have not mixed, so ⟨ΔL⟩ and its error bar are not the "
        "equilibrium's; more sampling.samples, sampling.replicas (tempering) or chains = 2"
    ]


def _newton_line(newton: dict) -> str:
    """What Newton needed: iterations per step, and every step it did not take as asked."""
    if not newton.get("steps"):
        return ""
    parts = [f"{newton.get('iterations_per_step', 0):.1f} iterations per step"]
    if "xtol" in newton:
        parts[0] += f" (a step below newton.xtol = {newton['xtol']:.1e} converged)"
    refined = newton.get("refined_steps", 0)
    if refined:
        how = [f"{newton.get('continued_solves', 0)} solves with the thermal loads ramped in"]
        if newton.get("max_depth", 0):
            how.append(f"substeps down to 1/2^{newton['max_depth']} of the step")
        parts.append(
            f"{refined} of {newton['steps']} steps solved again (newton.refined_steps: "
            + ", ".join(how)
            + ")"
        )
        if refined > 0.01 * newton["steps"]:
            parts.append(
                "more than 1 % of the steps needed that: time.dt is large for this scene "
                "(in a potential at weak tension such steps can buckle compressed parts "
                "of the filament and bias the result, docs/dynamics.md 'Other limits'); "
                "compare with a smaller time.dt"
            )
    limited = newton.get("limited_newton_steps", 0)
    if limited:
        parts.append(
            f"{limited} Newton steps shortened to solver.max_rotation_step "
            "(newton.limited_newton_steps; the solution is the same)"
        )
    return "  newton: " + "; ".join(parts)


def _athermal(summary: dict) -> list[str]:
    e = summary["ensemble"]
    lines = [
        f"  ⟨ΔL⟩ = {_num(e['mean'], 'µm')} ± {_num(e['standard_error'], 'µm')}  "
        f"(± is ensemble.standard_error: spread of the per-system means over "
        f"{e.get('systems')} systems; geometric ΔL, {e.get('count')} filaments)",
    ]
    theory = summary.get("theory", {})
    if "mean_excess_length" in theory:
        lines.append(
            f"  theory.mean_excess_length = {_num(theory['mean_excess_length'], 'µm')}: "
            f"deviation {_dev(e.get('deviation_from_theory_in_se'))} "
            "(ensemble.deviation_from_theory_in_se, in units of ensemble.standard_error)"
        )
    elif theory.get("note"):
        lines.append(f"  theory: {theory['note']}")
    if e.get("systems", 0) < 2:
        lines.append("  WARNING one system: no ensemble error bar (ensemble.systems >= 2)")
    return lines


def _static(summary: dict) -> list[str]:
    lines = []
    for i, f in enumerate(summary.get("filaments", [])):
        lines.append(
            f"  filament {i}: ΔL = {_num(f['excess_length'], 'µm')} (excess_length, end "
            f"displacement), geometric {_num(f['excess_length_geometric'], 'µm')}; "
            f"right end u = [{_num(f['right_end_displacement'][0])}, "
            f"{_num(f['right_end_displacement'][1])}] µm"
        )
    lines.append("  no error bar: one deterministic static solve")
    return lines


def result_block(summary: dict, out) -> str:
    """The console's account of a complete run, from its summary (pure)."""
    mode = summary.get("mode", "?")
    head = f"result: {mode}"
    if "slice" in summary:
        a, b = summary["slice"]
        head += f", systems {a}–{b - 1} only (a slice: merge the slices with fenics-filament merge)"
    lines = [head]
    if "athermal_twins_only" in summary:
        lines.append(f"  {summary['note']}")
    elif mode in ("brownian", "equilibrium"):
        lines += _ensemble_mean(summary)
    elif mode == "athermal":
        lines += _athermal(summary)
    elif mode == "static":
        lines += _static(summary)
    for note in (summary.get("notes") or {}).values():
        lines.append(f"  note: {note}")
    wall = summary.get("wall_time")
    if isinstance(wall, int | float):
        ranks = summary.get("ranks", 1)
        lines.append(f"  wall time {wall:.1f} s on {ranks} rank{'s' if ranks != 1 else ''}")
    files = {"brownian": ["systems/", "timeseries/ (ΔL series, HDF5)"], "athermal": ["systems/"]}
    files["equilibrium"] = files["brownian"]
    if "merged_from" in summary:
        files = {}  # the per-system files stay in the slices
        lines.append(f"  merged from {', '.join(summary['merged_from'])}")
    extra = "".join(f", {out}/{name}" for name in files.get(mode, []))
    lines.append(f"  files: {out}/summary.json{extra}")
    return "\n".join(lines)


def reference_block(plan, reference: dict | None, unresolved: dict | None) -> str:
    """What ``fenics-filament check`` prints of a thermal scene's references, before a run
    (``plan``: its `fenics_filament.plan.RunPlan`, whose scheme and Δt they are for)."""
    lines = [f"theory for time.scheme = {plan.scheme.name!r}, dt = {plan.dt:g} s:"]
    if reference is None:
        lines.append("  no thermal reference (a potential: only the unresolved-modes correction)")
    elif "chain_scheme" not in reference:
        lines.append(f"  {reference.get('note', 'no thermal reference')}")
    else:
        lines.append(
            f"  chain_scheme = {reference['chain_scheme']:.4g} µm (what the run must match), "
            f"chain_gibbs = {reference['chain_gibbs']:.4g} µm, "
            f"chain_implicit_euler = {reference['chain_implicit_euler']:.4g} µm"
        )
        if "continuum" in reference:
            lines.append(f"  continuum = {reference['continuum']:.4g} µm")
        if "known_bias" in reference:
            lines.append(f"  known_bias: {reference['known_bias']}")
    if unresolved is not None and "correction" in unresolved:
        n, correction = plan.scene.filament.elements, unresolved["correction"]
        text = (
            f"  unresolved modes (n > {n}): +{correction:.4g} µm "
            "added as excess_length.mean_with_unresolved_modes"
        )
        if "validity" in unresolved:
            ok = "valid" if unresolved["validity"] < 0.1 else "NOT valid"
            text += (
                f"; potential curvature / (κ z_(N+1)^4) = {unresolved['validity']:.2g} ({ok}: "
                "must be << 1)"
            )
        lines.append(text)
    return "\n".join(lines)
