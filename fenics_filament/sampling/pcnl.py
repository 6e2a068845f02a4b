r"""The preconditioned Crank–Nicolson Langevin chain (pCNL) on a Gaussian reference.

Target `\pi(x) \propto e^{-\Phi(x)}\,\mathcal N(m, C)(x)` with the
reference Gaussian `\mathcal N(m, C)`, `C = P^{-1}` (banded P: the
harmonic chain, `fenics_filament.sampling.chain.ReissnerChain.harmonic_reference`),
optionally conditioned on a hyperplane `y\cdot x = 0` (the roller's slice).
The proposal (Beskos, Roberts, Stuart & Voss 2008; Cotter, Roberts, Stuart &
White, Stat. Sci. 28, 424 (2013), their pCNL with step δ/2):

.. math::
    x' = m + \rho\,(x - m) - \beta\,C\,\nabla\Phi(x) + \sqrt{1-\rho^2}\,\xi, \qquad
    \rho = \frac{1-\delta/4}{1+\delta/4}, \quad \beta = \frac{\delta/2}{1+\delta/4},

`\xi \sim \mathcal N(0, C)`, accepted by exact Metropolis–Hastings with the
proposal's Gaussian densities. Only the target's value must be exact; its
gradient sets the efficiency. ``langevin = False`` drops the gradient (pCN); at
δ = 4 (ρ = 0) that is the independence sampler from the reference.
Without a hyperplane the chain is the same with the conditioning left out.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import linalg
from scipy.linalg import lapack

#: pCNL's optimal acceptance rate (Roberts & Rosenthal 1998: 0.574), the burn-in target.
TARGET_ACCEPTANCE = 0.574
#: Largest step δ (ρ = 0: the proposal forgets the state; beyond, ρ < 0).
MAX_STEP = 4.0


def step_coefficients(delta: float) -> tuple[float, float]:
    """(ρ, β) of the pCNL proposal with step δ (module docstring)."""
    return (1 - delta / 4) / (1 + delta / 4), (delta / 2) / (1 + delta / 4)


class GaussianReference:
    r"""The Gaussian `\mathcal N(m, P^{-1})`, conditioned on `y\cdot x = 0` if ``y``.

    ``P``: sparse SPD precision, banded in the given order (the chain's
    interleaved order has half-bandwidth 3); ``b``: the mean solves
    `P m = b` before the conditioning. One banded Cholesky factor, then
    O(n) per sample and per covariance product. Raises
    `numpy.linalg.LinAlgError` if P is not positive definite.
    """

    def __init__(self, P, b, y=None):
        P = P.tocoo()
        upper = P.row <= P.col
        rows, cols, vals = P.row[upper], P.col[upper], P.data[upper]
        self.band = int(np.max(cols - rows)) if cols.size else 0
        ab = np.zeros((self.band + 1, P.shape[0]))
        np.add.at(ab, (self.band + rows - cols, cols), vals)
        self.factor = linalg.cholesky_banded(ab, lower=False)  # P = UᵀU
        self.P = P.tocsr()
        self.size = P.shape[0]
        self.y = None if y is None else np.asarray(y, dtype=float)
        mean = self._solve(np.asarray(b, dtype=float))
        if self.y is not None:
            self._Cy = self._solve(self.y)
            self._yCy = float(self.y @ self._Cy)
            mean = self._condition(mean)
        self.mean = mean

    def _solve(self, v):
        """P⁻¹ v by the banded factor (LAPACK pbtrs, without scipy's argument checks)."""
        out, info = lapack.dpbtrs(self.factor, v.reshape(-1, 1), lower=0)
        if info != 0:
            raise np.linalg.LinAlgError(f"dpbtrs failed (info = {info})")
        return out.ravel()

    def _condition(self, v):
        """v minus its component along C y: onto y·v = 0 (kriging)."""
        return v - self._Cy * ((self.y @ v) / self._yCy)

    def project(self, x):
        """x onto the hyperplane (a no-op without one; removes round-off drift)."""
        return x if self.y is None else self._condition(x)

    def sample(self, rng) -> np.ndarray:
        """ξ ~ N(0, C), conditioned: U⁻¹ ζ with ζ standard normal, then kriged."""
        zeta = rng.standard_normal(self.size)
        xi, info = lapack.dtbtrs(self.factor, zeta.reshape(-1, 1), uplo="U")
        if info != 0:
            raise np.linalg.LinAlgError(f"dtbtrs failed (info = {info})")
        xi = xi.ravel()
        return xi if self.y is None else self._condition(xi)

    def covariance_times(self, g) -> np.ndarray:
        """C g (the conditioned covariance: C g − C y (yᵀC g)/(yᵀC y))."""
        Cg = self._solve(g)
        return Cg if self.y is None else self._condition(Cg)

    def quadratic(self, v) -> float:
        """vᵀ P v (on the hyperplane: the conditioned Gaussian's quadratic form)."""
        return float(v @ (self.P @ v))


class PCNLChain:
    r"""One pCNL Markov chain of a target on a `GaussianReference`.

    ``target.evaluate(x)`` returns an object with ``base``, ``tempered`` (−ln π =
    base + scale·tempered, up to a constant) and their gradients ``grad_base``,
    ``grad_tempered``. ``scale`` multiplies the tempered part (replica exchange in
    the potential amplitude, `fenics_filament.sampling.tempering`); ``step``
    δ ∈ (0, 4]; ``rng`` a numpy Generator, two draws per proposal (ξ and the
    Metropolis uniform) whatever happens, so a chain is reproducible from its seed.
    """

    def __init__(self, reference, target, x0, rng, step=1.0, scale=1.0, langevin=True):
        self.reference, self.target, self.rng = reference, target, rng
        self.step, self.scale, self.langevin = float(step), float(scale), langevin
        self.proposals = self.accepted = 0
        x0 = reference.project(np.asarray(x0, dtype=float))
        self.set_state(x0, target.evaluate(x0))

    # -------------------------------------------------------------- state

    def set_state(self, x, evaluation) -> None:
        """Take state x with its target evaluation (a replica swap hands both over)."""
        self.x, self.evaluation = x, evaluation
        self._neglog, self._drift = self._terms(x, evaluation)

    def _terms(self, x, ev):
        """(−ln π, C ∇Φ) at x: ∇Φ = ∇(−ln π) − P (x − m)."""
        neglog = ev.base + self.scale * ev.tempered
        if not self.langevin:
            return neglog, None
        grad = ev.grad_base + self.scale * ev.grad_tempered
        grad_phi = grad - self.reference.P @ (x - self.reference.mean)
        return neglog, self.reference.covariance_times(grad_phi)

    @property
    def neglog(self) -> float:
        """−ln π at the current state (this chain's scale)."""
        return self._neglog

    def rescale(self, scale: float) -> None:
        """Change the tempered factor (keeps the state)."""
        self.scale = float(scale)
        self.set_state(self.x, self.evaluation)

    # -------------------------------------------------------------- one proposal

    def _mean(self, x, drift, rho, beta):
        m = self.reference.mean
        mu = m + rho * (x - m)
        return mu if drift is None else mu - beta * drift

    def propose(self) -> bool:
        """One proposal and its Metropolis–Hastings decision; True if accepted."""
        rho, beta = step_coefficients(self.step)
        ref = self.reference
        noise = math.sqrt(1.0 - rho * rho)
        x = self.x
        mu_x = self._mean(x, self._drift, rho, beta)
        y = ref.project(mu_x + noise * ref.sample(self.rng))
        uniform = self.rng.random()
        ev = self.target.evaluate(y)
        neglog_y, drift_y = self._terms(y, ev)
        # ln[π(y) q(y → x)] − ln[π(x) q(x → y)], q Gaussian of covariance (1 − ρ²) C
        mu_y = self._mean(y, drift_y, rho, beta)
        var = 2.0 * noise * noise
        log_alpha = self._neglog - neglog_y
        log_alpha += (ref.quadratic(y - mu_x) - ref.quadratic(x - mu_y)) / var
        self.proposals += 1
        if uniform == 0.0 or math.log(uniform) < log_alpha:
            self.x, self.evaluation, self._neglog, self._drift = y, ev, neglog_y, drift_y
            self.accepted += 1
            return True
        return False

    def adapt(self, accepted: bool, count: int) -> None:
        """Burn-in only: ln δ += (accepted − 0.574)/(count + 1)^0.6, δ ≤ 4 (Robbins–Monro)."""
        gain = (float(accepted) - TARGET_ACCEPTANCE) / (count + 1) ** 0.6
        self.step = float(min(MAX_STEP, self.step * math.exp(gain)))

    @property
    def acceptance(self) -> float:
        return self.accepted / self.proposals if self.proposals else float("nan")
