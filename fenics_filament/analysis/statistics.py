r"""Means of correlated time series with honest error bars (numpy only).

Block averaging (Flyvbjerg & Petersen, J. Chem. Phys. 91, 461 (1989)):
the series is halved repeatedly into blocks of `2^k` samples; the
naive standard error of the block means grows with `k` until the
blocks are longer than the correlation time and then plateaus at the true
standard error of the mean. We report the largest estimate among the
levels that still have at least ``min_blocks`` blocks (conservative; the
plateau value within its own scatter
`\sigma_k/\sqrt{2(n_k-1)}`). The ratio to the naive error gives the
integrated autocorrelation time `\tau_{int} = \tfrac12 (\sigma/\sigma_0)^2`
in samples.

**Plateau check.** If the correlation time is not short against the
longest blocks the estimate is still rising at the last level and
underestimates the error. `block_analysis` flags this: ``plateau`` is
False when the top level exceeds the one below it by more than their
combined scatter `\sqrt{s_{top}^2 + s_{prev}^2}`,
`s_k = \sigma_k/\sqrt{2(n_k-1)}`, or when the series is too short to
have two levels (< ``2 min_blocks`` samples). Measured on AR(1) series with
correlation time `\tau` samples (400 seeds each): for n = 2^14 samples
flagged in 1.5 % of the series for `\tau \le 20` (false alarms),
10 % at `\tau = n/256`, 37 % at `n/128`, 88 % at `n/64`,
100 % at `n/32`; for n = 3000 (longest blocks 64 samples) 2 % at
`\tau = 1`, 7 % at 4, 78 % at 20.
"""

import numpy as np


def block_analysis(x, min_blocks: int = 32) -> dict:
    """Block-averaging standard error of the mean of ``x`` and whether it has plateaued.

    Returns ``{"stderr": float, "plateau": bool, "levels": [(stderr_k, n_blocks_k), ...]}``
    (level 0 is the naive error of the raw series).
    """
    x = np.asarray(x, dtype=float)
    n = x.size
    if n < 2:
        return {"stderr": float("nan"), "plateau": False, "levels": []}
    blocks = x
    levels = [(float(np.std(x, ddof=1) / np.sqrt(n)), n)]
    while blocks.size // 2 >= min_blocks:
        m = blocks.size // 2
        blocks = 0.5 * (blocks[: 2 * m : 2] + blocks[1 : 2 * m : 2])
        levels.append((float(np.std(blocks, ddof=1) / np.sqrt(blocks.size)), blocks.size))
    plateau = False
    if len(levels) >= 2:
        (prev, n_prev), (top, n_top) = levels[-2], levels[-1]
        scatter = np.hypot(prev / np.sqrt(2 * (n_prev - 1)), top / np.sqrt(2 * (n_top - 1)))
        plateau = bool(top - prev <= scatter)
    return {"stderr": max(s for s, _ in levels), "plateau": plateau, "levels": levels}


def mean_and_error(x, min_blocks: int = 32) -> dict:
    """Mean, block standard error, naive error, τ_int (in samples) and plateau flag of a series."""
    x = np.asarray(x, dtype=float)
    naive = float(np.std(x, ddof=1) / np.sqrt(x.size)) if x.size > 1 else float("nan")
    blocks = block_analysis(x, min_blocks)
    error = blocks["stderr"]
    tau = 0.5 * (error / naive) ** 2 if naive > 0 else float("nan")
    return {
        "mean": float(np.mean(x)) if x.size else float("nan"),
        "stderr": error,
        "naive_stderr": naive,
        "tau_int_samples": float(tau),
        "samples": int(x.size),
        "plateau": blocks["plateau"],
    }


def ensemble_statistics(values_by_system) -> dict:
    """Mean, spread and standard error of per-filament values, grouped by system.

    Filaments of one system share a realisation of the potential, so they
    are not independent samples of the disorder: the standard error is that
    of the per-system means (``systems`` samples); ``std`` is the spread of
    all filaments.
    """
    values = np.asarray(values_by_system, dtype=float)  # (systems, filaments)
    n_systems = values.shape[0]
    system_means = values.mean(axis=1)
    nan = float("nan")
    return {
        "count": int(values.size),
        "systems": int(n_systems),
        "mean": float(values.mean()),
        "std": float(np.std(values, ddof=1)) if values.size > 1 else nan,
        "standard_error": float(np.std(system_means, ddof=1) / np.sqrt(n_systems))
        if n_systems > 1
        else nan,
    }


def filament_ensemble(filaments_by_system, shared_disorder: bool) -> dict:
    """The ensemble mean of per-filament means and its errors, thermal and ensemble.

    ``filaments_by_system``: for every system the list of its filaments'
    statistics (dicts with ``mean``, ``stderr`` and ``plateau``, as
    `mean_and_error` gives; without ``stderr`` the thermal error is NaN).
    ``shared_disorder``: the filaments of a system share a realisation of the
    potential, so the independent samples are the systems (the means over their
    filaments); otherwise every filament is one.

    Returns ``mean`` (over all filaments), ``stderr_thermal`` (the filaments'
    block errors combined: √Σ stderr² / count), ``stderr_ensemble`` (the spread
    of the independent samples' means, NaN with one), ``stderr`` (the ensemble
    error if there is more than one sample, else the thermal one), ``filaments``,
    ``ensemble_samples``, ``filaments_without_plateau`` and ``spread`` (what the
    ensemble error is the spread of, in words).
    """
    filaments = [f for system in filaments_by_system for f in system]
    means = np.array([f["mean"] for f in filaments])
    errors = np.array([f.get("stderr", np.nan) for f in filaments])
    thermal = np.sqrt(np.sum(errors**2)) / len(means)
    if shared_disorder:
        samples = np.array([np.mean([f["mean"] for f in system]) for system in filaments_by_system])
        spread = "spread of the per-system means (mean over a system's filaments, which share "
        spread += "its potential realisation): thermal + disorder"
    else:
        samples = means
        spread = "spread of the filament means (independent without a potential)"
    n = len(samples)
    ensemble = np.std(samples, ddof=1) / np.sqrt(n) if n > 1 else float("nan")
    return {
        "mean": float(np.mean(means)),
        "stderr": float(ensemble if n > 1 else thermal),
        "stderr_thermal": float(thermal),
        "stderr_ensemble": float(ensemble),
        "filaments": len(means),
        "ensemble_samples": n,
        "filaments_without_plateau": sum(not f.get("plateau", False) for f in filaments),
        "spread": spread,
    }


def jackknife(estimator, samples) -> tuple[float, float]:
    """(estimate, standard error) of ``estimator`` of the mean of ``samples`` (rows).

    The estimate is ``estimator`` of the mean row; the error is the delete-one
    jackknife over the rows (e.g. the systems of a run, which are independent
    realisations): √((k−1)/k Σ (θ_(i) − θ̄)²). NaN error with fewer than two rows;
    a NaN in any row makes the estimate and the error NaN.
    """
    rows = np.asarray(samples, dtype=float)
    estimate = float(estimator(rows.mean(axis=0)))
    k = rows.shape[0]
    if k < 2:
        return estimate, float("nan")
    total = rows.sum(axis=0)
    leave_out = np.array([estimator((total - rows[i]) / (k - 1)) for i in range(k)])
    spread = np.sum((leave_out - leave_out.mean()) ** 2)
    return estimate, float(np.sqrt((k - 1) / k * spread))
