"""Scene files: what to simulate, as a validated, immutable value.

A scene is a TOML file (format documented in docs/scene.md).
`load_scene` reads one, `scene_from_mapping` validates a parsed
table. Every problem (an unknown key, a wrong type, a non-physical value) is
reported as a `SceneError` whose message
starts with the dotted key, before anything is built or run. This module holds
the value and its parsing only: what a run resolves from it (Δt's scheme, the
Newton settings, the drag, the potential's evaluation, the step-size guard) is
`fenics_filament.plan.resolve`.

Defaults are the paper's filament (docs/conventions.md, "The filament").
"""

import dataclasses
import json
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

from fenics_filament import validation as validate
from fenics_filament.errors import SceneError
from fenics_filament.potentials.parameters import PotentialParameters
from fenics_filament.units import thermal_energy

SUPPORT_TYPES = ("clamped", "pinned", "roller", "free")
TANGENTS = ("mip", "consistent")
#: Newton backends of a time step (fe/compiled.py; "snes" the reference and the fallback).
BACKENDS = ("compiled", "snes")
#: ``ensemble.control_variate`` (docs/variance_reduction.md): the control of each
#: Brownian system in a potential — its realisation's static equilibrium at T = 0
#: (its athermal twin) or its exact linear-response ΔL.
CONTROL_VARIATES = ("none", "athermal_twin", "linear_response")
#: ``ensemble.start``: a Brownian trajectory starts from the static equilibrium of the
#: end loads (straight) or from its realisation's athermal equilibrium.
STARTS = ("end_load", "athermal")

#: Which of (u_x, u_y, θ) each support type fixes.
SUPPORT_CONSTRAINTS = {
    "clamped": (True, True, True),
    "pinned": (True, True, False),
    "roller": (False, True, False),
    "free": (False, False, False),
}


def _reject_unknown(table: dict, allowed, prefix: str) -> None:
    for key in table:
        if key not in allowed:
            raise SceneError(
                f"{prefix}.{key}" if prefix else key,
                f"unknown key; allowed: {', '.join(sorted(allowed))}",
            )


# ---------------------------------------------------------------------------
# Sections
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class Filament:
    """The filament(s) of one system: geometry, cross-section, material."""

    length: float = 20.0  # L0 [µm]
    elements: int = 400  # linear elements per filament
    youngs_modulus: float = 1.3e10  # E [pN/µm²]
    poisson_ratio: float = 0.3  # ν
    area: float = 1.9e-5  # A [µm²]
    inertia: float = 4.3e-12  # I [µm⁴]
    polar_inertia: float = 8.6e-12  # I_p [µm⁴] (kept for the record; planar beam)
    shear_correction: float | None = None  # k_s; None: Cowper's circular value
    count: int = 1  # filaments per system
    spacing: float = 10.0  # distance between filaments along y [µm]
    origin: tuple[float, float] = (0.0, 0.0)  # left end of the first filament [µm]
    line_load: tuple[float, float] = (0.0, 0.0)  # dead load q [pN/µm]

    def line_y(self, index: int) -> float:
        """Reference y of filament ``index``: origin_y + index · spacing."""
        return self.origin[1] + index * self.spacing

    @property
    def shear_factor(self) -> float:
        """Shear correction factor k_s.

        Default: Cowper's value for a solid circular section,
        k_s = 6(1+ν)/(7+6ν) (0.886 at ν = 0.3).
        """
        if self.shear_correction is not None:
            return self.shear_correction
        nu = self.poisson_ratio
        return 6 * (1 + nu) / (7 + 6 * nu)

    @property
    def shear_modulus(self) -> float:
        """G = E / (2 (1 + ν))."""
        return self.youngs_modulus / (2 * (1 + self.poisson_ratio))

    @property
    def bending_stiffness(self) -> float:
        """κ = EI [pN·µm²]."""
        return self.youngs_modulus * self.inertia

    @property
    def axial_stiffness(self) -> float:
        """EA [pN]."""
        return self.youngs_modulus * self.area

    @property
    def shear_stiffness(self) -> float:
        """G A_s = k_s G A [pN]."""
        return self.shear_factor * self.shear_modulus * self.area


@dataclass(frozen=True)
class Support:
    """One end of the filament: support type and the loads applied there."""

    type: str = "pinned"
    force: tuple[float, float] = (0.0, 0.0)  # [Fx, Fy] in pN
    moment: float = 0.0  # pN·µm

    @property
    def constrained(self) -> tuple[bool, bool, bool]:
        """Which of (u_x, u_y, θ) this support fixes."""
        return SUPPORT_CONSTRAINTS[self.type]


@dataclass(frozen=True)
class Supports:
    left: Support = field(default_factory=lambda: Support(type="pinned"))
    right: Support = field(default_factory=lambda: Support(type="roller"))


@dataclass(frozen=True)
class Environment:
    temperature: float = 293.0  # K
    viscosity: float = 1e-3  # η [pN·s/µm²] (= 1e-3 Pa·s)


@dataclass(frozen=True)
class Drag:
    """Drag coefficients per unit length; None takes the slender-cylinder default."""

    parallel: float | None = None  # ζ_∥ [pN·s/µm²], default 2πη
    perpendicular: float | None = None  # ζ_⊥, default 4πη
    rotational: float | None = None  # ζ_r [pN·s], default 4πη r², r = √(A/π)


def drag_coefficients(drag: Drag, environment: Environment, filament: Filament):
    r"""(ζ_∥, ζ_⊥, ζ_r) per unit length; defaults 2πη, 4πη, 4πη r² with r = √(A/π).

    The slender-cylinder values of docs/conventions.md; a value set in
    ``[drag]`` overrides its default.
    """
    eta = environment.viscosity
    radius_squared = filament.area / math.pi
    parallel = drag.parallel if drag.parallel is not None else 2 * math.pi * eta
    perpendicular = drag.perpendicular if drag.perpendicular is not None else 4 * math.pi * eta
    rotational = (
        drag.rotational if drag.rotational is not None else 4 * math.pi * eta * radius_squared
    )
    return parallel, perpendicular, rotational


@dataclass(frozen=True)
class Time:
    """Brownian time stepping (absent: a static equilibrium solve)."""

    dt: float = 0.01  # s
    steps: int = 50000
    burn_in: int = 0  # steps discarded before averaging
    scheme: str = "implicit_euler_gibbs"  # or "midpoint", "implicit_euler" (the paper's)


@dataclass(frozen=True)
class Sampling:
    """The exact equilibrium sampler (docs/sampling.md; absent: no equilibrium run).

    Per filament: ``chains`` pCNL chains (1, or 2: from the straight state and from
    the athermal equilibrium of the realisation), each ``burn_in`` proposals (the
    step δ adapted) then ``samples`` recorded ones; ``replicas`` > 1: replica
    exchange in the potential amplitude; ``step``: a fixed δ in (0, 4] instead of
    the adapted one.
    """

    samples: int = 20000
    burn_in: int = 2000
    replicas: int = 1
    step: float | None = None
    chains: int = 1


@dataclass(frozen=True)
class Solver:
    """Newton (PETSc SNES) settings."""

    rtol: float = 1e-10
    atol: float = 1e-12  # residual norm [pN] that counts as converged
    xtol: float = 1e-12  # Newton step (max norm, µm and rad) that counts as converged
    #: Brownian runs at T > 0: a Newton step below this fraction of the rms thermal
    #: turn of the tangent per step (Eq. D16, `tangent_step`) also counts as
    #: converged (0: off). The error left is of the step's square (docs/throughput.md).
    xtol_thermal: float = 0.01
    max_iterations: int = 50
    tangent: str = "mip"  # Newton tangent: "mip" (independent section forces) or "consistent"
    load_increments: int = 1  # initial number of load increments (static)
    max_bisections: int = 12  # how often an increment may be halved
    max_substep_depth: int = 6  # dynamics: how often a failed time step may be bisected
    max_rotation_step: float = 0.5  # rad: a Newton step turning any θ by more is shortened
    backend: str = "compiled"  # time steps: "compiled" (fe/compiled.py) or "snes" (PETSc)


@dataclass(frozen=True)
class Ensemble:
    systems: int = 1
    seed: int = 0
    #: −1: every thermal random number negated (the antithetic twin of the same run;
    #: docs/dynamics.md, "Random streams").
    noise_sign: int = 1
    #: "athermal_twin" or "linear_response": the summary's ``control_variate`` block
    #: (docs/variance_reduction.md); "none": the plain mean only.
    control_variate: str = "none"
    #: M, the athermal systems of the twin's control mean (the twins included; systems
    #: k ≥ ensemble.systems are solved at T = 0 only); 0: M = ensemble.systems.
    athermal_systems: int = 0
    #: "end_load" (the straight static state) or "athermal" (the realisation's T = 0 equilibrium).
    start: str = "end_load"


@dataclass(frozen=True)
class Output:
    xdmf: bool = True
    every: int = 0  # time series: write XDMF every k steps (0: only the final state)


@dataclass(frozen=True)
class Scene:
    filament: Filament = field(default_factory=Filament)
    supports: Supports = field(default_factory=Supports)
    environment: Environment = field(default_factory=Environment)
    potential: PotentialParameters | None = None
    drag: Drag = field(default_factory=Drag)
    time: Time | None = None
    sampling: Sampling | None = None
    solver: Solver = field(default_factory=Solver)
    ensemble: Ensemble = field(default_factory=Ensemble)
    output: Output = field(default_factory=Output)

    @property
    def is_static(self) -> bool:
        """No [time] and no [sampling] section: a static (or athermal) solve."""
        return self.time is None and self.sampling is None

    @property
    def end_tension(self) -> float | None:
        """The tension τ of the paper's set-up: the x force on a right roller.

        None unless the right end is a roller (the theory's comparisons need
        one); negative for compression.
        """
        right = self.supports.right
        return right.force[0] if right.type == "roller" else None

    def to_dict(self) -> dict:
        """The scene as resolved (defaults filled in), JSON-serialisable."""
        out = {}
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if value is None:
                out[f.name] = None
            elif dataclasses.is_dataclass(value):
                out[f.name] = dataclasses.asdict(value)
            else:
                out[f.name] = value
        # Every default resolved: the values the run really uses.
        out["filament"]["shear_correction"] = self.filament.shear_factor
        out["filament"]["shear_factor"] = self.filament.shear_factor
        out["drag"] = dict(
            zip(
                ("parallel", "perpendicular", "rotational"),
                drag_coefficients(self.drag, self.environment, self.filament),
                strict=True,
            )
        )
        return out


# ---------------------------------------------------------------------------
# Parsing
# ---------------------------------------------------------------------------


def _parse_filament(table: dict) -> Filament:
    filament = _parse_simple(
        Filament,
        table,
        "filament",
        {
            "length": validate.positive,
            "elements": validate.positive_integer,
            "youngs_modulus": validate.positive,
            "poisson_ratio": validate.number,
            "area": validate.positive,
            "inertia": validate.positive,
            "polar_inertia": validate.positive,
            "shear_correction": validate.positive,
            "count": validate.positive_integer,
            "spacing": validate.positive,
            "origin": validate.vector2,
            "line_load": validate.vector2,
        },
    )
    if not -1.0 < filament.poisson_ratio < 0.5:
        raise SceneError(
            "filament.poisson_ratio", f"must lie in (-1, 0.5) (got {filament.poisson_ratio})"
        )
    return filament


def _parse_support(table: dict, key: str, default: Support) -> Support:
    _reject_unknown(table, {"type", "force", "moment"}, key)
    support = Support(
        type=validate.choice(table.get("type", default.type), f"{key}.type", SUPPORT_TYPES),
        force=validate.vector2(table.get("force", default.force), f"{key}.force"),
        moment=validate.number(table.get("moment", default.moment), f"{key}.moment"),
    )
    loads = (*support.force, support.moment)
    names = ("force[0]", "force[1]", "moment")
    for fixed, load, name in zip(support.constrained, loads, names, strict=True):
        if fixed and load != 0.0:
            raise SceneError(
                f"{key}.{name}",
                f"a load on a direction the {support.type} support fixes is a reaction; "
                "it cannot be prescribed",
            )
    return support


def _parse_supports(table: dict) -> Supports:
    _reject_unknown(table, {"left", "right"}, "supports")
    d = Supports()
    return Supports(
        left=_parse_support(
            validate.table(table.get("left", {}), "supports.left"), "supports.left", d.left
        ),
        right=_parse_support(
            validate.table(table.get("right", {}), "supports.right"), "supports.right", d.right
        ),
    )


def _parse_simple(cls, table: dict, prefix: str, checks: dict):
    """Parse a flat section whose fields all have a check function."""
    _reject_unknown(table, {f.name for f in dataclasses.fields(cls)}, prefix)
    kw = {}
    for name, check in checks.items():
        if name in table:
            kw[name] = check(table[name], f"{prefix}.{name}")
    return cls(**kw)


def _parse_sampling(table: dict) -> Sampling:
    table = {k: v for k, v in table.items() if v is not None}  # a recorded scene's step = None
    sampling = _parse_simple(
        Sampling,
        table,
        "sampling",
        {
            "samples": validate.positive_integer,
            "burn_in": validate.non_negative_integer,
            "replicas": validate.positive_integer,
            "step": validate.positive,
            "chains": validate.positive_integer,
        },
    )
    if sampling.step is not None and sampling.step > 4.0:
        raise SceneError("sampling.step", f"must lie in (0, 4] (got {sampling.step})")
    if sampling.chains > 2:
        raise SceneError(
            "sampling.chains",
            f"must be 1 or 2 (got {sampling.chains}): the straight start, and the athermal "
            "equilibrium",
        )
    return sampling


def _parse_potential(table: dict):
    return PotentialParameters.from_mapping(table)


SECTIONS = (
    "filament",
    "supports",
    "environment",
    "potential",
    "drag",
    "time",
    "sampling",
    "solver",
    "ensemble",
    "output",
)


def scene_from_mapping(data: dict) -> Scene:
    """Validate a parsed scene table and return the resolved `Scene`."""
    _reject_unknown(data, set(SECTIONS), "")
    tables = {name: validate.table(data[name], name) for name in SECTIONS if name in data}

    filament = _parse_filament(tables.get("filament", {}))
    supports = _parse_supports(tables.get("supports", {}))
    environment = _parse_simple(
        Environment,
        tables.get("environment", {}),
        "environment",
        {"temperature": validate.non_negative, "viscosity": validate.positive},
    )
    drag = _parse_simple(
        Drag,
        tables.get("drag", {}),
        "drag",
        {
            "parallel": validate.positive,
            "perpendicular": validate.positive,
            "rotational": validate.positive,
        },
    )
    time = None
    if "time" in tables:
        time = _parse_simple(
            Time,
            tables["time"],
            "time",
            {
                "dt": validate.positive,
                "steps": validate.positive_integer,
                "burn_in": validate.non_negative_integer,
                # a name here; `plan.resolve` refuses one that is not a class of
                # `fenics_filament.schemes` (the schemes' one list), before anything runs
                "scheme": validate.name,
            },
        )
        if time.burn_in >= time.steps:
            raise SceneError("time.burn_in", f"must be < time.steps ({time.steps})")
    sampling = _parse_sampling(tables["sampling"]) if "sampling" in tables else None
    solver = _parse_simple(
        Solver,
        tables.get("solver", {}),
        "solver",
        {
            "rtol": validate.positive,
            "atol": validate.positive,
            "xtol": validate.positive,
            "xtol_thermal": validate.non_negative,
            "max_iterations": validate.positive_integer,
            "load_increments": validate.positive_integer,
            "max_bisections": validate.non_negative_integer,
            "max_substep_depth": validate.non_negative_integer,
            "max_rotation_step": validate.positive,
            "tangent": lambda v, k: validate.choice(v, k, TANGENTS),
            "backend": lambda v, k: validate.choice(v, k, BACKENDS),
        },
    )
    ensemble = _parse_simple(
        Ensemble,
        tables.get("ensemble", {}),
        "ensemble",
        {
            "systems": validate.positive_integer,
            "seed": validate.non_negative_integer,
            "noise_sign": validate.sign,
            "control_variate": lambda v, k: validate.choice(v, k, CONTROL_VARIATES),
            "athermal_systems": validate.non_negative_integer,
            "start": lambda v, k: validate.choice(v, k, STARTS),
        },
    )
    output = _parse_simple(
        Output,
        tables.get("output", {}),
        "output",
        {"xdmf": validate.boolean, "every": validate.non_negative_integer},
    )
    potential = _parse_potential(tables["potential"]) if "potential" in tables else None

    scene = Scene(
        filament=filament,
        supports=supports,
        environment=environment,
        potential=potential,
        drag=drag,
        time=time,
        sampling=sampling,
        solver=solver,
        ensemble=ensemble,
        output=output,
    )
    _check_consistency(scene, tables)
    return scene


def fixes_rigid_motion(left: Support, right: Support) -> bool:
    """Do the two supports remove the three planar rigid-body motions?"""
    types = {left.type, right.type}
    if "clamped" in types:
        return True
    if left.type == "pinned" and right.type in ("pinned", "roller"):
        return True
    return right.type == "pinned" and left.type in ("pinned", "roller")


def _check_free_translations(scene: Scene) -> None:
    """Refuse a net dead load along a rigid translation that no support fixes.

    A translation is an exact symmetry of the beam whatever its shape, so a net
    force along one that both supports leave free (x: both ends roller or free; y:
    both free) has no static equilibrium: the static start of a run could only fail
    after its Newton iterations. Named by the load that carries the net force.
    """
    f, left, right = scene.filament, scene.supports.left, scene.supports.right
    for axis, name in ((0, "x"), (1, "y")):
        if left.constrained[axis] or right.constrained[axis]:
            continue
        loads = (
            ("supports.right.force", right.force[axis]),
            ("supports.left.force", left.force[axis]),
            ("filament.line_load", f.line_load[axis] * f.length),
        )
        net = sum(value for _, value in loads)
        if net != 0.0:
            key = next(k for k, value in loads if value != 0.0)
            raise SceneError(
                key,
                f"a net {name}-load of {net:g} pN with supports left={left.type}, "
                f"right={right.type}: no support holds the filament along {name} (a rigid "
                f"translation is free), so there is no static equilibrium to start from; "
                f"balance the {name}-loads or fix u_{name} at one end (pinned or clamped)",
            )


def _check_consistency(scene: Scene, tables: dict) -> None:
    """Checks that involve more than one section; nothing set may be silently ignored."""
    if scene.sampling is not None:
        _check_sampling(scene, tables)
    elif scene.is_static:
        if "drag" in tables:
            raise SceneError("drag", "drag acts only in a Brownian run: add a [time] section")
        if scene.output.every > 0:
            raise SceneError("output.every", "XDMF time series need a [time] section")
        if scene.potential is None and scene.ensemble.systems > 1:
            raise SceneError(
                "ensemble.systems",
                "a static scene without a potential has one equilibrium: systems > 1 "
                "needs a [potential] (one realisation per system) or a [time] section",
            )
    else:
        if scene.output.every > scene.time.steps:
            raise SceneError(
                "output.every",
                f"must be <= time.steps ({scene.time.steps}), or 0 for the final state",
            )
    if scene.output.every > 0 and not scene.output.xdmf:
        raise SceneError("output.every", "asks for XDMF snapshots but output.xdmf = false")
    if scene.is_static and not fixes_rigid_motion(scene.supports.left, scene.supports.right):
        raise SceneError(
            "supports",
            f"a static solve needs supports that fix rigid-body motion "
            f"(got left={scene.supports.left.type}, right={scene.supports.right.type}); "
            "use clamped, or pinned with pinned/roller, or add a [time] section",
        )
    _check_free_translations(scene)
    _check_variance_reduction(scene)
    if scene.potential is not None:
        f = scene.filament
        x0, y0 = f.origin
        scene.potential.check_covers(x0, x0 + f.length, y0, y0 + (f.count - 1) * f.spacing)


def _check_sampling(scene: Scene, tables: dict) -> None:
    """An equilibrium scene: no time stepping, T > 0, supports the sampler has a closed form for."""
    from fenics_filament.sampling.chain import check_supports  # numpy only

    if scene.time is not None:
        raise SceneError("sampling", "[sampling] (an equilibrium run) excludes [time]")
    if "drag" in tables:
        raise SceneError("drag", "drag acts only in a Brownian run: [sampling] has no dynamics")
    if scene.output.every > 0:
        raise SceneError("output.every", "XDMF time series need a [time] section")
    if scene.ensemble.noise_sign != 1:
        raise SceneError("ensemble.noise_sign", "the antithetic noise is a Brownian run's")
    T = scene.environment.temperature
    if T <= 0:
        raise SceneError("environment.temperature", f"the sampler needs T > 0 (got {T})")
    if scene.sampling.replicas > 1 and scene.potential is None:
        raise SceneError(
            "sampling.replicas", "replica exchange scales the potential: it needs a [potential]"
        )
    check_supports(scene.supports, scene.end_tension, scene.filament.length, thermal_energy(T))


def _check_variance_reduction(scene: Scene) -> None:
    """``ensemble.control_variate``, ``athermal_systems`` and ``start`` need what they use."""
    e = scene.ensemble
    brownian_in_potential = scene.time is not None and scene.potential is not None
    if e.start != "end_load" and not brownian_in_potential:
        raise SceneError("ensemble.start", f'"{e.start}" needs a [time] and a [potential] section')
    if e.control_variate != "none":
        if not brownian_in_potential:
            raise SceneError(
                "ensemble.control_variate",
                f'"{e.control_variate}" is a control for Brownian runs in a potential: '
                "it needs a [time] and a [potential] section",
            )
        if e.systems < 3:
            raise SceneError(
                "ensemble.control_variate",
                f"needs ensemble.systems >= 3 (got {e.systems}): β and the residual "
                "spread are estimated from the systems",
            )
        tau = scene.end_tension
        if e.control_variate == "linear_response" and (tau is None or tau < 0):
            raise SceneError(
                "ensemble.control_variate",
                '"linear_response" needs a right roller under a tension τ >= 0',
            )
    if e.athermal_systems:
        if e.control_variate != "athermal_twin":
            raise SceneError(
                "ensemble.athermal_systems",
                'counts the athermal controls of ensemble.control_variate = "athermal_twin"',
            )
        if e.athermal_systems < e.systems:
            raise SceneError(
                "ensemble.athermal_systems",
                f"must be >= ensemble.systems ({e.systems}): the twins are among them "
                f"(got {e.athermal_systems})",
            )


def load_scene(path: str | Path) -> Scene:
    """Read and validate a scene TOML file."""
    path = Path(path)
    try:
        with path.open("rb") as fh:
            data = tomllib.load(fh)
    except FileNotFoundError:
        raise SceneError("scene", f"file not found: {path}") from None
    except IsADirectoryError:
        raise SceneError("scene", f"{path} is a directory, not a scene file") from None
    except OSError as exc:
        raise SceneError("scene", f"cannot read {path}: {exc.strerror or exc}") from None
    except tomllib.TOMLDecodeError as exc:
        raise SceneError("scene", f"{path} is not valid TOML: {exc}") from None
    return scene_from_mapping(data)


def default_scene() -> Scene:
    """Every default: the paper's filament, pinned–roller, unloaded, static."""
    return scene_from_mapping({})


#: The main job, run by ``fenics-filament run`` without a scene file: the
#: paper's Brownian dynamics set-up (section VI) without a potential, short.
#: Five of the paper's filaments (400 elements, Δt = 0.01 s, 293 K) under a
#: tension τ = 1 pN, the default scheme ``implicit_euler_gibbs``; ⟨ΔL⟩ after
#: burn-in is compared in summary.json with the exact stationary mean of that
#: scheme on the same FE chain (``theory.chain_scheme``, the chain's Gibbs value),
#: beside the known frozen-mode bias (``theory.known_bias``) and the continuum
#: equipartition value. Newton's rtol = 1e-6 is matched to the noise
#: (docs/benchmarks.md); the iterations the thermal step test
#: (``solver.xtol_thermal``) saves: docs/throughput.md.
MAIN_SCENE = {
    "filament": {"count": 5, "spacing": 10.0},
    "supports": {"left": {"type": "pinned"}, "right": {"type": "roller", "force": [1.0, 0.0]}},
    "time": {"dt": 0.01, "steps": 4500, "burn_in": 300},
    "solver": {"rtol": 1e-6},
    "ensemble": {"systems": 1, "seed": 1},
}


def main_scene() -> Scene:
    """The built-in main job (`MAIN_SCENE`)."""
    return scene_from_mapping(MAIN_SCENE)


def scene_json(scene: Scene) -> str:
    """The scene as resolved, as indented JSON (what ``fenics-filament check`` prints)."""
    return json.dumps(scene.to_dict(), indent=2, default=str)
