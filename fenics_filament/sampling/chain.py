r"""The FE filament as a chain in nodal rotations and element strains (numpy only).

The FE model (`fenics_filament.forms.reissner`, `fenics_filament.fe.system`)
has P1 unknowns `(u_x, u_y, \theta)` at the nodes and integrates the
strains with the one-point (midpoint) rule. On element `j` of length
`h` the chord `\mathbf d_j = \mathbf r_{j+1} - \mathbf r_j` and the
midpoint rotation `\varphi_j = (\theta_j + \theta_{j+1})/2` give the
element's strains exactly,

.. math::
    \mathbf d_j = h\,\big[(1 + \Gamma_{1,j})\,\mathbf t_1(\varphi_j)
    + \Gamma_{2,j}\,\mathbf t_2(\varphi_j)\big], \qquad K_j = (\theta_{j+1} - \theta_j)/h,

so the coordinates `z = (\theta_0, \Gamma_{1,0}, \Gamma_{2,0}, \theta_1, \dots,
\theta_N)` (interleaved, element `j` owns ``z[3j:3j+4]``) map to the FE
unknowns with a constant Jacobian (`h^2` per element, a rotation times
a scaling, then a triangular sum): the FE Gibbs law
`e^{-U/k_BT}\,du\,d\theta` is `e^{-U/k_BT}\,d\theta\,d\Gamma`, flat in
the angles (docs/sampling.md). ``U`` is the FE energy:

- elastic (one-point rule, exact for P1): `\sum_j h\,[\tfrac12 EA\,\Gamma_{1,j}^2
  + \tfrac12 GA_s\,\Gamma_{2,j}^2 + \tfrac12 EI\,K_j^2]`;
- end loads: `-\mathbf F\cdot\mathbf u(L_0) - M_R\,\theta_N - M_L\,\theta_0`;
- the dead line load, and the potential `\int V(\mathbf r)\,ds`
  (Eq. eq:sim_virtual_work_pot), both by the trapezoidal rule on each element
  at the nodes, as ``fe.system.FilamentSystem.dx_nodal`` integrates them.

**Supports** (`SUPPORTED_PAIRS`). Pinned–roller: the roller's
`u_y(L_0) = 0` is met in closed form by a uniform rotation `c` of all
angles (the chain turns rigidly about the pin), `c = -\operatorname{atan2}(Y, X)`
of the unconstrained end point `(X, Y)` relative to the pin; the law on a
transverse hyperplane of the angles carries the coarea factor
`1/|\partial Y/\partial c| = 1/R`, `R = \sqrt{X^2 + Y^2}`. The branch
with the roller left of the pin (`X < 0`) is left out: its weight is below
`e^{-2\tau R/k_BT}`, and `check_supports` asks
`\tau L_0/k_BT \ge` `MIN_BRANCH_EXPONENT`. Pinned–free and
clamped–free need no constraint (clamped: `\theta_0 = 0` is dropped from the
coordinates). Every other pair is refused by name: its end constraints are not
met by one closed-form rigid motion.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import sparse

from fenics_filament.errors import SceneError

#: Support pairs (left, right) the sampler handles, and how the right end is met.
SUPPORTED_PAIRS = {
    ("pinned", "roller"): "rotation",
    ("pinned", "free"): "none",
    ("clamped", "free"): "none",
}

#: Pinned–roller: the smallest τ L0 / k_BT accepted (the left-out branch X < 0 weighs
#: less than exp(−2 τ R / k_BT), below e^-20 while the end stays beyond L0/2 of the pin).
MIN_BRANCH_EXPONENT = 20.0


def check_supports(supports, tension: float | None, length: float, kT: float) -> str:
    """How the sampler meets the right end of ``supports`` ("rotation" or "none").

    Raises `SceneError` naming ``supports`` for a pair with no closed form,
    and ``supports.right.force`` for a pinned–roller whose tension leaves the
    roller's second branch (the end left of the pin) a weight that is not negligible.
    """
    pair = (supports.left.type, supports.right.type)
    how = SUPPORTED_PAIRS.get(pair)
    if how is None:
        allowed = ", ".join(f"{a}–{b}" for a, b in SUPPORTED_PAIRS)
        raise SceneError(
            "supports",
            f"the equilibrium sampler has no closed form for left={pair[0]}, right={pair[1]} "
            f"(their end constraints are not met by one rigid motion); supported: {allowed}",
        )
    if how == "rotation" and kT > 0 and (tension or 0.0) * length / kT < MIN_BRANCH_EXPONENT:
        raise SceneError(
            "supports.right.force",
            f"the pinned–roller sampler needs a tension τ ≥ {MIN_BRANCH_EXPONENT:g} k_BT / L0 "
            f"= {MIN_BRANCH_EXPONENT * kT / length:.3g} pN (got {tension or 0.0:g}): below it "
            "the branch with the roller left of the pin is not negligible",
        )
    return how


@dataclass(frozen=True)
class Evaluation:
    """The target's −log density at a state, in two parts (dimensionless).

    ``base``: U_mech/k_BT (+ ln R with the roller); ``tempered``: U_V/k_BT, the
    potential's part, which replica exchange scales. Gradients with respect to the
    sampled coordinates. ``z``: the full chain state (roller rotation applied).
    """

    base: float
    tempered: float
    grad_base: np.ndarray
    grad_tempered: np.ndarray
    z: np.ndarray


class ReissnerChain:
    r"""One filament of the FE model as a chain in `(\theta, \Gamma_1, \Gamma_2)`.

    ``filament``, ``supports``: the scene's; ``index``: which filament of the
    system (its reference line y, ``filament.line_y(index)``); ``kT`` in pN·µm;
    ``field``: a `RandomField` or None,
    evaluated with ``evaluation`` (a method of ``potentials.EVALUATIONS``; None: the
    field's own). The sampled coordinates ``x`` are ``z[self.active]``.
    """

    def __init__(self, filament, supports, kT: float, index: int = 0, field=None, evaluation=None):
        self.filament, self.supports, self.kT = filament, supports, float(kT)
        tension = supports.right.force[0] if supports.right.type == "roller" else None
        self.constraint = check_supports(supports, tension, filament.length, kT)
        n = filament.elements
        self.elements, self.h = n, filament.length / n
        self.EA, self.GAs = filament.axial_stiffness, filament.shear_stiffness
        self.EI = filament.bending_stiffness
        self.origin = np.array([filament.origin[0], filament.line_y(index)])
        s = np.linspace(0.0, filament.length, n + 1)
        self.reference_positions = self.origin + np.column_stack([s, np.zeros_like(s)])
        self.weights = np.full(n + 1, self.h)  # trapezoidal rule on each element
        self.weights[[0, -1]] = 0.5 * self.h
        self.end_force = np.array(supports.right.force, dtype=float)
        self.moments = (float(supports.left.moment), float(supports.right.moment))
        self.line_load = np.array(filament.line_load, dtype=float)
        self.field, self.evaluation = field, evaluation
        self.size = 3 * n + 1
        start = 1 if supports.left.type == "clamped" else 0
        self.active = np.arange(start, self.size)
        self.angles = np.zeros(self.size, dtype=bool)  # e: the uniform-rotation direction
        self.angles[0::3] = True

    # ---------------------------------------------------------------- geometry

    def embed(self, x: np.ndarray) -> np.ndarray:
        """The full state z of sampled coordinates x (θ_0 = 0 when clamped)."""
        z = np.zeros(self.size)
        z[self.active] = x
        return z

    def _chords(self, z):
        theta, g1, g2 = z[0::3], z[1::3], z[2::3]
        phi = 0.5 * (theta[:-1] + theta[1:])
        c, s = np.cos(phi), np.sin(phi)
        a = 1.0 + g1
        d = self.h * np.column_stack([a * c - g2 * s, a * s + g2 * c])
        return d, c, s

    def positions(self, z: np.ndarray) -> np.ndarray:
        """Nodal positions r_i = X_0 + Σ_{k<i} d_k, shape (N + 1, 2)."""
        d, _, _ = self._chords(z)
        r = np.empty((self.elements + 1, 2))
        r[0] = self.origin
        np.cumsum(d, axis=0, out=r[1:])
        r[1:] += self.origin
        return r

    def fe_state(self, z: np.ndarray) -> np.ndarray:
        """Nodal FE unknowns (u_x, u_y, θ), shape (N + 1, 3), in arclength order."""
        return np.column_stack([self.positions(z) - self.reference_positions, z[0::3]])

    def from_fe_state(self, nodal: np.ndarray) -> np.ndarray:
        """The sampled coordinates x of nodal FE unknowns (u_x, u_y, θ) (arclength order).

        The inverse of `fe_state` followed by the slice of `constrain`: with
        the roller, the angles are shifted onto the sampler's hyperplane (the state
        must meet u_y(L0) = 0; its rotation back is then the identity).
        """
        r = self.reference_positions + nodal[:, :2]
        theta = nodal[:, 2]
        d = np.diff(r, axis=0) / self.h
        phi = 0.5 * (theta[:-1] + theta[1:])
        c, s = np.cos(phi), np.sin(phi)
        z = np.zeros(self.size)
        z[0::3] = theta
        z[1::3] = d[:, 0] * c + d[:, 1] * s - 1.0
        z[2::3] = -d[:, 0] * s + d[:, 1] * c
        if self.constraint == "rotation":
            y = self._slice_normal()
            z[self.angles] -= (y @ z) / (y @ self.angles)
        return z[self.active]

    def excess_length(self, z: np.ndarray) -> float:
        """ΔL = −(u_x(L0) − u_x(0)) of a full state z (``fe.system`` ``excess_length``)."""
        d, _, _ = self._chords(z)
        return float(self.filament.length - np.sum(d[:, 0]))

    # ---------------------------------------------------------------- energy

    def _field(self, r, order: int):
        if self.field is None:
            return None
        if order == 0:
            return self.field.value(r, self.evaluation), None
        v, grad, _ = self.field.evaluate(r, self.evaluation)
        return v, grad

    def _mechanical(self, z, r) -> float:
        """Elastic energy minus the work of the end loads and the line load, pN·µm."""
        theta, g1, g2 = z[0::3], z[1::3], z[2::3]
        u = r - self.reference_positions
        elastic = self.h * (0.5 * self.EA * g1 @ g1 + 0.5 * self.GAs * g2 @ g2)
        elastic += 0.5 * self.EI / self.h * np.sum(np.diff(theta) ** 2)
        loads = -(self.end_force @ u[-1]) - self.moments[1] * theta[-1] - self.moments[0] * theta[0]
        return float(elastic + loads - self.weights @ (u @ self.line_load))

    def energy(self, z: np.ndarray) -> tuple[float, float]:
        """(U_mech, U_V) of a full state z in pN·µm: elastic + loads, and ∫ V(r) ds."""
        r = self.positions(z)
        potential = 0.0
        if self.field is not None:
            potential = float(self.weights @ self._field(r, 0)[0])
        return self._mechanical(z, r), potential

    def _pull_back(self, d, c, s, forces):
        r"""Gradient in z of `\sum_i \mathbf f_i\cdot\mathbf r_i` for fixed nodal ``forces``.

        ``forces``: (k, N + 1, 2), k force sets at once; returns (k, size). The
        chord d_j moves every node i > j: its force is the reverse cumulative sum
        `\mathbf G_j = \sum_{i>j}\mathbf f_i` (O(N)).
        """
        G = np.cumsum(forces[:, :0:-1], axis=1)[:, ::-1]  # (k, N, 2): G_j = Σ_{i>j} f_i
        out = np.zeros((forces.shape[0], self.size))
        dphi = -G[..., 0] * d[:, 1] + G[..., 1] * d[:, 0]
        out[:, 1::3] = self.h * (G[..., 0] * c + G[..., 1] * s)
        out[:, 2::3] = self.h * (-G[..., 0] * s + G[..., 1] * c)
        out[:, 0:-1:3] += 0.5 * dphi
        out[:, 3::3] += 0.5 * dphi
        return out

    def energy_gradient(self, z: np.ndarray):
        """(U_mech, U_V, ∇U_mech, ∇U_V, ∇X, ∇Y) at a full state z (gradients in z).

        X, Y: the right end relative to the pin (for the roller's rotation).
        """
        d, c, s = self._chords(z)
        theta, g1, g2 = z[0::3], z[1::3], z[2::3]
        r = self.positions(z)
        forces = np.zeros((4, self.elements + 1, 2))
        forces[0] = -self.weights[:, None] * self.line_load
        forces[0, -1] -= self.end_force
        potential = 0.0
        if self.field is not None:
            v, grad = self._field(r, 1)
            potential = float(self.weights @ v)
            forces[1] = self.weights[:, None] * grad
        forces[2, -1, 0] = 1.0
        forces[3, -1, 1] = 1.0
        pulled = self._pull_back(d, c, s, forces)
        grad_mech = pulled[0]
        grad_mech[1::3] += self.h * self.EA * g1
        grad_mech[2::3] += self.h * self.GAs * g2
        bend = self.EI / self.h * np.diff(theta)
        grad_mech[0:-1:3] -= bend
        grad_mech[3::3] += bend
        grad_mech[0] -= self.moments[0]
        grad_mech[-1] -= self.moments[1]
        mech = self._mechanical(z, r)
        return mech, potential, grad_mech, pulled[1], pulled[2], pulled[3]

    # ---------------------------------------------------------------- the target

    def constrain(self, x: np.ndarray) -> tuple[np.ndarray, float]:
        """(z, R): the full state of sampled x with the roller met, and the end distance R.

        Pinned–roller: all angles turned by c = −atan2(Y, X) about the pin. Other
        supports: z = embed(x), R = 1 (no coarea factor).
        """
        z = self.embed(x)
        if self.constraint != "rotation":
            return z, 1.0
        d, _, _ = self._chords(z)
        X, Y = np.sum(d, axis=0)
        z[self.angles] -= math.atan2(Y, X)
        return z, math.hypot(X, Y)

    def evaluate(self, x: np.ndarray) -> Evaluation:
        r"""The target at sampled coordinates x: `-\ln\pi = U/k_BT + \ln R` in two parts.

        Roller: with `T(x) = x + c(x)\,e` and, at the turned state (Y = 0,
        X = R), `\nabla c = -\nabla Y/R`, the gradient of `F(T(x))` is
        `\nabla F - (e\cdot\nabla F)\,\nabla Y/R`, and
        `\nabla\ln R = \nabla X/R` (R is invariant under the turn).
        """
        z, R = self.constrain(x)
        mech, pot, g_mech, g_pot, gX, gY = self.energy_gradient(z)
        kT = self.kT
        base = mech / kT
        if self.constraint == "rotation":
            base += math.log(R)
            g_mech = g_mech - (g_mech @ self.angles) * gY / R
            g_pot = g_pot - (g_pot @ self.angles) * gY / R
            g_mech = g_mech + kT * gX / R
        a = self.active
        return Evaluation(base, pot / kT, g_mech[a] / kT, g_pot[a] / kT, z)

    # ---------------------------------------------------------------- the reference

    def _slice_normal(self) -> np.ndarray:
        r"""y with `y\cdot z = Y` of the chain linearised about the straight state.

        The sampler's hyperplane `y\cdot x = 0` (roller): transverse to the
        uniform rotation, since `y\cdot e = L_0`.
        """
        y = np.zeros(self.size)
        y[0:-1:3] += 0.5 * self.h
        y[3::3] += 0.5 * self.h
        y[2::3] = self.h
        return y

    def harmonic_reference(self):
        r"""The harmonic chain about the straight state: (P, b, y) on the sampled coordinates.

        ``P`` (sparse, 1/k_BT units) the Hessian of U_mech at z = 0 over k_BT:
        bending, the strains' stiffness and the dead loads' geometric stiffness
        (per element `\partial^2(\mathbf G\cdot\mathbf d)` with
        `\mathbf G_j = -\mathbf F - \sum_{i>j} w_i\mathbf q`: tension
        stiffens `\varphi^2` and couples `\varphi\Gamma_2`);
        ``b`` = −∇U_mech(0)/k_BT, so that the Gaussian's mean solves P m = b;
        ``y`` the roller's hyperplane normal (None without the roller).
        The potential is left out (its part of the target is exact in Φ).
        """
        n, h = self.elements, self.h
        tail = np.cumsum((self.weights[:, None] * self.line_load)[:0:-1], axis=0)[::-1]
        G = -self.end_force - tail  # (N, 2): the dead loads carried by each chord
        # local Hessian of (θ_j, Γ1_j, Γ2_j, θ_j+1) per element
        J = np.array([[0.5, 0, 0, 0.5], [0, 1, 0, 0], [0, 0, 1, 0]])
        rows, cols, vals = [], [], []
        local_index = np.arange(4)
        for j in range(n):
            gx, gy = G[j]
            H3 = h * np.array([[-gx, gy, -gx], [gy, 0, 0], [-gx, 0, 0]])
            H = J.T @ H3 @ J
            H[1, 1] += h * self.EA
            H[2, 2] += h * self.GAs
            k = self.EI / h
            H[np.ix_([0, 3], [0, 3])] += k * np.array([[1, -1], [-1, 1]])
            idx = 3 * j + local_index
            rows.append(np.repeat(idx, 4))
            cols.append(np.tile(idx, 4))
            vals.append(H.ravel())
        P = sparse.csr_matrix(
            (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
            shape=(self.size, self.size),
        )
        _, _, g_mech, _, _, _ = self.energy_gradient(np.zeros(self.size))
        a = self.active
        P = P[a][:, a] / self.kT
        b = -g_mech[a] / self.kT
        y = self._slice_normal()[a] if self.constraint == "rotation" else None
        return P, b, y
