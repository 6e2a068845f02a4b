r"""The equilibrium run: system ``k`` sampled from the FE Gibbs law in realisation ``k``.

`EquilibriumTask` follows the task protocol of
`fenics_filament.ensemble.protocol` (``systems``, ``units``, ``run``,
``summarise``), so systems spread over MPI ranks, resume, ``--systems A:B``
slices and ``merge`` work as for every other run. Per filament of a system:
``sampling.chains`` chains of the pCNL sampler (`fenics_filament.sampling`),
each with ``sampling.replicas`` replicas in the potential amplitude; only the
physical replica (V0 scale 1) is recorded.

**Seed rule**: chain ``c`` of filament ``i`` of system ``k`` draws from
``SeedSequence([ensemble.seed, k, i, c])`` (one child stream per replica and one
for the swaps); the field from ``potential.seed`` and ``k``, as in every mode.
A system's result therefore depends neither on the rank nor on the slice; an
interrupted system has no checkpoint and is sampled again from the start on
``--resume`` (the same numbers: the unit of resumption is the system).

**Starts**: chain 0 from the harmonic reference's mean (the straight, stretched
state); chain 1 from the athermal equilibrium of the realisation
(`fenics_filament.physics.athermal.CoupledStaticSolver`, the only FE solve of
the mode; without a potential the same straight state). The hot loop is numpy only.
"""

import dataclasses
import time

import h5py
import numpy as np

from fenics_filament.analysis.references import deviation
from fenics_filament.analysis.statistics import filament_ensemble
from fenics_filament.ensemble.protocol import Interrupted
from fenics_filament.ensemble.references import add_unresolved_modes, thermal_reference
from fenics_filament.potentials import brownian_evaluation, sample_field
from fenics_filament.sampling import (
    GaussianReference,
    PCNLChain,
    ReissnerChain,
    ReplicaExchange,
    amplitude_ladder,
    chain_statistics,
)
from fenics_filament.sampling.diagnostics import RHAT_WARNING
from fenics_filament.scene import Scene, Time
from fenics_filament.units import thermal_energy

#: The step δ a chain starts from when ``sampling.step`` is not given (then adapted).
INITIAL_STEP = 1.0

#: Proposals between two progress reports and stop checks.
REPORT_EVERY = 50


class EquilibriumTask:
    """Equilibrium sampling of every filament of system ``k`` in realisation ``k``."""

    mode = "equilibrium"

    def __init__(self, scene: Scene, out):
        self.scene, self.out, self.systems = scene, out, scene.ensemble.systems
        self.kT = thermal_energy(scene.environment.temperature)
        #: ``evaluation = "auto"`` resolved as a Brownian run resolves it: the same law.
        self.potential = (
            brownian_evaluation(scene.potential) if scene.potential is not None else None
        )
        self._reference = None
        self._athermal = None

    def units(self, k: int) -> int:
        s = self.scene.sampling
        return (s.burn_in + s.samples) * s.chains * self.scene.filament.count

    # ------------------------------------------------------------ one system

    def filament_chain(self, index, field) -> ReissnerChain:
        """The sampler's chain of filament ``index`` in ``field`` (None: no potential)."""
        f, supports = self.scene.filament, self.scene.supports
        return ReissnerChain(f, supports, self.kT, index=index, field=field)

    def reference_gaussian(self, chain) -> GaussianReference:
        """The harmonic reference (factored once: the same for every filament and system)."""
        if self._reference is None:
            self._reference = GaussianReference(*chain.harmonic_reference())
        return self._reference

    def athermal_states(self, field) -> list[np.ndarray]:
        """Nodal (u_x, u_y, θ) of each filament at the athermal equilibrium in ``field``."""
        from fenics_filament.fe.system import FilamentSystem
        from fenics_filament.physics.athermal import CoupledStaticSolver

        if self._athermal is None:
            system = FilamentSystem(self.scene.filament, self.scene.supports)
            self._athermal = CoupledStaticSolver(system, field, self.scene.solver)
        self._athermal.solve(field)
        system = self._athermal.system
        out = []
        for i in range(self.scene.filament.count):
            _, r, theta = system.centreline(i)
            out.append(np.column_stack([r - system.reference_centrelines()[i], theta]))
        return out

    def run(self, k: int, ctx) -> dict:
        scene, sampling = self.scene, self.scene.sampling
        start_wall = time.perf_counter()
        field = sample_field(self.potential, k) if self.potential is not None else None
        starts = None
        if sampling.chains > 1 and field is not None:
            starts = self.athermal_states(field)
        scales = amplitude_ladder(sampling.replicas)
        series = np.empty((sampling.chains, sampling.samples, scene.filament.count))
        filaments = []
        for i in range(scene.filament.count):
            chain = self.filament_chain(i, field)
            reference = self.reference_gaussian(chain)
            runs = []
            for c in range(sampling.chains):
                x0 = reference.mean if c == 0 or starts is None else chain.from_fe_state(starts[i])
                runs.append(self._sample(chain, reference, x0, scales, (k, i, c), ctx))
                series[c, :, i] = runs[-1]["series"]
            stats = chain_statistics(series[:, :, i])
            filaments.append(
                {
                    "system": k,
                    "filament": i,
                    **{key: stats[key] for key in ("mean", "stderr", "samples", "plateau")},
                    "tau_int_samples": stats["tau_int"],
                    "rhat": stats["rhat"],
                    "chain_means": stats["chain_means"],
                    "acceptance": [r["acceptance"] for r in runs],
                    "step": [r["step"] for r in runs],
                    "swap_acceptance": [r["swap_acceptance"] for r in runs],
                }
            )
        self._write_series(k, ctx.paths(k), series[0])
        return {
            "system": k,
            "filaments": filaments,
            "wall_time": time.perf_counter() - start_wall,
        }

    def _sample(self, chain, reference, x0, scales, key, ctx) -> dict:
        """One chain (with its replicas): burn-in with δ adapted, then the recorded proposals."""
        sampling = self.scene.sampling
        seeds = np.random.SeedSequence([self.scene.ensemble.seed, *key]).spawn(len(scales) + 1)
        step = INITIAL_STEP if sampling.step is None else sampling.step
        replicas = [
            PCNLChain(reference, chain, x0, np.random.default_rng(seed), step=step, scale=s)
            for seed, s in zip(seeds[:-1], scales, strict=True)
        ]
        exchange = ReplicaExchange(replicas, np.random.default_rng(seeds[-1]))
        adapt = sampling.step is None
        total = sampling.burn_in + sampling.samples
        out = np.empty(sampling.samples)
        for n in range(total):
            if n % REPORT_EVERY == 0:
                reason = ctx.stop_reason()
                if reason is not None:
                    raise Interrupted(f"system {key[0]} stopped while sampling ({reason})")
            if n == sampling.burn_in:  # acceptance rates of the recorded proposals only
                for r in replicas:
                    r.proposals = r.accepted = 0
                exchange.swap_attempts[:] = exchange.swap_accepts[:] = 0
            exchange.sweep(n if adapt and n < sampling.burn_in else None)
            if n >= sampling.burn_in:
                out[n - sampling.burn_in] = chain.excess_length(exchange.physical.evaluation.z)
            ctx.step_done()
            if (n + 1) % REPORT_EVERY == 0 or n + 1 == total:
                ctx.progress(REPORT_EVERY if (n + 1) % REPORT_EVERY == 0 else total % REPORT_EVERY)
        return {
            "series": out,
            "acceptance": exchange.physical.acceptance,
            "step": exchange.physical.step,
            "swap_acceptance": exchange.swap_acceptance,
        }

    def _write_series(self, k, paths, series) -> None:
        """ΔL of chain 0's physical replica after burn-in, [samples × filaments] (the figure's)."""
        paths["timeseries"].parent.mkdir(parents=True, exist_ok=True)
        with h5py.File(paths["timeseries"], "w") as h5:
            h5.create_dataset("excess_length", data=series).attrs["units"] = "um"
            h5.create_dataset("time", data=np.arange(1, len(series) + 1)).attrs["units"] = (
                "proposals after burn-in"
            )
            h5["excess_length"].attrs["description"] = (
                "excess length -(u_x(L0) - u_x(0)) per filament after each recorded proposal "
                "of chain 0 (physical replica) [samples x filaments]"
            )
            h5.attrs.update({"system": k, "seed": self.scene.ensemble.seed})

    # ------------------------------------------------------------ the summary

    def summarise(self, results: list[dict]) -> dict:
        scene = self.scene
        summary = combine_equilibrium(results, scene)
        if self.potential is not None:
            summary["potential_evaluation"] = self.potential.evaluation
        # The references of a Brownian run of the same scene: its chain_gibbs is dt-free,
        # and a scheme without a step guard (implicit Euler) keeps a hot scene's
        # reference from being refused on a dt that nothing here steps.
        brownian = dataclasses.replace(scene, sampling=None, time=Time(scheme="implicit_euler"))
        reference = None
        if scene.potential is None:
            try:
                reference = _gibbs_reference(thermal_reference(brownian))
            except Exception as exc:  # noqa: BLE001  (a reference never costs the summary)
                reference = {"error": f"thermal_reference failed: {exc!r}"}
        if reference is not None and "chain_gibbs" in reference:
            el = summary["excess_length"]
            reference["deviation_in_stderr"] = deviation(
                el["mean"], reference["chain_gibbs"], el["stderr_thermal"]
            )
        if reference is not None:
            summary["theory"] = reference
        return add_unresolved_modes(summary, brownian, reference)


def _gibbs_reference(reference: dict | None) -> dict | None:
    """A Brownian reference without its time-scheme entries: the sampler's law is Gibbs."""
    if reference is None:
        return None
    keep = ("static", "chain_gibbs", "continuum", "note")
    out = {key: reference[key] for key in keep if key in reference}
    if "chain_gibbs" in out:
        out["note"] = (
            "per filament, V0 = 0, the FE chain linearised about the static state: chain_gibbs "
            "its exact Gibbs mean (what the sampler targets, up to the chain's nonlinear "
            "correction, relative order 2 <dL>/L0); deviation_in_stderr = (mean - chain_gibbs) "
            "/ stderr_thermal"
        )
    return out


def combine_equilibrium(results: list[dict], scene: Scene) -> dict:
    """Ensemble summary of the per-system results of an equilibrium run (rank 0).

    The same ``excess_length`` statistics as a Brownian run
    (`fenics_filament.analysis.statistics.filament_ensemble`): without a potential
    every filament is an independent sample; with one, the systems are (the spread of
    the per-system means). Plus the sampler's diagnostics.
    """
    filaments = [f for r in results for f in r["filaments"]]
    el = filament_ensemble([r["filaments"] for r in results], scene.potential is not None)
    spread = el.pop("spread")
    rhat = [f["rhat"] for f in filaments]
    acceptance = [a for f in filaments for a in f["acceptance"]]
    swaps = [s for f in filaments for chain in f["swap_acceptance"] for s in chain]
    sampling = scene.sampling
    return {
        "mode": "equilibrium",
        "excess_length": el
        | {
            "filaments_above_rhat": sum(not r <= RHAT_WARNING for r in rhat),
            "averaged_samples": sampling.samples * sampling.chains,
            "note": "exact equilibrium sampler (docs/sampling.md), after burn-in; "
            "stderr_thermal: block averaging of each filament's chains (their correlation), "
            f"combined; stderr_ensemble: {spread}, over ensemble_samples; stderr = "
            "stderr_ensemble if ensemble_samples > 1, else stderr_thermal; "
            "filaments_without_plateau: filaments whose block-averaging error had not "
            f"plateaued; filaments_above_rhat: split R-hat above {RHAT_WARNING} (or undefined)",
        },
        "acceptance": {"mean": float(np.mean(acceptance)), "min": float(np.min(acceptance))},
        "tau_int": {
            "mean": float(np.mean([f["tau_int_samples"] for f in filaments])),
            "max": float(np.max([f["tau_int_samples"] for f in filaments])),
            "units": "proposals",
        },
        "swap_acceptance": (
            {"mean": float(np.mean(swaps)), "min": float(np.min(swaps))} if swaps else None
        ),
        "rhat": {"max": float(np.max(rhat)), "warning_above": RHAT_WARNING},
        "replicas": sampling.replicas,
        "chains": sampling.chains,
        "filaments": filaments,
        "systems": [{"system": r["system"], "wall_time": r["wall_time"]} for r in results],
    }
