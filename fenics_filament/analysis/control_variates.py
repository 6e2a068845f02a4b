r"""Control variates: an ensemble mean, less the part of its spread a cheap twin predicts.

numpy only. The samples are the systems of a run (independent realisations of
the potential): ``y[k]`` the quantity of interest of system k (its Brownian
⟨ΔL⟩), ``x[k]`` a control of the same system whose ensemble mean is known
better than ``y``'s (its athermal twin's ΔL, or its exact linear-response ΔL).
With the regression slope of y on x over the n pairs,

    β = S_xy / S_xx,   S_xy = Σ (x_k − x̄)(y_k − ȳ),   S_xx = Σ (x_k − x̄)²,

the control-variate estimate of ⟨y⟩ is

    θ = ȳ − β (x̄_n − μ̂),

with μ̂ the control's ensemble mean: exact (``mean`` given: the linear-response
sum of the sampled ensemble) or the mean x̄_M of M ≥ n controls (``extra``: the
M − n controls of systems that have no y, the n twins included, all drawn from
the same ensemble). β is the slope that minimises the variance in both cases
(for given n, M), so nothing is chosen after seeing the answer.

**Error, β's own included** (the regression formula): with the residual
variance s² = Σ (y_k − ȳ − β(x_k − x̄))² / (n − 2) and the controls' variance
s_x² over all M (n − 1 dof each way),

    SE² = s² (1/n + (x̄_n − μ̂)² / S_xx) + β² s_x² / M      (M = ∞: exact mean),

the variance of the intercept of a fitted line read at μ̂ (exact when y is
linear in x with Gaussian residuals, given the x's), plus the variance the
estimated μ̂ carries. For large n it tends to (σ_y²/n)(1 − (1 − n/M) ρ²), ρ the
correlation of y and x: the **variance-reduction factor** reported is
SE_plain² / SE², with SE_plain = s_y/√n the plain estimate's error (which is
always reported beside it). θ is unbiased when E[y | x] is linear in x (β̂ is
then independent of x̄_n − μ̂ given the x's); otherwise its bias is O(1/n).
"""

import numpy as np


def control_variate_mean(y, x, mean: float | None = None, extra=None) -> dict:
    r"""θ = ȳ − β(x̄_n − μ̂) and its error (module docstring), beside the plain ȳ.

    ``y``, ``x``: the n paired samples (n ≥ 3: the residual variance has n − 2
    dof). Exactly one of ``mean`` (the control's exact ensemble mean) and
    ``extra`` (the controls of the M − n further systems, possibly none) is
    given. Returns ``mean`` (θ), ``stderr``, ``plain_mean``, ``plain_stderr``,
    ``beta``, ``correlation`` (ρ of y and x over the pairs),
    ``variance_reduction`` (plain_stderr² / stderr²), ``control_mean`` (μ̂),
    ``control_mean_stderr`` (0 for an exact mean), ``pairs`` (n) and
    ``controls`` (M; None for an exact mean).
    """
    y, x = np.asarray(y, dtype=float), np.asarray(x, dtype=float)
    if y.ndim != 1 or y.shape != x.shape:
        raise ValueError(f"y and x must be 1-d of one length (got {y.shape}, {x.shape})")
    if (mean is None) == (extra is None):
        raise ValueError("give exactly one of mean (exact) and extra (further controls)")
    n = y.size
    if n < 3:
        raise ValueError(f"a control variate needs at least 3 pairs (got {n})")
    dx, dy = x - x.mean(), y - y.mean()
    sxx, sxy = float(dx @ dx), float(dx @ dy)
    if sxx <= 0:
        raise ValueError("the control does not vary over the pairs: no slope")
    beta = sxy / sxx
    residual = dy - beta * dx
    s2 = float(residual @ residual) / (n - 2)
    if mean is None:
        controls = np.concatenate([x, np.asarray(extra, dtype=float).ravel()])
        m = controls.size
        control_mean = float(controls.mean())
        control_var = float(np.var(controls, ddof=1)) / m
    else:
        m, control_mean, control_var = None, float(mean), 0.0
    shift = x.mean() - control_mean
    variance = s2 * (1.0 / n + shift**2 / sxx) + beta**2 * control_var
    plain_se = float(np.std(y, ddof=1) / np.sqrt(n))
    syy = float(dy @ dy)
    return {
        "mean": float(y.mean() - beta * shift),
        "stderr": float(np.sqrt(variance)),
        "plain_mean": float(y.mean()),
        "plain_stderr": plain_se,
        "beta": float(beta),
        "correlation": float(sxy / np.sqrt(sxx * syy)) if syy > 0 else float("nan"),
        "variance_reduction": float(plain_se**2 / variance) if variance > 0 else float("inf"),
        "control_mean": control_mean,
        "control_mean_stderr": float(np.sqrt(control_var)),
        "pairs": int(n),
        "controls": m,
    }
