r"""One Brownian trajectory of one system: the time loop and what it records.

A `Trajectory` advances an `OverdampedStepper`
from a start state through ``steps`` time steps and records its observables
(`fenics_filament.physics.recorder`; by default ΔL of every filament) after
every step. It knows nothing of files or MPI: the ensemble
runner (`fenics_filament.ensemble.runner`) asks it to `advance` in
pieces, takes a `snapshot` between them (a checkpoint) and can
`restore` one, so that an interrupted trajectory continues bit for bit.

Start state: the static equilibrium of the end loads (the tensioned straight
filament under a pure end tension), solved once per rank and shared by all
systems; with a potential the potential acts from the first step on.
"""

from dataclasses import dataclass, field

import numpy as np

from fenics_filament.physics.overdamped import OverdampedStepper, StepStatistics
from fenics_filament.physics.recorder import EXCESS_LENGTH, Recorder


@dataclass
class Snapshot:
    """Everything a trajectory needs to continue: state, next step, records, statistics.

    ``records``: the recorder's `Recorder.state` (observable name → array); a
    list or array is taken as the ΔL series alone (``excess_length``).
    """

    state: np.ndarray
    step: int
    records: dict = field(default_factory=dict)
    statistics: StepStatistics = field(default_factory=StepStatistics)

    def __post_init__(self):
        if not isinstance(self.records, dict):
            self.records = {EXCESS_LENGTH.name: np.asarray(self.records)}

    @property
    def series(self) -> np.ndarray:
        """The ΔL series so far, ``[steps × filaments]``."""
        return np.asarray(self.records.get(EXCESS_LENGTH.name, []))


class Trajectory:
    """The time loop of system ``index`` on ``stepper`` (which it re-keys to the system).

    ``start``: the initial state (a dof array of ``stepper.system.w``);
    ``observables``: what is recorded after every step (`Recorder`), the
    profiles averaged over the steps after ``burn_in``.
    """

    def __init__(
        self,
        stepper: OverdampedStepper,
        index: int,
        steps: int,
        start: np.ndarray,
        observables=(EXCESS_LENGTH,),
        burn_in: int = 0,
    ):
        self.stepper, self.index, self.steps = stepper, index, steps
        stepper.set_system(index)
        self.recorder = Recorder(stepper.system, observables, burn_in)
        self.restore(Snapshot(np.array(start, copy=True), 0, {}, StepStatistics()))

    @property
    def step(self) -> int:
        """The next time step to take (= steps taken)."""
        return self._step

    @property
    def done(self) -> bool:
        return self._step >= self.steps

    @property
    def series(self) -> np.ndarray:
        """ΔL of every filament after every step so far, ``[steps × filaments]``."""
        return self.recorder.series(EXCESS_LENGTH.name)

    def restore(self, snap: Snapshot) -> None:
        """Continue from ``snap`` (raises `MissingRecord` if it lacks a record kept here)."""
        self.recorder.restore(snap.step, snap.records)
        w = self.stepper.system.w
        w.x.array[:] = snap.state
        w.x.scatter_forward()
        self._step = int(snap.step)
        self.stepper.statistics = snap.statistics

    def snapshot(self) -> Snapshot:
        return Snapshot(
            self.stepper.system.w.x.array.copy(),
            self._step,
            self.recorder.state(),
            self.stepper.statistics,
        )

    def advance(self, until: int, should_stop=None, on_step=None) -> None:
        """Take steps up to ``until`` (exclusive), or fewer if ``should_stop()`` turns true.

        ``on_step(step_done)`` is called after every step. On a step that no
        substep refinement can solve the stepper leaves the state at the start
        of that step (so a snapshot then is a valid checkpoint) and
        `StepFailure` is raised.
        """
        while self._step < min(until, self.steps):
            if should_stop is not None and should_stop():
                return
            self.stepper.step(self._step)
            self.recorder.record()
            self._step += 1
            if on_step is not None:
                on_step(self._step)
