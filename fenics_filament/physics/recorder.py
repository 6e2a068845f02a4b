r"""What a Brownian trajectory records: named observables with units, filled step by step.

An `Observable` is a quantity of the system measured after every time step,
one row per filament. It is one of two kinds:

- a **series** (``averaged = False``): every step's value is kept, one value per
  filament (ΔL); the ensemble task reports its mean after burn-in with a
  block-averaging error (`fenics_filament.analysis.statistics.mean_and_error`)
  and the HDF5 time series holds it as a dataset ``[steps × filaments]``;
- a **profile** (``averaged = True``): a value per element of every filament
  whose time average after burn-in is kept as a running sum (a series of it
  would be steps × elements per filament); the HDF5 file holds the average
  ``[filaments × elements]`` beside the elements' arclength.

A `Recorder` holds the records of one trajectory. Its `state` is what a
checkpoint stores (the series so far, the profiles' running sums) and
`restore` continues from it bit for bit (the sums are added in the same
order). A new observable is one `Observable` here (added to
`BROWNIAN_OBSERVABLES`) and, if it has one, its reference where the summary
is made: the trajectory, the checkpoint, the time series, the per-system
result and the ensemble combination handle every observable by name.

The observables of a Brownian run:

- `EXCESS_LENGTH`: ΔL = −(u_x(L0) − u_x(0)) per filament (docs/conventions.md);
- `AXIAL_FORCE`: the section's axial force `N_e = EA\,\Gamma_{1,e}` of every
  element, `\Gamma_1 = \mathbf r'\cdot\mathbf t_1 - 1` at the element's one-point
  rule (forms/reissner.py), time-averaged. One step's `EA\,\Gamma_1` carries
  that step's axial fluctuation–dissipation noise (docs/dynamics.md, Eq. (D19)
  and below); its long time average is the mean axial force the soft modes feel,
  N(s) of the local-tension equipartition (`fenics_filament.theory.local_tension`).
"""

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Observable:
    """A named quantity with units, measured on a `FilamentSystem` after every step.

    ``probe(system)`` does the set-up once and returns the measurement, a
    function of no arguments giving the current value: shape ``(filaments,)``
    for a series, ``(filaments, elements)`` for a profile (``averaged``).
    ``coordinates(system)``: a profile's abscissa (``axis``: dataset name and
    units), e.g. the elements' arclength.
    """

    name: str
    units: str
    description: str
    probe: Callable
    averaged: bool = False
    axis: tuple[str, str] | None = None
    coordinates: Callable | None = None


class FilamentElements:
    """Index arrays of the elements of every filament of a system, ordered along s.

    Filaments lie along x at distinct heights (`Filament.line_y`); node j of
    filament i is ``nodes[i, j]`` (a row of ``system.node_coordinates``).
    """

    def __init__(self, system):
        X = system.node_coordinates
        f = system.filament
        rows = []
        for i in range(f.count):
            mine = np.flatnonzero(np.isclose(X[:, 1], f.line_y(i)))
            rows.append(mine[np.argsort(X[mine, 0])])
        self.nodes = np.array(rows)  # (filaments, nodes)
        self.dofs = system.node_dofs[self.nodes]  # (filaments, nodes, 3): u_x, u_y, θ
        x = X[self.nodes, 0]
        self.h = np.diff(x, axis=1)  # element lengths (filaments, elements)
        self.midpoints = 0.5 * (x[:, 1:] + x[:, :-1]) - f.origin[0]


def _excess_length_probe(system):
    return system.excess_length


def _axial_force_probe(system):
    r"""`EA\,\Gamma_1` per element: `\Gamma_1 = (1 + u_x')\cos\theta_m + u_y'\sin\theta_m - 1`.

    P1 elements, one-point rule: `u'` constant on the element, `\theta_m` the
    mean of its nodal rotations. Computed as `EA\,(\Delta x\cos\theta_m + \Delta
    y\sin\theta_m - h)/h` with `\Delta x = h + \Delta u_x`, `\Delta y = \Delta
    u_y` the element's chord: rounding leaves an absolute error of a few
    `10^{-16} EA` (5e-11 pN for the paper's filament).
    """
    elements = FilamentElements(system)
    index = np.ascontiguousarray(np.moveaxis(elements.dofs, -1, 0))  # (3, filaments, nodes)
    h = elements.h
    EA = system.EA

    def measure():
        ux, uy, theta = system.w.x.array[index]
        theta_m = 0.5 * (theta[:, 1:] + theta[:, :-1])
        dx = h + (ux[:, 1:] - ux[:, :-1])
        dy = uy[:, 1:] - uy[:, :-1]
        return float(EA.value) * ((dx * np.cos(theta_m) + dy * np.sin(theta_m) - h) / h)

    return measure


def _element_arclength(system):
    return FilamentElements(system).midpoints[0]


EXCESS_LENGTH = Observable(
    "excess_length",
    "um",
    "excess length -(u_x(L0) - u_x(0)) per filament after each step [steps x filaments]",
    _excess_length_probe,
)

AXIAL_FORCE = Observable(
    "axial_force",
    "pN",
    "axial section force EA Gamma_1 per element, averaged over the steps after burn-in "
    "[filaments x elements]",
    _axial_force_probe,
    averaged=True,
    axis=("element_arclength", "um"),
    coordinates=_element_arclength,
)

#: What every Brownian run records.
BROWNIAN_OBSERVABLES = (EXCESS_LENGTH, AXIAL_FORCE)


class MissingRecord(ValueError):
    """A snapshot lacks the record of an observable the recorder keeps."""

    def __init__(self, names):
        self.names = list(names)
        super().__init__(f"no record of {', '.join(self.names)} in the snapshot")


class Recorder:
    """The records of one trajectory: every observable after every step.

    ``burn_in``: the steps before a profile's time average starts (a series keeps
    every step; its statistics skip the burn-in where they are made).
    """

    def __init__(self, system, observables=(EXCESS_LENGTH,), burn_in: int = 0):
        self.observables = tuple(observables)
        self.burn_in = int(burn_in)
        self._measure = {o.name: o.probe(system) for o in self.observables}
        self._system = system
        self.reset()

    @property
    def filaments(self) -> int:
        return self._system.filament.count

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(o.name for o in self.observables)

    def reset(self) -> None:
        """No step recorded."""
        self._step = 0
        self._series = {o.name: [] for o in self.observables if not o.averaged}
        self._sums = {o.name: None for o in self.observables if o.averaged}

    def record(self) -> None:
        """Measure every observable after one more step."""
        self._step += 1
        for name, values in self._series.items():
            values.append(self._measure[name]())
        if self._step > self.burn_in:
            for name, total in self._sums.items():
                value = self._measure[name]()
                self._sums[name] = value.copy() if total is None else total + value

    @property
    def averaged_steps(self) -> int:
        """Steps in the profiles' time averages."""
        return max(0, self._step - self.burn_in)

    def series(self, name: str) -> np.ndarray:
        """The series ``name`` so far, ``[steps × filaments]``."""
        return np.array(self._series[name])

    def average(self, name: str) -> np.ndarray | None:
        """The profile ``name`` averaged over the steps after burn-in (None before any)."""
        total = self._sums[name]
        return None if total is None else total / self.averaged_steps

    def state(self) -> dict[str, np.ndarray]:
        """What a checkpoint keeps: each series so far, each profile's running sum."""
        out = {name: np.asarray(values) for name, values in self._series.items()}
        for name, total in self._sums.items():
            out[name] = np.zeros(0) if total is None else total.copy()
        return out

    def restore(self, step: int, state: dict) -> None:
        """Continue from ``state`` (as `state` gave it) after ``step`` steps.

        Raises `MissingRecord` if ``state`` lacks an observable this recorder
        keeps (a checkpoint of an older fenics-filament): the steps before it
        cannot be measured again.
        """
        missing = [name for name in self.names if name not in state]
        if missing and step > 0:
            raise MissingRecord(missing)
        self._step = int(step)
        self._series = {name: list(state.get(name, [])) for name in self._series}
        self._sums = {
            name: (None if name not in state or np.size(state[name]) == 0 else state[name].copy())
            for name in self._sums
        }

    def coordinates(self, observable: Observable) -> np.ndarray | None:
        """A profile's abscissa on this recorder's system."""
        if observable.coordinates is None:
            return None
        return observable.coordinates(self._system)

    def write(self, h5, dt: float) -> None:
        """Every record into the open HDF5 file ``h5``, with its units and description.

        A series as ``name`` ``[steps × filaments]`` beside ``time`` (s); a profile
        as its time average ``name`` ``[filaments × elements]`` (attribute
        ``averaged_steps``) beside its axis.
        """
        steps = 0
        for o in self.observables:
            if o.averaged:
                mean = self.average(o.name)
                if mean is None:
                    continue
                data = h5.create_dataset(o.name, data=mean)
                data.attrs["averaged_steps"] = self.averaged_steps
                if o.axis is not None and o.axis[0] not in h5:
                    axis = h5.create_dataset(o.axis[0], data=self.coordinates(o))
                    axis.attrs["units"] = o.axis[1]
            else:
                values = self.series(o.name)
                steps = len(values)
                data = h5.create_dataset(o.name, data=values)
            data.attrs["units"] = o.units
            data.attrs["description"] = o.description
        h5.create_dataset("time", data=dt * np.arange(1, steps + 1)).attrs["units"] = "s"
