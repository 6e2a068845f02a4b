# # The Reissner beam from its pieces: mesh, weak form, Newton
#
# `fenics-filament run` turns a scene into a finite-element problem and solves it.
# This demo writes that problem out as a plain DOLFINx program, for a FEniCSx user
# who wants to see (or reuse) the pieces:
#
# 1. the system: an interval mesh embedded in the plane, a P1 space of the
#    unknowns (u_x, u_y, θ), the support as Dirichlet conditions, the end vertex
#    as a tagged facet (what `fenics_filament.fe.system.FilamentSystem` builds);
# 2. the weak form, from the pure-UFL functions of `fenics_filament.forms.reissner`
#    (the repository's top-level `forms/` folder, installed as
#    `fenics_filament.forms`): the internal virtual work of the section forces
#    N δΓ1 + Q δΓ2 + M δK under the one-point rule (reduced integration, which
#    removes shear and membrane locking), minus the work of the end load;
# 3. Newton's method: `dolfinx.fem.petsc.NonlinearProblem` (PETSc SNES) with the
#    consistent tangent from `ufl.derivative`, the load applied in increments.
#
# The problem has an exact answer: a cantilever clamped at s = 0 under an end
# moment M rolls into a circular arc of curvature M/EI, so the end rotation is
# θ(L) = ML/EI and the tip sits at ((EI/M) sin(ML/EI), (EI/M)(1 − cos(ML/EI))).
# The paper's filament (L0 = 20 µm, EI = 0.0559 pN·µm², EA L²/EI ≈ 2·10⁹) is
# rolled into a quarter, a half and a whole circle; the load cases are dealt to the
# MPI ranks, each solved on its own process:
#
#     .venv/bin/python demos/beam_from_pieces.py --out results/beam_from_pieces
#     .venv/bin/mpirun -n 2 .venv/bin/python demos/beam_from_pieces.py
#
# Last, the library solves the same scene in one call (`physics.static.solve_static`,
# with its own Newton tangent) and lands on the same state. Writes
# `beam_from_pieces.png` (the centrelines on the exact arcs) and
# `beam_from_pieces.json` (the errors).

import argparse
import json
from pathlib import Path

import dolfinx_solver  # noqa: F401  (before dolfinx)
from mpi4py import MPI

import numpy as np
import ufl
from dolfinx import default_scalar_type, fem, mesh
from dolfinx.fem.petsc import NonlinearProblem

from fenics_filament.fe.system import FilamentSystem
from fenics_filament.forms import reissner
from fenics_filament.physics.static import solve_static
from fenics_filament.scene import scene_from_mapping

LENGTH = 20.0  # L0 [µm]
TURNS = (0.25, 0.5, 1.0)  # the arcs: ML/EI = 2π × turns


# ## The filament's constants
# The scene gives the paper's filament and its derived stiffnesses (EA, GA_s with
# Cowper's shear correction, EI); nothing else of the library is needed for them.


def cantilever(moment: float, elements: int):
    return scene_from_mapping(
        {
            "filament": {"length": LENGTH, "elements": elements},
            "supports": {"left": {"type": "clamped"}, "right": {"type": "free", "moment": moment}},
            "solver": {"load_increments": 8},
        }
    )


# ## The problem, by hand


def solve_by_hand(scene, increments: int) -> tuple[np.ndarray, np.ndarray, int]:
    """Nodal reference x, the state (u_x, u_y, θ) per node, Newton iterations in all."""
    f = scene.filament
    # (1) The system. One filament on this process: an interval mesh in the plane.
    msh = mesh.create_interval(MPI.COMM_SELF, f.elements, [0.0, f.length], gdim=2)
    W = fem.functionspace(msh, ("Lagrange", 1, (3,)))  # (u_x, u_y, θ) at every node
    w = fem.Function(W)
    u, theta = ufl.as_vector((w[0], w[1])), w[2]
    q = ufl.TestFunction(W)
    v, eta = ufl.as_vector((q[0], q[1])), q[2]
    t0 = ufl.as_vector((1.0, 0.0))  # the reference tangent

    left = mesh.locate_entities_boundary(msh, 0, lambda x: np.isclose(x[0], 0.0))
    right = mesh.locate_entities_boundary(msh, 0, lambda x: np.isclose(x[0], f.length))
    clamp = fem.locate_dofs_topological(W, 0, left)  # all three components
    bcs = [fem.dirichletbc(np.zeros(3, dtype=default_scalar_type), clamp, W)]
    tags = mesh.meshtags(msh, 0, right.astype(np.int32), np.full(right.size, 2, dtype=np.int32))
    ds_right = ufl.Measure("ds", domain=msh, subdomain_data=tags)(2)
    dx_reduced = ufl.Measure("dx", domain=msh, metadata={"quadrature_degree": 0})

    def constant(value):
        return fem.Constant(msh, default_scalar_type(value))

    EA, GAs = constant(f.axial_stiffness), constant(f.shear_stiffness)
    EI = constant(f.bending_stiffness)
    end_load = fem.Constant(msh, np.zeros(3, dtype=default_scalar_type))  # (F_x, F_y, M)

    # (2) The weak form: internal minus external virtual work, and its tangent.
    F = reissner.elastic_residual(u, theta, v, eta, t0, EA, GAs, EI, dx_reduced)
    F = F - reissner.end_load_work(end_load, v, eta, ds_right)
    J = ufl.derivative(F, w, ufl.TrialFunction(W))

    # (3) Newton (SNES), with an LU solve of every linearisation.
    problem = NonlinearProblem(
        F,
        w,
        bcs=bcs,
        J=J,
        petsc_options_prefix="beam_from_pieces_",
        petsc_options={
            "snes_type": "newtonls",
            "snes_linesearch_type": "basic",
            "snes_rtol": 1e-10,
            "snes_atol": 1e-12,
            "snes_max_it": 50,
            "snes_divergence_tolerance": "unlimited",
            "ksp_type": "preonly",
            "pc_type": "lu",
        },
    )
    iterations = 0
    for k in range(1, increments + 1):  # the moment in equal increments
        end_load.value[2] = scene.supports.right.moment * k / increments
        problem.solve()
        reason = problem.solver.getConvergedReason()
        if reason <= 0:
            raise RuntimeError(f"Newton failed at increment {k} (SNES reason {reason})")
        iterations += problem.solver.getIterationNumber()

    # The nodal values, component by component, ordered along the filament.
    x = W.sub(0).collapse()[0].tabulate_dof_coordinates()[:, 0]
    order = np.argsort(x)
    dofs = [np.asarray(W.sub(i).collapse()[1]).ravel() for i in range(3)]
    state = np.column_stack([w.x.array[d] for d in dofs])
    return x[order], state[order], iterations


# ## The library, in one call
# `FilamentSystem` builds the same mesh, space, supports and forms; `solve_static`
# ramps the load and solves with the library's Newton (its MIP tangent, the
# rotation limit). Its nodal state, ordered the same way:


def solve_with_library(scene) -> tuple[np.ndarray, int]:
    system = FilamentSystem(scene.filament, scene.supports)
    result = solve_static(system, scene.solver)
    s, r, theta = system.centreline()
    return np.column_stack([r[:, 0] - s, r[:, 1], theta]), result.newton_iterations


def main(argv=None) -> list[dict]:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--out", default="results/beam_from_pieces")
    parser.add_argument("--elements", type=int, default=100)
    parser.add_argument("--increments", type=int, default=8)
    args = parser.parse_args(argv)
    out = Path(args.out)
    comm = MPI.COMM_WORLD
    EI = cantilever(0.0, args.elements).filament.bending_stiffness

    rows = []
    for i in range(comm.rank, len(TURNS), comm.size):
        moment = 2 * np.pi * TURNS[i] * EI / LENGTH
        scene = cantilever(moment, args.elements)
        x, state, iterations = solve_by_hand(scene, args.increments)
        library, library_iterations = solve_with_library(scene)
        # The exact arc at the nodes' arclength s = x.
        kappa = moment / EI
        exact = np.column_stack([np.sin(kappa * x) / kappa, (1 - np.cos(kappa * x)) / kappa])
        position = np.column_stack([x + state[:, 0], state[:, 1]])
        rows.append(
            {
                "turns": TURNS[i],
                "moment": moment,
                "newton_iterations": iterations,
                "end_rotation": float(state[-1, 2]),
                "end_rotation_exact": kappa * LENGTH,
                "tip_error": float(np.hypot(*(position[-1] - exact[-1])) / LENGTH),
                "max_node_error": float(np.max(np.hypot(*(position - exact).T)) / LENGTH),
                "library_difference": float(np.max(np.abs(state - library))),
                "library_newton_iterations": library_iterations,
                "centreline": position.tolist(),
            }
        )
    rows = sorted(sum(comm.gather(rows, root=0) or [], []), key=lambda r: r["turns"])
    if comm.rank != 0:
        return rows

    # ## What it shows
    # θ(L) is ML/EI to the solver's tolerance; the nodes lie on the arc up to O(h²)
    # (each element is a chord of length h along its mid-element tangent); the
    # hand-built problem and the library's agree to Newton's tolerance. The consistent
    # tangent takes many iterations per increment at this slenderness; the library's
    # MIP tangent (section forces updated from the linearised strains) takes fewer.
    print(f"{args.elements} elements, {args.increments} load increments")
    print(
        " turns   θ(L)/(ML/EI) - 1   tip error / L   max node error / L   vs library"
        "   Newton (by hand, library)"
    )
    for r in rows:
        print(
            f"{r['turns']:6.2f} {r['end_rotation'] / r['end_rotation_exact'] - 1:18.1e}"
            f" {r['tip_error']:15.2e} {r['max_node_error']:20.2e}"
            f" {r['library_difference']:12.1e} {r['newton_iterations']:10d}"
            f" {r['library_newton_iterations']:8d}"
        )
    out.mkdir(parents=True, exist_ok=True)
    table = out / "beam_from_pieces.json"
    table.write_text(json.dumps({"elements": args.elements, "cases": rows}, indent=1))
    print(f"wrote {table}")

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5, 4))
    for r in rows:
        R = LENGTH / r["end_rotation_exact"]
        phi = np.linspace(0.0, r["end_rotation_exact"], 200)
        ax.plot(R * np.sin(phi), R * (1 - np.cos(phi)), "-", color="0.6", lw=3)
        c = np.array(r["centreline"])
        ax.plot(c[:, 0], c[:, 1], ".", ms=3, label=f"ML/EI = 2π × {r['turns']:g}")
    ax.set_aspect("equal")
    ax.set_xlabel("x [µm]")
    ax.set_ylabel("y [µm]")
    ax.set_title("FE nodes (dots) on the exact arcs (grey)")
    ax.legend(fontsize=8)
    fig.tight_layout()
    figure = out / "beam_from_pieces.png"
    fig.savefig(figure, dpi=120)
    print(f"wrote {figure}")
    return rows


if __name__ == "__main__":
    main()
