"""The C source of the compiled Newton solve (`fenics_filament.fe.compiled`).

No equation of the model is written here: residual, tangent and MIP section
forces come from the FFCx ``tabulate_tensor_float64`` kernels of the problem's
own compiled forms and expression, called by address. The C code gathers their
coefficients from one flat store, assembles into 3 × 3 node blocks of a
block-tridiagonal matrix (dolfinx's Dirichlet convention: constrained rows
and columns zero, 1 on the diagonal, residual rows equal to the iterate),
solves by block LU plus one refinement step (PETSc's ``richardson`` with two
iterations of an LU preconditioner) and runs the Newton loop of
`fenics_filament.fe.newton.convergence_test` with the rotation limit of
`fenics_filament.fe.newton.RotationLimit`.
"""

NEWTON_SOURCE = r"""
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

typedef void (*kernel_t)(double *, const double *, const double *, const double *,
                         const int *, const uint8_t *, void *);
typedef void (*table_t)(long, const double *, const double *, long, long, double, double,
                        double, double, int, double *, double *, double *);
typedef void (*callback_t)(void);

typedef struct {
    kernel_t kernel;
    const int32_t *gather; /* ncells x stride: store index of each packed coefficient */
    int32_t stride;
    const double *constants;
} form_t;

typedef struct {
    int32_t ncells, nblocks, nfixed, nrotations;
    const double *coordinates;  /* ncells x 6 */
    const int32_t *cell_blocks; /* ncells x 2: node block of each cell vertex */
    const int32_t *fixed;
    const int32_t *rotations;
    double *store;
    int32_t iterate; /* offset of w in the store */
    form_t residual, jacobian, step_jacobian;
    form_t step_offset;      /* the cell integrals of the step-constant part at w = 0 */
    const double *step_rest; /* its other integrals (end loads), assembled, or NULL */
    int32_t mip;
    form_t forces;
    int32_t forces_size;
    const int32_t *forces_out; /* ncells x forces_size store indices */
    int32_t base, step;
    int32_t potential; /* 0 none, 1 table kernel, 2 callback */
    int32_t nnodes;
    const double *reference; /* nnodes x 2 */
    const int32_t *node_dofs; /* nnodes x 3 */
    int32_t anchor; /* offset of w_n (midpoint evaluation) or -1 */
    const int32_t *gradient_out, *hessian_out; /* nnodes x 2, nnodes x 4 store indices */
    table_t table;
    const double *table_coefficients;
    long table_nx, table_ny;
    double table_x0, table_y0, table_ihx, table_ihy;
    int32_t table_sine;
    callback_t callback;
    double rtol, atol, xtol, max_rotation;
    int32_t max_iterations;
    double *work; /* ff_work_size doubles of scratch, or NULL: allocated per call */
} problem_t;

typedef struct {
    double *D, *L, *U;    /* blocks (i,i), (i,i-1), (i,i+1) */
    double *SD, *SL, *SU; /* the step-constant part */
    double *G, *X;        /* factor: inverse pivot blocks, G^-1 U */
    double *F, *y, *r, *t, *b, *packed, *points, *values;
} work_t;

static void gather(const problem_t *p, const form_t *f, int32_t c, double *out)
{
    const int32_t *g = f->gather + (size_t)c * f->stride;
    for (int32_t j = 0; j < f->stride; ++j) out[j] = p->store[g[j]];
}

static const int zero_index = 0;

static void assemble_vector(const problem_t *p, work_t *w, const form_t *f, double *b)
{
    memset(b, 0, sizeof(double) * 3 * p->nblocks);
    for (int32_t c = 0; c < p->ncells; ++c) {
        double A[6] = {0, 0, 0, 0, 0, 0};
        gather(p, f, c, w->packed);
        f->kernel(A, w->packed, f->constants, p->coordinates + 6 * c, &zero_index, NULL, NULL);
        for (int q = 0; q < 2; ++q) {
            const int32_t blk = p->cell_blocks[2 * c + q];
            for (int k = 0; k < 3; ++k) b[3 * blk + k] += A[3 * q + k];
        }
    }
}

/* D, L, U = the blocks of form f, added to the blocks start (or to zero if start is NULL) */
static void assemble_blocks(const problem_t *p, work_t *w, const form_t *f, double *D, double *L,
                            double *U, const double *const *start)
{
    const size_t n = (size_t)9 * p->nblocks;
    double *blocks[3] = {D, L, U};
    for (int k = 0; k < 3; ++k)
        if (start)
            memcpy(blocks[k], start[k], sizeof(double) * n);
        else
            memset(blocks[k], 0, sizeof(double) * n);
    for (int32_t c = 0; c < p->ncells; ++c) {
        double A[36];
        memset(A, 0, sizeof A);
        gather(p, f, c, w->packed);
        f->kernel(A, w->packed, f->constants, p->coordinates + 6 * c, &zero_index, NULL, NULL);
        for (int a = 0; a < 2; ++a) {
            const int32_t row = p->cell_blocks[2 * c + a];
            for (int b = 0; b < 2; ++b) {
                const int32_t col = p->cell_blocks[2 * c + b];
                double *B = col == row ? D : (col < row ? L : U);
                B += 9 * row;
                for (int i = 0; i < 3; ++i)
                    for (int j = 0; j < 3; ++j) B[3 * i + j] += A[(3 * a + i) * 6 + 3 * b + j];
            }
        }
    }
}

/* y = A x for the block-tridiagonal A */
static void multiply(int32_t nb, const double *D, const double *L, const double *U,
                     const double *x, double *y)
{
    for (int32_t i = 0; i < nb; ++i) {
        for (int r = 0; r < 3; ++r) {
            double s = 0.0;
            for (int k = 0; k < 3; ++k) s += D[9 * i + 3 * r + k] * x[3 * i + k];
            if (i > 0)
                for (int k = 0; k < 3; ++k) s += L[9 * i + 3 * r + k] * x[3 * (i - 1) + k];
            if (i < nb - 1)
                for (int k = 0; k < 3; ++k) s += U[9 * i + 3 * r + k] * x[3 * (i + 1) + k];
            y[3 * i + r] = s;
        }
    }
}

static void update_potential(const problem_t *p, work_t *w)
{
    if (p->potential == 2) {
        p->callback();
        return;
    }
    const double *x = p->store + p->iterate;
    for (int32_t j = 0; j < p->nnodes; ++j)
        for (int k = 0; k < 2; ++k) {
            const int32_t d = p->node_dofs[3 * j + k];
            const double u = p->anchor >= 0 ? 0.5 * (x[d] + p->store[p->anchor + d]) : x[d];
            w->points[2 * j + k] = p->reference[2 * j + k] + u;
        }
    const long n = p->nnodes;
    double *v = w->values, *g = v + n, *h = v + 3 * n;
    p->table(n, w->points, p->table_coefficients, p->table_nx, p->table_ny, p->table_x0,
             p->table_y0, p->table_ihx, p->table_ihy, p->table_sine, v, g, h);
    for (long j = 0; j < 2 * n; ++j) p->store[p->gradient_out[j]] = g[j];
    for (long j = 0; j < 4 * n; ++j) p->store[p->hessian_out[j]] = h[j];
}

/* The step-constant part A_s (blocks SD, SL, SU) and b_s (zero constrained rows). */
static void step_part(const problem_t *p, work_t *w)
{
    assemble_blocks(p, w, &p->step_jacobian, w->SD, w->SL, w->SU, NULL);
    assemble_vector(p, w, &p->step_offset, w->b);
    if (p->step_rest)
        for (int32_t i = 0; i < 3 * p->nblocks; ++i) w->b[i] += p->step_rest[i];
    for (int32_t i = 0; i < p->nfixed; ++i) w->b[p->fixed[i]] = 0.0;
}

/* F(x) = per-iteration part + A_s x + b_s, constrained rows = x */
static void residual(const problem_t *p, work_t *w)
{
    const double *x = p->store + p->iterate;
    if (p->potential) update_potential(p, w);
    assemble_vector(p, w, &p->residual, w->F);
    multiply(p->nblocks, w->SD, w->SL, w->SU, x, w->t);
    const int32_t n = 3 * p->nblocks;
    for (int32_t i = 0; i < n; ++i) w->F[i] += w->t[i] + w->b[i];
    for (int32_t i = 0; i < p->nfixed; ++i) w->F[p->fixed[i]] = x[p->fixed[i]];
}

static void jacobian(const problem_t *p, work_t *w)
{
    const double *const step[3] = {w->SD, w->SL, w->SU};
    assemble_blocks(p, w, &p->jacobian, w->D, w->L, w->U, step);
    for (int32_t f = 0; f < p->nfixed; ++f) {
        const int32_t d = p->fixed[f], b = d / 3, k = d % 3;
        for (int j = 0; j < 3; ++j) {
            w->D[9 * b + 3 * k + j] = w->L[9 * b + 3 * k + j] = w->U[9 * b + 3 * k + j] = 0.0;
            w->D[9 * b + 3 * j + k] = 0.0;
            if (b > 0) w->U[9 * (b - 1) + 3 * j + k] = 0.0;
            if (b < p->nblocks - 1) w->L[9 * (b + 1) + 3 * j + k] = 0.0;
        }
        w->D[9 * b + 3 * k + k] = 1.0;
    }
}

/* inverse of a 3 x 3 block from its cofactors (one division, no branches per entry);
   0 if singular */
static inline int invert3(const double *A, double *out)
{
    const double c00 = A[4] * A[8] - A[5] * A[7], c01 = A[5] * A[6] - A[3] * A[8],
                 c02 = A[3] * A[7] - A[4] * A[6];
    const double det = A[0] * c00 + A[1] * c01 + A[2] * c02;
    if (!(fabs(det) > 0.0) || !isfinite(det)) return 0;
    const double r = 1.0 / det;
    out[0] = c00 * r;
    out[1] = (A[2] * A[7] - A[1] * A[8]) * r;
    out[2] = (A[1] * A[5] - A[2] * A[4]) * r;
    out[3] = c01 * r;
    out[4] = (A[0] * A[8] - A[2] * A[6]) * r;
    out[5] = (A[2] * A[3] - A[0] * A[5]) * r;
    out[6] = c02 * r;
    out[7] = (A[1] * A[6] - A[0] * A[7]) * r;
    out[8] = (A[0] * A[4] - A[1] * A[3]) * r;
    return 1;
}

static inline void product3(const double *A, const double *B, double *C)
{
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j)
            C[3 * i + j] = A[3 * i] * B[j] + A[3 * i + 1] * B[3 + j] + A[3 * i + 2] * B[6 + j];
}

static int factor(int32_t nb, work_t *w)
{
    double S[9], T[9];
    for (int32_t i = 0; i < nb; ++i) {
        memcpy(S, w->D + 9 * i, sizeof S);
        if (i > 0) {
            product3(w->L + 9 * i, w->X + 9 * (i - 1), T);
            for (int k = 0; k < 9; ++k) S[k] -= T[k];
        }
        if (!invert3(S, w->G + 9 * i)) return 0;
        if (i < nb - 1) product3(w->G + 9 * i, w->U + 9 * i, w->X + 9 * i);
    }
    return 1;
}

static void substitute(int32_t nb, const work_t *w, const double *b, double *x)
{
    double s[3];
    for (int32_t i = 0; i < nb; ++i) {
        for (int r = 0; r < 3; ++r) {
            s[r] = b[3 * i + r];
            if (i > 0)
                for (int k = 0; k < 3; ++k) s[r] -= w->L[9 * i + 3 * r + k] * x[3 * (i - 1) + k];
        }
        for (int r = 0; r < 3; ++r)
            x[3 * i + r] = w->G[9 * i + 3 * r] * s[0] + w->G[9 * i + 3 * r + 1] * s[1] +
                           w->G[9 * i + 3 * r + 2] * s[2];
    }
    for (int32_t i = nb - 2; i >= 0; --i)
        for (int r = 0; r < 3; ++r)
            for (int k = 0; k < 3; ++k)
                x[3 * i + r] -= w->X[9 * i + 3 * r + k] * x[3 * (i + 1) + k];
}

/* y = J^-1 F by LU and one refinement step; 0 on a singular pivot */
static int linear_solve(const problem_t *p, work_t *w)
{
    const int32_t nb = p->nblocks, n = 3 * nb;
    if (!factor(nb, w)) return 0;
    substitute(nb, w, w->F, w->y);
    multiply(nb, w->D, w->L, w->U, w->y, w->t);
    for (int32_t i = 0; i < n; ++i) w->r[i] = w->F[i] - w->t[i];
    substitute(nb, w, w->r, w->t);
    for (int32_t i = 0; i < n; ++i) w->y[i] += w->t[i];
    return 1;
}

static void section_forces(const problem_t *p, work_t *w, int iteration)
{
    double *x = p->store + p->iterate, *base = p->store + p->base, *step = p->store + p->step;
    const int32_t n = 3 * p->nblocks;
    for (int32_t i = 0; i < n; ++i) {
        step[i] = iteration == 0 ? 0.0 : x[i] - base[i];
        if (iteration == 0) base[i] = x[i];
    }
    for (int32_t c = 0; c < p->ncells; ++c) {
        double out[16];
        memset(out, 0, sizeof out);
        gather(p, &p->forces, c, w->packed);
        p->forces.kernel(out, w->packed, p->forces.constants, p->coordinates + 6 * c, &zero_index,
                         NULL, NULL);
        for (int k = 0; k < p->forces_size; ++k)
            p->store[p->forces_out[(size_t)c * p->forces_size + k]] = out[k];
    }
    for (int32_t i = 0; i < n; ++i) base[i] = x[i];
}

static double norm2(const double *v, int32_t n)
{
    double s = 0.0;
    for (int32_t i = 0; i < n; ++i) s += v[i] * v[i];
    return sqrt(s);
}

/* Converged reasons as PETSc's: 2 fnorm abs, 3 fnorm relative, 4 step; failures
   -4 nan, -5 max iterations, -3 singular linear solve. */
static int test(const problem_t *p, int it, double fnorm, double fnorm0, double step)
{
    if (fnorm != fnorm) return -4;
    if (fnorm <= p->atol) return 2;
    if (it > 0 && fnorm <= p->rtol * fnorm0) return 3;
    if (it > 0 && step <= p->xtol) return 4;
    if (it >= p->max_iterations) return -5;
    return 0;
}

/* Doubles of scratch a solve needs. */
long ff_work_size(const problem_t *p)
{
    const size_t nb = p->nblocks, n = 3 * nb, nn = p->nnodes;
    size_t stride = p->residual.stride;
    if (p->jacobian.stride > stride) stride = p->jacobian.stride;
    if (p->step_jacobian.stride > stride) stride = p->step_jacobian.stride;
    if (p->step_offset.stride > stride) stride = p->step_offset.stride;
    if (p->mip && p->forces.stride > stride) stride = p->forces.stride;
    return (long)(8 * 9 * nb + 5 * n + stride + 7 * nn + 2 * nn + 8);
}

static int alloc(work_t *w, const problem_t *p)
{
    const size_t nb = p->nblocks, n = 3 * nb, nn = p->nnodes;
    double *m = p->work ? p->work : (double *)calloc((size_t)ff_work_size(p), sizeof(double));
    if (!m) return 0;
    w->D = m; w->L = m + 9 * nb; w->U = m + 18 * nb;
    w->SD = m + 27 * nb; w->SL = m + 36 * nb; w->SU = m + 45 * nb;
    w->G = m + 54 * nb; w->X = m + 63 * nb;
    w->F = m + 72 * nb; w->y = w->F + n; w->r = w->y + n; w->t = w->r + n; w->b = w->t + n;
    w->packed = w->b + n;
    w->values = w->packed + (ff_work_size(p) - 8 - 9 * nn - 72 * nb - 5 * n);
    w->points = w->values + 7 * nn;
    return 1;
}

static void release(work_t *w, const problem_t *p)
{
    if (!p->work) free(w->D);
}

/* The assembled residual and Jacobian blocks at the store's iterate (self-check). */
int ff_assemble(const problem_t *p, double *F, double *D, double *L, double *U)
{
    work_t w;
    if (!alloc(&w, p)) return -1;
    step_part(p, &w);
    residual(p, &w);
    jacobian(p, &w);
    const size_t n = 3 * (size_t)p->nblocks, m = 9 * (size_t)p->nblocks;
    memcpy(F, w.F, n * sizeof(double));
    memcpy(D, w.D, m * sizeof(double));
    memcpy(L, w.L, m * sizeof(double));
    memcpy(U, w.U, m * sizeof(double));
    release(&w, p);
    return 0;
}

/* The MIP section forces of iteration 0 at the store's iterate (self-check). */
int ff_section_forces(const problem_t *p)
{
    work_t w;
    if (!alloc(&w, p)) return -1;
    section_forces(p, &w, 0);
    release(&w, p);
    return 0;
}

/* Newton from the store's iterate; returns the converged reason (> 0) or a failure
   (< 0); out: iterations, shortened steps; fnorm: the last residual norm. */
int ff_newton(const problem_t *p, int32_t *iterations, int32_t *limited, double *fnorm_out)
{
    work_t w;
    if (!alloc(&w, p)) return -1;
    double *x = p->store + p->iterate;
    const int32_t n = 3 * p->nblocks;
    step_part(p, &w);
    residual(p, &w);
    double fnorm = norm2(w.F, n);
    const double fnorm0 = fnorm;
    int reason = test(p, 0, fnorm, fnorm0, 0.0), it = 0;
    *limited = 0;
    while (reason == 0) {
        if (p->mip) section_forces(p, &w, it);
        jacobian(p, &w);
        if (!linear_solve(p, &w)) {
            reason = -3;
            break;
        }
        double largest = 0.0;
        for (int32_t i = 0; i < p->nrotations; ++i) {
            const double a = fabs(w.y[p->rotations[i]]);
            if (a > largest) largest = a;
        }
        if (largest > p->max_rotation) {
            const double s = p->max_rotation / largest;
            for (int32_t i = 0; i < n; ++i) w.y[i] *= s;
            ++*limited;
        }
        double step = 0.0;
        for (int32_t i = 0; i < n; ++i) {
            x[i] -= w.y[i];
            if (fabs(w.y[i]) > step || w.y[i] != w.y[i]) step = fabs(w.y[i]);
        }
        residual(p, &w);
        fnorm = norm2(w.F, n);
        ++it;
        reason = test(p, it, fnorm, fnorm0, step);
    }
    *iterations = it;
    *fnorm_out = fnorm;
    release(&w, p);
    return reason;
}
/* ---- The banded thermal impulse of implicit_euler_gibbs (physics/step_noise.py, Eq. (D19)) */

typedef struct {
    int32_t ncells, ndofs, m, bandwidth, nnodes;
    const double *coordinates;  /* ncells x 6 */
    const double *store;        /* coefficients of the step */
    const double *start_store;  /* the same with the start tension, no shear, no curvature */
    form_t soft;                /* K_soft (bilinear, 6 x 6 per cell) */
    form_t load;                /* the per-element loads' virtual work (linear, 6 per cell) */
    const int32_t *cell_dofs;   /* ncells x 6 */
    const int32_t *soft_slots;  /* ncells x 36: offset in the lower band (Fortran), or -1 */
    const int32_t *drag_slots;  /* nnodes x 4: (ux ux, uy uy, uy ux, th th) offsets, or -1 */
    const double *theta;        /* nnodes: start-of-step rotations */
    const double *node_weight;  /* nnodes */
    double zeta[3];             /* parallel, normal, rotational drag */
    const int32_t *band_dofs;   /* m: the dof of each band unknown */
    const double *dof_weight;   /* ndofs */
    double *work;               /* ff_band_work_size doubles */
} band_noise_t;

long ff_band_work_size(const band_noise_t *p)
{
    const long stride = p->soft.stride > p->load.stride ? p->soft.stride : p->load.stride;
    return 2L * (p->bandwidth + 1) * p->m + 3L * p->m + p->ndofs + stride;
}

/* The Cholesky factor L of the band matrix ab (LAPACK's lower band storage, kd
   subdiagonals), in place, left-looking: dpbtrf's factor without its BLAS calls (at
   kd = 5 they are most of dpbtrf's time). 0, or j + 1 if the leading minor of order
   j + 1 is not positive (dpbtrf's info). */
static int band_cholesky(int32_t m, int32_t kd, double *ab)
{
    const size_t ld = (size_t)kd + 1;
    for (int32_t j = 0; j < m; ++j) {
        double *cj = ab + (size_t)j * ld;
        const int32_t p0 = j > kd ? j - kd : 0;
        double d = cj[0];
        for (int32_t p = p0; p < j; ++p) {
            const double l = ab[(size_t)p * ld + (j - p)];
            d -= l * l;
        }
        if (!(d > 0.0) || !isfinite(d)) return j + 1;
        d = sqrt(d);
        cj[0] = d;
        for (int32_t i = j + 1; i <= j + kd && i < m; ++i) {
            double s = cj[i - j];
            for (int32_t p = i - kd > p0 ? i - kd : p0; p < j; ++p)
                s -= ab[(size_t)p * ld + (i - p)] * ab[(size_t)p * ld + (j - p)];
            cj[i - j] = s / d;
        }
    }
    return 0;
}

/* ab = C + h K_soft / 2 in LAPACK's lower band storage, K_soft from the coefficients in
   store (assembled in cell order, as dolfinx does, then scaled) */
static void band_covariance(const band_noise_t *p, const double *store, double h, double *ab,
                            double *packed)
{
    const long size = (long)(p->bandwidth + 1) * p->m;
    memset(ab, 0, sizeof(double) * size);
    for (int32_t c = 0; c < p->ncells; ++c) {
        double A[36];
        memset(A, 0, sizeof A);
        const int32_t *g = p->soft.gather + (size_t)c * p->soft.stride;
        for (int32_t j = 0; j < p->soft.stride; ++j) packed[j] = store[g[j]];
        p->soft.kernel(A, packed, p->soft.constants, p->coordinates + 6 * c, &zero_index, NULL,
                       NULL);
        const int32_t *slot = p->soft_slots + 36 * (size_t)c;
        for (int k = 0; k < 36; ++k)
            if (slot[k] >= 0) ab[slot[k]] += A[k];
    }
    for (long k = 0; k < size; ++k) ab[k] *= 0.5 * h;
    const double zp = p->zeta[0], zn = p->zeta[1], zr = p->zeta[2];
    for (int32_t i = 0; i < p->nnodes; ++i) {
        const double c = cos(p->theta[i]), s = sin(p->theta[i]), w = p->node_weight[i];
        const double values[4] = {w * (zp * c * c + zn * s * s), w * (zp * s * s + zn * c * c),
                                  w * (zp - zn) * c * s, w * zr};
        for (int k = 0; k < 4; ++k)
            if (p->drag_slots[4 * i + k] >= 0) ab[p->drag_slots[4 * i + k]] += values[k];
    }
}

/* The (sub)step's thermal impulse L L0^-1 b0 (A = L L^T the covariance of the step, A0 = L0 L0^T
   that of the start state's per-element loads, b0 their impulse with the FDT loads of
   thermal), written back as the nodal load density impulse / (h W) on the band dofs, zero
   elsewhere. Returns 0, or 1 if A is not positive definite, 2 if A0 is not. */
int ff_banded_impulse(const band_noise_t *p, double h, double *thermal)
{
    const int32_t m = p->m, bw = p->bandwidth, ld = bw + 1;
    double *ab = p->work, *ab0 = ab + (size_t)ld * m, *b0 = ab0 + (size_t)ld * m;
    double *white = b0 + m, *y = white + m, *load = y + m, *packed = load + p->ndofs;
    band_covariance(p, p->store, h, ab, packed);
    if (band_cholesky(m, bw, ab)) return 1;
    band_covariance(p, p->start_store, h, ab0, packed);
    if (band_cholesky(m, bw, ab0)) return 2;
    memset(load, 0, sizeof(double) * p->ndofs);
    for (int32_t c = 0; c < p->ncells; ++c) {
        double b[6] = {0, 0, 0, 0, 0, 0};
        const int32_t *g = p->load.gather + (size_t)c * p->load.stride;
        for (int32_t j = 0; j < p->load.stride; ++j) packed[j] = p->store[g[j]];
        p->load.kernel(b, packed, p->load.constants, p->coordinates + 6 * c, &zero_index, NULL,
                       NULL);
        for (int k = 0; k < 6; ++k) load[p->cell_dofs[6 * c + k]] += b[k];
    }
    for (int32_t j = 0; j < m; ++j) {
        const int32_t d = p->band_dofs[j];
        b0[j] = h * (p->dof_weight[d] * thermal[d] + load[d]);
    }
    /* white = L0^-1 b0, then y = L white (the diagonals summed in numpy's order) */
    for (int32_t j = 0; j < m; ++j) {
        double s = b0[j];
        for (int32_t k = bw; k >= 1; --k)
            if (j - k >= 0) s -= ab0[(size_t)(j - k) * ld + k] * white[j - k];
        white[j] = s / ab0[(size_t)j * ld];
    }
    for (int32_t j = 0; j < m; ++j) {
        double s = ab[(size_t)j * ld] * white[j];
        for (int32_t k = 1; k <= bw && k <= j; ++k)
            s += ab[(size_t)(j - k) * ld + k] * white[j - k];
        y[j] = s;
    }
    memset(thermal, 0, sizeof(double) * p->ndofs);
    for (int32_t j = 0; j < m; ++j) {
        const int32_t d = p->band_dofs[j];
        thermal[d] = y[j] / (h * p->dof_weight[d]);
    }
    return 0;
}
/* ---- The quasi-static balance of a shape in a tabulated potential (fe/linearisation.py,
   QuasiStaticBalance.axial_force, Eq. (D19)): the axial force N_e of every element and the
   transverse curvature t2 . grad grad V t2 at the nodes, for set_reference_tension. */

typedef struct {
    int32_t nnodes, nfilaments, nper; /* nodes in all, filaments, nodes per filament */
    const int32_t *node_dofs;         /* nnodes x 3 */
    const double *reference;          /* nnodes x 2 */
    const int32_t *nodes;             /* nfilaments x nper, along s */
    const int32_t *cells;             /* nfilaments x (nper - 1): DG0 dof of each element */
    const double *node_weight;        /* nnodes */
    double line_load[2], end_force[2], end_moments;
    int32_t roller;
    table_t table;
    const double *table_coefficients;
    long table_nx, table_ny;
    double table_x0, table_y0, table_ihx, table_ihy;
    int32_t table_sine;
    int32_t ncurvature;
    const int32_t *curvature_nodes; /* ncurvature: the node of each P1 dof */
    double *work;                   /* 9 nnodes + 2 nper doubles */
} balance_t;

int ff_quasi_static(const balance_t *p, const double *w, double scale, double *tension,
                    double *curvature)
{
    const long n = p->nnodes;
    double *pts = p->work, *v = pts + 2 * n, *g = v + n, *h = g + 2 * n, *bx = h + 4 * n;
    double *by = bx + p->nper;
    for (long j = 0; j < n; ++j)
        for (int k = 0; k < 2; ++k)
            pts[2 * j + k] = p->reference[2 * j + k] + w[p->node_dofs[3 * j + k]];
    p->table(n, pts, p->table_coefficients, p->table_nx, p->table_ny, p->table_x0, p->table_y0,
             p->table_ihx, p->table_ihy, p->table_sine, v, g, h);
    for (long j = 0; j < 2 * n; ++j) g[j] *= scale;
    for (long j = 0; j < 4 * n; ++j) h[j] *= scale;
    for (long j = 0; j < n; ++j) { /* v: the curvature at node j */
        const double th = w[p->node_dofs[3 * j + 2]], tx = -sin(th), ty = cos(th);
        const double *H = h + 4 * j;
        v[j] = tx * (H[0] * tx + H[1] * ty) + ty * (H[2] * tx + H[3] * ty);
    }
    for (int32_t k = 0; k < p->ncurvature; ++k) curvature[k] = v[p->curvature_nodes[k]];
    const int32_t m = p->nper;
    for (int32_t f = 0; f < p->nfilaments; ++f) {
        const int32_t *nd = p->nodes + (size_t)f * m;
        double ax = 0.0, ay = 0.0; /* sum over the nodes beyond element e */
        for (int32_t e = m - 1; e >= 1; --e) {
            const int32_t i = nd[e];
            ax += p->node_weight[i] * (g[2 * i] - p->line_load[0]);
            ay += p->node_weight[i] * (g[2 * i + 1] - p->line_load[1]);
            bx[e - 1] = ax;
            by[e - 1] = ay;
        }
        double nx = p->end_force[0], ny = p->end_force[1];
        if (p->roller) { /* the roller's reaction from the moment balance */
            double moment = 0.0, length = 0.0;
            for (int32_t e = 0; e < m - 1; ++e) {
                const double dx = pts[2 * nd[e + 1]] - pts[2 * nd[e]];
                const double dy = pts[2 * nd[e + 1] + 1] - pts[2 * nd[e] + 1];
                moment += dx * ny - dy * nx - (dx * by[e] - dy * bx[e]);
                length += dx;
            }
            ny += (-p->end_moments - moment) / length;
        }
        for (int32_t e = 0; e < m - 1; ++e) {
            const double te = 0.5 * (w[p->node_dofs[3 * nd[e] + 2]] +
                                     w[p->node_dofs[3 * nd[e + 1] + 2]]);
            tension[p->cells[(size_t)f * (m - 1) + e]] =
                (nx - bx[e]) * cos(te) + (ny - by[e]) * sin(te);
        }
    }
    return 0;
}
/* ---- The nodal thermal load of a Wiener increment, Eq. (D5) (physics/step_noise.py,
   set_thermal_load, node blocks (u_x, u_y, theta)): numpy's arithmetic, operation by
   operation, so the same doubles. */
void ff_thermal_load(long nb, const double *w_n, const double *dW, const double *weight,
                     double zp, double zn, double zr, double kT, double h, double *f)
{
    const double sp = sqrt(zp), sq = sqrt(zn), sr = sqrt(zr);
    for (long b = 0; b < nb; ++b) {
        const double th = w_n[3 * b + 2], c = cos(th), s = sin(th);
        const double ax = dW[3 * b], ay = dW[3 * b + 1], ar = dW[3 * b + 2];
        const double along = c * ax + s * ay;
        const double scale = sqrt(2.0 * kT / weight[b]) / h;
        f[3 * b] = scale * (sp * c * along + sq * (ax - c * along));
        f[3 * b + 1] = scale * (sp * s * along + sq * (ay - s * along));
        f[3 * b + 2] = scale * sr * ar;
    }
}
"""
