r"""The problem builder: every residual F, its Newton tangent J and every SNES hook.

One place composes the weak forms of `fenics_filament.forms` into the
nonlinear problems the physics solves, and one place attaches what PETSc
SNES must call during a Newton solve:

- `static_problem`: the equilibrium of a `FilamentSystem`,
  internal minus external virtual work, plus a potential's virtual work;
- `overdamped_problem`: one time step of the overdamped Brownian beam
  (docs/dynamics.md, Eq. (D1)): drag, internal, external, potential and
  thermal virtual work, with the start-of-step state ``w_n``, the step
  ``dt`` (a Constant) and the nodal thermal load (a Function) as data, so
  that one compiled form serves every step, substep and system;
- `beam_tangent` (`fenics_filament.schemes`): the **tangent choice**
  (``solver.tangent``), written once: the MIP tangent (independent section
  forces, forms/reissner.py) or UFL's consistent derivative;
- the **SNES hooks**, all attached by `newton_problem`: the MIP section
  force update (SNES update hook, before each Jacobian), the potential's
  refresh from the current iterate (wrapping the residual and Jacobian
  callbacks), an optional residual monitor, and the project's convergence
  test (`fenics_filament.fe.newton`).

Nothing here steps in time or ramps loads: that is the physics layer
(`fenics_filament.physics`).
"""

import inspect
import weakref
from dataclasses import dataclass

from petsc4py import PETSc

import dolfinx.fem.petsc
import numpy as np
import ufl
from dolfinx import cpp as _cpp
from dolfinx import default_scalar_type, fem

from fenics_filament.fe.coupling import PotentialCoupling
from fenics_filament.fe.newton import RotationLimit, nonlinear_problem
from fenics_filament.fe.system import FilamentSystem
from fenics_filament.forms import overdamped
from fenics_filament.scene import Solver
from fenics_filament.schemes import TimeScheme, beam_tangent

# -- the tangent choice --------------------------------------------------------


# -- static equilibrium --------------------------------------------------------


def static_residual(system: FilamentSystem, extra=None, end_loads=True, body_loads=True):
    """Internal minus external virtual work (+ ``extra``), the static residual."""
    F = system.elastic_residual()
    for on, work in ((end_loads, system.end_load_work()), (body_loads, system.body_load_work())):
        if on and work is not None:
            F = F - work
    return F if extra is None else F + extra


def static_problem(
    system: FilamentSystem,
    params: Solver,
    name: str,
    coupling: PotentialCoupling | None = None,
    end_loads: bool = True,
    body_loads: bool = True,
    potential_hessian: bool = True,
    monitor=None,
):
    """The nonlinear problem of the static equilibrium of ``system``.

    The loads are dead, so the tangent is the beam's (`beam_tangent`)
    plus, with a ``coupling``, the potential's: its Hessian term when
    ``potential_hessian`` (the consistent linearisation), else UFL's
    derivative of the force term, which cannot see that ∇V depends on the
    state (kept to show what the Hessian buys, tests/test_potential_coupling.py).
    """
    extra = coupling.residual() if coupling is not None else None
    F = static_residual(system, extra, end_loads=end_loads, body_loads=body_loads)
    J = beam_tangent(system, params.tangent)
    if coupling is not None:
        J = J + (
            coupling.jacobian()
            if potential_hessian
            else ufl.derivative(extra, system.w, ufl.TrialFunction(system.W))
        )
    return newton_problem(system, F, J, params, name, coupling=coupling, monitor=monitor)


# -- one overdamped time step --------------------------------------------------


@dataclass
class OverdampedProblem:
    """The Newton problem of one time step and the data it reads.

    ``w_n`` the start-of-step state, ``dt`` the (sub)step, ``thermal`` the
    nodal thermal load (None at T = 0: no term is built), ``stiffness_noise``
    the per-element (moment, transverse force) DG0 loads of
    ``implicit_euler_gibbs`` (None otherwise), ``drag_form`` and
    ``elastic_form`` (elastic − external virtual work) for the linearisation
    of the chain. ``step``: the step-constant affine part of the residual
    (`StepConstantPart`; ``problem`` solves the per-iteration part plus
    it), or None on a distributed mesh (``problem`` then solves the whole
    residual).
    """

    problem: object
    w_n: fem.Function
    dt: fem.Constant
    thermal: fem.Function | None
    drag_form: ufl.Form
    elastic_form: ufl.Form
    stiffness_noise: tuple[fem.Function, fem.Function] | None = None
    noise_scale: fem.Constant | None = None
    step: "StepConstantPart | None" = None


def overdamped_problem(
    system: FilamentSystem,
    zeta: tuple[float, float, float],
    scheme: TimeScheme,
    params: Solver,
    thermal: bool,
    coupling: PotentialCoupling | None = None,
    name: str = "overdamped",
) -> OverdampedProblem:
    r"""One time step of the overdamped beam, docs/dynamics.md Eqs. (D1), (D11).

    .. math::
        F(w; w_n, \mathbf f_{th}) = \text{drag}(w - w_n)/\Delta t + \delta\Pi_{int}
        - \delta\Pi_{ext} + \delta\Pi_V - \text{thermal} .

    The time scheme (`fenics_filament.schemes`) gives the internal work and its
    tangent (``ImplicitEuler``, ``ImplicitEulerGibbs``: at the end of the step;
    ``SplitMidpoint``: the split midpoint of forms/overdamped.py), whether the
    soft-stiffness thermal loads of Eq. (D14) join (``stiffness_noise_loads``) and
    where the potential is taken (``potential_at_midpoint``); its ``dt`` is the
    start value of the (sub)step Constant. The loads are dead, the same in all.
    ``zeta`` = (ζ_∥, ζ_⊥, ζ_r) per unit length. The tangent is the drag's
    (exact: θ_n is data) plus the beam's (MIP or consistent, ``params.tangent``)
    plus the potential's Hessian term.

    The residual is split (`StepConstantPart`): drag, external and thermal
    loads, affine in ``w``, are assembled once per solve; the SNES problem holds
    the per-iteration part (internal work, soft-stiffness loads, potential) and
    its callbacks add the constant part. Each part is its own form, so each
    keeps its own quadrature rule: in one form with the internal work, the
    rotational drag's nodal rule is replaced by the one-point rule (measured:
    the θ rows then equal the midpoint-rule drag to 1e-14).
    """
    msh, W = system.mesh, system.W

    def constant(value):
        return fem.Constant(msh, default_scalar_type(value))

    zeta_parallel, zeta_perpendicular, zeta_rotational = map(constant, zeta)
    dt_c = constant(scheme.dt)  # the (sub)step solved: the stepper sets it per solve
    w_n = fem.Function(W, name="previous_state")
    w_n.x.array[:] = system.w.x.array
    u, theta = system.split()
    u_n, theta_n = system.split(w_n)
    v, eta = system.test_functions()
    dx = system.dx_nodal
    drag = overdamped.drag_residual(
        u, theta, u_n, theta_n, v, eta, dt_c, zeta_parallel, zeta_perpendicular,
        zeta_rotational, dx,
    )  # fmt: skip
    state = (u, theta, u_n, theta_n, v, eta)
    internal = scheme.internal_work(system, state)
    external = system.external_work()
    elastic = internal if external is None else internal - external
    # The step-constant affine part: drag (affine in w: θ_n is data), external and
    # thermal loads (independent of w); the rest is re-assembled every iteration.
    step_residual = drag if external is None else drag - external
    iteration_residual = internal
    load = stiffness = noise_tangent = None
    # Scales the thermal loads: 1 for the step itself; a continuation that ramps
    # them from 0 (after a failed Newton solve) reaches the same equation at 1.
    noise_scale = constant(1.0)
    if thermal:
        load = fem.Function(W, name="thermal_load")
        step_residual = step_residual - noise_scale * overdamped.thermal_work(load, v, eta, dx)
        if scheme.stiffness_noise_loads:
            S = fem.functionspace(msh, ("DG", 0))
            stiffness = (
                fem.Function(S, name="thermal_moment"),
                fem.Function(S, name="thermal_transverse_force"),
            )
            noise = scheme.stiffness_noise_work(system, state, *stiffness)
            iteration_residual = iteration_residual - noise_scale * noise
            noise_tangent = -noise_scale * ufl.derivative(noise, system.w, ufl.TrialFunction(W))
    beam = scheme.internal_tangent(system, state, internal, params.tangent)
    iteration_jacobian = beam if noise_tangent is None else beam + noise_tangent
    if coupling is not None:
        if scheme.potential_at_midpoint:
            coupling.evaluate_at_midpoint(w_n)
        iteration_residual = iteration_residual + coupling.residual()
        iteration_jacobian = iteration_jacobian + coupling.jacobian()
    step_jacobian = ufl.derivative(drag, system.w, ufl.TrialFunction(W))
    step = None
    if msh.comm.size == 1:
        problem = newton_problem(
            system, iteration_residual, iteration_jacobian, params, name, coupling=coupling
        )
        step = StepConstantPart(system, step_residual, step_jacobian)
        _attach_step_part(problem, step)
    else:  # a distributed mesh: the whole residual and tangent, dolfinx's callbacks
        F, J = step_residual + iteration_residual, step_jacobian + iteration_jacobian
        problem = newton_problem(system, F, J, params, name, coupling=coupling)
    return OverdampedProblem(problem, w_n, dt_c, load, drag, elastic, stiffness, noise_scale, step)


# -- the step-constant part of a time step -------------------------------------


class StepConstantPart:
    r"""The part of a step's residual that is affine in the iterate: `A w + b`.

    The drag of docs/dynamics.md Eq. (D1) is affine in `w` (its tensor is
    frozen at `\theta_n`, data of the step), the external and thermal loads
    do not depend on `w`: their sum ``residual`` is exactly
    `A w + b` with the block-diagonal (nodal rule) `A` = ``jacobian``
    and `b` = ``residual`` at `w = 0`. Both are assembled once per
    solve (`refresh`, after the step's data are set) instead of in every
    Newton iteration, which takes the cos/sin of `\theta_n` out of the
    per-iteration kernels. ``vector`` (`b`, zero in the constrained rows)
    is assembled by `refresh`; `matrix` assembles `A` (zero
    constrained rows and columns) into a PETSc matrix of the Newton matrix's
    pattern on first use after a refresh. The compiled backend assembles
    `A` from ``jacobian_form``'s kernel and `b` from the kernel of
    ``offset_cell_form`` (the cell integrals of `b`) plus
    `rest_vector` (its other integrals: the end loads) itself.
    """

    def __init__(self, system: FilamentSystem, residual, jacobian):
        self.zero_state = fem.Function(system.W, name="zero_state")
        self.residual_form = fem.form(residual)
        offset = ufl.replace(residual, {system.w: self.zero_state})
        self.offset_form = fem.form(offset)
        cell = [i for i in offset.integrals() if i.integral_type() == "cell"]
        rest = [i for i in offset.integrals() if i.integral_type() != "cell"]
        self.offset_cell_form = fem.form(ufl.Form(cell))
        self._rest_form = fem.form(ufl.Form(rest)) if rest else None
        self._rest_vector, self._rest_data = np.zeros(system.dof_count), None
        self.jacobian_form = fem.form(jacobian)
        self.fixed = fixed_dofs(system.bcs)
        self._bcs = [bc._cpp_object for bc in system.bcs]
        self.vector = np.zeros(system.dof_count)
        self._matrix = None
        self._stale = True

    def refresh(self) -> None:
        """Assemble `b` from the current step data; `A` on its next use."""
        compiled = self.offset_form._cpp_object
        self.vector[:] = 0.0
        _cpp.fem.assemble_vector(self.vector, compiled, *_packed(compiled))
        self.vector[self.fixed] = 0.0
        self._stale = True

    def rest_vector(self) -> np.ndarray | None:
        """The non-cell integrals of `b` (None if there are none), assembled again
        only when their packed constants or coefficients differ from the last call's."""
        if self._rest_form is None:
            return None
        compiled = self._rest_form._cpp_object
        constants, coefficients = _packed(compiled)
        data = b"".join(a.tobytes() for a in (constants, *coefficients.values()))
        if data != self._rest_data:
            self._rest_vector[:] = 0.0
            _cpp.fem.assemble_vector(self._rest_vector, compiled, constants, coefficients)
            self._rest_data = data
        return self._rest_vector

    def matrix(self, pattern) -> PETSc.Mat:
        """`A` in a block matrix of the bilinear form ``pattern``'s sparsity (built once)."""
        if self._matrix is None:
            self._matrix = dolfinx.fem.petsc.create_matrix(pattern, kind="baij")
        if self._stale:
            A, compiled = self._matrix, self.jacobian_form._cpp_object
            A.zeroEntries()
            _cpp.fem.petsc.assemble_matrix(A, compiled, *_packed(compiled), self._bcs)
            A.assemble()
            self._stale = False
        return self._matrix


def _attach_step_part(problem, step: StepConstantPart) -> None:
    """Add the step-constant part to ``problem``'s residual and Jacobian callbacks.

    Wraps the registered callbacks (the per-iteration forms, with every other
    hook): the residual gains `A x + b` and the Jacobian `A`, whose
    constrained rows and columns are zero, so dolfinx's Dirichlet rows (``x``
    in the residual, 1 on the diagonal) are kept.
    """
    snes = problem.solver
    b, (function, _, f_kwargs) = snes.getFunction()
    A, P, (jacobian, _, j_kwargs) = snes.getJacobian()
    f_kwargs, j_kwargs = dict(f_kwargs or {}), dict(j_kwargs or {})
    product = b.duplicate()
    same = PETSc.Mat.Structure.SAME_NONZERO_PATTERN
    J = problem.J  # not ``problem``: the SNES holds these callbacks, and a callback
    # holding the problem would make a cycle through PETSc that no collector frees

    def residual(snes_, x, b_):
        function(snes_, x, b_, **f_kwargs)
        step.matrix(J).mult(x, product)
        b_.axpy(1.0, product)
        with b_.localForm() as local:
            local.array[:] += step.vector

    def jacobian_(snes_, x, A_, P_):
        jacobian(snes_, x, A_, P_, **j_kwargs)
        A_.axpy(1.0, step.matrix(J), same)

    snes.setFunction(residual, b)
    snes.setJacobian(jacobian_, A, P)


# -- the Newton problem and its hooks ------------------------------------------


def newton_problem(
    system: FilamentSystem,
    F,
    J,
    params: Solver,
    name: str,
    coupling: PotentialCoupling | None = None,
    monitor=None,
):
    """A SNES problem for ``F = 0`` with tangent ``J`` and every hook it needs.

    - the rotation limit of a Newton step (`fe.newton.RotationLimit`,
      ``params.max_rotation_step``), as ``problem.rotation_limit``;
    - lean residual and Jacobian callbacks (the same vector and matrix as
      dolfinx's, bit for bit, without its per-call Python generality;
      docs/throughput.md);
    - the MIP section-force update when ``params.tangent == "mip"``;
    - the potential's refresh before every residual and Jacobian with a ``coupling``;
    - ``monitor(snes, iteration, norm)`` as the SNES monitor, if given.
    """
    problem = nonlinear_problem(F, system.w, system.bcs, params, name, J=J)
    problem.rotation_limit = RotationLimit(system.node_dofs[:, 2], params.max_rotation_step)
    problem.solver.setLineSearchPreCheck(problem.rotation_limit)
    _attach_lean_residual(problem)
    _attach_lean_jacobian(problem)
    if params.tangent == "mip":
        _attach_section_force_update(problem, system)
    if coupling is not None:
        _attach_coupling(problem, coupling)
    if monitor is not None:
        problem.solver.setMonitor(_held_weakly(monitor))
    return problem


def _held_weakly(callback):
    """``callback``, or for a bound method a caller that holds its object weakly.

    The SNES keeps its callbacks in PETSc, out of sight of Python's cycle
    collector: a callback that refers back to the object owning the problem
    (a solver's own ``_monitor``) would keep that object, its mesh and its MPI
    communicators alive for the life of the process.
    """
    if not inspect.ismethod(callback):
        return callback
    method = weakref.WeakMethod(callback)

    def call(*args):
        bound = method()
        if bound is not None:
            bound(*args)

    return call


def _attach_lean_residual(problem) -> None:
    """Replace dolfinx's residual callback by one without its per-call generality.

    The system lives on one process (no ghosts to update) and every Dirichlet
    condition is homogeneous, so, while the iterate ``x`` satisfies them, the
    lifting term vanishes and the constrained rows are just ``x``: the residual
    is ``assemble(F)`` with ``b[bc] = x[bc]``, dolfinx's own result. An iterate
    that does not satisfy the conditions (never met: the start states and the
    Newton updates keep them) goes through dolfinx's callback.
    """
    snes = problem.solver
    b, (function, _, kwargs) = snes.getFunction()
    kwargs = dict(kwargs or {})
    u, form, bcs = kwargs["u"], kwargs["residual"], kwargs["bcs"]
    if u.function_space.dofmap.index_map.num_ghosts > 0:
        return  # a distributed mesh: dolfinx's callback, with its ghost updates
    if any(np.any(bc.g.x.array != 0) if hasattr(bc.g, "x") else bc.g.value != 0 for bc in bcs):
        return
    fixed = fixed_dofs(bcs)

    def residual(snes_, x, b_):
        values = x.array_r
        if fixed.size and np.any(values[fixed] != 0):
            function(snes_, x, b_, **kwargs)
            return
        u.x.array[:] = values
        with b_.localForm() as local:
            array = local.array
            array[:] = 0.0
            _cpp.fem.assemble_vector(array, compiled, *_packed(compiled))
            array[fixed] = values[fixed]

    compiled = form._cpp_object
    snes.setFunction(residual, b)


def _attach_lean_jacobian(problem) -> None:
    """Replace dolfinx's Jacobian callback by the same assembly, called directly.

    dolfinx's ``assemble_jacobian`` goes through ``singledispatch`` and Python
    packing helpers on every call; this calls the C++ assembler with the same
    packed data, zeroes the Dirichlet rows and columns and puts 1 on their
    diagonal as dolfinx does (the same matrix, bit for bit; 26 → 16 µs per call
    at 40 elements). Like the lean residual it assumes a system on one process
    (no ghosts to update); problems with a separate preconditioner form, or a
    distributed mesh, keep dolfinx's callback.
    """
    snes = problem.solver
    A, P, (_, _, kwargs) = snes.getJacobian()
    kwargs = dict(kwargs or {})
    form = kwargs["jacobian"]
    u = kwargs["u"]
    if (
        kwargs.get("preconditioner") is not None
        or form.function_spaces[0] is not form.function_spaces[1]
        or u.function_space.dofmap.index_map.num_ghosts > 0
    ):
        return  # a preconditioner, a rectangular block or a distributed mesh: dolfinx's
    compiled, space = form._cpp_object, form.function_spaces[0]
    bcs = [bc._cpp_object for bc in kwargs["bcs"]]
    flush = PETSc.Mat.AssemblyType.FLUSH

    def jacobian(snes_, x, A_, P_):
        u.x.array[:] = x.array_r
        A_.zeroEntries()
        _cpp.fem.petsc.assemble_matrix(A_, compiled, *_packed(compiled), bcs)
        A_.assemblyBegin(flush)
        A_.assemblyEnd(flush)
        _cpp.fem.petsc.insert_diagonal(A_, space, bcs, 1.0)
        A_.assemble()

    snes.setJacobian(jacobian, A, P)


def _packed(compiled) -> tuple:
    """The constants and coefficients of a compiled form, packed for its assembler."""
    return _cpp.fem.pack_constants(compiled), _cpp.fem.pack_coefficients(compiled)


def _attach_section_force_update(problem, system: FilamentSystem) -> None:
    """Update the MIP section forces at the start of every Newton iteration.

    Registered as the SNES update hook, which PETSc calls with the current
    iterate before it assembles the Jacobian. Iteration 0 takes the forces
    of the initial guess; iteration k those of the linearised strains of
    step k (forms/reissner.py, ``elastic_jacobian_mip``).
    """
    base, step = system.mip_base, system.mip_step

    def update(snes, iteration):
        x = snes.getSolution().array_r
        if iteration == 0:
            base.x.array[:] = x
            step.x.array[:] = 0.0
        else:
            step.x.array[:] = x - base.x.array
        system.update_section_forces()
        base.x.array[:] = x

    problem.solver.setUpdate(update)


def _attach_coupling(problem, coupling: PotentialCoupling) -> None:
    """Make ``problem``'s SNES refresh ``coupling`` before every residual assembly.

    The registered residual callback and its context are read back from the
    SNES and wrapped; the Jacobian callback is wrapped the same way (a no-op
    unless the iterate changed since the last residual). SNES evaluates the
    Jacobian at the point of the last residual, so the Hessian is always the
    one of the current iterate.
    """
    snes = problem.solver
    b, (function, _, f_kwargs) = snes.getFunction()
    A, P, (jacobian, _, j_kwargs) = snes.getJacobian()
    f_kwargs, j_kwargs = dict(f_kwargs or {}), dict(j_kwargs or {})
    assemble_residual = dolfinx.fem.petsc.assemble_residual
    if function is not assemble_residual:
        assemble_residual = function  # already wrapped or custom: compose with it

    def residual(snes_, x, b_):
        coupling.update(x)
        assemble_residual(snes_, x, b_, **f_kwargs)

    def jacobian_(snes_, x, A_, P_):
        coupling.update(x)
        jacobian(snes_, x, A_, P_, **j_kwargs)

    snes.setFunction(residual, b)
    snes.setJacobian(jacobian_, A, P)


def fixed_dofs(bcs) -> np.ndarray:
    """Indices (int32) of the dofs the Dirichlet conditions ``bcs`` fix."""
    if not bcs:
        return np.zeros(0, dtype=np.int32)
    return np.concatenate([bc.dof_indices()[0] for bc in bcs]).astype(np.int32)


def free_dofs(system: FilamentSystem) -> np.ndarray:
    """Indices of the dofs of ``system.w`` that no Dirichlet condition fixes."""
    return np.setdiff1d(np.arange(system.dof_count), fixed_dofs(system.bcs))
