r"""Mixing diagnostics of Markov chains: split R̂ and the block-averaged error (numpy only).

R̂ (Gelman & Rubin 1992, on split chains as in Vehtari, Gelman, Simpson, Carpenter
& Bürkner 2021): every chain is halved, and with W the mean of the halves'
variances and B/n the variance of their means,
`\hat R = \sqrt{((n-1)/n\,W + B/n)/W}`; 1 when the halves agree, above 1.05
a warning (two starts, or the two halves of one chain, that have not forgotten
where they began). The error of a mean is the block-averaging error of
`fenics_filament.analysis.statistics` per chain, whose plateau flag says
whether the chain is long against its correlation time; τ_int is in proposals.
"""

from __future__ import annotations

import numpy as np

from fenics_filament.analysis.statistics import mean_and_error

#: The console warns above this R̂.
RHAT_WARNING = 1.05


def gelman_rubin(chains) -> float:
    """Split R̂ of equally long chains (rows of ``chains``).

    NaN below 4 samples per chain or when every half is one constant; infinite when
    the halves are constant but differ (chains stuck in different states).
    """
    chains = np.atleast_2d(np.asarray(chains, dtype=float))
    n = chains.shape[1] // 2
    if n < 2:
        return float("nan")
    halves = np.concatenate([chains[:, :n], chains[:, n : 2 * n]])
    within = float(np.mean(np.var(halves, axis=1, ddof=1)))
    between = float(np.var(np.mean(halves, axis=1), ddof=1))  # B / n
    if within <= 0:  # constant halves
        return float("inf") if between > 0 else float("nan")
    return float(np.sqrt(((n - 1) / n * within + between) / within))


def chain_statistics(chains) -> dict:
    """Mean and error of an observable from one or more chains (rows, equal length).

    ``mean``: over all samples; ``stderr``: the chains' block errors combined,
    √(Σ se²)/m; ``tau_int``: the largest chain's τ_int (proposals); ``plateau``:
    every chain's block error plateaued; ``rhat``: `gelman_rubin`.
    """
    chains = np.atleast_2d(np.asarray(chains, dtype=float))
    each = [mean_and_error(c) for c in chains]
    m = len(each)
    return {
        "mean": float(np.mean(chains)),
        "stderr": float(np.sqrt(sum(e["stderr"] ** 2 for e in each)) / m),
        "tau_int": float(max(e["tau_int_samples"] for e in each)),
        "samples": int(chains.size),
        "plateau": all(e["plateau"] for e in each),
        "rhat": gelman_rubin(chains),
        "chain_means": [e["mean"] for e in each],
    }
