"""Was seed 1's +18 % in research/mode_bias.py a loop made by one far Newton root? (docs/notes/)

    OPENBLAS_NUM_THREADS=1 .venv/bin/python research/turned_root.py --seed 1 --steps 12400
    OPENBLAS_NUM_THREADS=1 .venv/bin/python research/turned_root.py --seed 1 --steps 12400 \\
        --without-check

The main job's filament of ``research/mode_bias.py`` (400 elements, Δt = 0.01 s,
τ = 1 pN, no potential), one filament from the static state, ``ensemble.seed`` =
``--seed``. After every step: the largest change of a nodal rotation over the step
(the section turn), the largest |θ| of the state and ΔL = −u_x(L0); and the steps
whose first solve was rejected or failed (``refined_steps``). Printed: where |θ|
first exceeds π (a part of the filament turned by 2π: a loop), how long it stays,
⟨ΔL⟩ with and without those steps, the largest turn of the other steps.

``--without-check``: ``physics.overdamped.MAX_SECTION_TURN`` = ∞, the stepper as it
was before the check (a converged root is accepted whatever it turns).
``--save-before K``: write the state before step K to ``--state`` (.npy; the data
file of tests/test_dynamics_turned_root.py is ``--seed 1 --save-before 12385``).
About 1.2 ms of CPU per step (12 400 steps: 14–16 s).
"""

import argparse
import time

import dolfinx_solver  # noqa: F401  (MPI before dolfinx)

import numpy as np
from mode_bias import scene_for

from fenics_filament.ensemble.tasks import brownian_stepper
from fenics_filament.physics import overdamped


def trace(seed: int, steps: int, save_before: int | None = None, state_path: str = ""):
    """Per step: (section turn, max |θ|, ΔL, refined) arrays of one run of ``seed``."""
    stepper = brownian_stepper(scene_for(400, 0.01, steps), seed=seed)
    system = stepper.system
    w = system.w.x.array
    right = int(np.argmax(system.node_coordinates[:, 0]))
    turn, largest, excess, refined = (np.zeros(steps) for _ in range(4))
    for k in range(steps):
        if k == save_before:
            np.save(state_path, w.copy())
        before, start = stepper.statistics.refined_steps, w[stepper.th].copy()
        stepper.step(k)
        turn[k] = np.max(np.abs(w[stepper.th] - start))
        largest[k] = np.max(np.abs(w[stepper.th]))
        excess[k] = -w[stepper.ux][right]
        refined[k] = stepper.statistics.refined_steps - before
    return turn, largest, excess, refined, stepper.statistics


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--steps", type=int, default=12400)
    parser.add_argument("--burn", type=int, default=300)
    parser.add_argument("--without-check", action="store_true")
    parser.add_argument("--save-before", type=int, metavar="K")
    parser.add_argument("--state", default="state_before_step.npy")
    args = parser.parse_args()
    if args.without_check:
        overdamped.MAX_SECTION_TURN = np.inf
    clock = time.process_time()
    turn, largest, excess, refined, stats = trace(
        args.seed, args.steps, args.save_before, args.state
    )
    cpu = time.process_time() - clock
    looped = largest > np.pi
    check = "without the turn check" if args.without_check else "with the turn check"
    print(f"seed {args.seed}, {args.steps} steps, {check}: {cpu:.0f} CPU-s")
    if looped.any():
        first, last = np.flatnonzero(looped)[[0, -1]]
        print(
            f"  |θ| > π (a 2π-turned part) first after step {first} (turn {turn[first]:.3g} rad), "
            f"last after step {last}; {int(looped.sum())} steps"
        )
    else:
        print("  |θ| > π after no step")
    kept = np.arange(args.steps) >= args.burn
    print(f"  largest section turn of a step, |θ| ≤ π: {np.max(turn[~looped]):.3g} rad")
    print(
        f"  ⟨ΔL⟩ after {args.burn} steps: {np.mean(excess[kept]):.5f} µm; without the "
        f"|θ| > π steps: {np.mean(excess[kept & ~looped]):.5f} µm"
    )
    print(
        f"  refined steps {stats.refined_steps} (continued {stats.continued_solves}, "
        f"depth ≤ {stats.max_depth}); first at steps {np.flatnonzero(refined)[:5].tolist()}"
    )


if __name__ == "__main__":
    main()
