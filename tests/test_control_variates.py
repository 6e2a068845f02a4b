"""The control-variate estimator (analysis.control_variates) on synthetic ensembles."""

import numpy as np
import pytest
from conftest import assert_within

from fenics_filament.analysis.control_variates import control_variate_mean

#: Synthetic systems: control x ~ N(MU_X, 1); y = 2 + 0.8 x + N(0, 0.5²), so ρ = 0.85,
#: the exact ⟨y⟩ = 2 + 0.8 MU_X; the large-n variance reduction 1/(1 − (1 − n/M)ρ²).
MU_X, TRUE_MEAN, RHO = 3.0, 2.0 + 0.8 * 3.0, 0.8 / np.hypot(0.8, 0.5)
SEEDS, PAIRS, CONTROLS = 4000, 10, 40


def draw(rng, n):
    x = rng.normal(MU_X, 1.0, n)
    return 2.0 + 0.8 * x + rng.normal(0.0, 0.5, n), x


@pytest.mark.parametrize("known_mean", [True, False], ids=["exact_mean", "M_controls"])
def test_unbiased_and_its_stated_error_is_the_spread_over_seeds(known_mean):
    """Over 4000 seeds of n = 10 pairs (and M = 40 controls): the mean of θ equals the
    exact ⟨y⟩ and the mean of the plain ȳ, each within 4 SE of the seeds' mean; the mean
    of the stated SE² equals the variance of θ over the seeds within 4 combined SE (the
    variance's SE from the fourth moment of θ, the mean SE²'s from its spread); θ's
    spread is smaller than ȳ's by the predicted factor within 4 SE of that ratio."""
    rng = np.random.default_rng(20261218)
    est, stated, plain = [], [], []
    for _ in range(SEEDS):
        y, x = draw(rng, PAIRS)
        if known_mean:
            r = control_variate_mean(y, x, mean=MU_X)
        else:
            r = control_variate_mean(y, x, extra=rng.normal(MU_X, 1.0, CONTROLS - PAIRS))
        est.append(r["mean"])
        stated.append(r["stderr"] ** 2)
        plain.append(r["plain_mean"])
    est, stated, plain = map(np.array, (est, stated, plain))
    se_mean = est.std(ddof=1) / np.sqrt(SEEDS)
    assert_within((est.mean(), se_mean), TRUE_MEAN, what="control-variate mean")
    diff = est - plain  # paired: the same seeds
    assert_within((diff.mean(), diff.std(ddof=1) / np.sqrt(SEEDS)), 0.0, what="paired with plain")
    var = est.var(ddof=1)
    centred = (est - est.mean()) ** 2
    var_se = centred.std(ddof=1) / np.sqrt(SEEDS)
    stated_se = stated.std(ddof=1) / np.sqrt(SEEDS)
    assert_within((stated.mean(), np.hypot(var_se, stated_se)), var, what="stated SE^2")
    fraction = 0.0 if known_mean else PAIRS / CONTROLS
    predicted = 1.0 - (1.0 - fraction) * RHO**2  # large-n value of var(θ)/var(ȳ)
    ratio = var / plain.var(ddof=1)
    # The ratio's SE: relative √(2/SEEDS) from each variance; above the large-n value
    # the finite-n excess (β's error, O(1/n)) is allowed.
    ratio_se = ratio * np.sqrt(4.0 / SEEDS)
    upper = predicted * (1 + 2.0 / PAIRS) + 4 * ratio_se
    assert predicted - 4 * ratio_se < ratio < upper, (ratio, predicted)


def test_summary_reports_the_plain_estimate_and_the_correlation():
    """One ensemble of 200 pairs and 600 further controls: the plain estimate is ȳ with
    s_y/√n, ρ the sample correlation, the reduction plain SE² / SE² (> 1 here)."""
    rng = np.random.default_rng(7)
    y, x = draw(rng, 200)
    r = control_variate_mean(y, x, extra=rng.normal(MU_X, 1.0, 600))
    rho = np.corrcoef(x, y)[0, 1]
    assert r["correlation"] == pytest.approx(rho, rel=1e-12)
    assert r["plain_mean"] == pytest.approx(y.mean(), rel=1e-14)
    assert r["plain_stderr"] == pytest.approx(y.std(ddof=1) / np.sqrt(200), rel=1e-12)
    assert r["variance_reduction"] == pytest.approx((r["plain_stderr"] / r["stderr"]) ** 2)
    assert r["variance_reduction"] > 1.5
    assert r["pairs"] == 200 and r["controls"] == 800


def test_refuses_what_it_cannot_estimate():
    y, x = draw(np.random.default_rng(1), 5)
    with pytest.raises(ValueError, match="exactly one"):
        control_variate_mean(y, x)
    with pytest.raises(ValueError, match="exactly one"):
        control_variate_mean(y, x, mean=0.0, extra=[])
    with pytest.raises(ValueError, match="at least 3"):
        control_variate_mean(y[:2], x[:2], mean=0.0)
    with pytest.raises(ValueError, match="does not vary"):
        control_variate_mean(y, np.ones(5), mean=1.0)
