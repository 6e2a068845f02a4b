"""Static Newton: MIP tangent against UFL's consistent tangent (iterations, time, answer).

Run: .venv/bin/python benchmarks/bench_static_newton.py
"""

import time

import dolfinx_solver  # noqa: F401

import numpy as np

from fenics_filament.fe.newton import NewtonFailure
from fenics_filament.fe.system import FilamentSystem
from fenics_filament.physics.static import solve_static
from fenics_filament.scene import scene_from_mapping

L, EI = 20.0, 1.3e10 * 4.3e-12
CASES = {
    "end moment, full circle": {
        "supports": {
            "left": {"type": "clamped"},
            "right": {"type": "free", "moment": 2 * np.pi * EI / L},
        }
    },
    "tip force, PL²/EI = 10": {
        "supports": {
            "left": {"type": "clamped"},
            "right": {"type": "free", "force": [0, -10 * EI / L**2]},
        }
    },
    "tension 1 pN + line load 1e-3 pN/µm": {
        "filament": {"line_load": [0.0, -1e-3]},
        "supports": {"right": {"type": "roller", "force": [1.0, 0.0]}},
    },
}

HEADER = "| case | elements | increments | tangent | Newton its | bisections | ms |"
print(HEADER + " max |Δw| vs consistent |")
print("|---|---|---|---|---|---|---|---|")
for name, case in CASES.items():
    for n in (100, 400):
        for increments in (8, 2):
            states = {}
            for tangent in ("consistent", "mip"):
                data = {**case, "filament": {**case.get("filament", {}), "elements": n}}
                data["solver"] = {"tangent": tangent, "load_increments": increments}
                scene = scene_from_mapping(data)
                system = FilamentSystem(scene.filament, scene.supports)
                start = time.perf_counter()
                try:
                    stats = solve_static(system, scene.solver)
                except NewtonFailure:
                    print(f"| {name} | {n} | {increments} | {tangent} | failed | | | |")
                    continue
                ms = 1e3 * (time.perf_counter() - start)
                states[tangent] = system.w.x.array.copy()
                diff = (
                    f"{np.max(np.abs(states[tangent] - states['consistent'])):.1e}"
                    if "consistent" in states
                    else "—"
                )
                print(
                    f"| {name} | {n} | {increments} | {tangent} | {stats.newton_iterations} "
                    f"| {stats.bisections} | {ms:.0f} | {diff} |"
                )
