r"""Athermal ensembles: static equilibria of filaments in quenched random potentials.

A scene with a ``[potential]`` and no ``[time]`` section. System ``k`` of
``ensemble.systems`` lives in realisation ``k`` of the potential,
``sample_field(scene.potential, k)``, drawn from
``SeedSequence([potential.seed, k])``. **Seed rule**: the fields depend only on
``potential.seed`` and the system index; ``ensemble.seed`` is the seed of the
thermal noise of Brownian runs and does not enter a static run (it is recorded
in the summary). Temperature does not enter a static equilibrium either: the
result is the T = 0 (athermal, "thermal part absent") shape (docs/conventions.md).

Each system's filaments are solved together (one mesh, one Newton solve): first
the end loads alone, then the potential ramped in (`CoupledStaticSolver`,
the two stages of `fenics_filament.physics.static.solve_static` with the coupling
attached to the SNES).

Excess length. The summary gives, per filament, the end-displacement
ΔL = −u_x(L0) + u_x(0) (docs/conventions.md; ``excess_length``), which for a
Reissner beam includes the axial stretch
(−τL0/EA at tension τ), and the **geometric** excess length
``excess_length_geometric`` = contour length − end-to-end projection on x of the
deformed centreline (the nodal polygon), the ΔL of the inextensible theory
(Eq. contour-length). Ensemble statistics and the theory comparison use the
geometric one; at the paper's parameters the stretch (1.2e-7 µm at τ = 0.006 pN)
is comparable with ΔL itself.

MPI: system k runs on rank ``k % size`` of ``comm`` (each system on
``COMM_SELF``); rank 0 gathers. A system's result does not depend on which rank
solved it nor on what that rank solved before (the state is reset to straight),
so the summary does not depend on the number of ranks.
"""

from fenics_filament.fe.coupling import PotentialCoupling
from fenics_filament.fe.system import FilamentSystem, filament_results
from fenics_filament.physics.static import StaticResult, StaticSolver
from fenics_filament.potentials import RandomField
from fenics_filament.scene import Scene, Solver
from fenics_filament.theory import ensemble as theory_ensemble
from fenics_filament.theory.ensemble import THEORY_MODES


class CoupledStaticSolver:
    """Newton solver for the static equilibrium of ``system`` in a potential.

    A `fenics_filament.physics.static.StaticSolver` with the potential as its
    extra term: (1) the end loads alone, so that the tension is in the
    tangent before any transverse load acts (solved once: the same straight,
    tensioned state for every realisation); (2) the potential, ramped by
    ``coupling.scale`` from 0 to 1, with the Hessian term in the Jacobian and
    the coupling's refresh before every residual and Jacobian
    (`fenics_filament.fe.problem.newton_problem`).

    Built once per rank and reused for every realisation (the forms compile
    once). ``history`` holds the SNES residual norms of the last solve, one
    list per increment.
    """

    def __init__(self, system: FilamentSystem, field: RandomField, params: Solver, name="athermal"):
        self.system = system
        self.coupling = PotentialCoupling(system, field)
        self.history: list[list[float]] = []

        self.static = StaticSolver(system, params, self.coupling, monitor=self._monitor, name=name)
        system.w.x.array[:] = 0.0

    @property
    def prestate_result(self) -> StaticResult:
        return self.static.prestate_result

    def _monitor(self, snes, iteration, norm):
        if iteration == 0:
            self.history.append([])
        self.history[-1].append(float(norm))

    def solve(self, field: RandomField | None = None) -> StaticResult:
        """Equilibrium in ``field`` (default: the current one), from the stage-1 state."""
        if field is not None:
            self.coupling.set_field(field)
        self.history = []
        return self.static.solve()


# ----------------------------------------------------------------- results


def linear_response_excess_lengths(field: RandomField, scene: Scene) -> list[float] | None:
    """Each filament's linear-response ΔL in ``field`` (theory.ensemble, THEORY_MODES modes).

    Σ_n (L0/4) z_n² f_n² / (κ z_n⁴ + τ z_n²)² with the realisation's own force modes
    f_n on the filament's line; its ensemble mean is
    ``theory.ensemble.mean_excess_length``. None unless the right end is a roller
    under a tension τ >= 0.
    """
    tau, f = scene.end_tension, scene.filament
    if tau is None or tau < 0:
        return None
    out = []
    for i in range(f.count):
        fn = theory_ensemble.force_modes(field, f.length, THEORY_MODES, f.line_y(i), f.origin[0])
        out.append(
            theory_ensemble.linear_response_excess_length(fn**2, f.length, f.bending_stiffness, tau)
        )
    return out


def system_result(k: int, solver: CoupledStaticSolver, scene: Scene, stats) -> dict:
    """Result of system ``k``: per filament ΔL (end and geometric) and its linear response."""
    system, coupling = solver.system, solver.coupling
    filaments = filament_results(system)
    lines = [scene.filament.line_y(i) for i in range(scene.filament.count)]
    response = linear_response_excess_lengths(coupling.field, scene)
    for i, (fil, y) in enumerate(zip(filaments, lines, strict=True)):
        fil["line_y"] = y
        if response is not None:
            fil["excess_length_linear_response"] = response[i]
    return {
        "system": k,
        "realisation": k,
        "filaments": filaments,
        "solver": stats.to_dict(),
        "residual_history": solver.history,
    }
