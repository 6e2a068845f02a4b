r"""The thermal loads of one (sub)step of an `OverdampedStepper` (Eqs. (D5), (D14), (D19)).

The nodal FDT load of the Wiener increment (`set_thermal_load`, Eq. (D5)) and
the soft-stiffness loads of ``implicit_euler_gibbs`` (`set_stiffness_noise`,
Eqs. (D14), (D19)): per element, or, in a potential or with compressed elements,
the whole thermal impulse of covariance `2k_BT\,h\,(C + \tfrac12 hK_{soft})`
from banded Cholesky factors (`_banded_impulse`), `K_{soft}` taken about the
quasi-static balance of the current shape (`set_reference_tension`).

Each function takes the stepper whose loads it sets (``stepper``: its system,
drag, start-of-step state ``w_n``, thermal-load Function and noise) and keeps
its work arrays on it; `fenics_filament.physics.overdamped.OverdampedStepper`
calls them through methods of the same names.
"""

import numpy as np
import scipy.linalg
import ufl
from dolfinx import fem

from fenics_filament.fe.compiled import (
    CompiledBandedImpulse,
    CompiledQuasiStaticBalance,
    NotApplicable,
    thermal_load_kernel,
)
from fenics_filament.fe.linearisation import QuasiStaticBalance
from fenics_filament.fe.problem import free_dofs
from fenics_filament.forms import overdamped as forms_overdamped
from fenics_filament.physics.fixman import fixman_moments
from fenics_filament.physics.step_failures import NoiseCovarianceRefused

#: The shear stiffness a compressed element's K_soft borrows, in units of its |N_e|
#: (Eq. (D19)): it keeps the element's negative string stiffness off its zig-zag.
COMPRESSION_SHEAR = 2.0


def set_reference_tension(stepper) -> None:
    r"""`K_{soft}` of the soft-stiffness loads about the current state, Eq. (D19).

    Bending, the string stiffness of the axial force `N_e` of every element
    and, in a potential, the transverse curvature `k_{\perp,i} = \mathbf t_2
    \cdot\nabla\nabla V\,\mathbf t_2` at the nodes. `N_e` is the
    quasi-static axial force of the current shape
    (`fenics_filament.fe.linearisation.QuasiStaticBalance`) where the
    supports make the balance determinate (a free right end; pinned–roller),
    else `EA\,\Gamma_1` of the current state — never the axial force of a
    time step's solution. A run calls this at its start (the static equilibrium
    of the end loads: `N_e = \tau` pinned–roller); in a potential
    `set_stiffness_noise` calls it again at the start of every (sub)step,
    since the potential's forces move with the shape.

    Without a potential and with every `N_e \ge 0` the loads are drawn per
    element (Eq. (D14)); otherwise (`banded_noise`) the step's whole
    thermal impulse is drawn from a banded Cholesky factor of
    `2k_BT\,h\,(C + \tfrac12 h K_{soft})`, in which a compressed element's
    `K_{soft}` also carries the shear stiffness ``COMPRESSION_SHEAR`` ×
    `|N_e|`. `compressed_elements` counts the elements with
    `N_e < 0`.
    """
    if stepper._balance is None:
        stepper._set_up_noise()
    system = stepper.system
    w = system.w.x.array
    grad = None
    fast = stepper._compiled_balance if stepper._start_tension is not None else None
    if fast is not None:  # the same in C: the field at the nodes, the curvature, N_e
        scale = float(stepper.coupling.scale.value)
        tension = fast.evaluate(w, scale, stepper.transverse_curvature.x.array)
    elif stepper.coupling is not None:
        scale = float(stepper.coupling.scale.value)
        _, grad, hess = stepper.coupling.field.evaluate(system.nodal_positions(w))
        grad, hess = scale * grad, scale * hess
        theta = w[stepper.th]
        t2 = np.stack([-np.sin(theta), np.cos(theta)], axis=1)
        curvature = np.einsum("ni,nij,nj->n", t2, hess, t2)
        stepper.transverse_curvature.x.array[:] = curvature[stepper._curvature_nodes]
    if fast is not None:
        pass
    elif stepper._balance.determinate:
        tension = stepper._balance.axial_force(w, grad)
    else:
        system.mip_base.x.array[:] = w
        system.mip_step.x.array[:] = 0.0
        system.update_section_forces()
        tension = system.section_forces.x.array.reshape(-1, 2)[:, 0].copy()
    if stepper._start_tension is None:  # what a run without the potential would sample
        own = stepper._balance.axial_force(w) if stepper._balance.determinate else tension
        stepper._start_tension = np.maximum(own, 0.0)
        stepper._start_scale = np.sqrt(
            stepper.kT * stepper._start_tension / stepper._element_length
        )
    stepper.compressed_elements = int(np.sum(tension < 0))
    stepper.reference_tension.x.array[:] = tension
    stepper._shear_weight.x.array[:] = COMPRESSION_SHEAR * np.maximum(-tension, 0.0)
    stepper.banded_noise = stepper.coupling is not None or stepper.compressed_elements > 0
    stepper._transverse_scale = np.sqrt(
        stepper.kT * np.maximum(tension, 0.0) / stepper._element_length
    )
    if stepper._soft_form is None or stepper._soft_banded != stepper.banded_noise:
        stepper._set_up_soft_form()


def _set_up_noise(stepper) -> None:
    """The fixed pieces of the soft-stiffness noise: spaces, the balance (once)."""
    system = stepper.system
    moment, _ = stepper.stiffness_noise
    S = moment.function_space
    cell = ufl.TestFunction(S)
    h = fem.assemble_vector(fem.form(cell * ufl.dx(domain=system.mesh))).array
    stepper._element_length = h
    stepper._moment_scale = np.sqrt(stepper.kT * system.filament.bending_stiffness / h)
    stepper._balance = QuasiStaticBalance(system, S, stepper.node_weight)
    stepper.reference_tension = fem.Function(S, name="reference_tension")
    stepper._start_tension = None
    stepper._shear_weight = fem.Function(S, name="compression_shear")
    stepper.transverse_curvature, stepper._soft_form = None, None
    if stepper.coupling is not None:
        P1 = fem.functionspace(system.mesh, ("Lagrange", 1))
        stepper.transverse_curvature = fem.Function(P1, name="transverse_curvature")
        stepper._curvature_nodes = system.nodes_of(P1)
    stepper._compiled_balance = None
    if stepper.coupling is not None:  # in C where the field is a table with its kernel
        field = stepper.coupling.field
        table = field.hermite_table if field._method(None) == "hermite_table" else None
        try:
            stepper._compiled_balance = CompiledQuasiStaticBalance(
                stepper._balance, table, stepper._curvature_nodes
            )
        except NotApplicable:
            pass


def _set_up_soft_form(stepper) -> None:
    """K_soft's compiled form for `banded_noise` and, if banded, its band slots."""
    system = stepper.system
    stepper._soft_banded = stepper.banded_noise
    v, eta = system.test_functions()
    trial = ufl.TrialFunction(system.W)
    dv, deta = ufl.as_vector((trial[0], trial[1])), trial[2]
    _, theta_n = system.split(stepper.w_n)
    soft = forms_overdamped.soft_stiffness(
        v, eta, dv, deta, theta_n, system.t0, system.EI, stepper.reference_tension,
        system.dx_reduced,
    )  # fmt: skip
    if stepper.banded_noise:
        soft = soft + forms_overdamped.shear_soft_stiffness(
            v, eta, dv, deta, theta_n, system.t0, stepper._shear_weight, system.dx_reduced
        )
    if stepper.coupling is not None:
        soft = soft + forms_overdamped.transverse_curvature_stiffness(
            v, dv, theta_n, stepper.transverse_curvature, system.dx_nodal
        )
    stepper._soft_form = fem.form(soft)
    if not stepper.banded_noise:
        return
    stepper._start_load_form = fem.form(
        forms_overdamped.stiffness_noise_work(
            *stepper.stiffness_noise, theta_n, v, eta, system.t0, system.dx_reduced
        )
    )
    # Free dofs node by node along each filament: K_soft and C are banded there.
    free = set(free_dofs(system).tolist())
    order = np.concatenate([system.node_dofs[n].ravel() for n in stepper._balance.filaments])
    stepper._band_dofs = np.array([d for d in order if d in free], dtype=np.int64)
    stepper._band_index = np.full(stepper.size, -1, dtype=np.int64)
    stepper._band_index[stepper._band_dofs] = np.arange(len(stepper._band_dofs))
    stepper._dof_weight = np.zeros(stepper.size)
    for k in range(3):
        stepper._dof_weight[system.node_dofs[:, k]] = stepper.node_weight
    # K_soft is assembled in place; each stored entry's slot in the lower band.
    stepper._soft_matrix = fem.create_matrix(stepper._soft_form)
    A = stepper._soft_matrix
    rb, cb = A.block_size
    block_rows = np.repeat(np.arange(len(A.indptr) - 1), np.diff(A.indptr))
    a, b = np.divmod(np.arange(rb * cb), cb)
    rows = stepper._band_index[(block_rows[:, None] * rb + a).ravel()]
    cols = stepper._band_index[(np.asarray(A.indices)[:, None] * cb + b).ravel()]
    keep = (rows >= 0) & (cols >= 0) & (rows >= cols)
    m = len(stepper._band_dofs)
    stepper._bandwidth = max(int(np.max(rows[keep] - cols[keep])), 1)
    stepper._band_source = np.flatnonzero(keep)
    stepper._band_slot = (rows[keep] - cols[keep]) * m + cols[keep]
    # The slots of the lumped drag's node blocks (u_x u_x, u_y u_y, u_y u_x, θ θ).
    stepper._drag_slots = []
    for p, q in (
        (stepper.ux, stepper.ux),
        (stepper.uy, stepper.uy),
        (stepper.uy, stepper.ux),
        (stepper.th, stepper.th),
    ):
        i, j = stepper._band_index[p], stepper._band_index[q]
        both = (i >= 0) & (j >= 0)
        slot = np.abs(i - j)[both] * m + np.minimum(i, j)[both]
        stepper._drag_slots.append((both, slot))
    stepper._compiled_impulse = _compiled_impulse(stepper)


def _compiled_impulse(stepper):
    """`CompiledBandedImpulse` of the stepper's banded noise, or None where it does not
    apply (no C compiler, a distributed mesh, dofs not in node blocks): then scipy's."""
    load = stepper._start_load_form  # the per-element loads with the start state's tension
    start = [
        (stepper.reference_tension, lambda: stepper._start_tension),
        (stepper._shear_weight, lambda: 0.0),
    ]
    if stepper.transverse_curvature is not None:
        start.append((stepper.transverse_curvature, lambda: 0.0))
    band = (stepper._band_dofs, stepper._band_index, stepper._bandwidth, stepper._dof_weight)
    try:
        return CompiledBandedImpulse(
            stepper.system, stepper._soft_form, load, band, start, stepper.zeta,
            stepper.node_weight, stepper.th,
        )  # fmt: skip
    except NotApplicable:
        return None


def noise_stiffness(stepper, sparse: bool = False):
    r"""`K_{soft}` on the free dofs: the soft-stiffness loads have covariance
    `k_BT\,K_{soft}` (Eq. (D19); for tests and the linear analysis), about
    the state of the last `set_reference_tension`."""
    stepper.w_n.x.array[:] = stepper.system.w.x.array
    free = free_dofs(stepper.system)
    M = fem.assemble_matrix(stepper._soft_form)  # a new matrix: the caller may keep it
    if sparse:
        return M.to_scipy().tocsr()[free][:, free]
    return M.to_dense()[np.ix_(free, free)]


def set_stiffness_noise(stepper, step: int, path: tuple[int, ...]) -> None:
    """Draw the soft-stiffness loads of (sub)step ``path`` of ``step`` (Eqs. (D14), (D19)).

    Per element; or, with `banded_noise`, the whole thermal impulse of the
    (sub)step, FDT part included, of covariance ``2 kT h (C + h K_soft / 2)``: the
    impulse that the per-element loads with the start state's tension and the
    FDT loads of `set_thermal_load` would give, recoloured by banded
    Cholesky factors (`_banded_impulse`), so that it is drawn from the same
    random numbers (common random numbers with a run without the potential; the
    Brownian bridge of a refined step). It replaces the nodal thermal load of
    `set_thermal_load`: call it after that, at the start of the step.
    """
    if stepper.stiffness_noise is None:
        return
    moment, transverse = stepper.stiffness_noise
    if stepper.coupling is not None:
        stepper.set_reference_tension()
    n = moment.x.array.size
    z = stepper.noise.stiffness_normals(step, path, 2 * n)
    if not stepper.banded_noise:
        moment.x.array[:] = stepper._moment_scale * z[:n]
        transverse.x.array[:] = stepper._transverse_scale * z[n:]
        return
    h = float(stepper.dt.value)
    f = stepper.thermal.x.array
    fixman = None
    if stepper.fixman is not None:  # set_thermal_load added it: not part of the impulse
        theta = stepper.w_n.x.array[stepper.th]
        fixman = fixman_moments(stepper.fixman, theta, stepper.kT) / stepper.node_weight
        f[stepper.th] -= fixman
    compiled = stepper._compiled_impulse
    if compiled is None:
        impulse = stepper._banded_impulse(z, step, h)
        f[:] = 0.0
        f[stepper._band_dofs] = impulse / (h * stepper._dof_weight[stepper._band_dofs])
    else:  # the same in C: the covariance, its factors, the recoloured impulse in f
        stepper.w_n.x.array[:] = stepper.system.w.x.array
        moment.x.array[:] = stepper._moment_scale * z[:n]
        transverse.x.array[:] = stepper._start_scale * z[n:]
        refused = compiled.impulse(stepper.w_n.x.array, h, f)
        if refused == 1:
            raise NoiseCovarianceRefused(
                stepper.system_index, step, h, stepper._largest_stable_step()
            )
        if refused:
            raise np.linalg.LinAlgError("the start state's noise covariance is not positive")
    moment.x.array[:] = 0.0
    transverse.x.array[:] = 0.0
    if fixman is not None:
        f[stepper.th] += fixman
    stepper.thermal.x.scatter_forward()


def _banded_impulse(stepper, z: np.ndarray, step: int, h: float) -> np.ndarray:
    r"""The (sub)step's impulse of covariance `2k_BT\,h\,A`,
    `A = C + \tfrac12 hK_{soft}`, on the free dofs (band order), Eq. (D19).

    From the impulse `b_0 = h(W f_{th} + F(z))` of the FDT loads (the nodal
    thermal load, ``W`` the node weights) and of the per-element loads of the
    normals ``z`` with the start state's tension, of covariance
    `2k_BT\,h\,A_0 = 2k_BT\,h\,L_0L_0^T`: `L\,L_0^{-1} b_0`, with
    `A = LL^T`. `NoiseCovarianceRefused` where `A` is not
    positive definite.
    """
    try:
        factor = scipy.linalg.cholesky_banded(stepper._banded_covariance(h), lower=True)
    except np.linalg.LinAlgError:
        raise NoiseCovarianceRefused(
            stepper.system_index, step, h, stepper._largest_stable_step()
        ) from None
    n = z.size // 2
    moment, transverse = stepper.stiffness_noise
    moment.x.array[:] = stepper._moment_scale * z[:n]
    transverse.x.array[:] = stepper._start_scale * z[n:]
    load = fem.assemble_vector(stepper._start_load_form).array
    b0 = (h * (stepper._dof_weight * stepper.thermal.x.array + load))[stepper._band_dofs]
    start = scipy.linalg.cholesky_banded(stepper._banded_covariance(h, start=True), lower=True)
    white = scipy.linalg.solve_banded((start.shape[0] - 1, 0), start, b0)
    y = factor[0] * white
    for k in range(1, factor.shape[0]):
        y[k:] += factor[k, :-k] * white[:-k]
    return y


def _banded_covariance(stepper, h: float, start: bool = False) -> np.ndarray:
    """``C + h K_soft / 2`` on the free dofs in lower banded storage (band order).

    ``start``: K_soft of the per-element loads with the start state's tension
    (bending and string stiffness only), whose impulse `_banded_impulse`
    recolours.
    """
    stepper.w_n.x.array[:] = stepper.system.w.x.array
    A = stepper._soft_matrix
    A.data[:] = 0.0
    if start:
        coefficients = [stepper.reference_tension, stepper._shear_weight]
        if stepper.transverse_curvature is not None:
            coefficients.append(stepper.transverse_curvature)
        saved = [c.x.array.copy() for c in coefficients]
        for c in coefficients[1:]:
            c.x.array[:] = 0.0
        stepper.reference_tension.x.array[:] = stepper._start_tension
        fem.assemble_matrix(A, stepper._soft_form)
        for c, values in zip(coefficients, saved, strict=True):
            c.x.array[:] = values
    else:
        fem.assemble_matrix(A, stepper._soft_form)
    ab = np.zeros((stepper._bandwidth + 1, len(stepper._band_dofs)))
    flat = ab.reshape(-1)
    flat[stepper._band_slot] = 0.5 * h * A.data[stepper._band_source]
    # The lumped drag C (Eq. (D3)) of the start of the step, node by node.
    theta = stepper.w_n.x.array[stepper.th]
    c, s = np.cos(theta), np.sin(theta)
    zp, zn, zr = stepper.zeta
    w = stepper.node_weight
    values = (
        w * (zp * c * c + zn * s * s),
        w * (zp * s * s + zn * c * c),
        w * (zp - zn) * c * s,
        w * zr,
    )
    for (both, slot), value in zip(stepper._drag_slots, values, strict=True):
        flat[slot] += np.broadcast_to(value, both.shape)[both]
    return ab


def _largest_stable_step(stepper) -> float:
    """2/|λ_min| of K_soft φ = λ C φ: the largest h with C + h K_soft / 2 positive."""
    K = stepper.noise_stiffness()
    ab = stepper._banded_covariance(0.0)
    m = ab.shape[1]
    C = np.zeros((m, m))
    for k in range(ab.shape[0]):
        idx = np.arange(m - k)
        C[idx + k, idx] = C[idx, idx + k] = ab[k, : m - k]
    band = stepper._band_index[free_dofs(stepper.system)]
    Kb = np.zeros((m, m))
    Kb[np.ix_(band, band)] = K
    lowest = float(scipy.linalg.eigh(Kb, C, eigvals_only=True, subset_by_index=[0, 0])[0])
    return 2.0 / abs(lowest) if lowest < 0 else np.inf


def set_thermal_load(stepper, dW: np.ndarray, h: float) -> None:
    r"""Nodal thermal load for the Wiener increment ``dW`` over a (sub)step ``h``, Eq. (D5).

    `\mathbf f_i = C_i^{1/2}\,\Delta W_i\,\sqrt{2k_BT/w_i}\,/\,h`, with the
    nodal drag `C_i` of Eq. (D2) at the start-of-step rotation
    `\theta_{n,i}`, so that the nodal impulse `h\,w_i\,\mathbf f_i`
    has covariance `2k_BT\,h\,w_i C_i` (Eq. (D6)).
    """
    if stepper.thermal is None:
        return
    f = stepper.thermal.x.array
    kernel = thermal_load_kernel() if stepper._block_weight is not None else None
    if kernel is not None:  # node blocks, in C: numpy's arithmetic, the same doubles
        zp, zn, zr = (float(z) for z in stepper.zeta)
        dW = np.ascontiguousarray(dW, dtype=float)
        kernel(
            len(stepper._block_weight), stepper.w_n.x.array.ctypes.data, dW.ctypes.data,
            stepper._block_weight.ctypes.data, zp, zn, zr, float(stepper.kT), float(h),
            f.ctypes.data,
        )  # fmt: skip
    else:
        _numpy_thermal_load(stepper, dW, h, f)
    if stepper.fixman is not None:  # nodal moment m_k, as the load density m_k / w_k
        theta = stepper.w_n.x.array[stepper.th]
        f[stepper.th] += fixman_moments(stepper.fixman, theta, stepper.kT) / stepper.node_weight
    stepper.thermal.x.scatter_forward()


def _numpy_thermal_load(stepper, dW: np.ndarray, h: float, f: np.ndarray) -> None:
    """`set_thermal_load`'s nodal load (Eq. (D5)) into ``f``, in numpy."""
    if stepper._block_weight is not None:  # node blocks (u_x, u_y, θ): strided views
        theta, (ax, ay, ar) = stepper.w_n.x.array[2::3], dW.reshape(-1, 3).T
        fx, fy, fr = f.reshape(-1, 3).T
        weight = stepper._block_weight
    else:
        theta, ax, ay, ar = (
            stepper.w_n.x.array[stepper.th],
            dW[stepper.ux],
            dW[stepper.uy],
            dW[stepper.th],
        )
        fx, fy, fr = np.empty_like(ax), np.empty_like(ax), np.empty_like(ax)
        weight = stepper.node_weight
    c, s = np.cos(theta), np.sin(theta)
    along = c * ax + s * ay  # t·a
    sp, sq = np.sqrt(stepper.zeta[0]), np.sqrt(stepper.zeta[1])
    scale = np.sqrt(2.0 * stepper.kT / weight) / h
    fx[:] = scale * (sp * c * along + sq * (ax - c * along))
    fy[:] = scale * (sp * s * along + sq * (ay - s * along))
    fr[:] = scale * np.sqrt(stepper.zeta[2]) * ar
    if stepper._block_weight is None:
        f[stepper.ux], f[stepper.uy], f[stepper.th] = fx, fy, fr
