"""Helpers shared by the tests (import them: ``from conftest import strip_timings``)."""

import copy

import numpy as np

#: Keys that differ between otherwise identical runs (timings, rank counts).
RUN_DEPENDENT = {"ranks", "rank"}


def strip_timings(d):
    """``d`` (a summary or a part of one) without wall times and rank counts, recursively."""
    if isinstance(d, dict):
        return {
            k: strip_timings(v)
            for k, v in d.items()
            if "wall_time" not in k and k not in RUN_DEPENDENT
        }
    if isinstance(d, list):
        return [strip_timings(v) for v in d]
    return d


def merged(base: dict, overrides: dict) -> dict:
    """``base`` with ``overrides`` merged in, nested mappings key by key (a copy)."""
    out = copy.deepcopy(base)
    for key, value in overrides.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = merged(out[key], value)
        else:
            out[key] = copy.deepcopy(value)
    return out


def pinned_roller_mapping(tension: float = 1.0, **overrides) -> dict:
    """The scene mapping of one pinned–roller filament under the end tension τ = ``tension``
    [pN] (4 µm, 20 elements, Δt = 0.01 s, 10 steps), with ``overrides`` by section merged
    in key by key (``filament={"elements": 100}`` keeps the length)."""
    base = {
        "filament": {"length": 4.0, "elements": 20},
        "supports": {
            "left": {"type": "pinned"},
            "right": {"type": "roller", "force": [tension, 0.0]},
        },
        "time": {"dt": 0.01, "steps": 10},
    }
    return merged(base, overrides)


def pinned_roller_scene(tension: float = 1.0, **overrides):
    """`pinned_roller_mapping` as a validated scene (`scene_from_mapping`)."""
    from fenics_filament.scene import scene_from_mapping

    return scene_from_mapping(pinned_roller_mapping(tension, **overrides))


#: A small Brownian ensemble (3 systems of 2 filaments of 12 elements), for run-layer tests;
#: ``.format(steps=N)``.
BROWNIAN_SCENE = """
[filament]
length = 2.0
elements = 12
count = 2
[supports]
left = {{ type = "pinned" }}
right = {{ type = "roller", force = [1.0, 0.0] }}
[time]
dt = 0.002
steps = {steps}
burn_in = 10
[ensemble]
systems = 3
seed = 7
[output]
xdmf = false
"""


#: The paper's exponential potential (V0 = 0.175 pN, ξ = 1.6 µm) on a coarse 16 × 16-mode,
#: 30 × 60 µm box with a coarse table grid (1.2 MB): the backend, noise and lifetime tests.
COARSE_EXPONENTIAL = {
    "kind": "exponential",
    "amplitude": 0.175,
    "correlation_length": 1.6,
    "box": [30.0, 60.0],
    "modes": [16, 16],
    "seed": 5,
    "origin": [-5.0, -5.0],
    "grid": [40, 80],
}

#: Supports of the backend tests: the paper's and a cantilever, both under an end load.
SUPPORT_PAIRS = {
    "pinned-roller": {"left": {"type": "pinned"}, "right": {"type": "roller", "force": [1.0, 0.0]}},
    "clamped-free": {"left": {"type": "clamped"}, "right": {"type": "free", "force": [1.0, 0.0]}},
}

#: A small exponential potential for the run-layer tests, as a TOML section to append
#: to `BROWNIAN_SCENE`.
SMALL_POTENTIAL_TOML = """
[potential]
kind = "exponential"
amplitude = 0.175
correlation_length = 0.5
box = [2.0, 2.0]
modes = [8, 8]
seed = 5
"""


# -- the statistical assertion every statistical test makes ---------------------------

#: Standard errors a statistical test allows between an estimate and its exact value: a
#: false alarm of 6·10⁻⁵ per assertion when the error bar is honest.
Z = 4.0


def _mean_and_stderr(estimate):
    if isinstance(estimate, dict):
        return float(estimate["mean"]), float(estimate["stderr"]), estimate.get("plateau")
    mean, stderr = estimate
    return float(mean), float(stderr), None


def assert_within(estimate, reference, z=Z, budget=0.0, require_plateau=True, what=""):
    """Assert |mean − reference| < z·stderr + budget: the test's statistical statement.

    ``estimate``: a mapping with ``mean`` and ``stderr`` (and the block-averaging
    ``plateau`` flag, `analysis.statistics.mean_and_error`), or a (mean, stderr) pair.
    ``budget``: a declared bias allowance (the scheme's known bias at this mesh and
    step), which is the test's power and is stated in its docstring. With
    ``require_plateau`` an error bar whose block average has not levelled off is
    refused: it underestimates the error, so "z SE" would not be z true SE (a test
    that must use such a series passes a model error bar instead and says so).
    """
    mean, stderr, plateau = _mean_and_stderr(estimate)
    assert np.isfinite(mean) and np.isfinite(stderr) and stderr > 0, (what, estimate)
    if require_plateau and plateau is not None:
        assert plateau, f"{what}: the error bar has no plateau (an underestimate): {estimate}"
    allowed = z * stderr + budget
    assert abs(mean - reference) < allowed, (
        f"{what}: {mean:.6g} is {abs(mean - reference) / stderr:.2f} SE from {reference:.6g} "
        f"(allowed {z} SE + {budget:.3g}): {estimate}"
    )


def assert_apart(estimate, reference, z, require_plateau=True, what=""):
    """Assert |mean − reference| > z·stderr: an effect (a bias, a disorder part) is resolved.

    An error bar without a plateau is refused here too: too small an error would make an
    effect look resolved when it is not.
    """
    mean, stderr, plateau = _mean_and_stderr(estimate)
    assert np.isfinite(mean) and np.isfinite(stderr) and stderr >= 0, (what, estimate)
    if require_plateau and plateau is not None:
        assert plateau, f"{what}: the error bar has no plateau (an underestimate): {estimate}"
    assert abs(mean - reference) > z * stderr, (
        f"{what}: {mean:.6g} is only {abs(mean - reference) / stderr:.2f} SE from "
        f"{reference:.6g} (required > {z}): {estimate}"
    )


def ar1_mean_square_stderr(variance, step_factor, samples):
    """Standard error of the mean of u² over ``samples`` steps of a linear mode, under the null.

    A linear mode advances as u_{k+1} = r u_k + noise with the scheme's one-step factor
    ``step_factor`` r (implicit Euler and ``implicit_euler_gibbs``: 1/(1 + λΔt); the split
    midpoint: (1 − λΔt/2)/(1 + λΔt/2)); for Gaussian u of variance σ² the lag-k
    correlation of u² is r^{2k}, so Var(mean u²) = 2σ⁴ (1 + r²) / ((1 − r²) N). Used
    where a series is too short against the mode's correlation time for block averaging
    to reach its plateau (mode 1 of a 20 µm filament at Δt = 0.01 s: λΔt ≈ 0.02,
    τ_int ≈ 25 steps).
    """
    r2 = step_factor**2
    return float(np.sqrt(2.0 * variance**2 * (1 + r2) / ((1 - r2) * samples)))
