r"""Reproducible Wiener increments and their Brownian-bridge refinement.

Every random number of a Brownian run is a pure function of
``(seed, system, step)`` (and, inside a refined step, of the position of
the substep in the bisection tree): the streams are
`numpy.random.SeedSequence` objects with ``entropy = seed`` and a
``spawn_key`` naming the draw, fed to the counter-based Philox generator.
Hence a result depends neither on how systems are spread over MPI ranks
nor on where a run was interrupted and resumed (docs/dynamics.md, "Random
streams").

The increments are those of a standard Wiener process per degree of
freedom, `\Delta W \sim N(0, h)` over a (sub)step of length
`h`. The thermal loads are built from them in
`fenics_filament.physics.overdamped` (Eq. (D5) of docs/dynamics.md).

Brownian bridge (Eq. (D8)). Given the increment `\Delta W` over
`[t, t+h]`, the increment over the first half, conditioned on the
sum, is `\Delta W_1 = \Delta W/2 + \sqrt{h/4}\,z` with an
independent standard normal `z`, and `\Delta W_2 = \Delta W -
\Delta W_1`. Both halves are then exactly `N(0, h/2)`, independent,
and sum to the original increment: a refined step samples the *same*
Brownian path, never new noise.
"""

import numpy as np

#: spawn_key tags that keep the streams of different kinds apart.
_STEP, _BRIDGE, _STIFFNESS = 0, 1, 2


def _generator(seed: int, key: tuple[int, ...]) -> np.random.Generator:
    sequence = np.random.SeedSequence(entropy=int(seed), spawn_key=tuple(int(k) for k in key))
    return np.random.Generator(np.random.Philox(sequence))


def wiener_increment(seed: int, system: int, step: int, size: int, h: float) -> np.ndarray:
    r"""Increment `\Delta W \sim N(0, h I)` of ``size`` Wiener processes over ``step``."""
    z = _generator(seed, (_STEP, system, step)).standard_normal(size)
    return np.sqrt(h) * z


def bridge_split(
    dW: np.ndarray, h: float, seed: int, system: int, step: int, path: tuple[int, ...]
) -> tuple[np.ndarray, np.ndarray]:
    r"""Split the increment ``dW`` over a (sub)step of length ``h`` into its two halves, Eq. (D8).

    ``path`` locates the (sub)step in the bisection tree of step ``step``
    (``()`` the full step, ``(0,)`` its first half, ``(0, 1)`` the second
    quarter, ...). The split is deterministic in ``(seed, system, step,
    path)``: refining the same substep twice gives the same halves.
    """
    code = int("1" + "".join(str(b) for b in path), 2)  # unique per path, ≥ 1
    z = _generator(seed, (_BRIDGE, system, step, code)).standard_normal(dW.shape)
    first = 0.5 * dW + np.sqrt(h / 4.0) * z
    return first, dW - first


class ThermalNoise:
    """The one owner of a trajectory's random numbers: its whole key and its step.

    ``seed`` (``ensemble.seed``), ``system`` (the system index), ``dt`` (the
    time step) and ``size`` (dofs of the system). `increment` draws
    the Wiener increment of a step, `split` the Brownian-bridge halves
    of a (sub)step; nothing else in a run draws thermal noise.
    """

    def __init__(self, seed: int, system: int, dt: float, size: int, sign: int = 1):
        self.seed, self.system, self.dt, self.size = int(seed), int(system), float(dt), int(size)
        if sign not in (1, -1):
            raise ValueError(f"sign: must be 1 or -1 (got {sign!r})")
        self.sign = sign  # −1: the antithetic twin, every random number negated

    def increment(self, step: int) -> np.ndarray:
        """ΔW ~ N(0, dt I) of time step ``step``."""
        return self.sign * wiener_increment(self.seed, self.system, step, self.size, self.dt)

    def split(self, dW: np.ndarray, h: float, step: int, path: tuple[int, ...]):
        """The two halves of the increment ``dW`` over a (sub)step ``h`` (Eq. (D8)).

        ``dW`` already carries the sign; the bridge's normal is negated with it, so
        the twin's refined path is the negated refined path.
        """
        first, second = bridge_split(self.sign * dW, h, self.seed, self.system, step, path)
        return self.sign * first, self.sign * second

    def stiffness_normals(self, step: int, path: tuple[int, ...], size: int) -> np.ndarray:
        """Standard normals of the soft-stiffness loads of (sub)step ``path`` of ``step`` (D14).

        Unlike the Wiener increment these are not refined by a bridge: their
        covariance does not scale with the step, and every (sub)step of
        ``implicit_euler_gibbs`` is an exact-in-law step of its own length.
        """
        code = int("1" + "".join(str(b) for b in path), 2)
        generator = _generator(self.seed, (_STIFFNESS, self.system, step, code))
        return self.sign * generator.standard_normal(size)
