"""The physics of the runs: static equilibria, athermal ensembles, Brownian stepping.

- :mod:`~fenics_filament.physics.static`: load stages and adaptive increments;
- :mod:`~fenics_filament.physics.athermal`: equilibrium in one potential realisation;
- :mod:`~fenics_filament.physics.overdamped`: one time step, substeps, thermal loads;
- :mod:`~fenics_filament.physics.noise`: the reproducible Wiener increments;
- :mod:`~fenics_filament.physics.trajectory`: the time loop of one system.
"""
