"""Bad input to the potential parameters: clear SceneErrors naming the field (issue 4)."""

import math

import pytest

from fenics_filament.errors import SceneError
from fenics_filament.potentials import PotentialParameters

GOOD = {
    "kind": "force_controlled",
    "amplitude": 1 / 256**2,
    "correlation_length": 1.0,
    "box": [5.0, 20.0],
    "modes": [32, 128],
    "seed": 7,
}


def make(**changes):
    table = dict(GOOD)
    table.update(changes)
    return PotentialParameters(**table)


def test_good_table_builds_and_normalises_types():
    params = make()
    assert params.box == (5.0, 20.0) and params.modes == (32, 128)
    assert params.boundary == "sine" and params.origin == (0.0, 0.0)
    assert PotentialParameters.from_mapping(GOOD) == params


@pytest.mark.parametrize(
    ("changes", "field"),
    [
        ({"amplitude": -1.0}, "potential.amplitude"),
        ({"amplitude": math.nan}, "potential.amplitude"),
        ({"amplitude": "0.1"}, "potential.amplitude"),
        ({"correlation_length": 0.0}, "potential.correlation_length"),
        ({"correlation_length": -2.0}, "potential.correlation_length"),
        ({"correlation_length": math.inf}, "potential.correlation_length"),
        ({"correlation_length": True}, "potential.correlation_length"),
        ({"kind": "gaussian"}, "potential.kind"),
        ({"boundary": "dirichlet"}, "potential.boundary"),
        ({"evaluation": "magic"}, "potential.evaluation"),
        ({"box": [5.0]}, "potential.box"),
        ({"box": [5.0, -1.0]}, "potential.box"),
        ({"box": "5x20"}, "potential.box"),
        ({"modes": [0, 10]}, "potential.modes"),
        ({"modes": [10.5, 10]}, "potential.modes"),
        ({"seed": -1}, "potential.seed"),
        ({"seed": 1.5}, "potential.seed"),
        ({"origin": [0.0, "a"]}, "potential.origin"),
        ({"grid": [32, 256]}, "potential.grid"),  # sine box needs grid > modes
        ({"grid": [64, 256], "boundary": "periodic"}, "potential.grid"),  # needs 2M + 1
        ({"modes": [2048, 1024]}, "potential.modes"),  # too many amplitudes
    ],
)
def test_bad_values_name_the_field(changes, field):
    with pytest.raises(SceneError) as error:
        make(**changes)
    assert error.value.field == field
    assert str(error.value).startswith(field + ": ")


def test_grid_that_holds_the_cutoff_is_accepted():
    assert make(grid=[33, 129]).grid == (33, 129)
    assert make(grid=[65, 257], boundary="periodic").grid == (65, 257)


def test_unknown_and_missing_keys_from_mapping():
    with pytest.raises(SceneError, match=r"^potential\.amplitud: unknown key; allowed: kind"):
        PotentialParameters.from_mapping({**GOOD, "amplitud": 1.0})
    table = dict(GOOD)
    del table["modes"]
    with pytest.raises(SceneError, match=r"^potential\.modes: missing"):
        PotentialParameters.from_mapping(table)
    with pytest.raises(TypeError):
        PotentialParameters(**{**GOOD, "amplitud": 1.0})


def test_box_smaller_than_filament():
    params = make(origin=[0.0, -10.0])
    params.check_covers(0.0, 5.0, 0.0, 0.0)  # the full length, on the box's bulk line
    with pytest.raises(SceneError, match=r"^potential\.box: "):
        params.check_covers(0.0, 5.5, 0.0, 0.0)
    with pytest.raises(SceneError, match=r"^potential\.box: "):
        params.check_covers(0.0, 5.0, -11.0, 0.0)
    make().check_covers(0.0, 5.0, 0.0, 0.0)  # the paper's filament on the edge y = 0


def test_paper_exponential_potential_keeps_k_xi_at_another_correlation_length():
    """The paper's set: 43 × 72 = 3096 modes at ξ = 1.6 µm; at ξ = 0.8 µm the highest
    wavenumber of the box doubles (k_max ξ kept), at ξ = 3.2 µm the paper's modes stay."""
    from fenics_filament.potentials.parameters import paper_exponential_potential

    paper = paper_exponential_potential()
    assert paper["modes"] == [43, 72] and paper["correlation_length"] == 1.6
    for xi in (0.8, 3.2):
        table = paper_exponential_potential(correlation_length=xi)
        assert table["correlation_length"] == xi and table["box"] == paper["box"]
        k_max = [m / side for m, side in zip(table["modes"], table["box"], strict=True)]
        k_paper = [m / side for m, side in zip(paper["modes"], paper["box"], strict=True)]
        scale = max(1.0, 1.6 / xi)
        assert k_max == pytest.approx([scale * k for k in k_paper], rel=0.02)
        PotentialParameters.from_mapping(table)  # a valid [potential] table
    with pytest.raises(SceneError, match="correlation_length"):
        paper_exponential_potential(correlation_length=0.0)
