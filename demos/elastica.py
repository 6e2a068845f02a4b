# # The elastica: a cantilever under a large transverse tip force
#
# This demo bends the paper's filament (L0 = 20 µm, EI = 0.0559 pN·µm²)
# as a cantilever under a dead tip force P, for load parameters
# α = PL²/EI from 0.5 to 10, and compares the tip with the inextensible
# elastica, whose solution is a pair of elliptic integrals
# (`fenics_filament.theory.elastica.cantilever_tip_load`).
#
# Run it with
#
#     python demos/elastica.py --out results/elastica
#     mpirun -n 2 python demos/elastica.py     # each rank takes some load cases
#
# It writes `elastica.png` and one XDMF file per load case.

import argparse
from pathlib import Path

import dolfinx_solver  # noqa: F401  (before dolfinx)
from mpi4py import MPI

import numpy as np

from fenics_filament.fe.system import FilamentSystem
from fenics_filament.io.output import BeamWriter
from fenics_filament.physics.static import solve_static
from fenics_filament.scene import scene_from_mapping
from fenics_filament.theory.elastica import cantilever_tip_load

parser = argparse.ArgumentParser(description=__doc__)
parser.add_argument("--out", default="results/elastica")
parser.add_argument("--elements", type=int, default=100)
args = parser.parse_args()
out = Path(args.out)
comm = MPI.COMM_WORLD
if comm.rank == 0:
    out.mkdir(parents=True, exist_ok=True)
comm.barrier()

# ## The scene
#
# A scene fixes the filament and its supports: clamped at s = 0, free at
# s = L0 with a downward force. Everything else keeps the paper's defaults.


def cantilever(P):
    return scene_from_mapping(
        {
            "filament": {"elements": args.elements},
            "supports": {"left": {"type": "clamped"}, "right": {"type": "free", "force": [0, -P]}},
            "solver": {"load_increments": 4},
        }
    )


# ## Solving
#
# Each load case is an independent static solve on one process, so the
# load cases are split over the MPI ranks.

alphas = np.array([0.5, 1.0, 2.0, 3.0, 5.0, 7.5, 10.0])
rows = []
for i in range(comm.rank, len(alphas), comm.size):
    alpha = alphas[i]
    scene = cantilever(alpha * 1.3e10 * 4.3e-12 / 20.0**2)
    system = FilamentSystem(scene.filament, scene.supports)
    stats = solve_static(system, scene.solver)
    ux, uy, theta = system.end_state(system.right_ends)[0]
    with BeamWriter(system, out / f"cantilever_alpha_{alpha:g}.xdmf") as writer:
        writer.write(alpha)
    x_tip, deflection, _ = cantilever_tip_load(alpha, scene.filament.length)
    rows.append((alpha, 20.0 + ux, -uy, x_tip, deflection, stats.newton_iterations))

rows = sorted(sum(comm.gather(rows, root=0) or [], []))

# ## Comparison
#
# The tip position of the FE beam against the elastica, and a plot of
# both as functions of α.

if comm.rank == 0:
    print(" alpha   x_tip(FE)  x_tip(ela)  defl(FE)  defl(ela)  rel.err  Newton")
    for alpha, x_fe, d_fe, x_ex, d_ex, its in rows:
        err = max(abs(x_fe - x_ex), abs(d_fe - d_ex)) / 20.0
        print(
            f"{alpha:6.2f} {x_fe:10.5f} {x_ex:11.5f} {d_fe:9.5f} {d_ex:10.5f} {err:8.1e} {its:6d}"
        )

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    a = np.array(rows)
    fine = np.linspace(0.2, 10.0, 100)
    exact = np.array([cantilever_tip_load(x, 20.0) for x in fine])
    fig, ax = plt.subplots(figsize=(5, 3.5))
    ax.plot(fine, exact[:, 0] / 20, "-", color="C0", label="elastica $x_{tip}/L$")
    ax.plot(fine, exact[:, 1] / 20, "-", color="C1", label="elastica deflection$/L$")
    ax.plot(a[:, 0], a[:, 1] / 20, "o", color="C0", label="Reissner FE")
    ax.plot(a[:, 0], a[:, 2] / 20, "s", color="C1")
    ax.set_xlabel(r"$\alpha = PL^2/EI$")
    ax.legend()
    fig.tight_layout()
    fig.savefig(out / "elastica.png", dpi=120)
    print(f"wrote {out / 'elastica.png'}")
