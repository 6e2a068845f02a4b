"""The two memory caps of the automatic Hermite table (potentials/patches.py).

A table that meets its 1e-6 ∇V target may take up to ``MAX_TARGET_TABLE_BYTES``
(the box of 50 filaments 10 µm apart in the paper's exponential field: a Brownian
run takes the table, not the exact series); a field that cannot meet it within that
cap keeps the finest grid below ``MAX_TABLE_BYTES`` (the paper's force-controlled
set: the grid it had before the second cap). Grid choice only: no table is built.
"""

import dolfinx_solver  # noqa: F401

from fenics_filament.potentials import patches
from fenics_filament.potentials.parameters import PotentialParameters
from fenics_filament.potentials.sampling import brownian_evaluation, sample_field

EXPONENTIAL = dict(kind="exponential", amplitude=0.175, correlation_length=1.6, modes=[43, 72])


def test_a_many_filament_box_takes_a_table_that_meets_the_target():
    fifty = PotentialParameters(seed=7, box=[24.0, 500.0], origin=[-2.0, -5.0], **EXPONENTIAL)
    field = sample_field(fifty, 0)
    size = patches.table_bytes(field)
    assert patches.MAX_TABLE_BYTES < size <= patches.MAX_TARGET_TABLE_BYTES
    assert patches.table_meets_target(field)
    assert brownian_evaluation(fifty).evaluation == "hermite_table"


def test_a_field_short_of_the_target_keeps_the_grid_below_the_first_cap():
    force = PotentialParameters(
        kind="force_controlled", amplitude=1 / 256**2, correlation_length=1.0,
        box=[5.0, 20.0], modes=[32, 128], seed=1,
    )  # fmt: skip
    field = sample_field(force, 0)
    cells, capped = patches._cells(field, patches.TARGET_GRADIENT_ERROR)
    assert capped and not patches.table_meets_target(field)
    size = patches.table_bytes(field)  # the finest grid below the first cap: one 5 %
    assert patches.MAX_TABLE_BYTES / 1.05**2 < size <= patches.MAX_TABLE_BYTES  # step short
