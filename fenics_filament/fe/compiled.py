"""The compiled Newton backend of a time step (``solver.backend = "compiled"``).

The same Newton solve as the SNES problem of `fenics_filament.fe.problem.overdamped_problem`
(its convergence test, MIP section-force update, rotation limit and the
step-constant part), run in C (`fenics_filament.fe.compiled_source`): the
residual, tangent and section forces are the FFCx kernels of the problem's own
compiled forms and expression, called by address, so the UFL forms stay the
only statement of the equations. The linear solve is a block-tridiagonal LU of
the 3 × 3 node blocks plus one refinement step, where SNES has PETSc's block
LU plus one refinement; the results agree to round-off (tests/test_compiled.py).

`compiled_newton` builds it, or says in one sentence why it does not
apply (then the stepper uses SNES): a distributed mesh, forms with integrals
other than one over all cells, a mesh whose cells do not join consecutive node
blocks, no C compiler. A potential is evaluated in C when its evaluation is
``hermite_table`` (the table's own C kernel, by address), otherwise by a
Python callback per residual (the coupling's own ``update``).

The library is compiled once per machine with the system C compiler into
``$FENICS_FILAMENT_CACHE`` (`fenics_filament.c_library.shared_library`),
keyed by the hash of source, flags and platform.
"""

import ctypes
import functools

from petsc4py import PETSc

import cffi
import numpy as np
import scipy.sparse
import ufl
from dolfinx import cpp as _cpp

from fenics_filament.c_library import CompileError, shared_library
from fenics_filament.fe.compiled_source import NEWTON_SOURCE
from fenics_filament.fe.newton import NewtonFailure
from fenics_filament.potentials import patches

#: Flags of the compiled Newton library (portable: no ``-march=native``, so one
#: cache serves the nodes of a heterogeneous cluster).
FLAGS = ("-O3", "-fno-math-errno", "-fPIC", "-shared")

_ffi = cffi.FFI()


class CompiledBackendWarning(RuntimeWarning):
    """``solver.backend = "compiled"`` was asked for and SNES solves instead."""


class NotApplicable(Exception):
    """The compiled backend cannot solve this problem (the message says why)."""


@functools.cache
def library():
    """The compiled Newton library (ctypes), built on first use; raises NotApplicable."""
    try:
        lib = shared_library("compiled_newton", NEWTON_SOURCE, FLAGS)
    except CompileError as error:
        raise NotApplicable(f"no C compiler for it ({error})") from None
    pointer = ctypes.POINTER(_Problem)
    lib.ff_newton.argtypes = [pointer, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p]
    lib.ff_assemble.argtypes = [pointer] + [ctypes.c_void_p] * 4
    lib.ff_section_forces.argtypes = [pointer]
    lib.ff_work_size.argtypes = [pointer]
    lib.ff_work_size.restype = ctypes.c_long
    for function in (lib.ff_newton, lib.ff_assemble, lib.ff_section_forces):
        function.restype = ctypes.c_int
    band = ctypes.POINTER(_BandNoise)
    lib.ff_band_work_size.argtypes = [band]
    lib.ff_band_work_size.restype = ctypes.c_long
    lib.ff_banded_impulse.argtypes = [band, ctypes.c_double, ctypes.c_void_p]
    lib.ff_banded_impulse.restype = ctypes.c_int
    lib.ff_quasi_static.argtypes = [ctypes.POINTER(_Balance), _p, _d, _p, _p]
    lib.ff_quasi_static.restype = ctypes.c_int
    lib.ff_thermal_load.argtypes = [_l, _p, _p, _p, *[_d] * 5, _p]
    lib.ff_thermal_load.restype = None
    return lib


@functools.cache
def thermal_load_kernel():
    """``ff_thermal_load`` (ctypes) of the compiled library, or None without a compiler
    (asked once per process)."""
    try:
        return library().ff_thermal_load
    except NotApplicable:
        return None


_p, _i32, _d, _l = ctypes.c_void_p, ctypes.c_int32, ctypes.c_double, ctypes.c_long


class _Form(ctypes.Structure):
    _fields_ = [("kernel", _p), ("gather", _p), ("stride", _i32), ("constants", _p)]


class _Problem(ctypes.Structure):
    _fields_ = [
        *[(n, _i32) for n in ("ncells", "nblocks", "nfixed", "nrotations")],
        *[(n, _p) for n in ("coordinates", "cell_blocks", "fixed", "rotations", "store")],
        ("iterate", _i32),
        *[(n, _Form) for n in ("residual", "jacobian", "step_jacobian", "step_offset")],
        ("step_rest", _p),
        ("mip", _i32),
        ("forces", _Form),
        ("forces_size", _i32),
        ("forces_out", _p),
        ("base", _i32),
        ("step", _i32),
        ("potential", _i32),
        ("nnodes", _i32),
        ("reference", _p),
        ("node_dofs", _p),
        ("anchor", _i32),
        ("gradient_out", _p),
        ("hessian_out", _p),
        ("table", _p),
        ("table_coefficients", _p),
        ("table_nx", _l),
        ("table_ny", _l),
        *[(n, _d) for n in ("table_x0", "table_y0", "table_ihx", "table_ihy")],
        ("table_sine", _i32),
        ("callback", _p),
        *[(n, _d) for n in ("rtol", "atol", "xtol", "max_rotation")],
        ("max_iterations", _i32),
        ("work", _p),
    ]


class _BandNoise(ctypes.Structure):
    _fields_ = [
        *[(n, _i32) for n in ("ncells", "ndofs", "m", "bandwidth", "nnodes")],
        *[(n, _p) for n in ("coordinates", "store", "start_store")],
        ("soft", _Form),
        ("load", _Form),
        *[(n, _p) for n in ("cell_dofs", "soft_slots", "drag_slots", "theta", "node_weight")],
        ("zeta", _d * 3),
        *[(n, _p) for n in ("band_dofs", "dof_weight", "work")],
    ]


class _Balance(ctypes.Structure):
    _fields_ = [
        *[(n, _i32) for n in ("nnodes", "nfilaments", "nper")],
        *[(n, _p) for n in ("node_dofs", "reference", "nodes", "cells", "node_weight")],
        *[(n, _d * 2) for n in ("line_load", "end_force")],
        ("end_moments", _d),
        ("roller", _i32),
        ("table", _p),
        ("table_coefficients", _p),
        ("table_nx", _l),
        ("table_ny", _l),
        *[(n, _d) for n in ("table_x0", "table_y0", "table_ihx", "table_ihy")],
        ("table_sine", _i32),
        ("ncurvature", _i32),
        ("curvature_nodes", _p),
        ("work", _p),
    ]


def _address(array: np.ndarray) -> int:
    return array.ctypes.data


def _cell_kernel(form) -> int:
    """Address of the one cell kernel of a compiled dolfinx Form; NotApplicable otherwise."""
    ufcx = form.ufcx_form
    offsets = [ufcx.form_integral_offsets[i] for i in range(5)]
    if offsets[1] != 1 or offsets[4] != 1 or ufcx.form_integral_ids[0] != -1:
        raise NotApplicable("a form has integrals other than one over all cells")
    return int(_ffi.cast("uintptr_t", ufcx.form_integrals[0].tabulate_tensor_float64))


class CompiledNewton:
    """The compiled Newton solve of one `OverdampedProblem`.

    `solve` advances ``system.w`` as ``solve_checked(built.problem)`` does
    (returns the iteration count, raises `NewtonFailure`, counts shortened
    steps in ``problem.rotation_limit``); `self_check` compares one residual,
    Jacobian and section-force evaluation with dolfinx's.
    """

    def __init__(self, system, built, params, coupling=None):
        if system.mesh.comm.size > 1:
            raise NotApplicable("a distributed mesh")
        if built.step is None:
            raise NotApplicable("the step's residual is not split")
        self.system, self.built, self.params, self.coupling = system, built, params, coupling
        self.lib = library()
        problem, step = built.problem, built.step
        self.forms = {
            "residual": problem.F,
            "jacobian": problem.J,
            "step_jacobian": step.jacobian_form,
            "step_offset": step.offset_cell_form,
        }
        kernels = {name: _cell_kernel(form) for name, form in self.forms.items()}
        self.mip = params.tangent == "mip"
        msh = system.mesh
        cells = np.arange(msh.topology.index_map(1).size_local, dtype=np.int32)
        blocks = np.ascontiguousarray(system.W.dofmap.list, dtype=np.int32)
        if blocks.shape[1] != 2 or np.any(np.abs(blocks[:, 0] - blocks[:, 1]) != 1):
            raise NotApplicable("the cells do not join consecutive node blocks")
        self.cell_blocks = blocks
        geometry = msh.geometry.x[msh.geometry.dofmaps[0]]
        self.coordinates = np.ascontiguousarray(geometry.reshape(len(cells), 6))

        # The flat store: every Function the kernels read, one segment each.
        functions = {}
        for form in self.forms.values():
            for f in form._cpp_object.coefficients:
                functions.setdefault(_address(f.x.array), f.x.array)
        if self.mip:
            expression = system._mip_forces
            for f in ufl.algorithms.extract_coefficients(expression.ufl_expression):
                functions.setdefault(_address(f.x.array), f.x.array)
        self.segments = []  # (store offset, Function array)
        self.offset = {}
        size = 0
        for key, array in functions.items():
            self.segments.append((size, array))
            self.offset[key] = size
            size += array.size
        self.store = np.zeros(size)
        self.gather = {name: self._gather(form) for name, form in self.forms.items()}

        n = system.dof_count
        self.n = n
        self.iterate = self.offset[_address(system.w.x.array)]
        s = _Problem()
        s.ncells, s.nblocks = len(cells), n // 3
        self.fixed = step.fixed.astype(np.int32)
        self.rotations = np.ascontiguousarray(system.node_dofs[:, 2], dtype=np.int32)
        s.nfixed, s.nrotations = self.fixed.size, self.rotations.size
        s.coordinates, s.cell_blocks = _address(self.coordinates), _address(self.cell_blocks)
        s.fixed, s.rotations, s.store = (
            _address(self.fixed),
            _address(self.rotations),
            _address(self.store),
        )
        s.iterate = self.iterate
        for name in self.forms:
            form = getattr(s, name)
            form.kernel, form.stride = kernels[name], self.gather[name].shape[1]
            form.gather = _address(self.gather[name])
        s.mip = int(self.mip)
        if self.mip:
            self._set_up_forces(s, system, cells)
        s.potential, s.anchor = 0, -1
        if coupling is not None:
            self._set_up_potential(s, system, coupling, built)
        s.rtol, s.atol, s.xtol = params.rtol, params.atol, params.xtol
        s.max_rotation, s.max_iterations = params.max_rotation_step, params.max_iterations
        self.struct = s
        self.work = np.zeros(self.lib.ff_work_size(ctypes.byref(s)))
        s.work = _address(self.work)
        self._outputs = [self.iterate]
        if self.mip:
            self._outputs += [s.base, s.step, self.forces_offset]
        if coupling is not None:
            self._outputs += [
                self.offset[_address(coupling.grad_V.x.array)],
                self.offset[_address(coupling.hess_V.x.array)],
            ]
        self._written = [(o, a) for o, a in self.segments if o in self._outputs]
        self._counts = (ctypes.c_int32(), ctypes.c_int32(), ctypes.c_double())

    # -- set-up --------------------------------------------------------------

    def _probe(self, pack):
        """Store index of every packed coefficient: pack with each Function holding its indices."""
        saved = [array.copy() for _, array in self.segments]
        try:
            for offset, array in self.segments:
                array[:] = np.arange(offset, offset + array.size, dtype=float)
            packed = pack()
        finally:
            for (_, array), copy in zip(self.segments, saved, strict=True):
                array[:] = copy
        return np.ascontiguousarray(np.rint(packed), dtype=np.int32)

    def _gather(self, form):
        compiled = form._cpp_object

        def pack():
            packed = _cpp.fem.pack_coefficients(compiled)
            (array,) = packed.values()
            return array.reshape(array.shape[0], -1)

        return self._probe(pack)

    def _set_up_forces(self, s, system, cells) -> None:
        expression = system._mip_forces
        compiled = expression._cpp_object
        mesh_cpp = system.mesh._cpp_object
        self.forces_gather = self._probe(
            lambda: _cpp.fem.pack_coefficients(compiled, mesh_cpp, cells).reshape(len(cells), -1)
        )
        s.forces.kernel = int(
            _ffi.cast("uintptr_t", expression.ufcx_expression.tabulate_tensor_float64)
        )
        s.forces.gather, s.forces.stride = (
            _address(self.forces_gather),
            self.forces_gather.shape[1],
        )
        forces = system.section_forces
        size = expression.value_size * expression.X().shape[0]
        if size > 16:
            raise NotApplicable("the section-force expression has more than 16 values per cell")
        self.forces_offset = self.offset[_address(forces.x.array)]
        dofs = np.asarray(forces.function_space.dofmap.list, dtype=np.int32)
        bs = forces.function_space.dofmap.bs
        if dofs.shape[1] * bs != size:
            raise NotApplicable("the section forces are not one value block per cell")
        self.forces_out = np.ascontiguousarray(
            self.forces_offset + (dofs[:, :, None] * bs + np.arange(bs)).reshape(len(cells), -1),
            dtype=np.int32,
        )
        s.forces_size, s.forces_out = size, _address(self.forces_out)
        s.base = self.offset[_address(system.mip_base.x.array)]
        s.step = self.offset[_address(system.mip_step.x.array)]

    def _set_up_potential(self, s, system, coupling, built) -> None:
        s.nnodes = len(system.node_coordinates)
        self.reference = np.ascontiguousarray(system.node_coordinates[:, :2], dtype=float)
        self.node_dofs = np.ascontiguousarray(system.node_dofs, dtype=np.int32)
        s.reference, s.node_dofs = _address(self.reference), _address(self.node_dofs)
        if coupling._anchor is not None:
            s.anchor = self.offset[_address(built.w_n.x.array)]
        grad = self.offset[_address(coupling.grad_V.x.array)]
        hess = self.offset[_address(coupling.hess_V.x.array)]
        inverse_g = np.empty_like(coupling._g)
        inverse_g[coupling._g] = np.arange(len(coupling._g))
        inverse_h = np.empty_like(coupling._h)
        inverse_h[coupling._h] = np.arange(len(coupling._h))
        self.gradient_out = np.ascontiguousarray(
            grad + (inverse_g[:, None] * 2 + np.arange(2)).ravel(), dtype=np.int32
        )
        self.hessian_out = np.ascontiguousarray(
            hess + (inverse_h[:, None] * 4 + np.arange(4)).ravel(), dtype=np.int32
        )
        s.gradient_out, s.hessian_out = _address(self.gradient_out), _address(self.hessian_out)
        self._grad, self._hess = grad, hess

        def refresh():  # the coupling's own evaluation, at the store's iterate
            coupling.update(self.store[self.iterate : self.iterate + self.n])
            self.store[grad : grad + coupling.grad_V.x.array.size] = coupling.grad_V.x.array
            self.store[hess : hess + coupling.hess_V.x.array.size] = coupling.hess_V.x.array

        self._callback = ctypes.CFUNCTYPE(None)(refresh)
        self.callback_address = ctypes.cast(self._callback, ctypes.c_void_p).value

    @property
    def evaluation(self) -> str:
        """How the potential is evaluated in the loop: ``"none"``, ``"C"`` or ``"callback"``."""
        if self.coupling is None:
            return "none"
        return "C" if self._table() is not None else "callback"

    def _table(self):
        field = self.coupling.field
        if field._method(None) != "hermite_table" or patches.kernel() is None:
            return None
        return field.hermite_table

    def _prepare(self) -> None:
        """Copy the step's data into the store, pack the constants, point at the table."""
        for offset, array in self.segments:
            self.store[offset : offset + array.size] = array
        s = self.struct
        rest = self.built.step.rest_vector()
        s.step_rest = None if rest is None else _address(rest)
        self._constants = []
        for name, form in self.forms.items():
            constants = _cpp.fem.pack_constants(form._cpp_object)
            self._constants.append(constants)
            getattr(s, name).constants = _address(constants) if constants.size else None
        if self.mip:
            constants = _cpp.fem.pack_constants(self.system._mip_forces._cpp_object)
            self._constants.append(constants)
            s.forces.constants = _address(constants) if constants.size else None
        if self.coupling is not None:
            table = self._table()
            if table is None:
                s.potential, s.callback = 2, self.callback_address
            else:
                s.potential = 1
                s.table = ctypes.cast(patches.kernel(), ctypes.c_void_p).value
                s.table_coefficients = table._address
                nx, ny, x0, y0, ihx, ihy, sine = table._constants
                s.table_nx, s.table_ny, s.table_x0, s.table_y0 = nx, ny, x0, y0
                s.table_ihx, s.table_ihy, s.table_sine = ihx, ihy, sine

    def _write_back(self) -> None:
        for offset, array in self._written:
            array[:] = self.store[offset : offset + array.size]
        if self.coupling is not None:
            self.coupling._last = None  # V itself was not refreshed: re-evaluate on use

    # -- the solve -----------------------------------------------------------

    def solve(self) -> int:
        """Newton from the current ``system.w``; the iteration count, or NewtonFailure."""
        self._prepare()
        iterations, limited, fnorm = self._counts
        reason = self.lib.ff_newton(
            ctypes.byref(self.struct),
            ctypes.addressof(iterations),
            ctypes.addressof(limited),
            ctypes.addressof(fnorm),
        )
        self._write_back()
        self.built.problem.rotation_limit.count += limited.value
        if reason <= 0:
            raise NewtonFailure("compiled", reason, iterations.value, fnorm.value)
        return iterations.value

    def self_check(self, tolerance: float = 1e-12) -> str | None:
        """One residual, Jacobian and section-force evaluation against dolfinx's.

        At the current state and step data: None if they agree to ``tolerance``
        relative to their largest entry, else what differs. Leaves the state as it was.
        """
        system, problem, step = self.system, self.built.problem, self.built.step
        state = system.w.x.array.copy()
        step.refresh()
        if self.mip:
            system.mip_base.x.array[:] = state
            system.mip_step.x.array[:] = 0.0
            system.update_section_forces()
        x = problem.x.copy()
        x.array[:] = state
        b = x.duplicate()
        problem.solver.computeFunction(x, b)
        problem.solver.computeJacobian(x, problem.A, problem.A)
        reference_F = b.array.copy()
        aij = problem.A.convert("aij", PETSc.Mat())  # a copy: SNES keeps its block matrix
        reference_J = scipy.sparse.csr_matrix(aij.getValuesCSR()[::-1], shape=(self.n, self.n))
        aij.destroy()
        nb = self.n // 3
        F, D, L, U = np.zeros(self.n), np.zeros(9 * nb), np.zeros(9 * nb), np.zeros(9 * nb)
        self._prepare()
        self.lib.ff_assemble(ctypes.byref(self.struct), *map(_address, (F, D, L, U)))
        J = _block_tridiagonal(D, L, U, nb)
        problems = []
        scale_J = abs(reference_J).max()
        scale_F = max(np.abs(reference_F).max(), scale_J * np.abs(state).max())
        difference = abs(J - reference_J).max()
        if difference > tolerance * scale_J:
            problems.append(f"Jacobian differs by {difference:.2e}")
        if np.abs(F - reference_F).max() > tolerance * scale_F:
            problems.append(f"residual differs by {np.abs(F - reference_F).max():.2e}")
        if self.mip:
            reference = system.section_forces.x.array.copy()
            self.lib.ff_section_forces(ctypes.byref(self.struct))
            offset = self.forces_offset
            mine = self.store[offset : offset + reference.size]
            if np.abs(mine - reference).max() > tolerance * max(np.abs(reference).max(), 1e-300):
                problems.append(f"section forces differ by {np.abs(mine - reference).max():.2e}")
        system.w.x.array[:] = state
        if self.coupling is not None:
            self.coupling._last = None
            self.coupling.update(state)
        return "; ".join(problems) or None


class CompiledBandedImpulse:
    r"""The banded thermal impulse of ``implicit_euler_gibbs`` in C (Eq. (D19)).

    What `fenics_filament.physics.step_noise._banded_impulse` computes with dolfinx
    and scipy, in one call: `A = C + \tfrac12 hK_{soft}` and the start state's
    `A_0` in LAPACK's lower band storage (K_soft from the FFCx kernel of the
    stepper's own compiled form ``soft_form``, summed over cells in dolfinx's
    order; the lumped drag of Eq. (D3)), their banded Cholesky factors (the
    factor of ``scipy.linalg.cholesky_banded``, to round-off), the
    per-element loads' impulse from the kernel of ``load_form``, and the
    recoloured impulse `L\,L_0^{-1}b_0` written as the nodal load density.

    ``start``: the Functions whose values `A_0` replaces, and by what (a
    callable of no argument giving the array). Raises NotApplicable where the
    forms are not one cell integral or the dofs are not node blocks.
    """

    def __init__(self, system, soft_form, load_form, band, start, zeta, node_weight, theta_dofs):
        if system.mesh.comm.size > 1:
            raise NotApplicable("a distributed mesh")
        self.lib = library()
        band_dofs, band_index, bandwidth, dof_weight = band
        self.forms = {"soft": soft_form, "load": load_form}
        kernels = {name: _cell_kernel(form) for name, form in self.forms.items()}
        msh = system.mesh
        blocks = np.asarray(system.W.dofmap.list, dtype=np.int64)
        node_dofs = np.asarray(system.node_dofs)
        if blocks.shape[1] != 2 or not np.array_equal(
            node_dofs, 3 * (node_dofs[:, :1] // 3) + np.arange(3)
        ):
            raise NotApplicable("the dofs are not node blocks")
        ncells = len(blocks)
        geometry = msh.geometry.x[msh.geometry.dofmaps[0]]
        self.coordinates = np.ascontiguousarray(geometry.reshape(ncells, 6))
        self.cell_dofs = np.ascontiguousarray(
            (3 * blocks[:, :, None] + np.arange(3)).reshape(ncells, 6), dtype=np.int32
        )
        ld = bandwidth + 1
        rows = band_index[self.cell_dofs][:, :, None]
        cols = band_index[self.cell_dofs][:, None, :]
        keep = (rows >= 0) & (cols >= 0) & (rows >= cols)
        self.soft_slots = np.ascontiguousarray(
            np.where(keep, cols * ld + (rows - cols), -1).reshape(ncells, 36), dtype=np.int32
        )
        nodes = band_index[node_dofs]  # (nnodes, 3)
        slots = []
        for p, q in ((0, 0), (1, 1), (1, 0), (2, 2)):
            i, j = nodes[:, p], nodes[:, q]
            both = (i >= 0) & (j >= 0)
            slots.append(np.where(both, np.minimum(i, j) * ld + np.abs(i - j), -1))
        self.drag_slots = np.ascontiguousarray(np.stack(slots, axis=1), dtype=np.int32)
        self.band_dofs = np.ascontiguousarray(band_dofs, dtype=np.int32)
        self.dof_weight = np.ascontiguousarray(dof_weight, dtype=float)
        self.node_weight = np.ascontiguousarray(node_weight, dtype=float)
        self.theta_dofs = np.asarray(theta_dofs)
        self.theta = np.zeros(len(self.theta_dofs))

        functions = {}
        for form in self.forms.values():
            for f in form._cpp_object.coefficients:
                functions.setdefault(_address(f.x.array), f.x.array)
        self.segments, offset, size = [], {}, 0
        for key, array in functions.items():
            self.segments.append((size, array))
            offset[key] = size
            size += array.size
        self.store, self.start_store = np.zeros(size), np.zeros(size)
        self.start = [(offset[_address(f.x.array)], f.x.array.size, value) for f, value in start]
        self.gather = {name: self._gather(form) for name, form in self.forms.items()}

        s = _BandNoise()
        s.ncells, s.ndofs, s.m, s.bandwidth = ncells, system.dof_count, len(band_dofs), bandwidth
        s.nnodes = len(self.theta_dofs)
        s.coordinates, s.store = _address(self.coordinates), _address(self.store)
        s.start_store = _address(self.start_store)
        for name in self.forms:
            form = getattr(s, name)
            form.kernel, form.stride = kernels[name], self.gather[name].shape[1]
            form.gather = _address(self.gather[name])
        s.cell_dofs, s.soft_slots = _address(self.cell_dofs), _address(self.soft_slots)
        s.drag_slots, s.theta = _address(self.drag_slots), _address(self.theta)
        s.node_weight, s.band_dofs = _address(self.node_weight), _address(self.band_dofs)
        s.dof_weight = _address(self.dof_weight)
        s.zeta[:] = [float(z) for z in zeta]
        self.struct = s
        self.work = np.zeros(self.lib.ff_band_work_size(ctypes.byref(s)))
        s.work = _address(self.work)

    def _gather(self, form):
        """Store index of every packed coefficient of ``form``, as `CompiledNewton._probe`."""
        saved = [array.copy() for _, array in self.segments]
        try:
            for offset, array in self.segments:
                array[:] = np.arange(offset, offset + array.size, dtype=float)
            (packed,) = _cpp.fem.pack_coefficients(form._cpp_object).values()
        finally:
            for (_, array), copy in zip(self.segments, saved, strict=True):
                array[:] = copy
        return np.ascontiguousarray(np.rint(packed.reshape(packed.shape[0], -1)), dtype=np.int32)

    def impulse(self, w_n: np.ndarray, h: float, thermal: np.ndarray) -> int:
        """Replace ``thermal`` (the nodal thermal load, FDT part set) by the (sub)step's whole
        thermal load density; ``w_n`` the start state. 0, or 1 (2) if A (A_0) is not
        positive definite."""
        store, start = self.store, self.start_store
        for offset, array in self.segments:
            store[offset : offset + array.size] = array
        start[:] = store
        for offset, size, value in self.start:
            start[offset : offset + size] = value()
        np.take(w_n, self.theta_dofs, out=self.theta)
        s = self.struct
        self._constants = []
        for name, form in self.forms.items():
            constants = _cpp.fem.pack_constants(form._cpp_object)
            self._constants.append(constants)
            getattr(s, name).constants = _address(constants) if constants.size else None
        return self.lib.ff_banded_impulse(ctypes.byref(s), h, _address(thermal))


class CompiledQuasiStaticBalance:
    """`QuasiStaticBalance.axial_force` and the transverse curvature in one C call (Eq. (D19)).

    For `fenics_filament.physics.step_noise.set_reference_tension` in a potential whose
    evaluation is ``hermite_table`` (its C kernel, by address) and supports that make the
    balance determinate: the field's gradient and Hessian at the nodes of the state
    (times the coupling's ``scale``), the curvature `t_2 . grad grad V t_2` per node and the
    axial force `N_e` per element, as the numpy path computes them (to round-off).
    Raises NotApplicable otherwise.
    """

    def __init__(self, balance, table, curvature_nodes):
        if not balance.determinate:
            raise NotApplicable("the balance is not determinate")
        if table is None or patches.kernel() is None:
            raise NotApplicable("the potential is not a hermite_table with its C kernel")
        self.lib = library()
        system = balance._system
        self.table = table  # kept alive: the kernel reads its coefficients
        self.node_dofs = np.ascontiguousarray(balance.node_dofs, dtype=np.int32)
        self.reference = np.ascontiguousarray(system.node_coordinates[:, :2], dtype=float)
        self.nodes = np.ascontiguousarray(balance._nodes, dtype=np.int32)
        self.cells = np.ascontiguousarray(balance._cells, dtype=np.int32)
        self.node_weight = np.ascontiguousarray(balance.node_weight, dtype=float)
        self.curvature_nodes = np.ascontiguousarray(curvature_nodes, dtype=np.int32)
        s = _Balance()
        s.nnodes, (s.nfilaments, s.nper) = len(self.node_dofs), self.nodes.shape
        s.node_dofs, s.reference = _address(self.node_dofs), _address(self.reference)
        s.nodes, s.cells = _address(self.nodes), _address(self.cells)
        s.node_weight = _address(self.node_weight)
        s.line_load[:] = [float(x) for x in balance.line_load]
        s.end_force[:] = [float(x) for x in balance.end_force]
        s.end_moments, s.roller = float(balance.end_moments), int(balance.roller)
        s.table = ctypes.cast(patches.kernel(), ctypes.c_void_p).value
        s.table_coefficients = table._address
        nx, ny, x0, y0, ihx, ihy, sine = table._constants
        s.table_nx, s.table_ny, s.table_x0, s.table_y0 = nx, ny, x0, y0
        s.table_ihx, s.table_ihy, s.table_sine = ihx, ihy, sine
        s.ncurvature, s.curvature_nodes = len(self.curvature_nodes), _address(self.curvature_nodes)
        self.work = np.zeros(9 * s.nnodes + 2 * s.nper)
        s.work = _address(self.work)
        self.struct = s
        self.tension = np.zeros(self.cells.size)

    def evaluate(self, w: np.ndarray, scale: float, curvature: np.ndarray) -> np.ndarray:
        """N_e per DG0 dof of the state ``w`` (a W dof array); the curvature per P1 dof
        of ``curvature`` written in place. The returned array is reused by the next call."""
        w = np.ascontiguousarray(w, dtype=float)
        self.lib.ff_quasi_static(
            ctypes.byref(self.struct), _address(w), scale, _address(self.tension),
            _address(curvature),
        )  # fmt: skip
        return self.tension


def _block_tridiagonal(D, L, U, nb: int) -> scipy.sparse.csr_matrix:
    """The sparse matrix of 3 × 3 blocks D (i, i), L (i, i − 1), U (i, i + 1)."""
    rows, cols, values = [], [], []
    i, j = np.meshgrid(np.arange(3), np.arange(3), indexing="ij")
    for blocks, shift in ((D, 0), (L, -1), (U, 1)):
        for b in range(max(0, -shift), nb - max(0, shift)):
            rows.append(3 * b + i.ravel())
            cols.append(3 * (b + shift) + j.ravel())
            values.append(blocks[9 * b : 9 * b + 9])
    n = 3 * nb
    rows, cols, values = map(np.concatenate, (rows, cols, values))
    return scipy.sparse.csr_matrix((values, (rows, cols)), shape=(n, n))


def compiled_newton(system, built, params, coupling=None):
    """(CompiledNewton, None), or (None, why it does not apply)."""
    try:
        return CompiledNewton(system, built, params, coupling), None
    except NotApplicable as reason:
        return None, str(reason)
