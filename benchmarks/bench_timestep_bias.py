"""The error Δt costs: implicit Euler's stationary ⟨ΔL⟩ of the FE chain against Δt.

For the main job's filament (the paper's, 400 elements, τ = 1 pN, 293 K) the
exact implicit-Euler mean of ΔL (fenics_filament.analysis.references.thermal_reference)
beside the Δt → 0 (Gibbs) value and continuum equipartition, and the cost of
a run of fixed physical length (steps ∝ 1/Δt; ~2.5 ms per filament-step).

Run: .venv/bin/python benchmarks/bench_timestep_bias.py
"""

from dataclasses import replace

import dolfinx_solver  # noqa: F401

from fenics_filament.ensemble.references import thermal_reference
from fenics_filament.scene import main_scene

scene = main_scene()
print("| Δt [s] | ⟨ΔL⟩ chain, implicit Euler [µm] | / Gibbs | steps per 30 s of physical time |")
print("|---|---|---|---|")
gibbs = None
for dt in (1e-2, 1e-3, 1e-4, 1e-5, 1e-6):
    ref = thermal_reference(replace(scene, time=replace(scene.time, dt=dt)))
    gibbs = ref["chain_gibbs"]
    mean = ref["chain_implicit_euler"]
    print(f"| {dt:g} | {mean:.4e} | {mean / gibbs:.3f} | {30 / dt:.0f} |")
print(f"\nGibbs (Δt → 0): {gibbs:.4e} µm; continuum equipartition: {ref['continuum']:.4e} µm")
