"""Dimensional consistency: lengths x lam, energies x mu scale each result by its dimension."""

import numpy as np
import pytest

import fenics_filament.theory as th

# dimension (length power, energy power) of each argument
ARG_DIM = {
    "L0": (1, 0),
    "xi": (1, 0),
    "x1": (1, 0),
    "x2": (1, 0),
    "kappa": (1, 1),
    "tau": (-1, 1),
    "V0": (-1, 1),
    "kT": (0, 1),
    "g": (-2, 1),
}
BASE = dict(L0=5.0, xi=0.9, kappa=0.05, tau=0.03, V0=0.02, kT=4e-3, g=0.1, x1=1.1, x2=3.2)
LENGTH, ENERGY, FREE = (1, 0), (0, 1), (0, 0)

CASES = [
    (th.excess_length_strong_tension, ["L0", "kappa", "tau", "V0", "xi"], LENGTH),
    (th.excess_length_large_tension, ["L0", "tau", "V0", "xi"], LENGTH),
    (th.excess_length_large_bending, ["L0", "kappa", "V0", "xi"], LENGTH),
    (th.excess_length_large_xi, ["L0", "tau", "V0", "xi"], LENGTH),
    (th.hanging_rope_excess_length, ["L0", "tau", "g"], LENGTH),
    (th.excess_length_flexible, ["L0", "tau", "V0", "xi", "kT"], LENGTH),
    (th.excess_length_flexible_long, ["L0", "tau", "V0", "xi", "kT"], LENGTH),
    (th.flexible_free_energy, ["L0", "tau", "V0", "xi", "kT"], ENERGY),
    (th.excess_length_semiflexible, ["L0", "kappa", "tau", "V0", "xi", "kT"], LENGTH),
    (th.excess_length_semiflexible_long, ["L0", "kappa", "tau", "V0", "xi", "kT"], LENGTH),
    (th.semiflexible_free_energy_shift, ["L0", "kappa", "tau", "V0", "xi"], ENERGY),
    (th.mho_free_energy_shift, ["L0", "kappa", "tau", "V0", "xi", "kT"], ENERGY),
    (th.excess_length_mho, ["L0", "kappa", "tau", "V0", "xi", "kT"], LENGTH),
    (th.valley_free_energy_force_controlled, ["L0", "kappa", "tau", "V0", "xi"], ENERGY),
    (th.valley_free_energy_force_controlled_long, ["L0", "kappa", "tau", "V0", "xi"], ENERGY),
    (th.excess_length_valley_force_controlled, ["L0", "kappa", "tau", "V0", "xi", "kT"], LENGTH),
    (
        th.excess_length_valley_force_controlled_long,
        ["L0", "kappa", "tau", "V0", "xi", "kT"],
        LENGTH,
    ),
    (th.thermal_excess_length, ["L0", "kappa", "tau", "kT"], LENGTH),
    (th.nonthermal_persistence_length, ["kappa", "tau", "V0", "xi"], LENGTH),
    (th.phi_parameter, ["kappa", "tau", "V0", "xi"], FREE),
    (th.pinning_strength, ["V0", "xi", "tau", "kT"], FREE),
    (th.prestress, ["L0", "kappa", "tau", "V0", "xi"], (-3, 1)),
    (th.tangent_correlation_large_tension, ["x1", "x2", "L0", "tau", "V0", "xi"], FREE),
]
MODE_CASES = [  # functions of (n, ...): n is dimensionless
    (th.force_mode_variance, ["L0", "V0", "xi"], (-4, 2)),
    (th.excess_bending_energy_mode, ["L0", "kappa", "tau", "V0", "xi"], ENERGY),
    (th.bending_energy_mode, ["L0", "kappa", "tau", "V0", "xi", "kT"], ENERGY),
    (th.excess_tension_energy_mode, ["L0", "kappa", "tau", "V0", "xi"], ENERGY),
    (th.potential_energy_mode, ["L0", "kappa", "tau", "V0", "xi"], ENERGY),
    (th.potential_energy_mode_as_printed, ["L0", "kappa", "tau", "V0", "xi"], ENERGY),
    (th.mode_variance_strong_tension, ["L0", "kappa", "tau", "V0", "xi", "kT"], (2, 0)),
    (th.thermal_mode_variance, ["L0", "kappa", "tau", "kT"], (2, 0)),
    (th.bending_energy_weak_tension, ["L0", "kappa", "tau", "V0", "xi", "kT"], ENERGY),
    (th.valley_path_variance, ["L0", "xi"], (2, 0)),
]


def scaled(names, lam, mu):
    return [BASE[k] * lam ** ARG_DIM[k][0] * mu ** ARG_DIM[k][1] for k in names]


@pytest.mark.parametrize("lam,mu", [(3.0, 1.0), (1.0, 7.0), (0.4, 2.5)])
@pytest.mark.parametrize("func,names,dim", CASES, ids=[c[0].__name__ for c in CASES])
def test_scaling(func, names, dim, lam, mu):
    a = np.asarray(func(*scaled(names, 1.0, 1.0)))
    b = np.asarray(func(*scaled(names, lam, mu)))
    assert np.allclose(b, a * lam ** dim[0] * mu ** dim[1], rtol=1e-8)


@pytest.mark.parametrize("lam,mu", [(3.0, 1.0), (1.0, 7.0), (0.4, 2.5)])
@pytest.mark.parametrize("func,names,dim", MODE_CASES, ids=[c[0].__name__ for c in MODE_CASES])
def test_mode_scaling(func, names, dim, lam, mu):
    n = np.arange(1, 12)
    a = func(n, *scaled(names, 1.0, 1.0))
    b = func(n, *scaled(names, lam, mu))
    assert np.allclose(b, a * lam ** dim[0] * mu ** dim[1], rtol=1e-10)


def test_scaling_test_can_fail():
    """A wrong dimension is detected (guards against a vacuous test)."""
    a = th.excess_length_strong_tension(*scaled(["L0", "kappa", "tau", "V0", "xi"], 1, 1))
    b = th.excess_length_strong_tension(*scaled(["L0", "kappa", "tau", "V0", "xi"], 3, 1))
    assert not np.isclose(b, a * 9)
