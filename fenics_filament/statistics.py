r"""Means of correlated time series with honest error bars (numpy only).

Block averaging (Flyvbjerg & Petersen, J. Chem. Phys. 91, 461 (1989)):
the series is halved repeatedly into blocks of :math:`2^k` samples; the
naive standard error of the block means grows with :math:`k` until the
blocks are longer than the correlation time and then plateaus at the true
standard error of the mean. We report the largest estimate among the
levels that still have at least ``min_blocks`` blocks (conservative; the
plateau value within its own scatter
:math:`\sigma_k/\sqrt{2(n_k-1)}`). The ratio to the naive error gives the
integrated autocorrelation time :math:`\tau_{int} = \tfrac12 (\sigma/\sigma_0)^2`
in samples.
"""

import numpy as np


def block_standard_error(x, min_blocks: int = 32) -> float:
    """Standard error of the mean of the (correlated) series ``x`` by block averaging."""
    x = np.asarray(x, dtype=float)
    n = x.size
    if n < 2:
        return float("nan")
    best = np.std(x, ddof=1) / np.sqrt(n)
    blocks = x
    while blocks.size // 2 >= min_blocks:
        m = blocks.size // 2
        blocks = 0.5 * (blocks[: 2 * m : 2] + blocks[1 : 2 * m : 2])
        best = max(best, np.std(blocks, ddof=1) / np.sqrt(blocks.size))
    return float(best)


def mean_and_error(x, min_blocks: int = 32) -> dict:
    """Mean, block standard error, naive error and τ_int (in samples) of a time series."""
    x = np.asarray(x, dtype=float)
    naive = float(np.std(x, ddof=1) / np.sqrt(x.size)) if x.size > 1 else float("nan")
    error = block_standard_error(x, min_blocks)
    tau = 0.5 * (error / naive) ** 2 if naive > 0 else float("nan")
    return {
        "mean": float(np.mean(x)) if x.size else float("nan"),
        "stderr": error,
        "naive_stderr": naive,
        "tau_int_samples": float(tau),
        "samples": int(x.size),
    }
