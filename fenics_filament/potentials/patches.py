"""Bicubic Hermite patch tables of a `RandomField`: the ``hermite_table`` method.

Built once per realisation (docs/field_evaluation.md):

* exact V and its derivatives V_x, V_y, V_xy, V_xx, V_yy, V_xxy, V_xyy at the nodes
  of a regular grid, by the separable series (GEMMs, exact to round-off, no FFT);
* per cell, the 16 monomial coefficients c_ij (p = Σ c_ij t^i u^j in the local
  coordinates t, u ∈ [0, 1]) of the bicubic Hermite interpolants of V, V_x and V_y
  (corner values, first and mixed derivatives): 48 doubles per cell.

Evaluation per point: fold into the table, one gather of the cell's 48 doubles,
Horner in u then in t. The returned gradient is (p_Vx, p_Vy) and the returned
Hessian its exact Jacobian (consistent Newton linearisation; symmetric only to
interpolation accuracy); V is the separate patch p_V (C¹ across cells, like p_Vx
and p_Vy).

Sine box: the table covers only the box [0, Lx] × [0, Ly]; a point of the odd
continuation is folded into it, s' = L - |(s mod 2L) - L|, with σ = -1 where it
is reflected, and V = σxσy V', ∇V = (σy V'_x, σx V'_y),
∇∇V = [[σxσy ∂x V'_x, ∂y V'_x], [∂x V'_y, σxσy ∂y V'_y]] (a quarter of the
memory of the full period; the interpolant stays C¹ across the reflection lines
because the nodal data there are exact). Periodic box: one period.

Kernel: the per-point loop is a small C function (`KERNEL_SOURCE`), compiled
once with the system C compiler (which DOLFINx's JIT needs anyway) into
``$FENICS_FILAMENT_CACHE`` (default ``~/.cache/fenics-filament``) and called
through ctypes. numpy calls on (N, 12)-sized operands cost ≈ 3–10 µs each here,
so the same arithmetic in numpy (`HermiteTable.evaluate_numpy`, the fallback
if compiling fails or ``FENICS_FILAMENT_NO_KERNEL=1``) takes ≈ 0.2 ms at 401 points.

Grid: ``params.grid`` if given, else the coarsest grid whose a-priori estimate
(`gradient_error_estimate`) of the relative ∇V error is below
`TARGET_GRADIENT_ERROR`.
"""

from __future__ import annotations

import ctypes
import functools
import os
import warnings
from dataclasses import dataclass

import numpy as np

from fenics_filament.c_library import CompileError, shared_library

#: Relative ∇V error (max |error| / max |∇V|) the automatic grid aims at.
TARGET_GRADIENT_ERROR = 1e-6

#: Memory cap of an automatic table that falls short of its target [bytes]; a field
#: whose table would need more than `MAX_TARGET_TABLE_BYTES` (e.g. the paper's force
#: controlled set, 32 × 128 modes up to k = 20/µm: ≈ 1 GB for 1e-6) gets the finest
#: grid below this cap, and a warning with its estimated error.
MAX_TABLE_BYTES = 2**27

#: Memory cap of an automatic table that meets its target [bytes], set by measurement:
#: the paper's exponential field over the box of 50 filaments 10 µm apart (24 × 500 µm,
#: benchmarks/bench_throughput.py, 40 elements × 50) needs 197 × 4089 cells (295 MB)
#: for 1e-6; built in 1.5 s with a peak RSS of 0.78 GB, it evaluates at 70 ns per point
#: against 2.4 µs for the exact series (and ~100 ns per point for the 36 MB table of
#: 5 filaments: a larger table costs no time per point).
MAX_TARGET_TABLE_BYTES = 320 * 2**20

#: Safety factor of `gradient_error_estimate`: the measured max |error| /
#: max |∇V| is 0.74–1.05 times the bare rms-ratio estimate (exponential and force
#: controlled, sine and periodic, docs/field_evaluation.md).
ESTIMATE_CALIBRATION = 1.5

_BYTES_PER_CELL = 48 * 8

# 1D cubic Hermite: coefficients of t^0..t^3 from (p(0), p(1), p'(0), p'(1)).
_HERMITE = np.array([[1, 0, 0, 0], [0, 0, 1, 0], [-3, 3, -2, -1], [2, -2, 1, 1]], dtype=float)


def gradient_error_estimate(field, spacing: tuple[float, float]) -> float:
    """A-priori relative error of the interpolated ∇V on cells of width ``spacing``.

    A mode of wavenumber k interpolated by cubic Hermite has an error of order
    (k h)⁴/384 of its amplitude per direction; with the modes' gradient
    amplitudes w_k = |A_k| |k| the estimate is the rms ratio
    sqrt(Σ (w_k e_k)²) / sqrt(Σ w_k²), e_k = ((k_x h_x)⁴ + (k_y h_y)⁴)/384,
    times `ESTIMATE_CALIBRATION`.
    """
    kx, ky = field._wavenumbers
    w = np.abs(field.amplitudes) * np.hypot(kx[:, None], ky[None, :])
    norm = np.sqrt((w**2).sum())
    if norm == 0:
        return 0.0
    e = ((kx[:, None] * spacing[0]) ** 4 + (ky[None, :] * spacing[1]) ** 4) / 384
    return float(ESTIMATE_CALIBRATION * np.sqrt(((w * e) ** 2).sum()) / norm)


def _spacing(field, cells) -> tuple[float, float]:
    lx, ly = field.params.box
    return lx / cells[0], ly / cells[1]


def _cells(field, target: float) -> tuple[tuple[int, int], bool]:
    """The table's cells: ``params.grid``, or the coarsest grid of near-square cells
    (refined in steps of ≈ 5 %) whose `gradient_error_estimate` <= ``target``
    within `MAX_TARGET_TABLE_BYTES`, else the finest grid within `MAX_TABLE_BYTES`;
    and whether the caps stopped the refinement short of the target."""
    p = field.params
    if p.grid is not None:
        return tuple(p.grid), False
    lx, ly = p.box
    h = min(lx, ly) / 2
    chosen = None  # the finest grid so far within MAX_TABLE_BYTES
    while True:
        cells = (max(2, int(np.ceil(lx / h))), max(2, int(np.ceil(ly / h))))
        size = _BYTES_PER_CELL * cells[0] * cells[1]
        if chosen is not None and size > MAX_TARGET_TABLE_BYTES:
            return chosen, True
        if chosen is None or size <= MAX_TABLE_BYTES:
            chosen = cells
        if gradient_error_estimate(field, _spacing(field, cells)) <= target:
            return cells, False
        h /= 1.05


def table_grid(field, target: float = TARGET_GRADIENT_ERROR) -> tuple[int, int]:
    """Cells (nx, ny) of the table (`_cells`; a ``RuntimeWarning`` with its
    estimated error if the memory cap stopped the automatic grid short of ``target``)."""
    cells, capped = _cells(field, target)
    if capped:
        error = gradient_error_estimate(field, _spacing(field, cells))
        warnings.warn(
            f"hermite_table: grid {list(cells)} capped by MAX_TABLE_BYTES; estimated "
            f"relative ∇V error {error:.1e} > {target:.0e} (set potential.grid)",
            RuntimeWarning,
            stacklevel=3,
        )
    return cells


def table_bytes(field, target: float = TARGET_GRADIENT_ERROR) -> int:
    """Memory of ``field``'s table (``params.grid`` or automatic, without warnings)."""
    nx, ny = _cells(field, target)[0]
    return _BYTES_PER_CELL * nx * ny


def table_meets_target(field, target: float = TARGET_GRADIENT_ERROR) -> bool:
    """Whether ``field``'s table (``params.grid`` or automatic, within
    `MAX_TARGET_TABLE_BYTES`) has an estimated relative ∇V error <= ``target``."""
    cells = _cells(field, target)[0]
    return gradient_error_estimate(field, _spacing(field, cells)) <= target


def _nodal_derivatives(field, cells):
    """Exact ∂_x^a ∂_y^b V at the (nx+1) × (ny+1) table nodes, keyed (a, b)."""
    lx, ly = field.params.box
    x = np.linspace(0.0, lx, cells[0] + 1)
    y = np.linspace(0.0, ly, cells[1] + 1)
    kx, ky = field._wavenumbers
    fx0, fx1 = field._factors(x, axis=0)
    fy0, fy1 = field._factors(y, axis=1)
    fx = [fx0, fx1, fx0 * -(kx**2)]
    fy = [fy0, fy1, fy0 * -(ky**2)]
    a = np.array(field.amplitudes)
    left = [f @ a for f in fx]
    orders = [(0, 0), (1, 0), (0, 1), (1, 1), (2, 0), (0, 2), (2, 1), (1, 2)]
    return {(i, j): np.real(left[i] @ fy[j].T) for i, j in orders}


def _patch_coefficients(g, gx, gy, gxy, spacing):
    """Monomial coefficients (nx, ny, 4 [t power], 4 [u power]) of the bicubic patches."""
    hx, hy = spacing
    gt, gu, gtu = gx * hx, gy * hy, gxy * (hx * hy)
    nx, ny = g.shape[0] - 1, g.shape[1] - 1
    f = np.empty((nx, ny, 4, 4))  # [p(0), p(1), p'(0), p'(1)] in t × the same in u
    for a, (row, row_u) in enumerate(((g, gu), (gt, gtu))):
        for di in range(2):
            for dj in range(2):
                cx, cy = slice(di, di + nx), slice(dj, dj + ny)
                f[:, :, 2 * a + di, dj] = row[cx, cy]
                f[:, :, 2 * a + di, 2 + dj] = row_u[cx, cy]
    # C = H F Hᵀ per cell, as one GEMM on the flattened 4 × 4 blocks
    c = f.reshape(nx * ny, 16) @ np.kron(_HERMITE, _HERMITE).T
    return c.reshape(nx, ny, 4, 4)


# --------------------------------------------------------------------- the C kernel
KERNEL_SOURCE = r"""
#include <math.h>

/* s mod period in [0, period] (numpy's float mod; fmod only when outside) */
static inline double wrap(double s, double period)
{
    if (!(s >= 0 && s < period)) {
        s = fmod(s, period);
        if (s < 0) s += period;
    }
    return s;
}

/* V, grad V (n x 2), Hessian (n x 2 x 2) from the bicubic patch table `coef`
   (nx*ny rows of 48 doubles, [j (u power)][i (t power)][field V, Vx, Vy]).
   See fenics_filament/potentials/patches.py; evaluate_numpy is the same arithmetic. */
void hermite_table_eval(long n, const double *pts, const double *coef, long nx, long ny,
                        double x0, double y0, double ihx, double ihy, int sine,
                        double *v, double *g, double *h)
{
    const double fx = (double)nx, fy = (double)ny;
    for (long p = 0; p < n; ++p) {
        double sx = (pts[2 * p] - x0) * ihx, sy = (pts[2 * p + 1] - y0) * ihy;
        double sgx = 1.0, sgy = 1.0;
        if (!isfinite(sx) || !isfinite(sy)) {
            v[p] = g[2 * p] = g[2 * p + 1] = NAN;
            h[4 * p] = h[4 * p + 1] = h[4 * p + 2] = h[4 * p + 3] = NAN;
            continue;
        }
        if (sine) {
            const double qx = wrap(sx, 2.0 * fx) - fx, qy = wrap(sy, 2.0 * fy) - fy;
            if (!(qx < 0)) sgx = -1.0;
            if (!(qy < 0)) sgy = -1.0;
            sx = fx - fabs(qx);
            sy = fy - fabs(qy);
        } else {
            sx = wrap(sx, fx);
            sy = wrap(sy, fy);
        }
        long i = (long)sx, j = (long)sy;
        if (i > nx - 1) i = nx - 1;
        if (j > ny - 1) j = ny - 1;
        const double t = sx - (double)i, u = sy - (double)j;
        const double *c = coef + 48 * (i * ny + j);
        double a[4][3], b[4][3];
        for (int k = 0; k < 12; ++k) {
            const double c0 = c[k], c1 = c[12 + k], c2 = c[24 + k], c3 = c[36 + k];
            a[k / 3][k % 3] = ((c3 * u + c2) * u + c1) * u + c0;
            b[k / 3][k % 3] = (3.0 * c3 * u + 2.0 * c2) * u + c1;
        }
        double val[3], dt[3], du[3];
        for (int f = 0; f < 3; ++f) {
            val[f] = ((a[3][f] * t + a[2][f]) * t + a[1][f]) * t + a[0][f];
            dt[f] = (3.0 * a[3][f] * t + 2.0 * a[2][f]) * t + a[1][f];
            du[f] = ((b[3][f] * t + b[2][f]) * t + b[1][f]) * t + b[0][f];
        }
        const double both = sgx * sgy;
        v[p] = both * val[0];
        g[2 * p] = sgy * val[1];
        g[2 * p + 1] = sgx * val[2];
        h[4 * p] = both * dt[1] * ihx;
        h[4 * p + 1] = du[1] * ihy;
        h[4 * p + 2] = dt[2] * ihx;
        h[4 * p + 3] = both * du[2] * ihy;
    }
}
"""

#: Flags of the kernel library (`fenics_filament.c_library.shared_library`).
_FLAGS = ("-O3", "-fPIC", "-shared")


@functools.cache
def kernel():
    """The compiled ``hermite_table_eval`` (ctypes), or None (then numpy is used).

    The library is keyed by the hash of source and flags, compiled into a
    temporary file and renamed into place, so concurrent MPI ranks are safe.
    ``FENICS_FILAMENT_NO_KERNEL=1`` (read on first use) forces numpy.
    """
    if os.environ.get("FENICS_FILAMENT_NO_KERNEL", "") not in ("", "0"):
        return None
    try:
        function = shared_library("hermite_table", KERNEL_SOURCE, _FLAGS).hermite_table_eval
    except CompileError as error:
        warnings.warn(
            f"hermite_table: C kernel unavailable ({error}); evaluating in numpy",
            RuntimeWarning,
            stacklevel=2,
        )
        return None
    double, pointer, long = ctypes.c_double, ctypes.c_void_p, ctypes.c_long
    function.argtypes = [long, pointer, pointer, long, long, double, double, double, double]
    function.argtypes += [ctypes.c_int, pointer, pointer, pointer]
    function.restype = None
    return function


# --------------------------------------------------------------------- the table
@dataclass(frozen=True, eq=False)
class HermiteTable:
    """Patch coefficients of V, V_x, V_y on ``cells`` = (nx, ny) cells of width ``spacing``.

    ``coefficients``: (nx·ny, 48), row of cell (i, j) at i·ny + j, laid out
    [j (u power), i (t power), field (V, V_x, V_y)]. ``setup_seconds``: build time.
    """

    coefficients: np.ndarray
    cells: tuple[int, int]
    spacing: tuple[float, float]
    origin: tuple[float, float]
    sine: bool
    setup_seconds: float = 0.0

    def __post_init__(self):  # constants of evaluate_numpy, as arrays
        set_ = object.__setattr__
        rows = self.cells[0] * self.cells[1]
        coefficients = np.ascontiguousarray(self.coefficients, dtype=float).reshape(rows, 48)
        coefficients.flags.writeable = False
        set_(self, "coefficients", coefficients)
        set_(self, "_cells", np.array(self.cells, dtype=float))
        set_(self, "_last_cell", np.array(self.cells, dtype=np.intp) - 1)
        set_(self, "_origin", np.array(self.origin, dtype=float))
        set_(self, "_inverse_spacing", 1.0 / np.array(self.spacing, dtype=float))
        # kernel arguments: the (read-only, kept alive) table and the constants
        set_(self, "_address", self.coefficients.ctypes.data)
        (x0, y0), (ihx, ihy) = self.origin, self._inverse_spacing
        set_(self, "_constants", (*self.cells, x0, y0, float(ihx), float(ihy), int(self.sine)))

    @classmethod
    def build(cls, field, cells: tuple[int, int] | None = None) -> HermiteTable:
        """The table of ``field`` (``cells`` default: `table_grid`)."""
        import time

        start = time.perf_counter()
        cells = table_grid(field) if cells is None else tuple(int(c) for c in cells)
        lx, ly = field.params.box
        spacing = (lx / cells[0], ly / cells[1])
        d = _nodal_derivatives(field, cells)
        fields = [
            (d[0, 0], d[1, 0], d[0, 1], d[1, 1]),  # V
            (d[1, 0], d[2, 0], d[1, 1], d[2, 1]),  # V_x
            (d[0, 1], d[1, 1], d[0, 2], d[1, 2]),  # V_y
        ]
        c = np.empty((cells[0], cells[1], 4, 4, 3))  # rows of [j, i, f]
        for k, g in enumerate(fields):
            c[..., k] = _patch_coefficients(*g, spacing).transpose(0, 1, 3, 2)
        return cls(
            coefficients=c,
            cells=cells,
            spacing=spacing,
            origin=tuple(float(o) for o in field.params.origin),
            sine=field.params.boundary == "sine",
            setup_seconds=time.perf_counter() - start,
        )

    @property
    def nbytes(self) -> int:
        """Memory of the table in bytes (48 doubles per cell)."""
        return self.coefficients.nbytes

    def evaluate(self, points: np.ndarray):
        """(V, ∇V, ∇∇V) at ``points`` (N, 2), shapes (N,), (N, 2), (N, 2, 2)."""
        function = kernel()
        if function is None:
            return self.evaluate_numpy(points)
        points = np.ascontiguousarray(points, dtype=float)
        n = points.shape[0]
        out = np.empty(7 * n)  # [V | ∇V | ∇∇V], one allocation, contiguous views
        address = out.ctypes.data
        function(
            n,
            points.ctypes.data,
            self._address,
            *self._constants,
            address,
            address + 8 * n,
            address + 24 * n,
        )
        return out[:n], out[n : 3 * n].reshape(n, 2), out[3 * n :].reshape(n, 2, 2)

    def evaluate_numpy(self, points: np.ndarray):
        """`evaluate` in numpy (the kernel's arithmetic, vectorised over points)."""
        n = points.shape[0]
        cells = self._cells
        s = points - self._origin
        s *= self._inverse_spacing
        if self.sine:  # fold the odd continuation into the box, σ = -1 where reflected
            np.mod(s, 2 * cells, out=s)
            s -= cells
            sign = np.where(s < 0, 1.0, -1.0)
            np.abs(s, out=s)
            np.subtract(cells, s, out=s)
        else:
            np.mod(s, cells, out=s)
        index = s.astype(np.intp)  # NaN points: any index, NaN results (as the kernel)
        np.clip(index, 0, self._last_cell, out=index)
        s -= index
        flat = index[:, 0] * self.cells[1]
        flat += index[:, 1]
        c = self.coefficients.take(flat, axis=0).reshape(n, 4, 4, 3)  # [j, i, f]
        u = s[:, 1, None, None]
        a = ((c[:, 3] * u + c[:, 2]) * u + c[:, 1]) * u + c[:, 0]  # (n, i, f)
        b = (3 * c[:, 3] * u + 2 * c[:, 2]) * u + c[:, 1]
        t = s[:, 0, None]
        value = ((a[:, 3] * t + a[:, 2]) * t + a[:, 1]) * t + a[:, 0]  # (n, f)
        dt = (3 * a[:, 3] * t + 2 * a[:, 2]) * t + a[:, 1]
        du = ((b[:, 3] * t + b[:, 2]) * t + b[:, 1]) * t + b[:, 0]
        hess = np.empty((n, 2, 2))
        hess[:, :, 0] = dt[:, 1:] * self._inverse_spacing[0]
        hess[:, :, 1] = du[:, 1:] * self._inverse_spacing[1]
        v, grad = value[:, 0], value[:, 1:]
        if self.sine:
            both = sign[:, 0] * sign[:, 1]
            v = v * both
            grad = grad * sign[:, ::-1]
            hess[:, 0, 0] *= both
            hess[:, 1, 1] *= both
        return v, np.ascontiguousarray(grad), hess
