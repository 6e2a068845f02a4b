"""Parameters of a quenched random potential: the scene's ``[potential]`` table.

Validated on construction; every bad value raises
`fenics_filament.errors.SceneError` naming ``potential.<field>``.
Conventions (sine box vs periodic box, the mode cut-off) are derived in
``docs/potentials.md``.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from fenics_filament import validation as validate
from fenics_filament.errors import SceneError

#: The three statistical weights of the paper, section II "The model".
KINDS = ("energy_controlled", "force_controlled", "exponential")

#: ``sine``: the paper's box, V = Σ V_k sin(k_x x) sin(k_y y), k = π(m, n)/L
#: (Eq. Distrib-for-pot-Fourier); ``periodic``: stationary field on the torus.
BOUNDARIES = ("sine", "periodic")

#: Evaluation methods of `RandomField` (measured in docs/benchmarks.md).
#: ``hermite_table``: docs/field_evaluation.md. ``auto``: ``direct`` in static and
#: athermal solves (tens of evaluations per realisation: a table would cost more
#: than it saves); a Brownian run resolves it per scene to ``hermite_table`` when
#: the table of realisation 0 meets the 1e-6 relative ∇V target within the memory
#: cap, else ``direct`` (`brownian_evaluation`).
EVALUATIONS = ("auto", "direct", "grid_fd_bilinear", "hermite_table")
#: Methods that were removed, with the method that replaces each: a scene asking for
#: one is refused by name. ``spectral_hermite`` (exact derivatives on an FFT grid,
#: bicubic Hermite interpolation per call) gave way to ``hermite_table``, the same
#: interpolation of exact nodal derivatives with its patches built once and a
#: compiled kernel.
REMOVED_EVALUATIONS = {"spectral_hermite": "hermite_table"}
#: Upper bound on the number of amplitudes Mx·My (memory and cost per evaluation).
MAX_MODES = 2**20

#: Default evaluation: chosen from the benchmark tables in docs/field_evaluation.md
#: and docs/throughput.md.
DEFAULT_EVALUATION = "auto"

#: Default grid resolution of the gridded methods: points per shortest wavelength.
DEFAULT_POINTS_PER_WAVELENGTH = 16


def _fail(field: str, message: str) -> SceneError:
    return SceneError(f"potential.{field}", message)


def _real(field: str, value: Any) -> float:
    """A finite real number (ints accepted, bools and strings refused)."""
    return validate.number(value, f"potential.{field}")


def _integer(field: str, value: Any) -> int:
    return validate.integer(value, f"potential.{field}")


def _pair(field: str, value: Any, convert) -> tuple:
    x, y = validate.pair(value, f"potential.{field}")
    return (convert(field, x), convert(field, y))


def _choice(field: str, value: Any, allowed: tuple[str, ...]) -> str:
    return validate.choice(value, f"potential.{field}", allowed)


def _evaluation(value: Any) -> str:
    """One of `EVALUATIONS`; a removed method is refused with its replacement."""
    if isinstance(value, str) and value in REMOVED_EVALUATIONS:
        raise _fail(
            "evaluation",
            f"{value!r} was removed; {REMOVED_EVALUATIONS[value]!r} replaces it "
            f"(must be one of {', '.join(EVALUATIONS)})",
        )
    return _choice("evaluation", value, EVALUATIONS)


@dataclass(frozen=True)
class PotentialParameters:
    """A Gaussian quenched random potential V(x, y) (paper, section II).

    Fields (units µm, pN):

    ``kind``
        ``energy_controlled`` (Eq. potential-distribution-1),
        ``force_controlled`` (Eq. Force-Distribution / Distrib-for-pot-Fourier) or
        ``exponential`` (Eq. Exponential-suppression).
    ``amplitude``
        V0 in pN (V is an energy per length), ``>= 0``.
    ``correlation_length``
        ξ in µm, ``> 0``.
    ``box``
        [Lx, Ly] in µm: the sine box of the paper or one period of the periodic field.
    ``modes``
        [Mx, My], the mode cut-off. Sine box: amplitudes V_mn for m = 1..Mx,
        n = 1..My (Mx·My "Fourier modes", the paper's count), k = π(m/Lx, n/Ly).
        Periodic box: k = 2π(m/Lx, n/Ly) with |m| <= Mx, |n| <= My
        ((2Mx+1)(2My+1) complex modes, half of them independent).
    ``seed``
        Integer seed; realisation r is drawn from SeedSequence([seed, r]).
    ``boundary``
        ``sine`` (paper; V = 0 on the box edges, the filament line y = origin_y is the
        edge y = 0 of Eq. force-variance) or ``periodic`` (stationary).
    ``origin``
        [x0, y0], the lower-left corner of the box in scene coordinates.
    ``evaluation``
        Default method of `RandomField.evaluate`, one of `EVALUATIONS`
        (``auto``: see there).
    ``grid``
        [Nx, Ny] grid intervals per box side for the gridded methods; ``None``
        chooses `DEFAULT_POINTS_PER_WAVELENGTH` points per shortest wavelength
        (``hermite_table``: the coarsest grid meeting a 1e-6 relative ∇V error,
        `fenics_filament.potentials.patches.table_grid`).
    """

    kind: str
    amplitude: float
    correlation_length: float
    box: tuple[float, float]
    modes: tuple[int, int]
    seed: int = 0
    boundary: str = "sine"
    origin: tuple[float, float] = (0.0, 0.0)
    evaluation: str = DEFAULT_EVALUATION
    grid: tuple[int, int] | None = None

    def __post_init__(self):
        set_ = object.__setattr__
        set_(self, "kind", _choice("kind", self.kind, KINDS))
        set_(self, "boundary", _choice("boundary", self.boundary, BOUNDARIES))
        set_(self, "evaluation", _evaluation(self.evaluation))
        amplitude = _real("amplitude", self.amplitude)
        if amplitude < 0:
            raise _fail("amplitude", f"V0 must be >= 0 (got {amplitude})")
        set_(self, "amplitude", amplitude)
        xi = _real("correlation_length", self.correlation_length)
        if xi <= 0:
            raise _fail("correlation_length", f"xi must be > 0 (got {xi})")
        set_(self, "correlation_length", xi)
        box = _pair("box", self.box, _real)
        if min(box) <= 0:
            raise _fail("box", f"Lx and Ly must be > 0 (got {list(box)})")
        set_(self, "box", box)
        modes = _pair("modes", self.modes, _integer)
        if min(modes) < 1:
            raise _fail("modes", f"Mx and My must be >= 1 (got {list(modes)})")
        if modes[0] * modes[1] > MAX_MODES:
            raise _fail(
                "modes",
                f"Mx·My = {modes[0] * modes[1]} amplitudes is more than {MAX_MODES}: "
                "each Newton iteration would evaluate them all at every node",
            )
        set_(self, "modes", modes)
        set_(self, "seed", _integer("seed", self.seed))
        if self.seed < 0:
            raise _fail("seed", f"must be >= 0 (got {self.seed})")
        set_(self, "origin", _pair("origin", self.origin, _real))
        if self.grid is not None:
            grid = _pair("grid", self.grid, _integer)
            needed = self.minimum_grid()
            if grid[0] < needed[0] or grid[1] < needed[1]:
                raise _fail(
                    "grid",
                    f"grid {list(grid)} cannot hold the mode cut-off {list(modes)}: "
                    f"the {self.boundary} box needs grid >= {list(needed)}",
                )
            set_(self, "grid", grid)

    @classmethod
    def from_mapping(cls, table: Mapping[str, Any]) -> PotentialParameters:
        """Build from a scene's ``[potential]`` table; unknown keys raise SceneError."""
        allowed = [f.name for f in dataclasses.fields(cls)]
        for key in table:
            if key not in allowed:
                raise _fail(str(key), f"unknown key; allowed: {', '.join(allowed)}")
        required = [
            f.name
            for f in dataclasses.fields(cls)
            if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING
        ]
        for key in required:
            if key not in table:
                raise _fail(key, "missing (required)")
        return cls(**dict(table))

    def minimum_grid(self) -> tuple[int, int]:
        """Smallest [Nx, Ny] (intervals per box side) that holds the mode cut-off.

        Sine box: the period is 2L and 2N grid points hold |m| < N, so N >= M + 1.
        Periodic box: N points hold |m| <= M if N >= 2M + 1.
        """
        mx, my = self.modes
        if self.boundary == "sine":
            return (mx + 1, my + 1)
        return (2 * mx + 1, 2 * my + 1)

    def grid_intervals(self) -> tuple[int, int]:
        """The grid [Nx, Ny] the gridded methods use (explicit ``grid`` or the default)."""
        if self.grid is not None:
            return self.grid
        per_wavelength = DEFAULT_POINTS_PER_WAVELENGTH
        mx, my = self.modes
        if self.boundary == "sine":  # shortest wavelength 2L/M
            return (max(per_wavelength * mx // 2, mx + 1), max(per_wavelength * my // 2, my + 1))
        return (per_wavelength * mx, per_wavelength * my)  # shortest wavelength L/M

    def check_covers(self, xmin: float, xmax: float, ymin: float, ymax: float) -> None:
        """Raise SceneError("potential.box") unless the box holds [xmin, xmax] × [ymin, ymax].

        Pass the filaments' reference extent. Boundaries count as inside (the paper's
        filament lies on the sine box edge y = 0). The field itself is defined
        everywhere (odd/periodic continuation), so deflections may leave the box.
        """
        x0, y0 = self.origin
        lx, ly = self.box
        tol = 1e-12 * max(lx, ly, abs(x0), abs(y0))
        if xmin < x0 - tol or xmax > x0 + lx + tol or ymin < y0 - tol or ymax > y0 + ly + tol:
            raise _fail(
                "box",
                f"[{x0}, {x0 + lx}] x [{y0}, {y0 + ly}] does not cover the filaments' "
                f"extent [{xmin}, {xmax}] x [{ymin}, {ymax}]",
            )


#: The paper's exponential-suppression potential (section VI.C.1): V0 = 0.175 pN,
#: ξ = 1.6 µm, 43 × 72 = 3096 Fourier modes on the sine box that covers five filaments
#: of 20 µm, 10 µm apart, with 2 µm and 5 µm margins (a 24 × 50 µm box).
PAPER_EXPONENTIAL = {"amplitude": 0.175, "correlation_length": 1.6, "modes": (43, 72)}
PAPER_BOX = (24.0, 50.0)


def paper_exponential_potential(
    length: float = 20.0,
    count: int = 5,
    spacing: float = 10.0,
    amplitude_scale: float = 1.0,
    seed: int = 11,
    evaluation: str = "hermite_table",
    correlation_length: float | None = None,
) -> dict:
    """The ``[potential]`` table of the paper's exponential potential around ``count``
    filaments of ``length`` µm, ``spacing`` µm apart (the first on y = 0, from x = 0).

    The box keeps the paper's margins (2 µm in x, half a spacing in y) and its mode density
    (43 modes per 24 µm in x, 72 per 50 µm in y), so the spectrum near the filaments
    is the paper's for any size; 20 µm and 5 filaments give the paper's 3096 modes.
    ``correlation_length``: another ξ than the paper's 1.6 µm (same V0); below 1.6 µm the
    mode density grows as 1.6/ξ, so that the highest mode keeps the paper's k ξ.
    """
    xi = PAPER_EXPONENTIAL["correlation_length"]
    if correlation_length is not None:
        xi = float(correlation_length)
        if not (math.isfinite(xi) and xi > 0):
            raise SceneError("potential.correlation_length", f"must be > 0 µm (got {xi!r})")
    density = max(1.0, PAPER_EXPONENTIAL["correlation_length"] / xi)
    box = (length + 4.0, spacing * count)
    modes = tuple(
        max(1, round(density * m * side / paper))
        for m, side, paper in zip(PAPER_EXPONENTIAL["modes"], box, PAPER_BOX, strict=True)
    )
    return {
        "kind": "exponential",
        "amplitude": PAPER_EXPONENTIAL["amplitude"] * amplitude_scale,
        "correlation_length": xi,
        "box": list(box),
        "modes": list(modes),
        "origin": [-2.0, -0.5 * spacing],
        "seed": seed,
        "evaluation": evaluation,
    }
