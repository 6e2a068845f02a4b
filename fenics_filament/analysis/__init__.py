"""Analysis of runs: the analytic references and the statistics of correlated series.

- `references`: every reference a summary carries;
- `statistics`: block averaging, ensemble statistics.
"""
