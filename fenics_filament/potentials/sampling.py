"""Samplers for the three ensembles of section II: one realisation per (seed, r).

The Fourier amplitudes are independent Gaussians with the variances of
`fenics_filament.potentials.spectra` (derived in docs/potentials.md); the
field on a grid follows from them by inverse FFT (``RandomField.on_grid`` and the
gridded evaluation methods). Realisation ``r`` of seed ``s`` is drawn from
``numpy.random.default_rng(SeedSequence([s, r]))``, so an ensemble split over MPI
ranks is the same for any number of ranks.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from fenics_filament.potentials.field import RandomField
from fenics_filament.potentials.parameters import PotentialParameters
from fenics_filament.potentials.patches import table_meets_target
from fenics_filament.potentials.spectra import (
    periodic_amplitude_variance,
    sine_amplitude_variance,
)


def realisation_rng(seed: int, realisation: int) -> np.random.Generator:
    """The generator of realisation ``realisation`` of ``seed`` (rank-count independent)."""
    if isinstance(realisation, bool) or not isinstance(realisation, int | np.integer):
        raise TypeError(f"realisation must be an integer, got {realisation!r}")
    if realisation < 0:
        raise ValueError(f"realisation must be >= 0, got {realisation}")
    return np.random.default_rng(np.random.SeedSequence([int(seed), int(realisation)]))


def sample_amplitudes(params: PotentialParameters, rng: np.random.Generator) -> np.ndarray:
    """Draw the Fourier amplitudes of one field (sine: real A_mn; periodic: c = a - i b)."""
    if params.boundary == "sine":
        variance = sine_amplitude_variance(params)
        return np.sqrt(variance) * rng.standard_normal(variance.shape)
    variance = periodic_amplitude_variance(params)
    normal = rng.standard_normal((2, *variance.shape))
    amplitudes = np.sqrt(variance) * (normal[0] - 1j * normal[1])
    mx = params.modes[0]
    amplitudes[mx, 0] = amplitudes[mx, 0].real  # the constant mode is real
    return amplitudes


def sample_field(params: PotentialParameters, realisation: int = 0) -> RandomField:
    """Realisation ``realisation`` of the ensemble ``params`` (deterministic)."""
    rng = realisation_rng(params.seed, realisation)
    return RandomField(
        params=params, amplitudes=sample_amplitudes(params, rng), realisation=realisation
    )


def brownian_evaluation(params: PotentialParameters) -> PotentialParameters:
    """``params`` with ``evaluation = "auto"`` resolved for a Brownian run.

    A run evaluates the field a few times per step for thousands of steps, so the
    table (built once per realisation, 40–800 ms) pays for itself: ``hermite_table``
    when realisation 0's table meets its 1e-6 relative ∇V target within the memory
    cap (the paper's exponential potential: 19 µs instead of 0.5 ms per evaluation
    at 401 nodes, docs/field_evaluation.md), else the exact ``direct`` series (e.g.
    the paper's force-controlled sets, whose 1/k gradient spectrum would need
    ~0.4 GB for 1e-6). Any other ``evaluation`` is returned as it is.
    """
    if params.evaluation != "auto":
        return params
    table = table_meets_target(sample_field(params, 0))
    return dataclasses.replace(params, evaluation="hermite_table" if table else "direct")
