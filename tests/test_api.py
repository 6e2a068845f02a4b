"""The package's public API: every name resolves to the library object, and importing
the package (or using its scene functions) loads neither dolfinx nor MPI."""

import subprocess
import sys

import pytest

import fenics_filament


def test_every_public_name_is_the_library_object():
    import importlib

    import dolfinx_solver  # noqa: F401  (before dolfinx)

    for name in fenics_filament.__all__:
        module, attribute, _ = fenics_filament._API[name]
        assert getattr(fenics_filament, name) is getattr(importlib.import_module(module), attribute)
        assert name in dir(fenics_filament)


def test_scene_functions_do_not_load_dolfinx_and_the_rest_do():
    probe = (
        "import sys, fenics_filament as ff\n"
        "scene = ff.scene_from_mapping({'time': {'dt': 0.01, 'steps': 2}}); ff.sample_field\n"
        "plan = ff.resolve(scene); assert isinstance(plan, ff.RunPlan) and plan.dt == 0.01\n"
        "light = [m for m in ('dolfinx', 'mpi4py', 'petsc4py') if m in sys.modules]\n"
        "ff.run_scene\n"
        "print(light, 'dolfinx' in sys.modules, 'dolfinx_solver' in sys.modules)\n"
    )
    run = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    assert run.stdout.split() == ["[]", "True", "True"], run.stdout


def test_an_unknown_name_is_an_attribute_error():
    with pytest.raises(AttributeError, match="fenics_filament.*'run'"):
        fenics_filament.run  # noqa: B018


def test_the_plan_of_the_api_is_the_plan_a_run_resolves():
    """`resolve` from the package is `fenics_filament.plan.resolve`: a scene resolved
    through the API has the run's scheme and Δt, as ``summary["resolved"]`` records them."""
    from fenics_filament.plan import RunPlan, resolve

    assert fenics_filament.resolve is resolve and fenics_filament.RunPlan is RunPlan
    scene = fenics_filament.scene_from_mapping({"time": {"dt": 0.02, "steps": 3}})
    plan = fenics_filament.resolve(scene)
    assert plan.scene is scene and plan.scheme.dt == plan.dt == 0.02
    resolved = plan.to_dict()
    assert resolved["dt"] == 0.02 and resolved["scheme"] == "implicit_euler_gibbs"
