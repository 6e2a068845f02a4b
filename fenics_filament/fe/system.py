"""The finite element filament system: mesh, spaces, supports and form pieces.

A *system* is one or more straight filaments (the paper's "five filaments
per system") on one interval mesh embedded in the plane, each filament its
own connected component. The mesh lives on one MPI process
(``MPI.COMM_SELF`` by default): ensembles are parallel over systems, not
over the elements of a 400-element filament.

Unknowns are P1 (u_x, u_y, θ) in one blocked space. The pieces of the
weak form come from `fenics_filament.forms.reissner`; the solvers in
`fenics_filament.fe.problem` puts them together.
"""

from dataclasses import dataclass

from mpi4py import MPI

import basix.ufl
import numpy as np
import ufl
from dolfinx import default_scalar_type, fem, mesh

from fenics_filament.forms import reissner
from fenics_filament.scene import Filament, Supports

#: Facet (vertex) tags of the filament ends.
LEFT, RIGHT = 1, 2

#: One-point rule for the elastic energy (reduced integration, see forms/reissner.py).
REDUCED = {"quadrature_degree": 0}
#: Two-point nodal (trapezoidal) rule per element.
NODAL = {"quadrature_degree": 1, "quadrature_rule": "GLL"}


def filament_mesh(filament: Filament, comm=MPI.COMM_SELF) -> mesh.Mesh:
    """Interval mesh in the plane with ``filament.count`` straight filaments.

    Filament ``i`` runs from ``origin + (0, i·spacing)`` to
    ``origin + (L0, i·spacing)``, divided into ``filament.elements``
    equal elements.
    """
    n, count = filament.elements, filament.count
    x0 = filament.origin[0]
    s = np.linspace(0.0, filament.length, n + 1)
    points = np.concatenate(
        [np.column_stack([x0 + s, np.full_like(s, filament.line_y(i))]) for i in range(count)]
    )
    cells = np.concatenate(
        [np.column_stack([np.arange(n), np.arange(1, n + 1)]) + i * (n + 1) for i in range(count)]
    ).astype(np.int64)
    element = basix.ufl.element("Lagrange", "interval", 1, shape=(2,))
    if comm.rank != 0:
        points, cells = np.empty((0, 2)), np.empty((0, 2), dtype=np.int64)
    return mesh.create_mesh(comm, cells, element, points)


@dataclass(frozen=True)
class EndDofs:
    """Indices into the solution array of the (u_x, u_y, θ) dofs at one end."""

    ux: int
    uy: int
    theta: int


class FilamentSystem:
    """Filaments, their P1 (u_x, u_y, θ) unknowns and the beam's form pieces.

    Physical parameters are `dolfinx.fem.Constant` objects so that the
    compiled forms survive a change of EA, GA_s, EI or of the load factor.
    """

    def __init__(self, filament: Filament, supports: Supports, comm=MPI.COMM_SELF):
        self.filament = filament
        self.supports = supports
        self.mesh = filament_mesh(filament, comm)
        msh = self.mesh
        tdim = msh.topology.dim
        msh.topology.create_connectivity(tdim - 1, tdim)

        self.W = fem.functionspace(msh, ("Lagrange", 1, (3,)))
        self.w = fem.Function(self.W, name="state")  # (u_x, u_y, θ)

        # Ends: exterior vertices at s = 0 (left) and s = L0 (right).
        x0 = filament.origin[0]
        left = mesh.locate_entities_boundary(msh, 0, lambda x: np.isclose(x[0], x0))
        right = mesh.locate_entities_boundary(
            msh, 0, lambda x: np.isclose(x[0], x0 + filament.length)
        )
        facets = np.concatenate([left, right]).astype(np.int32)
        tags = np.concatenate([np.full(len(left), LEFT), np.full(len(right), RIGHT)])
        order = np.argsort(facets)
        self.end_tags = mesh.meshtags(msh, 0, facets[order], tags[order].astype(np.int32))
        self.left_ends = self._sorted_by_filament(left)
        self.right_ends = self._sorted_by_filament(right)

        # Parameters.
        def constant(value):
            return fem.Constant(msh, default_scalar_type(value))

        self.EA = constant(filament.axial_stiffness)
        self.GAs = constant(filament.shear_stiffness)
        self.EI = constant(filament.bending_stiffness)
        self.load_factor = constant(1.0)  # scales the end loads
        self.body_factor = constant(1.0)  # scales the line load
        self.line_load = fem.Constant(msh, np.array(filament.line_load, dtype=default_scalar_type))
        self.t0 = ufl.as_vector((1.0, 0.0))

        # End loads (F_x, F_y, M) as cell-wise constants read on the end vertices;
        # two functions, so that a one-element filament can carry both.
        Q = fem.functionspace(msh, ("DG", 0, (3,)))
        self.left_load = fem.Function(Q, name="left_load")
        self.right_load = fem.Function(Q, name="right_load")
        self._set_end_load(self.left_load, left, supports.left)
        self._set_end_load(self.right_load, right, supports.right)

        self.bcs = self._dirichlet_bcs(left, supports.left) + self._dirichlet_bcs(
            right, supports.right
        )

        # MIP Newton (forms/reissner.py, elastic_jacobian_mip): the section
        # forces at the integration point and the state they are linearised at.
        S = fem.functionspace(msh, ("DG", 0, (2,)))
        self.section_forces = fem.Function(S, name="section_forces")
        self.mip_base = fem.Function(self.W)
        self.mip_step = fem.Function(self.W)
        u_base, theta_base = self.split(self.mip_base)
        self._mip_forces = fem.Expression(
            reissner.linearised_section_forces(
                u_base, theta_base, self.mip_base, self.mip_step, self.t0, self.EA, self.GAs
            ),
            S.element.interpolation_points,
        )
        cell_map = msh.topology.index_map(msh.topology.dim)
        self._all_cells = np.arange(cell_map.size_local + cell_map.num_ghosts, dtype=np.int32)

        # Measures.
        self.dx_reduced = ufl.Measure("dx", domain=msh, metadata=REDUCED)
        self.dx_nodal = ufl.Measure("dx", domain=msh, metadata=NODAL)
        self.ds = ufl.Measure("ds", domain=msh, subdomain_data=self.end_tags)

        # Nodal maps: node j of the collapsed component spaces carries
        # (u_x, u_y, θ) at W dofs node_dofs[j]; node_coordinates[j] is its
        # reference position X.
        maps, coords = [], []
        for i in range(3):
            V_i, map_i = self.W.sub(i).collapse()
            maps.append(np.asarray(map_i).ravel())
            coords.append(V_i.tabulate_dof_coordinates()[:, :2])
        if not all(np.allclose(coords[0], c) for c in coords[1:]):
            raise RuntimeError("collapsed component spaces do not share their node order")
        self.node_dofs = np.stack(maps, axis=1)
        self.node_coordinates = coords[0]

        # Output spaces (vector displacement, scalar rotation) and their node maps.
        self.V_u = fem.functionspace(msh, ("Lagrange", 1, (2,)))
        self.V_theta = fem.functionspace(msh, ("Lagrange", 1))
        self._u_nodes = self.nodes_of(self.V_u)
        self._theta_nodes = self.nodes_of(self.V_theta)

    # -- set-up helpers ------------------------------------------------------

    def _sorted_by_filament(self, vertices) -> list[EndDofs]:
        """End dofs per filament, ordered by the filament's y position."""
        y = self.mesh.geometry.x[:, 1]
        v_to_geom = _vertex_to_geometry(self.mesh)
        ends = []
        for v in sorted(vertices, key=lambda v: y[v_to_geom[v]]):
            dofs = [
                int(fem.locate_dofs_topological(self.W.sub(i), 0, np.array([v], dtype=np.int32))[0])
                for i in range(3)
            ]
            ends.append(EndDofs(*dofs))
        return ends

    def _set_end_load(self, load: fem.Function, vertices, support) -> None:
        msh = self.mesh
        v_to_c = msh.topology.connectivity(0, 1)
        values = np.array([*support.force, support.moment])
        for v in vertices:
            for c in v_to_c.links(v):
                dofs = load.function_space.dofmap.cell_dofs(c)
                bs = load.function_space.dofmap.bs
                for d in dofs:
                    load.x.array[d * bs : (d + 1) * bs] = values
        load.x.scatter_forward()

    def _dirichlet_bcs(self, vertices, support) -> list[fem.DirichletBC]:
        bcs = []
        vertices = np.asarray(vertices, dtype=np.int32)
        for i, fixed in enumerate(support.constrained):
            if fixed:
                dofs = fem.locate_dofs_topological(self.W.sub(i), 0, vertices)
                bcs.append(fem.dirichletbc(default_scalar_type(0.0), dofs, self.W.sub(i)))
        return bcs

    @property
    def dof_count(self) -> int:
        """Number of dofs of the state ``w`` (all on this process)."""
        return self.W.dofmap.index_map.size_local * self.W.dofmap.index_map_bs

    def nodes_of(self, space: fem.FunctionSpace) -> np.ndarray:
        """For each dof block of a P1 ``space`` on this mesh, its node index.

        ``f.x.array.reshape(-1, bs)[b]`` holds the value at node
        ``nodes_of(space)[b]``, where nodes are numbered as `node_dofs`.
        Found by matching coordinates, so no numbering is assumed to agree.
        """
        return _match_nodes(self.node_coordinates, space.tabulate_dof_coordinates())

    def nodal_positions(self, x=None) -> np.ndarray:
        """Current positions X + u of all nodes (numbered as `node_dofs`), (N, 2).

        ``x``: a W dof array (default: the state ``w``).
        """
        x = self.w.x.array if x is None else x
        return self.node_coordinates + x[self.node_dofs[:, :2]]

    # -- form pieces ---------------------------------------------------------

    def split(self, w=None):
        """(u, θ) of a state function (default: the current state)."""
        w = self.w if w is None else w
        return ufl.as_vector((w[0], w[1])), w[2]

    def test_functions(self):
        """(v, η): virtual displacement and rotation."""
        q = ufl.TestFunction(self.W)
        return ufl.as_vector((q[0], q[1])), q[2]

    def elastic_residual(self):
        """Internal virtual work of the Reissner beam (reduced integration)."""
        u, theta = self.split()
        v, eta = self.test_functions()
        return reissner.elastic_residual(
            u, theta, v, eta, self.t0, self.EA, self.GAs, self.EI, self.dx_reduced
        )

    def elastic_jacobian(self):
        """Tangent of `elastic_residual` for the MIP Newton method.

        `fenics_filament.fe.problem.newton_problem` attaches the section
        force update it needs (`update_section_forces`); the
        converged solution is the same as with UFL's derivative, reached in a
        fraction of the iterations after large rotation steps.
        """
        u, theta = self.split()
        v, eta = self.test_functions()
        dw = ufl.TrialFunction(self.W)
        return reissner.elastic_jacobian_mip(
            u,
            theta,
            v,
            eta,
            self.w,
            dw,
            self.t0,
            self.EA,
            self.GAs,
            self.EI,
            self.section_forces,
            self.dx_reduced,
        )

    def update_section_forces(self) -> None:
        """MIP section forces from the strains at ``mip_base`` linearised by ``mip_step``.

        Called by the SNES update hook of `fenics_filament.fe.problem`, once
        per Newton iteration: the C++ interpolation is called directly, because
        ``Function.interpolate`` builds its ``singledispatch`` dispatcher anew on
        every call (about 20 µs, more than the interpolation itself at 40
        elements; docs/throughput.md).
        """
        self.section_forces._cpp_object.interpolate_expr(
            self._mip_forces._cpp_object, self._all_cells, self._all_cells
        )

    def end_load_work(self):
        """Virtual work of the end forces and moments, times ``load_factor``.

        None when no end carries a load.
        """
        v, eta = self.test_functions()
        terms = [
            reissner.end_load_work(load, v, eta, self.ds(tag))
            for support, load, tag in (
                (self.supports.left, self.left_load, LEFT),
                (self.supports.right, self.right_load, RIGHT),
            )
            if any(support.force) or support.moment
        ]
        if not terms:
            return None
        return self.load_factor * sum(terms[1:], terms[0])

    def body_load_work(self):
        """Virtual work of the dead line load, times ``body_factor``; None without one."""
        if not any(self.filament.line_load):
            return None
        v, _ = self.test_functions()
        return self.body_factor * reissner.line_load_work(self.line_load, v, self.dx_nodal)

    def external_work(self):
        """Virtual work of all external loads (end loads and line load); None without any."""
        terms = [t for t in (self.end_load_work(), self.body_load_work()) if t is not None]
        return sum(terms[1:], terms[0]) if terms else None

    def stored_energy(self):
        """Elastic energy functional (a UFL form of rank 0)."""
        u, theta = self.split()
        density = reissner.stored_energy_density(u, theta, self.t0, self.EA, self.GAs, self.EI)
        return density * self.dx_reduced

    # -- results -------------------------------------------------------------

    def end_state(self, ends: list[EndDofs]) -> np.ndarray:
        """(u_x, u_y, θ) at the given ends, one row per filament."""
        a = self.w.x.array
        return np.array([[a[e.ux], a[e.uy], a[e.theta]] for e in ends])

    def excess_length(self) -> np.ndarray:
        """ΔL = −u_x(L0) at each filament's right end (docs/conventions.md), minus u_x(0)."""
        left, right = self.end_state(self.left_ends), self.end_state(self.right_ends)
        return -(right[:, 0] - left[:, 0])

    def centreline(self, index: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Nodes of filament ``index`` ordered by arclength: (s, r, θ).

        ``s`` the reference arclength, ``r`` the current positions X + u (N, 2),
        ``θ`` the rotations.
        """
        X = self.node_coordinates
        y_ref = self.filament.line_y(index)
        mine = np.flatnonzero(np.isclose(X[:, 1], y_ref))
        mine = mine[np.argsort(X[mine, 0])]
        values = self.w.x.array[self.node_dofs[mine]]
        s = X[mine, 0] - self.filament.origin[0]
        return s, X[mine] + values[:, :2], values[:, 2]

    def centrelines(self) -> list[np.ndarray]:
        """Current centreline (nodal polygon, (n+1, 2)) of each filament, ordered by y."""
        return [self.centreline(i)[1] for i in range(self.filament.count)]

    def reference_centrelines(self) -> list[np.ndarray]:
        """Straight reference centreline of each filament."""
        out = []
        for i in range(self.filament.count):
            s, _, _ = self.centreline(i)
            y = self.filament.line_y(i)
            out.append(np.column_stack([self.filament.origin[0] + s, np.full_like(s, y)]))
        return out

    def geometric_excess_length(self) -> np.ndarray:
        """Contour length minus end-to-end x projection of each filament's polygon.

        The ΔL of the inextensible theory (Eq. contour-length): unlike
        `excess_length` it leaves out the axial stretch (−τL0/EA under a
        tension τ, 1.2e-7 µm for the paper's filament at τ = 0.006 pN). Per
        segment |d| − d_x = d_y² / (|d| + d_x), free of cancellation.
        """
        out = []
        for line in self.centrelines():
            d = np.diff(line, axis=0)
            length = np.hypot(d[:, 0], d[:, 1])
            out.append(np.sum(d[:, 1] ** 2 / (length + d[:, 0])))
        return np.array(out)

    def output_functions(self):
        """Displacement (vector P1) and rotation (P1) Functions for XDMF."""
        u = fem.Function(self.V_u, name="displacement")
        theta = fem.Function(self.V_theta, name="rotation")
        a = self.w.x.array
        u.x.array[:] = a[self.node_dofs[self._u_nodes, :2]].ravel()
        theta.x.array[:] = a[self.node_dofs[self._theta_nodes, 2]]
        return u, theta


def _match_nodes(reference: np.ndarray, other: np.ndarray) -> np.ndarray:
    """For each row of ``other`` (coordinates), the index of the same point in ``reference``."""
    other = other[:, : reference.shape[1]]
    ref_order = np.lexsort(reference.T[::-1])
    other_order = np.lexsort(other.T[::-1])
    if not np.allclose(reference[ref_order], other[other_order]):
        raise RuntimeError("node sets differ")
    out = np.empty(len(other), dtype=np.int64)
    out[other_order] = ref_order
    return out


def _vertex_to_geometry(msh: mesh.Mesh) -> np.ndarray:
    """Map from vertex index to row of ``msh.geometry.x`` (P1 geometry)."""
    tdim = msh.topology.dim
    msh.topology.create_connectivity(tdim, 0)
    c_to_v = msh.topology.connectivity(tdim, 0)
    dofmap = msh.geometry.dofmaps[0]
    n_vertices = msh.topology.index_map(0).size_local + msh.topology.index_map(0).num_ghosts
    out = np.empty(n_vertices, dtype=np.int64)
    for c in range(dofmap.shape[0]):
        out[c_to_v.links(c)] = dofmap[c]
    return out


def filament_results(system: FilamentSystem) -> list[dict]:
    """Per filament: right-end displacement, rotation, excess lengths.

    ``excess_length`` is ΔL = −(u_x(L0) − u_x(0)), which includes the axial
    stretch; ``excess_length_geometric`` the contour length minus the
    end-to-end projection (the inextensible theory's ΔL).
    """
    right = system.end_state(system.right_ends)
    excess = system.excess_length()
    geometric = system.geometric_excess_length()
    return [
        {
            "right_end_displacement": [float(ux), float(uy)],
            "right_end_rotation": float(th),
            "excess_length": float(dl),
            "excess_length_geometric": float(dg),
        }
        for (ux, uy, th), dl, dg in zip(right, excess, geometric, strict=True)
    ]
