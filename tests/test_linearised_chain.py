"""The references split at the FE boundary: `analysis.references` is numpy only and asks
for the linearised chain (`physics.linearised_chain`) only where a reference exists."""

import subprocess
import sys
from types import SimpleNamespace

import pytest

from fenics_filament.analysis import references
from fenics_filament.scene import scene_from_mapping


def _scene(left, right, temperature=None):
    mapping = {
        "filament": {"length": 2.0, "elements": 8},
        "supports": {"left": {"type": left}, "right": {"type": right}},
        "time": {"dt": 0.002, "steps": 10, "burn_in": 0, "scheme": "implicit_euler"},
    }
    if temperature is not None:
        mapping["environment"] = {"temperature": temperature}
    return scene_from_mapping(mapping)


def test_the_analysis_layer_imports_no_dolfinx():
    probe = (
        "import sys\n"
        "import fenics_filament.analysis.references, fenics_filament.analysis.statistics\n"
        "import fenics_filament.analysis.control_variates, fenics_filament.analysis.fits\n"
        "import fenics_filament.analysis.shapes\n"
        "print('dolfinx' in sys.modules, 'petsc4py' in sys.modules)\n"
    )
    run = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    assert run.stdout.split() == ["False", "False"], run.stdout


def _never(plan):
    raise AssertionError("the FE chain was built for a scene without a reference")


@pytest.mark.parametrize(
    "left, right, temperature, expected",
    [("free", "free", None, "rigid-body motion"), ("pinned", "roller", 0.0, None)],
)
def test_no_chain_is_built_where_no_reference_exists(left, right, temperature, expected):
    ref = references.thermal_reference(_scene(left, right, temperature), _never)
    if expected is None:
        assert ref is None  # T = 0: no thermal reference
    else:
        assert set(ref) == {"note"} and expected in ref["note"]


def test_the_numpy_evaluation_of_a_given_chain():
    """A 1-dof chain K = k, C = c, G = g (any object with the fields of
    `LinearisedChain`): Gibbs ⟨½ g y²⟩ = g kT / (2k) and implicit Euler's stationary
    g kT c / (2k (c + Δt k / 2)) exactly, each beside the static ΔL; a chain too large
    to assemble is a note with its size."""
    from scipy import sparse

    from fenics_filament.plan import resolve

    plan = resolve(_scene("pinned", "roller"))
    k, c, g, dt, kT = 3.0, 0.5, 2.0, plan.dt, plan.kT

    def matrix(value):
        return sparse.csr_matrix([[value]])

    chain = SimpleNamespace(static=1e-3, size=1, K=matrix(k), C=matrix(c), G=matrix(g))
    ref = references.thermal_reference(plan, lambda p: chain)
    assert ref["static"] == 1e-3
    assert ref["chain_gibbs"] == pytest.approx(1e-3 + g * kT / (2 * k), rel=1e-12)
    euler = 1e-3 + g * kT * c / (2 * k * (c + 0.5 * dt * k))
    assert ref["chain_implicit_euler"] == pytest.approx(euler, rel=1e-12)
    assert ref["chain_scheme"] == ref["chain_implicit_euler"]  # the scheme run
    big = SimpleNamespace(static=2e-3, size=10**9, K=None, C=None, G=None)
    note = references.thermal_reference(plan, lambda p: big)
    assert "dofs per filament exceed" in note["note"] and note["static"] == 2e-3


def test_a_new_scheme_brings_its_own_reference():
    """A scheme whose reference is neither of the two the layer evaluates anyway: the
    run's ``chain_scheme`` is its own `chain_reference`, beside the static ΔL (a new
    scheme is one class, with no edit here)."""
    import dataclasses
    from typing import ClassVar

    from scipy import sparse

    from fenics_filament.plan import resolve
    from fenics_filament.schemes import ImplicitEuler

    @dataclasses.dataclass(frozen=True)
    class Marked(ImplicitEuler):
        name: ClassVar[str] = "marked"
        reference_name: ClassVar[str] = "chain_marked"

        def chain_reference(self, K, C, G, kT):
            return 0.25 * float(G[0, 0]) * kT / float(K[0, 0])

    plan = resolve(_scene("pinned", "roller"))
    plan = dataclasses.replace(plan, scheme=Marked(plan.dt))
    one = sparse.csr_matrix([[2.0]])
    chain = SimpleNamespace(static=1e-3, size=1, K=one, C=one, G=one)
    ref = references.thermal_reference(plan, lambda p: chain)
    assert ref["scheme"] == "marked"
    assert ref["chain_scheme"] == pytest.approx(1e-3 + 0.25 * plan.kT, rel=1e-12)  # g = k = 2
    assert ref["chain_scheme"] not in (ref["chain_gibbs"], ref["chain_implicit_euler"])
