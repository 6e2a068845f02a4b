"""A sampled random potential as an immutable value object: V, ∇V, ∇∇V anywhere.

Two representations (docs/potentials.md, "Conventions"), coordinates relative to
the box origin (x0, y0):

* sine box:  V = Σ_{m,n>=1} A_mn sin(k_x x) sin(k_y y), k = π(m/Lx, n/Ly);
  defined everywhere as the odd continuation, period (2Lx, 2Ly);
* periodic:  V = Re Σ_{m=-Mx..Mx, n=0..My} c_mn exp(i k·x), k = 2π(m/Lx, n/Ly),
  with c_mn = a - i b on the half plane (n = 0, m < 0 are zero), period (Lx, Ly).

Evaluation methods (compared in docs/benchmarks.md):

* ``direct``: the series itself, separable: per point the 1D factors
  exp(i k_x x), exp(i k_y y) by a cumulative product, then one small GEMM
  (points × Mx) @ (Mx × My) per derivative order in x. Exact to round-off.
* ``grid_fd_bilinear``: the paper's section VI.B: V on the grid by FFT, ∇V and ∇∇V by
  central finite differences, bilinear interpolation.
* ``hermite_table``: bicubic Hermite patches of V, V_x, V_y from exact nodal
  derivatives, 16 monomial coefficients per cell and field precomputed once, one
  compiled loop per call; Hessian = exact Jacobian of the returned gradient
  (`fenics_filament.potentials.patches`, docs/field_evaluation.md).
"""

from __future__ import annotations

import dataclasses
import functools
from dataclasses import dataclass

import numpy as np

from fenics_filament.potentials.parameters import EVALUATIONS, PotentialParameters
from fenics_filament.potentials.patches import HermiteTable
from fenics_filament.potentials.spectra import periodic_wavenumbers, sine_wavenumbers


@dataclass(frozen=True)
class GridSample:
    """V and the force -∇V on a regular grid of the box; arrays indexed [i, j] = (x_i, y_j)."""

    x: np.ndarray
    y: np.ndarray
    value: np.ndarray
    force: np.ndarray


def _as_points(points) -> np.ndarray:
    points = np.asarray(points, dtype=float)
    if points.ndim != 2 or points.shape[1] != 2:
        raise ValueError(f"points must have shape (N, 2), got {points.shape}")
    return points


def _phase_powers(theta: np.ndarray, count: int) -> np.ndarray:
    """exp(i m θ) for m = 1..count, shape (N, count), by doubling products.

    Block [m0+1, 2 m0] = block [1, m0] · exp(i m0 θ): log2(count) vectorised steps,
    rounding error ≈ (1 + log2 count) ε.
    """
    out = np.empty((theta.size, count), dtype=complex)
    out[:, 0] = np.exp(1j * theta)
    filled = 1
    while filled < count:
        take = min(filled, count - filled)
        np.multiply(out[:, :take], out[:, filled - 1 : filled], out=out[:, filled : filled + take])
        filled += take
    return out


def _readonly(array: np.ndarray) -> np.ndarray:
    array = np.array(array)
    array.flags.writeable = False
    return array


@dataclass(frozen=True, eq=False)
class RandomField:
    """One realisation of a quenched random potential (paper, section II).

    ``amplitudes``: real (Mx, My) array A_mn for the sine box, complex (2Mx+1, My+1)
    array c_mn for the periodic box (see module docstring). Build it with
    `fenics_filament.potentials.sample_field`.
    """

    params: PotentialParameters
    amplitudes: np.ndarray
    realisation: int = 0

    def __post_init__(self):
        object.__setattr__(self, "amplitudes", _readonly(self.amplitudes))

    # ------------------------------------------------------------------ public API
    def value(self, points, method: str | None = None) -> np.ndarray:
        """V at ``points`` (N, 2), shape (N,), in pN."""
        if self._method(method) == "direct":
            return self._direct(_as_points(points), order=0)[0]
        return self.evaluate(points, method)[0]

    def gradient(self, points, method: str | None = None) -> np.ndarray:
        """∇V at ``points`` (N, 2), shape (N, 2); the force per length is -∇V."""
        if self._method(method) == "direct":
            return self._direct(_as_points(points), order=1)[1]
        return self.evaluate(points, method)[1]

    def hessian(self, points, method: str | None = None) -> np.ndarray:
        """∇∇V at ``points`` (N, 2), shape (N, 2, 2)."""
        return self.evaluate(points, method)[2]

    def evaluate(self, points, method: str | None = None):
        """(V, ∇V, ∇∇V) at ``points`` (N, 2): shapes (N,), (N, 2), (N, 2, 2).

        ``method`` overrides ``params.evaluation`` (one of ``EVALUATIONS``).
        """
        points = _as_points(points)
        method = self._method(method)
        if method == "direct":
            return self._direct(points, order=2)
        if method == "hermite_table":
            return self.hermite_table.evaluate(points)
        return self._grid_fd_bilinear(points)

    def on_grid(self, nx: int, ny: int) -> GridSample:
        """V and -∇V (exact series) on nx × ny points spanning the box, edges included."""
        (x0, y0), (lx, ly) = self.params.origin, self.params.box
        x = np.linspace(x0, x0 + lx, nx)
        y = np.linspace(y0, y0 + ly, ny)
        fx, dfx = self._factors(x - x0, axis=0)
        fy, dfy = self._factors(y - y0, axis=1)
        a = self.amplitudes
        value = np.real(fx @ a @ fy.T)
        force = -np.stack([np.real(dfx @ a @ fy.T), np.real(fx @ a @ dfy.T)], axis=-1)
        return GridSample(x=x, y=y, value=value, force=force)

    @functools.cached_property
    def hermite_table(self) -> HermiteTable:
        """The patch table of ``hermite_table`` (built on first use; ``params.grid`` or
        automatic), with its ``cells``, ``nbytes`` and ``setup_seconds``."""
        return HermiteTable.build(self)

    # ------------------------------------------------------------------ internals
    def _method(self, method: str | None) -> str:
        method = self.params.evaluation if method is None else method
        if method not in EVALUATIONS:
            raise ValueError(f"unknown evaluation {method!r}; one of {EVALUATIONS}")
        return "direct" if method == "auto" else method

    @functools.cached_property
    def _coefficients(self) -> np.ndarray:
        """A private writeable copy of the amplitudes for the GEMMs.

        numpy's matmul leaves BLAS for read-only complex operands (≈ 30x slower).
        """
        return np.array(self.amplitudes)

    @property
    def _swap_axes(self) -> bool:
        """Sum the GEMM over the longer mode axis: the elementwise work is N × (shorter)."""
        return self.params.modes[1] > self.params.modes[0]

    @functools.cached_property
    def _transposed(self) -> RandomField:
        """The same field with x and y exchanged (sine box), for `_direct`."""
        p = self.params
        swapped = dataclasses.replace(
            p, box=p.box[::-1], modes=p.modes[::-1], origin=p.origin[::-1], grid=None
        )
        return RandomField(
            params=swapped, amplitudes=self.amplitudes.T, realisation=self.realisation
        )

    @functools.cached_property
    def _real_coefficients(self) -> np.ndarray:
        """[[a, -b], [b, a]] of c = a - i b, so [Re E | Im E] @ it = [Re | Im] of E @ c."""
        a, b = self.amplitudes.real, -self.amplitudes.imag
        return np.block([[a, -b], [b, a]])

    @property
    def _is_sine(self) -> bool:
        return self.params.boundary == "sine"

    @functools.cached_property
    def _wavenumbers(self) -> tuple[np.ndarray, np.ndarray]:
        if self._is_sine:
            return sine_wavenumbers(self.params)
        return periodic_wavenumbers(self.params)

    def _factors(self, s: np.ndarray, axis: int):
        """1D factors along ``axis`` and their derivative, shape (len(s), modes).

        Sine box: sin(k s), k cos(k s) for m = 1..M. Periodic: exp(i k s) and
        i k exp(i k s) for m = -M..M (x) or 0..M (y).
        """
        k = self._wavenumbers[axis]
        count = self.params.modes[axis]
        step = (np.pi if self._is_sine else 2 * np.pi) / self.params.box[axis]
        pos = _phase_powers(step * s, count)
        if self._is_sine:
            return pos.imag, pos.real * k
        ones = np.ones((s.size, 1), dtype=complex)
        e = np.hstack([np.conj(pos[:, ::-1]), ones, pos]) if axis == 0 else np.hstack([ones, pos])
        return e, e * (1j * k)

    def _direct(self, points: np.ndarray, order: int):
        """The series summed exactly: separable factors and one GEMM per x-derivative."""
        x0, y0 = self.params.origin
        kx, ky = self._wavenumbers
        n = points.shape[0]
        a = self._coefficients
        if self._is_sine and self._swap_axes:
            v, *rest = self._transposed._direct(points[:, ::-1], order)
            rest = [r[:, ::-1] if r.ndim == 2 else r[:, ::-1, ::-1] for r in rest]
            return (v, *rest)
        if self._is_sine:
            ex = _phase_powers(np.pi / self.params.box[0] * (points[:, 0] - x0), kx.size)
            ey = _phase_powers(np.pi / self.params.box[1] * (points[:, 1] - y0), ky.size)
            b = np.empty(((order + 1) * n, kx.size))  # [sin, k cos, -k² sin](k_x x)
            np.copyto(b[:n], ex.imag)
            if order >= 1:
                np.multiply(ex.real, kx, out=b[n : 2 * n])
            if order >= 2:
                np.multiply(b[:n], -(kx**2), out=b[2 * n :])
            p = b @ a  # (order+1)·N × My
            sy = np.ascontiguousarray(ey.imag)
            cyk = ey.real * ky
            p0 = p[:n]
            v = np.einsum("ij,ij->i", p0, sy)
            if order == 0:
                return (v,)
            p1 = p[n : 2 * n]
            grad = np.stack([np.einsum("ij,ij->i", p1, sy), np.einsum("ij,ij->i", p0, cyk)], -1)
            if order == 1:
                return v, grad
            p2 = p[2 * n :]
            hxy = np.einsum("ij,ij->i", p1, cyk)
            hess = np.empty((n, 2, 2))
            hess[:, 0, 0] = np.einsum("ij,ij->i", p2, sy)
            hess[:, 0, 1] = hess[:, 1, 0] = hxy
            hess[:, 1, 1] = -np.einsum("ij,ij->i", p0, sy * ky**2)
            return v, grad, hess
        # periodic: real arithmetic only (complex GEMMs thrash OpenBLAS threads):
        # Re/Im of (E_x (i k_x)^p) @ c as one real GEMM [Re E | Im E] @ [[a, -b], [b, a]]
        ex, _ = self._factors(points[:, 0] - x0, axis=0)
        ey, _ = self._factors(points[:, 1] - y0, axis=1)
        cx, sx, cy, sy = ex.real, ex.imag, ey.real, ey.imag
        blocks = [np.hstack([cx, sx]), np.hstack([-sx * kx, cx * kx])]
        blocks = (blocks + [np.hstack([-cx * kx**2, -sx * kx**2])])[: order + 1]
        p = np.vstack(blocks) @ self._real_coefficients
        my = cy.shape[1]

        def rowsum(q, wre, wim):  # Re(q · w) summed over n, q = [Re | Im]
            return np.einsum("ij,ij->i", q[:, :my], wre) - np.einsum("ij,ij->i", q[:, my:], wim)

        p0 = p[:n]
        v = rowsum(p0, cy, sy)
        if order == 0:
            return (v,)
        p1 = p[n : 2 * n]
        cyk, syk = -sy * ky, cy * ky  # i k_y E_y
        grad = np.stack([rowsum(p1, cy, sy), rowsum(p0, cyk, syk)], -1)
        if order == 1:
            return v, grad
        p2 = p[2 * n :]
        hxy = rowsum(p1, cyk, syk)
        hess = np.empty((n, 2, 2))
        hess[:, 0, 0] = rowsum(p2, cy, sy)
        hess[:, 0, 1] = hess[:, 1, 0] = hxy
        hess[:, 1, 1] = rowsum(p0, -cy * ky**2, -sy * ky**2)
        return v, grad, hess

    # ---- grid_fd_bilinear: the paper's grid over one full period of the (continued) field
    @functools.cached_property
    def _period_grid(self):
        """(full coefficient array F over the period grid, period, spacing)."""
        nx, ny = self.params.grid_intervals()
        lx, ly = self.params.box
        mx, my = self.params.modes
        a = self.amplitudes
        if self._is_sine:
            gx, gy, period = 2 * nx, 2 * ny, (2 * lx, 2 * ly)
            f = np.zeros((gx, gy), dtype=complex)
            m, n = np.arange(1, mx + 1), np.arange(1, my + 1)
            for sm in (1, -1):
                for sn in (1, -1):
                    f[np.ix_(sm * m % gx, sn * n % gy)] += -0.25 * sm * sn * a
        else:
            gx, gy, period = nx, ny, (lx, ly)
            f = np.zeros((gx, gy), dtype=complex)
            m, n = np.arange(-mx, mx + 1), np.arange(0, my + 1)
            f[np.ix_(m % gx, n % gy)] += 0.5 * a
            f[np.ix_(-m % gx, -n % gy)] += 0.5 * np.conj(a)
        spacing = (period[0] / gx, period[1] / gy)
        return f, period, spacing

    def _synthesise(self, dx: int, dy: int) -> np.ndarray:
        """∂_x^dx ∂_y^dy V on the period grid, exactly, by one inverse FFT."""
        f, period, _ = self._period_grid
        gx, gy = f.shape
        kx = 2 * np.pi * np.fft.fftfreq(gx, d=period[0] / gx)
        ky = 2 * np.pi * np.fft.fftfreq(gy, d=period[1] / gy)
        spectrum = f * ((1j * kx[:, None]) ** dx * (1j * ky[None, :]) ** dy)
        return np.real(np.fft.ifft2(spectrum)) * (gx * gy)

    def _cell(self, points: np.ndarray):
        """Wrapped cell indices (i0, i1, j0, j1) and local coordinates (t, u) in [0, 1)."""
        f, period, (hx, hy) = self._period_grid
        gx, gy = f.shape
        x0, y0 = self.params.origin
        sx = np.mod(points[:, 0] - x0, period[0]) / hx
        sy = np.mod(points[:, 1] - y0, period[1]) / hy
        i0, j0 = np.floor(sx).astype(np.intp), np.floor(sy).astype(np.intp)
        t, u = sx - i0, sy - j0
        i0, j0 = i0 % gx, j0 % gy
        return i0, (i0 + 1) % gx, j0, (j0 + 1) % gy, t, u

    @functools.cached_property
    def _fd_data(self) -> np.ndarray:
        """The paper's grid: V by FFT, then central differences: [V, Vx, Vy, Vxx, Vxy, Vyy]."""
        _, _, (hx, hy) = self._period_grid
        v = self._synthesise(0, 0)

        def ddx(f):
            return (np.roll(f, -1, axis=0) - np.roll(f, 1, axis=0)) / (2 * hx)

        def ddy(f):
            return (np.roll(f, -1, axis=1) - np.roll(f, 1, axis=1)) / (2 * hy)

        vx, vy = ddx(v), ddy(v)
        hxy = 0.5 * (ddy(vx) + ddx(vy))
        return _readonly(np.stack([v, vx, vy, ddx(vx), hxy, ddy(vy)], axis=-1))

    def _grid_fd_bilinear(self, points: np.ndarray):
        data = self._fd_data
        i0, i1, j0, j1, t, u = self._cell(points)
        w = [(1 - t) * (1 - u), t * (1 - u), (1 - t) * u, t * u]
        vals = (
            data[i0, j0] * w[0][:, None]
            + data[i1, j0] * w[1][:, None]
            + data[i0, j1] * w[2][:, None]
            + data[i1, j1] * w[3][:, None]
        )
        hess = vals[:, [3, 4, 4, 5]].reshape(-1, 2, 2)
        return vals[:, 0], vals[:, 1:3].copy(), hess
