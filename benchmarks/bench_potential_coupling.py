"""Cost of one Newton iteration with and without the potential term.

One iteration = residual assembly + Jacobian assembly + LU solve (what SNES
does per iteration), plus, with the potential, the field evaluation
(V, ∇V, ∇∇V at the nodes, ``RandomField.evaluate``, method ``direct``).

Run: ``OPENBLAS_NUM_THREADS=1 .venv/bin/python benchmarks/bench_potential_coupling.py``
"""

import time
from dataclasses import replace

import dolfinx_solver  # noqa: F401  (before dolfinx)
from mpi4py import MPI  # noqa: F401

import dolfinx.fem.petsc
import ufl
from dolfinx import fem

from fenics_filament.fe.coupling import PotentialCoupling
from fenics_filament.fe.problem import static_residual
from fenics_filament.fe.system import FilamentSystem
from fenics_filament.potentials import sample_field
from fenics_filament.scene import load_scene


def best(fn, repeat=200):
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return sorted(times)[len(times) // 5]  # 20th percentile: robust to load


def iteration_cost(system, extra, jac_extra, coupling):
    F = static_residual(system, extra)
    J = ufl.derivative(F, system.w, ufl.TrialFunction(system.W))
    if jac_extra is not None:
        J = J + jac_extra
    Ff, Jf = fem.form(F), fem.form(J)
    A = dolfinx.fem.petsc.create_matrix(Jf)
    b = dolfinx.fem.petsc.create_vector(Ff.function_spaces)
    from petsc4py import PETSc

    ksp = PETSc.KSP().create(system.mesh.comm)
    ksp.setOperators(A)
    ksp.setType("preonly")
    ksp.getPC().setType("lu")
    x = b.duplicate()
    positions = [system.w.x.array.copy()]

    def one():
        if coupling is not None:
            positions[0][system.node_dofs[:, 1]] += 1e-9  # force a fresh evaluation
            coupling.update(positions[0])
        with b.localForm() as loc:
            loc.set(0.0)
        dolfinx.fem.petsc.assemble_vector(b, Ff)
        A.zeroEntries()
        dolfinx.fem.petsc.assemble_matrix(A, Jf, bcs=system.bcs)
        A.assemble()
        ksp.setOperators(A)
        ksp.solve(b, x)

    one()
    evaluate = None
    if coupling is not None:

        def evaluate():
            positions[0][system.node_dofs[:, 1]] += 1e-9
            coupling.update(positions[0])

    return best(one), (best(evaluate) if evaluate else 0.0)


def main():
    scene = load_scene("demos/scenes/force_controlled_tension.toml")
    field = sample_field(scene.potential, 0)
    print("| elements | modes | without [ms] | with [ms] | of which evaluation [ms] |")
    print("|---|---|---|---|---|")
    for elements in (100, 400):
        for modes in ((40, 160), (80, 320)):
            p = replace(scene.potential, modes=modes)
            f = sample_field(p, 0) if modes != scene.potential.modes else field
            system = FilamentSystem(replace(scene.filament, elements=elements), scene.supports)
            plain, _ = iteration_cost(system, None, None, None)
            coupling = PotentialCoupling(system, f)
            with_, ev = iteration_cost(system, coupling.residual(), coupling.jacobian(), coupling)
            print(
                f"| {elements} | {modes[0]}×{modes[1]} | {plain * 1e3:.3f} | "
                f"{with_ * 1e3:.3f} | {ev * 1e3:.3f} |"
            )


if __name__ == "__main__":
    main()
