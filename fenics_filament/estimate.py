r"""A rough memory and time estimate of a scene, before anything is built (no dolfinx).

``fenics-filament check`` prints it; ``fenics-filament run`` refuses a scene
whose estimate exceeds the memory available on the node (``MemAvailable``
of ``/proc/meminfo``, checked for every rank on the node) before any dolfinx
object is built. The model (per rank: every rank builds one system and
reuses it for all its systems) is calibrated on peak RSS
(``resource.getrusage(RUSAGE_CHILDREN).ru_maxrss``) of ``fenics-filament
run`` on a 2-core machine shared with other jobs, scenes of 2 filaments of
length 2 µm, pinned–roller, τ = 1 pN, ``xdmf = false``:

============================================  =======  =======  =======  =======
peak RSS [MB], elements per filament              400    1 000    4 000   40 000
============================================  =======  =======  =======  =======
static (200 000 elements: 835 MB)                 156       —       170      288
Brownian, T = 0 (no thermal reference)             —        —       205      321
Brownian, T > 0 (with the thermal reference)      248      675  > 8 100       —
Brownian, T = 0, potential 8×8 ``direct``          —        —       209      370
Brownian, T = 0, potential 64×64 ``direct``        —        —        —       835
============================================  =======  =======  =======  =======

(Brownian: 20 steps, ``dt = 0.002``; potential: exponential, box 2 × 2 µm.)

so, per rank:

- `BASE_BYTES` ≈ 160 MB (static) / 200 MB (Brownian): Python,
  dolfinx, PETSc, the compiled forms;
- `BYTES_PER_ELEMENT` = 1.9 kB per element of the rank's system
  (``elements × count``): mesh, spaces, vectors, the sparse Jacobian, the
  SNES and its direct solver (static and Brownian alike: slopes 1.6–1.9 kB);
- the ΔL series of a Brownian system, ``steps × (count·8 B + ~112 B)``
  (a list of small arrays), up to three times at its end;
- the potential's ``direct`` evaluation allocates per call a few
  nodes × modes arrays (`fenics_filament.potentials.field`):
  `BYTES_PER_NODE_MODE` per node and per mode ``(Mx + My)`` (measured
  38 B at 8×8, 50 B at 64×64 and ≥ 50 B at 256×256 — ≥ 2.39 GB, stopped
  after 3 min —, 80 002 nodes); the
  gridded evaluations hold the sampled grid (`BYTES_PER_GRID_POINT`
  per point of ``potential.grid_intervals()``, over the period), ``hermite_table``
  its table (``patches.table_bytes``); ``auto`` is the run plan's
  (``plan.resolved_potential``: ``direct`` in static solves, the table search in
  Brownian runs);
- **the thermal reference** (``ensemble.references.thermal_reference``, run
  once after the last step on rank 0 for every Brownian scene at T > 0 whose
  supports fix the rigid motions): sparse, banded solves for the linearised
  chain of one filament, n = 3·(elements + 1) unknowns, in blocks of 512
  columns: `REFERENCE_BYTES_PER_DOF` per unknown (measured 19 kB at
  4 000 elements: 230 MB over the start-up) and
  `REFERENCE_SECONDS_PER_N2` × n² of time (0.17 s at 400 elements,
  14 s at 4 000); skipped beyond ``theory.thermal.MAX_CHAIN_DOFS`` unknowns.

An equilibrium run (``[sampling]``, docs/sampling.md) is modelled by its measured
start-up (`BASE_BYTES`, the thermal reference included), the system and the
recorded ΔL, and `SECONDS_PER_ELEMENT_PROPOSAL` per element, proposal, chain
and replica.

The memory estimate is conservative by design (the guard refuses only when
it exceeds what is free; it does not reserve anything). **The time estimate
is rough** (± a factor 2–3: Newton iterations per step depend on the
scene, other jobs share the cores): `SECONDS_PER_ELEMENT_STEP` ≈ 5–9 µs
per element and time step (2 ms per filament-step at 400 elements;
measured 8.6 µs at 2 × 40 000 elements on a shared core), plus for a
``direct`` potential `SECONDS_PER_NODE_MODE_STEP` per node, mode
(Mx + My) and step (64×64 against 8×8 at 2 × 40 000 elements: 50 s against
14.5 s for 20 steps), a static solve
`SECONDS_PER_ELEMENT_SOLVE` per element, times the systems of the
busiest rank, plus ≈ 5 s of start-up (imports, form compilation when not
cached).
"""

import math
from dataclasses import dataclass
from pathlib import Path

from fenics_filament.io.console import nothing_to_compute
from fenics_filament.plan import as_plan
from fenics_filament.potentials import sample_field
from fenics_filament.potentials.patches import table_bytes
from fenics_filament.scene import fixes_rigid_motion
from fenics_filament.theory.thermal import MAX_CHAIN_DOFS

MB = 1024**2

#: Start-up memory of one rank [bytes]: Python, dolfinx, PETSc, compiled forms.
BASE_BYTES = {"static": 160 * MB, "athermal": 180 * MB, "brownian": 200 * MB}
#: An equilibrium run (``[sampling]``): peak RSS 214 MB for the main job's five filaments
#: of 400 elements sampled 10 500 proposals each, the thermal reference included.
BASE_BYTES["equilibrium"] = 210 * MB

#: Time of one sampler proposal per element [s] (docs/sampling.md: 0.57–0.63 ms at 400).
SECONDS_PER_ELEMENT_PROPOSAL = 1.5e-6

#: Memory per element of a rank's system [bytes] (measured slope 1.6–1.9 kB).
BYTES_PER_ELEMENT = 1900

#: Memory of the ΔL series per time step [bytes] (a list of small arrays) + per filament.
SERIES_BYTES_PER_STEP, SERIES_BYTES_PER_FILAMENT_STEP = 112, 3 * 8

#: ``direct`` potential evaluation: transient bytes per node and per mode (Mx + My)
#: (measured 38–50 B).
BYTES_PER_NODE_MODE = 64

#: ``direct`` potential evaluation: time per node, per mode (Mx + My) and per time step [s].
SECONDS_PER_NODE_MODE_STEP = 1.75e-7

#: Gridded potential evaluations: bytes per point of the sampled grid.
BYTES_PER_GRID_POINT = 200

#: Thermal reference: bytes per unknown of one filament, n = 3 (elements + 1) (blocked solves).
REFERENCE_BYTES_PER_DOF = 20e3

#: Time of one time step per element [s] (rough; ≈ 2 ms per filament-step at 400 elements).
SECONDS_PER_ELEMENT_STEP = 6e-6

#: Time of one static solve per element [s] (rough; measured 18 µs at 2 × 200 000 elements).
SECONDS_PER_ELEMENT_SOLVE = 2e-5

#: Time of the thermal reference per n² [s] (banded solves for n unit vectors).
REFERENCE_SECONDS_PER_N2 = 1.0e-7

#: Start-up time [s] (imports; form compilation when not cached is more).
STARTUP_SECONDS = 5.0


@dataclass(frozen=True)
class Estimate:
    """Peak memory of one rank and wall time of the run (rough), with their parts."""

    mode: str
    memory: float  # bytes, one rank (the peak of the busiest)
    seconds: float  # wall time, rough
    parts: dict  # bytes by item
    ranks: int
    nothing_to_compute: bool = False

    def describe(self, available: float | None = None) -> str:
        parts = ", ".join(f"{name} {_bytes(b)}" for name, b in self.parts.items() if b > 0)
        text = (
            f"estimate ({self.mode}): peak memory ≈ {_bytes(self.memory)} per rank ({parts}); "
            f"wall time ≈ {_seconds(self.seconds)} on {self.ranks} "
            f"rank{'s' if self.ranks != 1 else ''} (rough, ± a factor 2–3)"
        )
        if available is not None:
            text += f"; available now: {_bytes(available)}"
        return text


def _bytes(b: float) -> str:
    for unit, size in (("TB", 1024**4), ("GB", 1024**3), ("MB", MB)):
        if b >= size:
            return f"{b / size:.3g} {unit}"
    return f"{b / 1024:.3g} kB"


def _seconds(s: float) -> str:
    if s < 120:
        return f"{s:.0f} s"
    if s < 7200:
        return f"{s / 60:.0f} min"
    if s < 3 * 86400:
        return f"{s / 3600:.1f} h"
    return f"{s / 86400:.1f} days"


def _needs_reference(scene) -> bool:
    """Whether the summary will compute the thermal reference (see module doc)."""
    return (
        scene.time is not None
        and scene.environment.temperature != 0
        and fixes_rigid_motion(scene.supports.left, scene.supports.right)
    )


def _potential_bytes(scene, evaluation: str | None) -> float:
    p = scene.potential
    if p is None:
        return 0.0
    nodes = (scene.filament.elements + 1) * scene.filament.count
    if evaluation == "direct":
        return float(BYTES_PER_NODE_MODE * nodes * sum(p.modes))
    if evaluation == "hermite_table":
        return float(table_bytes(sample_field(p, 0)))
    try:
        nx, ny = p.grid_intervals()
    except Exception:  # noqa: BLE001  (an estimate never fails a check)
        return 0.0
    periods = 4 if p.boundary == "sine" else 1  # the sine box is continued over (2Lx, 2Ly)
    return float(BYTES_PER_GRID_POINT * periods * (nx + 1) * (ny + 1))


def estimate(plan, ranks: int = 1) -> Estimate:
    """The rough cost of a run plan (or a scene, resolved here) on ``ranks`` ranks.

    Pure (model in the module doc); the potential's evaluation is the plan's.
    """
    plan = as_plan(plan)
    scene = plan.scene
    f = scene.filament
    elements = f.elements * f.count
    sampling = scene.sampling
    mode = plan.mode
    systems = 1 if mode == "static" else scene.ensemble.systems
    steps = scene.time.steps if mode == "brownian" else 0
    evaluation = None if plan.potential is None else plan.potential.evaluation
    parts = {
        "start-up": float(BASE_BYTES[mode]),
        "system": float(BYTES_PER_ELEMENT * elements),
        "ΔL series": 3.0
        * steps
        * (SERIES_BYTES_PER_STEP + SERIES_BYTES_PER_FILAMENT_STEP * f.count),
        "potential": _potential_bytes(scene, evaluation),
    }
    busiest = math.ceil(systems / max(ranks, 1))
    if mode == "brownian":
        per_step = SECONDS_PER_ELEMENT_STEP * elements
        if evaluation == "direct":
            nodes = (f.elements + 1) * f.count
            per_step += SECONDS_PER_NODE_MODE_STEP * nodes * sum(scene.potential.modes)
        seconds = per_step * steps * busiest
    elif mode == "equilibrium":
        proposals = (sampling.burn_in + sampling.samples) * sampling.chains * sampling.replicas
        parts["ΔL series"] = 8.0 * sampling.samples * sampling.chains * f.count
        seconds = SECONDS_PER_ELEMENT_PROPOSAL * elements * proposals * busiest
    else:
        seconds = SECONDS_PER_ELEMENT_SOLVE * elements * busiest
    n = 3.0 * (f.elements + 1)
    if _needs_reference(scene) and n <= MAX_CHAIN_DOFS:
        parts["thermal reference"] = REFERENCE_BYTES_PER_DOF * n
        seconds += REFERENCE_SECONDS_PER_N2 * n**2
    # The reference runs after the stepping (the system stays allocated): the parts add up.
    return Estimate(
        mode=mode,
        memory=sum(parts.values()),
        seconds=STARTUP_SECONDS + seconds,
        parts=parts,
        ranks=max(ranks, 1),
        nothing_to_compute=_safe(nothing_to_compute, scene),
    )


def _safe(fn, *args):
    try:
        return bool(fn(*args))
    except Exception:  # noqa: BLE001
        return False


def available_memory(meminfo: str | Path = "/proc/meminfo") -> float | None:
    """``MemAvailable`` in bytes, else an estimate from ``MemFree`` + caches, else None."""
    try:
        fields = {}
        for line in Path(meminfo).read_text().splitlines():
            name, _, rest = line.partition(":")
            value = rest.split()
            if value:
                fields[name.strip()] = float(value[0]) * 1024  # kB
    except (OSError, ValueError):
        return None
    if "MemAvailable" in fields:
        return fields["MemAvailable"]
    if "MemFree" in fields:
        return fields["MemFree"] + fields.get("Cached", 0.0) + fields.get("Buffers", 0.0)
    return None


def memory_problem(cost: Estimate, ranks_here: int, available: float | None) -> str | None:
    """Why the scene cannot run here (its estimate exceeds the free memory), or None."""
    if available is None:
        return None  # nothing to compare with: run (the estimate is still in `check`)
    # Every rank holds its system; only rank 0 computes the thermal reference.
    other = cost.memory - cost.parts.get("thermal reference", 0.0)
    need = cost.memory + (max(ranks_here, 1) - 1) * other
    if need <= available:
        return None
    per = f" ({ranks_here} ranks on this node)" if ranks_here > 1 else ""
    return (
        f"the scene needs ≈ {_bytes(need)}{per}, more than the {_bytes(available)} available "
        f"(MemAvailable); {cost.describe()}. Reduce filament.elements, filament.count or "
        "potential.modes, or use fewer ranks per node; fenics-filament check SCENE shows "
        "the estimate"
    )
