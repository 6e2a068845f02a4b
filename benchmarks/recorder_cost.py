"""CPU cost of the records of a Brownian step: ΔL alone against every Brownian observable.

    OPENBLAS_NUM_THREADS=1 .venv/bin/python benchmarks/recorder_cost.py 400 5

The main job's configuration (benchmarks/step_time.py: the paper's filament, τ = 1
pN, Δt = 0.01 s), ``elements`` elements and ``filaments`` filaments. After 20
warm-up steps, rounds of 200 steps of one stepper alternate between a `Recorder`
of ΔL only and one of `BROWNIAN_OBSERVABLES` (ΔL and the time-averaged axial
force), recording after every step; the CPU seconds of each round
(``time.process_time``), the median per step of each kind; and the recording
alone: the median CPU time of one `Recorder.record` of every observable. Prints
one JSON line. The records change no state: the same steps are taken either way.
"""

import json
import sys
import time
from pathlib import Path

import dolfinx_solver  # noqa: F401  (MPI before dolfinx)

import numpy as np

from fenics_filament.ensemble.tasks import brownian_stepper
from fenics_filament.physics.recorder import BROWNIAN_OBSERVABLES, EXCESS_LENGTH, Recorder

sys.path.insert(0, str(Path(__file__).resolve().parent))
from step_time import paper_filament_scene  # noqa: E402  (a sibling script)


def measure(elements: int, filaments: int, rounds: int = 4, steps: int = 200) -> dict:
    stepper = brownian_stepper(paper_filament_scene(elements, filaments), seed=1)
    recorders = {
        "excess_length": Recorder(stepper.system, (EXCESS_LENGTH,)),
        "all": Recorder(stepper.system, BROWNIAN_OBSERVABLES),
    }
    times = {"excess_length": [], "all": []}
    record = []
    k = 0
    for r in range(2 * rounds + 1):
        kind = "all" if r % 2 else "excess_length"
        recorder = recorders[kind]
        t0 = time.process_time()
        for _ in range(20 if r == 0 else steps):
            stepper.step(k)
            recorder.record()
            k += 1
        elapsed = time.process_time() - t0
        if r > 0:  # the first round is the warm-up
            times[kind].append(elapsed / steps)
    for _ in range(2000):
        t0 = time.process_time()
        recorders["all"].record()
        record.append(time.process_time() - t0)
    step_ms = {k: 1e3 * float(np.median(v)) for k, v in times.items()}
    return {
        "elements": elements,
        "filaments": filaments,
        "cpu_ms_per_step_excess_length_only": step_ms["excess_length"],
        "cpu_ms_per_step_all_observables": step_ms["all"],
        "cpu_ms_per_record_all_observables": 1e3 * float(np.median(record)),
        "rounds": rounds,
        "steps_per_round": steps,
    }


if __name__ == "__main__":
    print(json.dumps(measure(int(sys.argv[1]), int(sys.argv[2]))))
