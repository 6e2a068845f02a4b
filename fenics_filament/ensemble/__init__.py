"""The ensemble runner: MPI dealing, stored results, checkpoints, resume, gathering.

- :mod:`~fenics_filament.ensemble.runner`: :func:`run_scene`, one code path for every scene;
- :mod:`~fenics_filament.ensemble.tasks`: static, athermal and Brownian tasks;
- :mod:`~fenics_filament.ensemble.checkpoint`: files on disk and the scene fingerprint.
"""
