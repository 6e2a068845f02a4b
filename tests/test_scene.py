"""Scene validation: every bad scene is refused before anything runs, naming the key."""

import math
import re
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

from fenics_filament.errors import SceneError
from fenics_filament.scene import default_scene, load_scene, scene_from_mapping

ROOT = Path(__file__).resolve().parents[1]

BAD_SCENES = [
    ({"filament": {"length": -1.0}}, "filament.length"),
    ({"filament": {"length": 0}}, "filament.length"),
    ({"filament": {"length": math.nan}}, "filament.length"),
    ({"filament": {"length": math.inf}}, "filament.length"),
    ({"filament": {"length": "20"}}, "filament.length"),
    ({"filament": {"elements": 0}}, "filament.elements"),
    ({"filament": {"elements": 10.5}}, "filament.elements"),
    ({"filament": {"elements": True}}, "filament.elements"),
    ({"filament": {"poisson_ratio": 0.5}}, "filament.poisson_ratio"),
    ({"filament": {"poisson_ratio": -1.0}}, "filament.poisson_ratio"),
    ({"filament": {"lenght": 20.0}}, "filament.lenght"),
    ({"filament": {"line_load": [1.0]}}, "filament.line_load"),
    ({"filamnet": {}}, "filamnet"),
    ({"supports": {"left": {"type": "hinged"}}}, "supports.left.type"),
    ({"supports": {"right": {"force": [1.0, 2.0]}}}, "supports.right.force[1]"),
    ({"supports": {"left": {"type": "pinned", "force": [1.0, 0.0]}}}, "supports.left.force[0]"),
    ({"supports": {"left": {"type": "free"}, "right": {"type": "free"}}}, "supports"),
    ({"environment": {"temperature": -1.0}}, "environment.temperature"),
    ({"environment": {"viscosity": 0.0}}, "environment.viscosity"),
    ({"time": {"dt": 0.0}}, "time.dt"),
    ({"time": {"dt": -0.01}}, "time.dt"),
    ({"time": {"dt": math.nan}}, "time.dt"),
    ({"time": {"steps": 10, "burn_in": 10}}, "time.burn_in"),
    ({"time": {"dt": 0.01, "stpes": 10}}, "time.stpes"),
    ({"drag": {"parallel": -1.0}}, "drag.parallel"),
    ({"solver": {"max_iterations": 0}}, "solver.max_iterations"),
    ({"ensemble": {"systems": 0}}, "ensemble.systems"),
    ({"output": {"xdmf": "yes"}}, "output.xdmf"),
    ({"potential": {"kind": "gaussian"}}, "potential."),
    ({"drag": {"parallel": 1.0}}, "drag"),
    ({"output": {"every": 10}}, "output.every"),
    ({"time": {"steps": 10}, "output": {"every": 20}}, "output.every"),
    ({"time": {"steps": 10}, "output": {"every": 5, "xdmf": False}}, "output.every"),
    ({"ensemble": {"systems": 8}}, "ensemble.systems"),
    (
        {
            "potential": {
                "kind": "exponential",
                "amplitude": 0.1,
                "correlation_length": 1.0,
                "box": [5.0, 20.0],
                "modes": [8, 8],
            }
        },
        "potential.box",
    ),
]


@pytest.mark.parametrize(("data", "key"), BAD_SCENES)
def test_bad_scene_names_the_key(data, key):
    with pytest.raises(SceneError) as info:
        scene_from_mapping(data)
    assert str(info.value).startswith(key), str(info.value)


def _brownian(left: dict, right: dict, line_load=(0.0, 0.0)) -> dict:
    return {
        "filament": {"length": 2.0, "elements": 8, "line_load": list(line_load)},
        "supports": {"left": left, "right": right},
        "time": {"dt": 0.002, "steps": 10},
    }


@pytest.mark.parametrize(
    "data, key, axis",
    [
        (
            _brownian({"type": "free"}, {"type": "roller", "force": [1.0, 0.0]}),
            "supports.right",
            "x",
        ),
        (
            _brownian({"type": "roller"}, {"type": "roller", "force": [-0.5, 0.0]}),
            "supports.right",
            "x",
        ),
        (
            _brownian({"type": "free", "force": [0.3, 0.0]}, {"type": "roller"}),
            "supports.left",
            "x",
        ),
        (
            _brownian({"type": "free"}, {"type": "free"}, line_load=(0.0, -0.1)),
            "filament.line",
            "y",
        ),
    ],
)
def test_a_net_load_along_a_free_translation_is_refused_by_name(data, key, axis):
    """No support holds the filament along that axis: no static start state, refused
    before anything is built (not after the start solve's Newton iterations)."""
    with pytest.raises(SceneError) as info:
        scene_from_mapping(data)
    message = str(info.value)
    assert message.startswith(key), message
    assert f"net {axis}-load" in message and "rigid translation is free" in message


def test_balanced_loads_and_a_fixed_end_are_accepted():
    balanced = _brownian(
        {"type": "free", "force": [-1.0, 0.0]}, {"type": "roller", "force": [1.0, 0.0]}
    )
    assert scene_from_mapping(balanced).supports.right.force == (1.0, 0.0)
    held = _brownian({"type": "pinned"}, {"type": "roller", "force": [1.0, 0.0]})
    assert scene_from_mapping(held).end_tension == 1.0
    free_y = _brownian({"type": "free"}, {"type": "roller", "force": [0.0, 0.0]}, (0.0, -0.1))
    assert scene_from_mapping(free_y).filament.line_load == (0.0, -0.1)  # the roller holds y


def test_defaults_are_the_papers_filament():
    scene = default_scene()
    f = scene.filament
    assert (f.length, f.elements, f.area, f.inertia) == (20.0, 400, 1.9e-5, 4.3e-12)
    assert f.youngs_modulus == 1.3e10 and f.poisson_ratio == 0.3
    assert scene.environment.temperature == 293.0
    assert (scene.supports.left.type, scene.supports.right.type) == ("pinned", "roller")
    # l_P = EI / k_B T ≈ 14 µm (docs/conventions.md)
    assert f.bending_stiffness / (1.380649e-5 * 293.0) == pytest.approx(13.8, abs=0.1)


def readme_scene() -> str:
    text = (ROOT / "docs" / "scene.md").read_text()
    blocks = re.findall(r"```toml\n(.*?)```", text, flags=re.S)
    assert blocks, "docs/scene.md has no ```toml scene example"
    return blocks[0]


def test_readme_example_scene_is_valid(tmp_path):
    path = tmp_path / "scene.toml"
    path.write_text(readme_scene())
    scene = load_scene(path)
    # Every key the example sets survives into the resolved scene.
    data = tomllib.loads(readme_scene())
    resolved = scene.to_dict()
    for section, table in data.items():
        if section in ("supports", "potential"):
            continue
        for key, value in table.items():
            got = resolved[section][key]
            assert got == (tuple(value) if isinstance(value, list) else value) or got == value


def test_every_readme_scene_block_is_valid():
    text = (ROOT / "docs" / "scene.md").read_text()
    blocks = re.findall(r"```toml\n(.*?)```", text, flags=re.S)
    assert len(blocks) >= 2
    for block in blocks:
        scene_from_mapping(tomllib.loads(block))


def test_check_command_exits_nonzero_on_bad_scene(tmp_path):
    path = tmp_path / "typo.toml"
    path.write_text("[filament]\nlenght = 20.0\n")
    run = subprocess.run(
        [sys.executable, "-m", "fenics_filament.cli", "check", str(path)],
        capture_output=True,
        text=True,
    )
    assert run.returncode != 0
    assert "filament.lenght" in run.stderr

    path.write_text("[filament]\nlength = 5.0\n")
    ok = subprocess.run(
        [sys.executable, "-m", "fenics_filament.cli", "check", str(path)],
        capture_output=True,
        text=True,
    )
    assert ok.returncode == 0, ok.stderr
    assert '"length": 5.0' in ok.stdout


def test_bad_toml_and_missing_file(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[filament\n")
    with pytest.raises(SceneError, match="^scene"):
        load_scene(bad)
    with pytest.raises(SceneError, match="^scene: file not found"):
        load_scene(tmp_path / "nope.toml")


def _hot(scheme, dt=0.01):
    return {
        "filament": {"length": 5.0, "elements": 50},
        "supports": {"right": {"type": "roller", "force": [1.0, 0.0]}},
        "environment": {"temperature": 29300.0},  # 100× room temperature: ℓ_P ≈ 0.14 µm
        "time": {"dt": dt, "steps": 100, "scheme": scheme},
    }


@pytest.mark.parametrize("scheme", ["implicit_euler_gibbs", "midpoint"])
def test_exact_scheme_refuses_a_step_newton_cannot_follow(scheme):
    """At 100× room temperature the exact dynamics turns the tangent by ≈ 1.15 rad rms
    per step of 0.01 s (measured: Newton fails from 1.1 rad on): refused before the
    run, naming time.dt, the advised Δt and the other scheme; the advised Δt passes,
    and implicit Euler (which damps these modes) is not refused."""
    from fenics_filament.plan import ADVISED_TANGENT_STEP, resolve, tangent_step

    with pytest.raises(SceneError) as info:
        resolve(scene_from_mapping(_hot(scheme)))
    message = str(info.value)
    assert message.startswith("time.dt:") and 'time.scheme = "implicit_euler"' in message
    advised = float(re.search(r"lower time.dt to ≤ ([0-9.e+-]+) s", message).group(1))
    assert 1e-6 < advised < 1e-3
    scene = resolve(scene_from_mapping(_hot(scheme, dt=advised))).scene
    assert tangent_step(scene) == pytest.approx(ADVISED_TANGENT_STEP, rel=0.05)
    resolve(scene_from_mapping(_hot("implicit_euler")))
    room = dict(_hot(scheme), environment={"temperature": 293.0})
    assert tangent_step(scene_from_mapping(room)) < 0.2  # the paper's filament: far inside
