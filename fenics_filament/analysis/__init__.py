"""Analysis of runs: the analytic references and the statistics of correlated series.

- :mod:`~fenics_filament.analysis.references`: every reference a summary carries;
- :mod:`~fenics_filament.analysis.statistics`: block averaging, ensemble statistics.
"""
