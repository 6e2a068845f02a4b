"""Replica exchange and R̂ on a two-mode toy whose law is known (numpy only).

The toy: x ∈ ℝ, reference N(0, 1), −ln π_s(x) = ½x² + s (V(x) − ½x²) with the tilted
double well V(x) = H ((x/a)² − 1)² + c x (H = 10 k_BT barrier, a = 2, c = 0.5): at
s = 1 the law is e^{−V}, whose left-well weight ∫_{x<0} e^{−V} / ∫ e^{−V} = 0.876 is
known by quadrature. The code path is the one the equilibrium run uses
(`PCNLChain` replicas on the ladder of `amplitude_ladder`, swapped by
`ReplicaExchange`, read by `chain_statistics`).
"""

import numpy as np
import pytest
from conftest import assert_apart, assert_within
from scipy import integrate, sparse

from fenics_filament.sampling import (
    GaussianReference,
    PCNLChain,
    ReplicaExchange,
    amplitude_ladder,
    chain_statistics,
    gelman_rubin,
)
from fenics_filament.sampling.chain import Evaluation

H, A, C = 10.0, 2.0, 0.5


def well(x):
    return H * ((x / A) ** 2 - 1) ** 2 + C * x


def well_slope(x):
    return 4 * H * ((x / A) ** 2 - 1) * x / A**2 + C


class DoubleWell:
    """−ln π = ½x² (base) + s (V − ½x²) (tempered)."""

    def evaluate(self, x):
        x = np.asarray(x, dtype=float)
        tempered = float(well(x[0]) - 0.5 * x[0] ** 2)
        return Evaluation(0.5 * float(x @ x), tempered, x.copy(), well_slope(x) - x, x)


def left_weight() -> float:
    total = integrate.quad(lambda x: np.exp(-well(x)), -10, 10, points=[-A, 0, A])[0]
    return integrate.quad(lambda x: np.exp(-well(x)), -10, 0, points=[-A])[0] / total


def sample_left(replicas, start, seed, sweeps=8000, burn_in=1000):
    """Indicator x < 0 of the physical replica after burn-in (δ adapted in burn-in)."""
    reference = GaussianReference(sparse.csr_matrix(np.eye(1)), np.zeros(1))
    seeds = np.random.SeedSequence(seed).spawn(replicas + 1)
    chains = [
        PCNLChain(reference, DoubleWell(), np.array([start]), np.random.default_rng(s), scale=k)
        for s, k in zip(seeds[:-1], amplitude_ladder(replicas), strict=True)
    ]
    exchange = ReplicaExchange(chains, np.random.default_rng(seeds[-1]))
    out = []
    for n in range(burn_in + sweeps):
        exchange.sweep(n if n < burn_in else None)
        if n >= burn_in:
            out.append(float(exchange.physical.x[0] < 0))
    return np.array(out), exchange


def test_replica_exchange_recovers_both_wells_where_one_chain_does_not():
    """Four replicas: the left-well weight within 4 of its block-averaged SE (and the SE
    below 0.03); one chain from the right well stays > 4 of its own SE away. Two chains
    from the two wells: R̂ flags the single chains (> 1.05) and passes the tempered ones."""
    exact = left_weight()
    assert 0.8 < exact < 0.95  # the tilt makes the wells unequal
    tempered = [sample_left(4, start, seed)[0] for start, seed in ((A, 1), (-A, 2))]
    single = [sample_left(1, start, seed)[0] for start, seed in ((A, 3), (-A, 4))]
    pt = chain_statistics(tempered[:1])
    one = chain_statistics(single[:1])
    assert_within(pt, exact, what="tempered left-well weight")
    assert pt["stderr"] < 0.03, pt
    # A chain caught in one well has no honest error bar (no plateau): only its distance counts.
    assert_apart(one, exact, 4, require_plateau=False, what="one chain's left-well weight")
    assert chain_statistics(tempered)["rhat"] < 1.05
    assert chain_statistics(single)["rhat"] > 1.05


def test_swap_acceptance_is_reported_per_neighbour_pair():
    _, exchange = sample_left(4, A, 5, sweeps=500, burn_in=100)
    rates = exchange.swap_acceptance
    assert len(rates) == 3 and all(0 < r <= 1 for r in rates)
    assert exchange.swap_attempts.sum() == pytest.approx(600 * 1.5, abs=1)  # 2, 1, 2, 1 …


def test_gelman_rubin_separates_shifted_chains_from_equal_ones():
    """iid N(0, 1) chains of 4000: R̂ − 1 is O(1/n) (< 0.01); one shifted by σ: R̂ = √(1 + 1/3)
    (four halves, two of them shifted) ≈ 1.15 > 1.05."""
    rng = np.random.default_rng(0)
    same = rng.standard_normal((2, 4000))
    assert abs(gelman_rubin(same) - 1) < 0.01
    shifted = same + np.array([[0.0], [1.0]])
    assert gelman_rubin(shifted) > 1.05
