"""Helpers shared by the tests (import them: ``from conftest import strip_timings``)."""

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
