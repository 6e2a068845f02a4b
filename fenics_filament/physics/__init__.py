"""The physics of the runs: static equilibria, athermal ensembles, Brownian stepping.

- `static`: load stages and adaptive increments;
- `athermal`: equilibrium in one potential realisation;
- `overdamped`: one time step, substeps, thermal loads;
- `noise`: the reproducible Wiener increments;
- `trajectory`: the time loop of one system;
- `recorder`: the observables a trajectory records (named, with units).
"""
