"""The exact equilibrium sampler of the FE filament's Gibbs law (numpy/scipy only).

`chain`: the one-point-rule Reissner chain in
nodal rotations and element strains, its energy, gradient and harmonic
reference; `pcnl`: the reference Gaussian and
the preconditioned Crank–Nicolson Langevin chain (Beskos, Roberts, Stuart &
Voss 2008; Cotter, Roberts, Stuart & White, Stat. Sci. 28, 424, 2013);
`tempering`: replica exchange in the potential
amplitude; `diagnostics`: R̂ and τ_int.
See docs/sampling.md.
"""

from fenics_filament.sampling.chain import SUPPORTED_PAIRS, ReissnerChain, check_supports
from fenics_filament.sampling.diagnostics import chain_statistics, gelman_rubin
from fenics_filament.sampling.pcnl import GaussianReference, PCNLChain
from fenics_filament.sampling.tempering import ReplicaExchange, amplitude_ladder

__all__ = [
    "SUPPORTED_PAIRS",
    "GaussianReference",
    "PCNLChain",
    "ReissnerChain",
    "ReplicaExchange",
    "amplitude_ladder",
    "chain_statistics",
    "check_supports",
    "gelman_rubin",
]
