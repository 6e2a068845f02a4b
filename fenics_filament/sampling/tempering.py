r"""Replica exchange (parallel tempering) in the potential amplitude.

Replica k samples `\pi_k \propto e^{-U_{mech}/k_BT - s_k U_V/k_BT}` (times the
roller's 1/R), `0 = s_0 < \dots < s_{K-1} = 1`: the potential's amplitude
V0 scaled by `s_k` (the field's shape is kept). After every replica's own
pCNL proposal, neighbours (k, k+1) swap states with probability
`\min\{1, e^{(s_k - s_{k+1})(t_k - t_{k+1})}\}`, `t = U_V/k_BT` of each
state: the exact Metropolis ratio of the product law, whose k = K−1 marginal is
the physical one. Even pairs on even sweeps, odd pairs on odd sweeps. Estimates
come from the physical replica only.
"""

from __future__ import annotations

import math

import numpy as np


def amplitude_ladder(replicas: int, power: float = 1.0) -> np.ndarray:
    """Scales s_k = (k/(K − 1))^power of V0, k = 0 … K − 1 (``[1.0]`` for one replica).

    A run uses power 1; ``benchmarks/bench_sampler.py --ladder-power 2`` packs the
    rungs near s = 0, where the swaps are rarest (docs/sampling.md).
    """
    if replicas == 1:
        return np.ones(1)
    return np.linspace(0.0, 1.0, replicas) ** power


class ReplicaExchange:
    """Replicas (`PCNLChain`, ascending scale) and swaps.

    ``rng``: the swap decisions' own Generator (one uniform per attempted swap).
    ``physical``: the last replica (scale 1).
    """

    def __init__(self, chains, rng):
        self.chains, self.rng = list(chains), rng
        self.sweeps = 0
        pairs = max(len(self.chains) - 1, 0)
        self.swap_attempts = np.zeros(pairs, dtype=np.int64)
        self.swap_accepts = np.zeros(pairs, dtype=np.int64)

    @property
    def physical(self):
        return self.chains[-1]

    def sweep(self, adapt_count: int | None = None) -> bool:
        """One proposal per replica, then the swaps; True if the physical replica's proposal
        was accepted. ``adapt_count``: burn-in index (adapts each replica's step)."""
        accepted = False
        for chain in self.chains:
            accepted = chain.propose()
            if adapt_count is not None:
                chain.adapt(accepted, adapt_count)
        for k in range(self.sweeps % 2, len(self.chains) - 1, 2):
            self._swap(k)
        self.sweeps += 1
        return accepted

    def _swap(self, k: int) -> None:
        a, b = self.chains[k], self.chains[k + 1]
        uniform = self.rng.random()
        log_alpha = (a.scale - b.scale) * (a.evaluation.tempered - b.evaluation.tempered)
        self.swap_attempts[k] += 1
        if uniform == 0.0 or math.log(uniform) < log_alpha:
            xa, ea, xb, eb = a.x, a.evaluation, b.x, b.evaluation
            a.set_state(xb, eb)
            b.set_state(xa, ea)
            self.swap_accepts[k] += 1

    @property
    def swap_acceptance(self) -> list[float]:
        """Accepted fraction of the swaps of each neighbour pair (k, k + 1)."""
        return [
            float(a / n) if n else float("nan")
            for a, n in zip(self.swap_accepts, self.swap_attempts, strict=True)
        ]
