"""The ensemble runner: MPI dealing, stored results, checkpoints, resume, gathering.

- `runner`: `run_scene`, one code path for every scene;
- `tasks`: static, athermal and Brownian tasks;
- `checkpoint`: files on disk and the scene fingerprint.
"""
