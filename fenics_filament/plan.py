r"""The resolved run: what a scene means, worked out once (no dolfinx).

A `Scene` (`fenics_filament.scene`) is what the user wrote; a `RunPlan`
is what a run of it uses, every default and every "auto" resolved:

- ``dt``, the time step [s] (None without ``[time]``), owned by ``scheme``;
- ``kT`` = k_B T [pN·µm];
- ``drag`` = (ζ_∥, ζ_⊥, ζ_r) per unit length (`fenics_filament.scene.drag_coefficients`);
- ``newton``, the Newton settings of the run: ``[solver]``, in a Brownian run at
  T > 0 with the thermal step test (`brownian_solver`);
- ``potential``, the potential with its ``evaluation`` resolved (``auto``:
  ``direct`` in a static solve, `fenics_filament.potentials.brownian_evaluation`
  in a Brownian or equilibrium run, which samples realisation 0 and searches a
  table grid — once, here);
- ``scheme``, the time scheme object (`fenics_filament.schemes`);
- ``tangent_step``, the rms thermal turn of the tangent per step, and the
  step-size guard it feeds (`check_step_size`);
- ``backend``, the Newton backend a time step asks for (what each system ran, and why
  not compiled where it fell back to SNES, is ``summary["newton"]["backend"]``).

`resolve` runs before anything is built: ``fenics-filament run`` resolves its
scene once (before the memory guard, before dolfinx is imported) and hands the
plan to the estimate, the task, the stepper, the noise and the references;
``fenics-filament check`` prints what of it a user sets by hand (the Newton step
test, the resolved evaluation). ``summary["resolved"]`` is `RunPlan.to_dict`.
"""

import dataclasses
import math
from dataclasses import dataclass

from fenics_filament.errors import SceneError
from fenics_filament.potentials import brownian_evaluation
from fenics_filament.potentials.parameters import PotentialParameters
from fenics_filament.scene import Scene, Solver, drag_coefficients
from fenics_filament.schemes import TimeScheme, time_scheme
from fenics_filament.theory.thermal import tangent_angle_step_rms
from fenics_filament.units import thermal_energy

#: Exact schemes: the largest rms tangent-angle change per step (rad,
#: `tangent_step`) they are run at. Measured (docs/stress.md): Newton
#: follows steps of 0.85 rad (1 µm filament at 100× room temperature, Δt = 10⁻⁴ s)
#: and fails at 1.1 rad (Δt = 10⁻² s), with the rotation limit of every Newton step.
MAX_TANGENT_STEP = 1.0
#: What the guard's advice aims at (rad per step).
ADVISED_TANGENT_STEP = 0.7


def mode_of(scene: Scene) -> str:
    """The kind of run: ``"brownian"``, ``"equilibrium"``, ``"athermal"`` or ``"static"``."""
    if scene.time is not None:
        return "brownian"
    if scene.sampling is not None:
        return "equilibrium"
    return "athermal" if scene.potential is not None else "static"


def tangent_step(scene: Scene, dt: float | None = None) -> float:
    """rms tangent-angle change per step of the exact dynamics (``theory.thermal``, Eq. D16).

    The linearised pinned filament's sine modes, the scene's κ, drag ζ⊥,
    temperature and end tension (0 unless the right end is a roller), one
    mode per element; ``dt`` defaults to ``time.dt``.
    """
    f = scene.filament
    tension = scene.end_tension or 0.0
    zeta_perp = drag_coefficients(scene.drag, scene.environment, f)[1]
    return tangent_angle_step_rms(
        f.length, f.bending_stiffness, tension, thermal_energy(scene.environment.temperature),
        zeta_perp, scene.time.dt if dt is None else dt, f.elements,
    )  # fmt: skip


def brownian_solver(scene: Scene, turn: float | None = None) -> Solver:
    """The Newton settings a Brownian run of ``scene`` uses: ``solver`` with the thermal step test.

    ``solver.xtol`` is raised to ``solver.xtol_thermal`` × `tangent_step` (the
    rms thermal turn of the tangent per step) at T > 0: Newton stops once its step
    is that small a fraction of the motion the noise makes, an error of the order
    of its square (the iterations it saves and the ⟨ΔL⟩ change it costs:
    docs/throughput.md, "The Newton step test"). Any other scene: ``solver``.
    ``turn``: `tangent_step` of the scene, if known.
    """
    params = scene.solver
    if scene.time is None or scene.environment.temperature <= 0 or params.xtol_thermal <= 0:
        return params
    turn = tangent_step(scene) if turn is None else turn
    xtol = max(params.xtol, params.xtol_thermal * turn)
    return dataclasses.replace(params, xtol=xtol)


def check_step_size(scene: Scene, scheme: TimeScheme, turn: float | None = None) -> None:
    """Refuse a step that turns the tangent beyond what Newton follows, where the scheme's
    guard applies (``scheme.step_guard``: the exact-at-any-Δt schemes); `SceneError` on
    ``time.dt`` with the advised Δt."""
    if not scheme.step_guard or scene.environment.temperature <= 0:
        return
    turn = tangent_step(scene, scheme.dt) if turn is None else turn
    if turn <= MAX_TANGENT_STEP:
        return
    lo, hi = math.log(scheme.dt) - 40.0, math.log(scheme.dt)
    for _ in range(60):  # the turn grows with dt: bisect for the advised one
        mid = 0.5 * (lo + hi)
        below = tangent_step(scene, math.exp(mid)) < ADVISED_TANGENT_STEP
        lo, hi = (mid, hi) if below else (lo, mid)
    raise SceneError(
        "time.dt",
        f'with time.scheme = "{scheme.name}" the tangent angle turns by ≈ {turn:.2f} rad '
        f"rms per step at this temperature (exact dynamics of the linearised filament), beyond "
        f"the {MAX_TANGENT_STEP} rad Newton can follow: lower time.dt to ≤ {math.exp(lo):.1e} s, "
        'or use time.scheme = "implicit_euler" (it runs, but damps the fast modes: a biased ⟨ΔL⟩)',
    )


def resolved_potential(scene: Scene) -> PotentialParameters | None:
    """The scene's potential with ``evaluation = "auto"`` resolved for the run it is in.

    A Brownian or equilibrium run: `brownian_evaluation` (realisation 0's
    table against its target: the search); a static solve: ``direct``.
    """
    p = scene.potential
    if p is None or p.evaluation != "auto":
        return p
    if scene.time is not None or scene.sampling is not None:
        return brownian_evaluation(p)
    return dataclasses.replace(p, evaluation="direct")


@dataclass(frozen=True)
class RunPlan:
    """A scene resolved for its run (see the module doc); build it with `resolve`."""

    scene: Scene
    mode: str
    kT: float
    drag: tuple[float, float, float]
    newton: Solver
    potential: PotentialParameters | None
    scheme: TimeScheme | None
    tangent_step: float | None
    backend: str

    @property
    def dt(self) -> float | None:
        """The time step [s] (the scheme's); None without ``[time]``."""
        return self.scheme.dt if self.scheme is not None else None

    @property
    def thermal(self) -> bool:
        """T > 0: thermal noise in the steps."""
        return self.kT > 0

    def scene_for_run(self) -> Scene:
        """The scene with its potential's evaluation resolved (for tasks that take a scene)."""
        if self.potential is self.scene.potential:
            return self.scene
        return dataclasses.replace(self.scene, potential=self.potential)

    def without_potential(self) -> "RunPlan":
        """The same run without its potential (the V0 = 0 references of a run in one)."""
        if self.scene.potential is None and self.potential is None:
            return self
        scene = dataclasses.replace(self.scene, potential=None)
        return dataclasses.replace(self, scene=scene, potential=None)

    def to_dict(self) -> dict:
        """What the run resolved, JSON-ready (``summary["resolved"]``)."""
        out = {
            "mode": self.mode,
            "dt": self.dt,
            "kT": self.kT,
            "drag": dict(zip(("parallel", "perpendicular", "rotational"), self.drag, strict=True)),
            "newton": dataclasses.asdict(self.newton),
            "potential_evaluation": None if self.potential is None else self.potential.evaluation,
            "scheme": None if self.scheme is None else self.scheme.name,
            "tangent_step": self.tangent_step,
            "backend": self.backend,
        }
        return out


def resolve(scene: Scene) -> RunPlan:
    """The `RunPlan` of ``scene``; `SceneError` (``time.dt``) from the step-size guard.

    Pure (numpy/scipy: no dolfinx, nothing compiled); the only costly part is the
    ``evaluation = "auto"`` search of a Brownian run in a potential (40–800 ms).
    """
    scheme = None
    turn = None
    if scene.time is not None:
        scheme = time_scheme(scene.time.scheme, scene.time.dt)  # the one read of time.dt
        if scene.environment.temperature > 0:
            turn = tangent_step(scene, scheme.dt)
        check_step_size(scene, scheme, turn)
    return RunPlan(
        scene=scene,
        mode=mode_of(scene),
        kT=thermal_energy(scene.environment.temperature),
        drag=drag_coefficients(scene.drag, scene.environment, scene.filament),
        newton=brownian_solver(scene, turn),
        potential=resolved_potential(scene),
        scheme=scheme,
        tangent_step=turn,
        backend=scene.solver.backend,
    )


def as_plan(scene_or_plan: Scene | RunPlan) -> RunPlan:
    """``scene_or_plan`` if it is a plan, else its `resolve`."""
    return scene_or_plan if isinstance(scene_or_plan, RunPlan) else resolve(scene_or_plan)
