"""The docs say what the code does: the default scheme, and every path they name.

Plain checks of written claims against the code, so that a change of either shows.
"""

import re
from pathlib import Path

import dolfinx_solver  # noqa: F401  (before dolfinx)

from fenics_filament.ensemble.tasks import brownian_stepper
from fenics_filament.scene import scene_from_mapping
from fenics_filament.schemes import SCHEME_CLASSES

ROOT = Path(__file__).resolve().parents[1]
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").rglob("*.md"))]


def documented_default_schemes() -> dict[str, str]:
    """The scheme each page calls the default, by page."""
    scene_md = (ROOT / "docs" / "scene.md").read_text()
    dynamics_md = (ROOT / "docs" / "dynamics.md").read_text()
    readme = (ROOT / "README.md").read_text()
    found = {
        "docs/scene.md": re.findall(r'^scheme = "(\w+)"\s+# \(default\)', scene_md, flags=re.M),
        "docs/dynamics.md": re.findall(r'\*\*`"(\w+)"`\*\* \(the default\)', dynamics_md),
        "README.md": re.findall(r"The default scheme,\s+`(\w+)`", readme),
    }
    for page, names in found.items():
        assert len(names) == 1, f"{page}: the default scheme is named {len(names)} times: {names}"
    return {page: names[0] for page, names in found.items()}


def test_the_documented_default_scheme_is_what_a_scene_without_one_runs():
    documented = documented_default_schemes()
    assert len(set(documented.values())) == 1, documented
    (default,) = set(documented.values())
    assert default in SCHEME_CLASSES
    scene = scene_from_mapping(
        {
            "filament": {"length": 2.0, "elements": 8},
            "supports": {"right": {"type": "roller", "force": [1.0, 0.0]}},
            "time": {"dt": 0.01, "steps": 2},
        }
    )
    assert scene.time.scheme == default
    assert brownian_stepper(scene).scheme == default  # what a run steps


def test_every_repository_path_the_docs_name_exists():
    pattern = re.compile(
        r"(?<![\w/.])(?:\.\./)*((?:docs|research|benchmarks|tests|demos|forms|fenics_filament)"
        r"/[\w./-]*\w\.(?:md|py|toml|png|json))"
    )
    missing = []
    for page in PAGES:
        for match in pattern.finditer(page.read_text()):
            if not (ROOT / match.group(1)).exists():
                missing.append(f"{page.relative_to(ROOT)}: {match.group(1)}")
    assert not missing, "\n".join(missing)


def test_no_docstring_carries_sphinx_roles():
    """The docs are not built (docs/index.md): a reference is a dotted path in backquotes,
    so a Sphinx role in the package or the forms would render nowhere."""
    role = re.compile(r":(?:math|func|class|mod|meth|attr|data|obj|ref|eq):`")
    found = [
        f"{path.relative_to(ROOT)}:{number}"
        for folder in ("fenics_filament", "forms")
        for path in sorted((ROOT / folder).rglob("*.py"))
        for number, line in enumerate(path.read_text().splitlines(), 1)
        if role.search(line)
    ]
    assert not found, found
