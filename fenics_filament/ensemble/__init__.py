"""The ensemble runner: MPI dealing, stored results, checkpoints, resume, gathering.

- `runner`: `run_scene`, one code path for every scene;
- `tasks`: `task_for`, the task a run plan asks for (and the tasks' public names);
- `protocol`: what a task is, and `Interrupted`;
- `static_task`, `athermal_task`, `brownian` (+ `brownian_summary`), `equilibrium`:
  one module per task;
- `references`: the references the tasks' summaries carry;
- `checkpoint`: files on disk and the scene fingerprint;
- `merge`, `experiments`: job-array slices, the experiment demos' options.
"""
