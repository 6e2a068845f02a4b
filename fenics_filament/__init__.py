"""fenics-filament: Brownian dynamics of semiflexible filaments in quenched random potentials.

The public API, each name importable from here:

- `load_scene`, `scene_from_mapping`, `main_scene`: a scene
  (a TOML file, a mapping, the built-in main job), validated and frozen
  (docs/scene.md);
- `resolve`: a scene's `RunPlan`, what a run makes of it, resolved once (the
  scheme with its Δt, k_BT, the drag, the Newton settings, the potential's
  evaluation, the step-size guard, the backend; ``summary["resolved"]``);
- `run_scene`: run a scene into a folder, as ``fenics-filament run`` does
  (docs/output.md);
- `FilamentSystem`: the filaments' mesh, P1 (u_x, u_y, θ) space, supports
  and form pieces; `solve_static`: its static equilibrium;
- `brownian_stepper`: the Brownian stepper a run of a scene steps with;
- `sample_field`: realisation k of a scene's quenched potential.

Importing the package imports neither dolfinx nor MPI: the scene functions,
`resolve` and ``fenics_filament.theory`` stay light. A name that needs dolfinx imports it on
first use, after ``dolfinx_solver`` (which must precede dolfinx), here, once.
The weak forms in pure UFL are `fenics_filament.forms` (the repository's
top-level ``forms/`` folder; docs/architecture.md).
"""

import importlib

__version__ = "0.1.0"

#: Public name -> (module, attribute, needs dolfinx).
_API = {
    "load_scene": ("fenics_filament.scene", "load_scene", False),
    "scene_from_mapping": ("fenics_filament.scene", "scene_from_mapping", False),
    "main_scene": ("fenics_filament.scene", "main_scene", False),
    "sample_field": ("fenics_filament.potentials", "sample_field", False),
    "resolve": ("fenics_filament.plan", "resolve", False),
    "RunPlan": ("fenics_filament.plan", "RunPlan", False),
    "run_scene": ("fenics_filament.ensemble.runner", "run_scene", True),
    "FilamentSystem": ("fenics_filament.fe.system", "FilamentSystem", True),
    "solve_static": ("fenics_filament.physics.static", "solve_static", True),
    "brownian_stepper": ("fenics_filament.ensemble.tasks", "brownian_stepper", True),
}

__all__ = sorted(_API)


def __getattr__(name: str):
    try:
        module, attribute, needs_dolfinx = _API[name]
    except KeyError:
        raise AttributeError(f"module 'fenics_filament' has no attribute {name!r}") from None
    if needs_dolfinx:
        import dolfinx_solver  # noqa: F401  (orders MPI ahead of dolfinx's bindings)
    value = getattr(importlib.import_module(module), attribute)
    globals()[name] = value
    return value


def __dir__():
    return sorted([*globals(), *__all__])
