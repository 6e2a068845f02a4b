"""Output of a potential with its filaments: the paper's Fig. 1 view.

- ``field.xdmf``: V (P1) and the force −∇V (P1 vector) on a triangle mesh of the
  box (``dolfinx.mesh.create_rectangle`` on ``COMM_SELF``), values evaluated
  exactly at the mesh nodes;
- ``beam.xdmf``: the filaments' mesh with displacement and rotation (open both in
  ParaView, "Warp By Vector" on the beam's displacement);
- ``field.png``: matplotlib heat map of V with contours and the deformed
  centrelines (displacement magnified, factor in the legend).
"""

from pathlib import Path

from mpi4py import MPI

import numpy as np
from dolfinx import fem, io, mesh

from fenics_filament.io.output import BeamWriter, single_collection_xdmf
from fenics_filament.io.plots import pyplot, save_figure

#: Mesh cells per shortest wavelength of the field, and the cap per box side.
CELLS_PER_WAVELENGTH = 8
MAX_CELLS = 512


def field_resolution(params) -> tuple[int, int]:
    """Cells per box side: CELLS_PER_WAVELENGTH per shortest wavelength, capped."""
    out = []
    for m, length in zip(params.modes, params.box, strict=True):
        wavelength = 2 * length / m if params.boundary == "sine" else length / m
        out.append(int(min(MAX_CELLS, max(8, np.ceil(CELLS_PER_WAVELENGTH * length / wavelength)))))
    return out[0], out[1]


def write_field_xdmf(field, path: str | Path, resolution=None) -> None:
    """V and −∇V of ``field`` on a P1 triangle mesh of its box."""
    p = field.params
    (x0, y0), (lx, ly) = p.origin, p.box
    nx, ny = field_resolution(p) if resolution is None else resolution
    box = mesh.create_rectangle(
        MPI.COMM_SELF, [np.array([x0, y0]), np.array([x0 + lx, y0 + ly])], [nx, ny]
    )
    S = fem.functionspace(box, ("Lagrange", 1))
    Vf = fem.Function(S, name="V")
    force = fem.Function(fem.functionspace(box, ("Lagrange", 1, (2,))), name="force")
    Vf.x.array[:] = field.value(S.tabulate_dof_coordinates()[:, :2])
    # One coordinate row per block of the vector space; x.array is block-major.
    grad = field.gradient(force.function_space.tabulate_dof_coordinates()[:, :2])
    force.x.array[:] = (-grad).ravel()
    with io.XDMFFile(MPI.COMM_SELF, str(path), "w") as xdmf:
        xdmf.write_mesh(box)
        xdmf.write_function(Vf)
        xdmf.write_function(force)
    single_collection_xdmf(path)


def plot_field(
    field, lines, path: str | Path, reference=None, title: str = "", forces: bool = True
) -> float:
    """PNG: heat map and contours of V, deformed centrelines (magnified). Returns the factor.

    ``forces``: arrows of the pinning force per length −∇V at (every few of) the
    filaments' nodes, where the potential acts on the deformed filament (the paper's
    Fig. sim_snapshot).
    """
    plt = pyplot()
    p = field.params
    nx, ny = (min(n + 1, 401) for n in field_resolution(p))
    grid = field.on_grid(nx, ny)
    lx, ly = p.box
    fig, ax = plt.subplots(figsize=(7, 7 * min(max(ly / lx, 0.3), 3.0)))
    image = ax.pcolormesh(grid.x, grid.y, grid.value.T, shading="auto", cmap="viridis")
    ax.contour(grid.x, grid.y, grid.value.T, levels=12, colors="w", linewidths=0.5)
    fig.colorbar(image, ax=ax, label="V [pN]", shrink=min(1.0, 1.2 * lx / ly))
    deflection = max((np.max(np.abs(line[:, 1] - line[0, 1])) for line in lines), default=0.0)
    factor = 0.05 * ly / deflection if deflection > 0 else 1.0
    for i, line in enumerate(lines):
        ref = line if reference is None else reference[i]
        shown = ref + factor * (line - ref)
        ax.plot(shown[:, 0], shown[:, 1], "r-", lw=1.5, label="filament" if i == 0 else None)
    if forces and lines:
        nodes = np.concatenate([line[:: max(1, len(line) // 40)] for line in lines])
        _, gradient, _ = field.evaluate(nodes)
        force = -np.asarray(gradient)
        scale = np.max(np.linalg.norm(force, axis=1))
        if scale > 0:
            starts = nodes.copy()
            if reference is not None:  # draw them at the magnified positions shown
                ref = np.concatenate([r[:: max(1, len(r) // 40)] for r in reference])
                starts = ref + factor * (nodes - ref)
            ax.quiver(
                starts[:, 0], starts[:, 1], force[:, 0], force[:, 1], color="orange",
                angles="xy", scale_units="xy", scale=scale / (0.04 * ly), width=0.003,
                label=f"pinning force −∇V (max {scale:.2g} pN/µm)",
            )  # fmt: skip
    ax.plot([], [], " ", label=f"displacement × {factor:.3g}")
    ax.set_xlabel("x [µm]")
    ax.set_ylabel("y [µm]")
    ax.set_aspect("equal")
    ax.set_title(title or f"{p.kind} potential, realisation {field.realisation}")
    ax.legend(loc="upper right", fontsize=8)
    save_figure(fig, path, dpi=120)
    return factor


def write_field_outputs(coupling, out: str | Path) -> dict:
    """field.xdmf, beam.xdmf and field.png for the coupling's system and field."""
    out = Path(out)
    write_field_xdmf(coupling.field, out / "field.xdmf")
    with BeamWriter(coupling.system, out / "beam.xdmf") as writer:
        writer.write(0.0)
    lines = coupling.system.centrelines()
    reference = coupling.system.reference_centrelines()
    factor = plot_field(coupling.field, lines, out / "field.png", reference)
    return {"xdmf": ["field.xdmf", "beam.xdmf"], "png": "field.png", "magnification": factor}
