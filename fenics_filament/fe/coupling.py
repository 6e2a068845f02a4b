r"""Coupling of a filament system to a quenched random potential (paper, section VI.B).

The potential's virtual work, Eq. eq:sim_virtual_work_pot, is added to the
residual as `+\,s\int \nabla V(\mathbf r)\cdot\delta\mathbf r\,ds` and its
consistent linearisation `s\int \delta\mathbf r\cdot(\nabla\nabla V)\,\Delta\mathbf u\,ds`
to the Jacobian (pure UFL in `fenics_filament.forms.potential`), with
`s` = `PotentialCoupling.scale` (a Constant, default 1, that a
static solve may ramp).

Quadrature: the paper's trapezoidal rule per element (``system.dx_nodal``,
the two-point GLL rule). The field enters through P1 Functions holding V, ∇V
and ∇∇V at the nodes; at the GLL points (the nodes) their interpolants are the
exact nodal values, so the assembled force is exactly
`\sum_i w_i \nabla V(\mathbf X_i + \mathbf u_i)\cdot\mathbf v_i` with
trapezoidal weights `w_i`, and it is the exact gradient of the assembled
energy `\sum_i w_i V(\mathbf X_i + \mathbf u_i)` (tested by finite
differences in ``tests/test_potential_coupling.py``).

Before every residual assembly the Functions are refreshed from the current
Newton iterate (`PotentialCoupling.update`): the SNES hook that calls it
is attached by the problem builder, `fenics_filament.fe.problem`.

Node ↔ dof maps come from `FilamentSystem` (``node_dofs`` from the
collapsed component spaces, ``nodes_of`` by coordinates): nothing assumes an
interleaved layout of W. The system's mesh lives on one process (``COMM_SELF``,
see `fenics_filament.fe.system`).
"""

from mpi4py import MPI  # noqa: F401  (loads MPI before dolfinx)

import numpy as np
import ufl
from dolfinx import default_scalar_type, fem

from fenics_filament.fe.system import FilamentSystem
from fenics_filament.forms import potential as potential_forms
from fenics_filament.potentials import RandomField


class PotentialCoupling:
    """The potential's virtual work on a `FilamentSystem` in one field.

    Attributes: ``scale`` (Constant multiplying the residual, the Jacobian and the
    energy), ``V``, ``grad_V``, ``hess_V`` (P1 Functions at the nodes), ``field``
    (the `RandomField`; `set_field` swaps it, e.g. per realisation),
    ``evaluations`` (number of field evaluations so far).
    """

    def __init__(self, system: FilamentSystem, field: RandomField):
        self.system = system
        self.field = field
        msh = system.mesh
        W = system.W
        self.scale = fem.Constant(msh, default_scalar_type(1.0))

        # Coefficient spaces: P1 scalar, vector and tensor.
        self.V = fem.Function(fem.functionspace(msh, ("Lagrange", 1)), name="potential")
        self.grad_V = fem.Function(fem.functionspace(msh, ("Lagrange", 1, (2,))), name="grad_V")
        self.hess_V = fem.Function(fem.functionspace(msh, ("Lagrange", 1, (2, 2))), name="hess_V")

        # Node of each dof block of the coefficient spaces (system.node_dofs numbering).
        self._v = system.nodes_of(self.V.function_space)
        self._g = system.nodes_of(self.grad_V.function_space)
        self._h = system.nodes_of(self.hess_V.function_space)
        self._last = None  # nodal positions of the last evaluation
        self.evaluations = 0
        # Midpoint evaluation (the time step of a scheme whose potential_at_midpoint,
        # fenics_filament.schemes, e.g. the split midpoint): the field is taken at
        # r((w_n + w)/2), whose derivative in w carries a factor ½.
        self._anchor = None
        self.jacobian_factor = fem.Constant(msh, default_scalar_type(1.0))

        dx = system.dx_nodal
        v, _ = system.test_functions()
        dw = ufl.TrialFunction(W)
        du = ufl.as_vector((dw[0], dw[1]))
        self._residual = self.scale * potential_forms.potential_residual(self.grad_V, v, dx)
        self._jacobian = (
            self.scale
            * self.jacobian_factor
            * potential_forms.potential_jacobian(self.hess_V, v, du, dx)
        )
        self._energy = fem.form(self.scale * potential_forms.potential_energy(self.V, dx))
        self.update(system.w.x.array)

    # -- forms ---------------------------------------------------------------

    def residual(self) -> ufl.Form:
        """``+scale ∫ ∇V(r)·δr ds``: add it to the residual F."""
        return self._residual

    def jacobian(self) -> ufl.Form:
        """``scale ∫ δr·(∇∇V) Δu ds``: add it to ``ufl.derivative(F_rest, w, dw)``."""
        return self._jacobian

    # -- state ---------------------------------------------------------------

    def evaluate_at_midpoint(self, w_n: fem.Function) -> None:
        r"""From now on evaluate the field at the midpoint of ``w_n`` and the iterate.

        The work term becomes `\int \nabla V(\mathbf r_{n+1/2})\cdot\delta\mathbf r\,ds`
        and its tangent carries the factor ½ of `\partial\mathbf r_{n+1/2}/\partial w`.
        """
        self._anchor = w_n
        self.jacobian_factor.value = 0.5
        self._last = None

    def update(self, x) -> None:
        """Refresh V, ∇V, ∇∇V at the nodal positions of ``x`` (PETSc Vec or W dof array).

        With `evaluate_at_midpoint`, at the positions of ``(w_n + x)/2``.
        """
        array = x.array_r if hasattr(x, "array_r") else np.asarray(x)
        if self._anchor is not None:
            array = 0.5 * (array + self._anchor.x.array)
        points = self.system.nodal_positions(array)
        if self._last is not None and np.array_equal(points, self._last):
            return
        V, grad, hess = self.field.evaluate(points)
        self.V.x.array[:] = V[self._v]
        self.grad_V.x.array[:] = grad[self._g].ravel()
        self.hess_V.x.array[:] = hess[self._h].reshape(len(self._h), 4).ravel()
        self._last = points
        self.evaluations += 1

    def set_field(self, field: RandomField) -> None:
        """Use another realisation; re-evaluates at the current state."""
        self.field = field
        self._last = None
        self.update(self.system.w.x.array)

    def energy(self) -> float:
        """``scale ∫ V(r) ds`` (trapezoidal rule) at the current state ``system.w``."""
        self.update(self.system.w.x.array)
        return float(fem.assemble_scalar(self._energy))
