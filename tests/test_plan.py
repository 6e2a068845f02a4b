"""The run plan: a scene is resolved once per run, and the run uses what the plan says.

`fenics_filament.plan.resolve` works out Δt's scheme, k_BT, the drag, the Newton
settings, the potential's evaluation and the step-size guard, without dolfinx; a
``fenics-filament run`` resolves once (the memory guard, the task and the runner
take the plan), and ``summary["resolved"]`` records it.
"""

import json
import subprocess
import sys

import pytest
from conftest import BROWNIAN_SCENE, SMALL_POTENTIAL_TOML

from fenics_filament import plan as plan_module
from fenics_filament.errors import SceneError
from fenics_filament.plan import resolve
from fenics_filament.potentials import sampling
from fenics_filament.scene import scene_from_mapping

POTENTIAL = SMALL_POTENTIAL_TOML


def test_resolve_imports_no_dolfinx():
    """The plan is pure: resolving the main job (the step guard, the Newton step test)
    loads no dolfinx, so ``check`` and the guards run before any JIT."""
    code = (
        "import sys; from fenics_filament.plan import resolve; "
        "from fenics_filament.scene import main_scene; p = resolve(main_scene()); "
        "print(p.dt, p.scheme.name, 'dolfinx' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["0.01", "implicit_euler_gibbs", "False"]


def test_a_run_resolves_once_and_records_what_it_resolved(tmp_path, monkeypatch):
    """``fenics-filament run`` of a Brownian scene in an ``auto`` potential: one
    `resolve`, one evaluation search (realisation 0's table against its target;
    before the plan: three, by the memory guard, the CLI's task and the runner's), and
    ``summary["resolved"]`` holds the Δt, scheme, drag, Newton settings and
    evaluation the run used."""
    from fenics_filament import cli

    calls = {"resolve": 0, "search": 0}
    real_resolve, real_search = plan_module.resolve, sampling.table_meets_target

    def counted_resolve(scene):
        calls["resolve"] += 1
        return real_resolve(scene)

    def counted_search(field):
        calls["search"] += 1
        return real_search(field)

    monkeypatch.setattr(plan_module, "resolve", counted_resolve)
    monkeypatch.setattr(cli, "resolve", counted_resolve)
    monkeypatch.setattr(sampling, "table_meets_target", counted_search)
    scene = BROWNIAN_SCENE.format(steps=12).replace("systems = 3", "systems = 1")
    (tmp_path / "scene.toml").write_text(scene.replace("count = 2", "count = 1") + POTENTIAL)
    code = cli.main(["run", str(tmp_path / "scene.toml"), "--out", str(tmp_path / "out")])
    assert code == 0
    assert calls == {"resolve": 1, "search": 1}
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    resolved = summary["resolved"]
    assert resolved["dt"] == summary["scene"]["time"]["dt"] == 0.002
    assert resolved["scheme"] == summary["scene"]["time"]["scheme"] == "implicit_euler_gibbs"
    assert resolved["drag"] == summary["scene"]["drag"]
    assert resolved["newton"]["xtol"] == summary["newton"]["xtol"]
    assert resolved["potential_evaluation"] == summary["potential_evaluation"]
    assert resolved["potential_evaluation"] in ("hermite_table", "direct")


def test_the_plan_is_what_the_stepper_steps():
    """The stepper built from a plan has the plan's one Δt (its scheme's), drag, k_BT
    and Newton settings, and its noise draws increments of that Δt."""
    from fenics_filament.ensemble.tasks import brownian_stepper

    scene = scene_from_mapping(
        {
            "filament": {"length": 2.0, "elements": 8},
            "supports": {"right": {"type": "roller", "force": [1.0, 0.0]}},
            "drag": {"perpendicular": 0.02},
            "time": {"dt": 0.003, "steps": 2, "scheme": "midpoint"},
        }
    )
    plan = resolve(scene)
    stepper = brownian_stepper(plan)
    assert stepper.time_scheme is plan.scheme and stepper.step_size == plan.dt == 0.003
    assert stepper.noise.dt == plan.dt and float(stepper.dt.value) == plan.dt
    assert stepper.zeta == plan.drag and plan.drag[1] == 0.02
    assert stepper.kT == plan.kT > 0
    assert plan.newton.xtol > scene.solver.xtol  # the thermal step test of the run
    stepper.step(0)
    assert float(stepper.dt.value) == plan.dt  # the (sub)step Constant after a whole step


def test_the_step_guard_is_the_plans_and_names_time_dt():
    """The guard moved from parsing to `resolve`: a hot scene parses, and resolving it
    is refused on ``time.dt``; implicit Euler (no guard) resolves."""
    hot = {
        "filament": {"length": 5.0, "elements": 50},
        "supports": {"right": {"type": "roller", "force": [1.0, 0.0]}},
        "environment": {"temperature": 29300.0},
        "time": {"dt": 0.01, "steps": 100},
    }
    scene = scene_from_mapping(hot)
    with pytest.raises(SceneError, match=r"^time\.dt: "):
        resolve(scene)
    hot["time"]["scheme"] = "implicit_euler"
    assert resolve(scene_from_mapping(hot)).scheme.step_guard is False


def test_check_of_an_athermal_brownian_scene_compiles_nothing(tmp_path):
    """``fenics-filament check`` resolves the scene (the evaluation search included) and
    prints what the run will use, without dolfinx (the references of a T > 0 scene only
    with ``check --references``): here T = 0 in an ``auto`` potential."""
    scene = BROWNIAN_SCENE.format(steps=12) + POTENTIAL
    scene = scene.replace("[time]", "[environment]\ntemperature = 0.0\n[time]")
    scene = scene.replace("count = 2", "count = 2\nspacing = 1.0")  # inside the box
    path = tmp_path / "scene.toml"
    path.write_text(scene)
    code = (
        "import sys; from fenics_filament.cli import main; "
        f"code = main(['check', {str(path)!r}]); print(code, 'dolfinx' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split()[-2:] == ["0", "False"], out.stderr
    assert "run: potential_evaluation = " in out.stderr and "run: newton.xtol = " in out.stderr
