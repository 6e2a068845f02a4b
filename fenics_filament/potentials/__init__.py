"""Quenched random potentials (paper, section II): parameters, samplers, evaluation.

numpy/scipy only. See docs/potentials.md for the derivations and conventions.
"""

from fenics_filament.potentials.field import GridSample, RandomField
from fenics_filament.potentials.parameters import (
    BOUNDARIES,
    DEFAULT_EVALUATION,
    EVALUATIONS,
    KINDS,
    PotentialParameters,
)
from fenics_filament.potentials.sampling import (
    brownian_evaluation,
    realisation_rng,
    sample_field,
)

__all__ = [
    "BOUNDARIES",
    "DEFAULT_EVALUATION",
    "EVALUATIONS",
    "KINDS",
    "GridSample",
    "PotentialParameters",
    "RandomField",
    "brownian_evaluation",
    "realisation_rng",
    "sample_field",
]
