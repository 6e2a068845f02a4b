r"""Fits of measured curves (numpy only): the power laws of the paper's Fig. arclength.

The paper describes ΔL(τ) by two regimes, ``ΔL ∼ τ^a + const`` (weak and
strong tension, section III, Fig. fig:arclength). `power_law_fit`
fits ``log y = log A + a log x`` by weighted least squares with the
standard errors of ``y`` propagated to ``log y`` (σ_log = σ/y), and returns
the exponent with its standard error from the covariance of the fit scaled
by the reduced χ² when that exceeds 1 (so that an inadequate model widens
the error instead of hiding it).
"""

import numpy as np


def power_law_fit(x, y, stderr, offset: float = 0.0) -> dict:
    r"""Fit ``y − offset = A x^a`` on a log–log scale.

    Parameters
    ----------
    x, y, stderr: the abscissae (> 0), the measured values and their standard errors.
    offset: a constant subtracted from ``y`` first (the ``const`` of ``τ^a + const``).

    Returns ``{"exponent", "exponent_stderr", "amplitude", "amplitude_rel_stderr",
    "chi2_reduced", "points"}``; needs at least 3 points with ``y > offset``.
    """
    x, y, s = (np.asarray(v, dtype=float) for v in (x, y, stderr))
    y = y - offset
    keep = (x > 0) & (y > 0) & (s > 0)
    x, y, s = x[keep], y[keep], s[keep]
    if x.size < 3:
        raise ValueError(f"power_law_fit: needs >= 3 points with y > offset (got {x.size})")
    lx, ly, sl = np.log(x), np.log(y), s / y
    design = np.column_stack([np.ones_like(lx), lx]) / sl[:, None]
    coef, *_ = np.linalg.lstsq(design, ly / sl, rcond=None)
    covariance = np.linalg.inv(design.T @ design)
    residual = (ly - coef[0] - coef[1] * lx) / sl
    dof = x.size - 2
    chi2 = float(residual @ residual / dof) if dof > 0 else float("nan")
    scale = max(chi2, 1.0) if dof > 0 else 1.0
    return {
        "exponent": float(coef[1]),
        "exponent_stderr": float(np.sqrt(covariance[1, 1] * scale)),
        "amplitude": float(np.exp(coef[0])),
        "amplitude_rel_stderr": float(np.sqrt(covariance[0, 0] * scale)),
        "chi2_reduced": chi2,
        "points": int(x.size),
    }
