"""fenics-filament: Brownian dynamics of semiflexible filaments in quenched random potentials."""

__version__ = "0.1.0"
