/* ADMM for Eq. 4 with an exact, closed-form x-update.
 *
 * Splits (scaled form, x on the padded grid P x N):
 *   u = M_P x     data: ||I - C u||^2, C the crop to the sensor          penalty rho_u
 *   w = x         [w >= 0] + l1 ||w||_1 + [w = 0 off the sensor]          penalty rho_w
 *   z_a = D_a x   a = x, y (circular on P)                                 penalty rho_d
 *   z_t = D_t x   (forward along t, no wrap)                              penalty rho_t
 * with weight lambda_a on differences joining two sensor voxels and 0 on the others, so
 * the objective is exactly Eq. 4 on the sensor grid. The x-update solves
 *   (rho_u M^T M + rho_w I + rho_d (Dx^T Dx + Dy^T Dy) + rho_t Dt^T Dt) x = rhs,
 * which an FFT in space turns, per spatial frequency, into a tridiagonal system along t
 * (rho_w + rho_d (Lx + Ly)) I + rho_t Dt^T Dt plus the rank one rho_u u u^H, u = conj(H_k):
 * Thomas' algorithm and Sherman-Morrison in O(N), per block of frequencies in cache.
 *
 * Memory: only the duals are stored. For a split z = prox(v), v = D x + d, the new dual
 * is d' = v - z = clip(v) and the x-update needs z - d' = v - 2 clip(v), which is folded
 * into the right-hand side while the dual is updated. Differences of weight 0 keep a zero
 * dual and contribute D x, so their duals are not stored: x, y and t duals live on the
 * sensor grid only.
 *
 * Over-relaxation (Boyd et al. 2011, 3.4.3): every split sees alpha A x + (1 - alpha) z
 * instead of A x, z its last value (the data split's is u). Weight-0 differences keep
 * z = D x (an added proximal term rho |D (x - x_prev)|^2 on them, which the x-update's
 * system absorbs).
 *
 * One float per split voxel: the prox input v. A split's dual and z are both functions of
 * it, d = v - prox(v) and z = prox(v) (for TV the clip and the soft threshold of v, for
 * w the l1 + non-negativity prox), so storing v instead of (d, z) halves the sensor-grid
 * state the right-hand-side pass streams (it is memory-bound: 6 sensor volumes read and
 * written per iteration instead of 10, analysis/video.md "Speed"). v = 0 is d = z = 0.
 *
 * The FFTs per iteration: each frame's rhs, built in a frame buffer, is transformed from
 * there into op->work (never written as a volume); after the per-frequency solve the
 * spectra go back into x out of place (the old x is dead by then). Small frames keep the
 * spectra transposed (sci_admm_transposed), the kernels' spectra copied to match. */
#include "internal/hot_loops.h" /* first: its #pragma applies to the whole file */
#include "internal/alloc_large.h"
#include "internal/solve2d_solvers.h"

#include <complex.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#define SC_PI 3.14159265358979323846

/* Alignment classes: fftwf_alignment_of is a byte offset below FFTW's SIMD alignment (at
 * most 64 bytes), and frames start at multiples of 8 bytes (frame_floats is even). */
enum { ALIGN_CLASSES = 8 };

typedef struct admm {
    sc_video_op *op;
    const sc_solve2d_params *p;
    const float *image;        /* sensor frame */
    float *x;                  /* padded volume, current x */
    float *dw;                 /* padded volume: prox input v of w = x (off the sensor v = dual) */
    float *dx, *dy, *dt;       /* sensor volumes: prox inputs v of the TV splits */
    float *u, *eta;            /* padded frames: data split and its dual */
    float *mx;                 /* padded frame: M x */
    double rho_u, rho_w, rho_d, rho_t; /* rho_d: the x and y differences, rho_t: the t ones */
    float alpha;               /* over-relaxation: A x replaced by alpha A x + (1 - alpha) z */
    double *lxy;               /* fc: 4 sin^2(pi fx / wp) + 4 sin^2(pi fy / hp) */
    size_t parts;              /* frame blocks of the right-hand side pass (threads used) */
    float *qt_start;           /* parts frames (hp x wp): q of the t edge entering each block */
    float *rhs_buf;            /* parts x (4 wr + hp wp) floats: row and t-edge buffers */
    float *solve_buf;          /* per part of the x-update: 3 n FBLOCK floats (Thomas factors, g) */
    float *rhs_frames;         /* parts frames (rhs_stride floats each): the rhs of one frame */
    size_t rhs_stride;         /* frame_floats rounded up to 64 bytes: every part's buffer aligned alike */
    /* The x-update's spectra (op->work, the data frame's in rhat) in the standard r2c layout
     * (frequency fy * (wp / 2 + 1) + fx) or transposed (fx * hp + fy, sci_admm_transposed):
     * htab holds the kernels' spectra in the same layout (op->table, or htab_own). */
    int transposed;
    const float *htab;
    float *htab_own;
    float *rhat;               /* the data frame's spectrum (op->frame, or rframe) */
    float *rframe, *dframe;    /* transposed: the data frame's spectrum and its real frame */
    /* The per-frame plans, one set per alignment class of the frames in op->work (a frame
     * is frame_floats floats, so frame k's start need not have frame 0's SIMD alignment,
     * and FFTW runs a plan on new arrays only at the alignment it was made for; one
     * FFTW_UNALIGNED plan instead would give up SIMD). Standard: r2c, one rhs frame -> its
     * spectrum; transposed: the 2-d pair as 1-d passes. */
    struct frame_plans {
        fftwf_plan r2c, rows_r2c, cols_fwd, cols_inv, rows_c2r;
    } fp[ALIGN_CLASSES];
    fftwf_plan c2r_volume;     /* standard: the spectra in op->work -> x, out of place */
    int x_pending;             /* x still as spectra in op->work: the next rhs pass inverts each
                                  frame just before it reads it (transposed, one part) */
} admm;

/* The spectrum of one real padded frame (rows of wr floats) into out (frame_floats), in
 * the x-update's layout. */
static const struct frame_plans *plans_for(const admm *a, float *frame)
{
    return &a->fp[(size_t)fftwf_alignment_of(frame) / 8 % ALIGN_CLASSES];
}

static void spec_forward(const admm *a, float *in, float *out)
{
    const struct frame_plans *fp = plans_for(a, out);
    if (!a->transposed) {
        fftwf_execute_dft_r2c(fp->r2c, in, (fftwf_complex *)out);
        return;
    }
    fftwf_execute_dft_r2c(fp->rows_r2c, in, (fftwf_complex *)out);
    fftwf_execute_dft(fp->cols_fwd, (fftwf_complex *)out, (fftwf_complex *)out);
}

/* The inverse (unnormalised), spec destroyed. */
static void spec_inverse(const admm *a, float *spec, float *out)
{
    const struct frame_plans *fp = plans_for(a, spec);
    fftwf_execute_dft(fp->cols_inv, (fftwf_complex *)spec, (fftwf_complex *)spec);
    fftwf_execute_dft_c2r(fp->rows_c2r, (fftwf_complex *)spec, out);
}

/* x-update's inverse for frames [k0, k1) (transposed layout): op->work -> x. */
static void inverse_range(size_t k0, size_t k1, void *data)
{
    admm *a = data;
    size_t ff = a->op->frame_floats;
    for (size_t k = k0; k < k1; k++) spec_inverse(a, a->op->work + k * ff, a->x + k * ff);
}

static inline float clampf(float v, float t)
{
    return v > t ? t : (v < -t ? -t : v);
}

/* The loops below are split at the sensor's edge so that each inner loop is branch-free
 * (vectorisable): voxels and differences on the sensor carry a dual, the others not. */

/* Update of a TV split z = prox(v) for m differences whose D x is dx; e holds the last
 * prox inputs (last dual clip(e, t), last z = e - clip(e, t)) and receives the new ones,
 * v = alpha D x + (1 - alpha) z + d. Returns q = z' - d' = v - 2 clip(v, t) for the
 * right-hand side. */
static void tv_dual_row(const float *restrict dx, float *restrict e, float *restrict q, size_t m, float t,
                        float alpha)
{
    for (size_t i = 0; i < m; i++) {
        float d = clampf(e[i], t), z = e[i] - d;
        float v = alpha * dx[i] + (1 - alpha) * z + d;
        e[i] = v;
        q[i] = v - 2 * clampf(v, t);
    }
}

/* q of the t edge (k - 1 -> k) over the whole padded frame (hp x wp), dual not updated:
 * the block that starts at frame k needs it while another block updates that dual. */
static void t_edge_q(const admm *a, size_t k, float *q)
{
    const sc_video_op *op = a->op;
    size_t w = op->w, h = op->h, wp = op->wp, ff = op->frame_floats;
    float tt = (float)(a->p->lambda_t / a->rho_t), al = a->alpha;
    for (size_t y = 0; y < op->hp; y++) {
        const float *x = a->x + k * ff + y * op->wr, *xp = x - ff;
        float *qr = q + y * wp;
        size_t et = y < h ? w : 0;
        const float *e = a->dt + ((k - 1) * h + y) * w;
        for (size_t i = 0; i < et; i++) {
            float d = clampf(e[i], tt), v = al * (x[i] - xp[i]) + (1 - al) * (e[i] - d) + d;
            qr[i] = v - 2 * clampf(v, tt);
        }
        for (size_t i = et; i < wp; i++) qr[i] = x[i] - xp[i];
    }
}

/* rhs = rho_w (w - dw') + rho_d (Dx^T qx + Dy^T qy + Dt^T qt) for frames [k0, k1), all
 * duals updated, in one pass over the volume; each frame's rhs is built in a frame buffer
 * (in cache) and transformed from there into its spectrum in op->work, so the rhs volume
 * is never written to memory and read back (analysis/video.md "Speed"). */
SCI_HOT_CLONES static void rhs_range(size_t k0, size_t k1, void *data)
{
    admm *a = data;
    const sc_video_op *op = a->op;
    size_t w = op->w, h = op->h, wp = op->wp, hp = op->hp, wr = op->wr, n = op->n;
    float rw = (float)a->rho_w, rd = (float)a->rho_d;
    float mu = (float)(a->p->lambda_l1 / a->rho_w), al = a->alpha;
    float tx = (float)(a->p->lambda_x / a->rho_d), ty = (float)(a->p->lambda_y / a->rho_d);
    float tt = (float)(a->p->lambda_t / a->rho_t), rt = (float)a->rho_t;
    size_t part = sci_parallel_part(op->threads, n, k0);
    float *buf = a->rhs_buf + part * (4 * wr + hp * wp);
    float *rhs = a->rhs_frames + part * a->rhs_stride;
    float *qprev = buf, *qrow = buf + wr, *qx = buf + 2 * wr, *diff = buf + 3 * wr;
    float *qt = buf + 4 * wr; /* per row: q of the t edge entering the current frame */
    if (a->x_pending) spec_inverse(a, op->work, a->x); /* one part: k0 = 0 */
    if (k0 == 0) memset(qt, 0, hp * wp * sizeof(float));
    else
        for (size_t i = 1; i < a->parts; i++)
            if (n * i / a->parts == k0) memcpy(qt, a->qt_start + i * hp * wp, hp * wp * sizeof(float));
    for (size_t k = k0; k < k1; k++) {
        const float *x = a->x + k * op->frame_floats;
        float *dw = a->dw + k * op->frame_floats;
        /* x_{k+1} from its spectrum, now, while it is read next (in cache); spectrum k
         * (inverted before) is overwritten by the rhs' below */
        if (a->x_pending && k + 1 < n)
            spec_inverse(a, op->work + (k + 1) * op->frame_floats, a->x + (k + 1) * op->frame_floats);
        /* y edges: the wrap edge (hp-1 -> 0) lies off the sensor: q = D x */
        for (size_t i = 0; i < wp; i++) qprev[i] = x[i] - x[(hp - 1) * wr + i];
        for (size_t y = 0; y < hp; y++) {
            const float *xr = x + y * wr, *xn = x + ((y + 1) % hp) * wr;
            float *rr = rhs + y * wr, *dwr = dw + y * wr;
            int row_in = y < h;
            /* w split: prox of [w >= 0] + l1 on the sensor, w = 0 off it */
            size_t lim = row_in ? w : 0;
            for (size_t i = 0; i < lim; i++) {
                float e = dwr[i], zp = e - mu > 0 ? e - mu : 0.0f;
                float v = al * xr[i] + (1 - al) * zp + (e - zp);
                float z = v - mu > 0 ? v - mu : 0.0f;
                dwr[i] = v;
                rr[i] = rw * (2 * z - v);
            }
            for (size_t i = lim; i < wp; i++) { /* w = 0 off the sensor */
                float v = al * xr[i] + dwr[i];
                dwr[i] = v;
                rr[i] = -rw * v;
            }
            rr[wp] = 0;
            if (wr > wp + 1) rr[wp + 1] = 0;
            /* x edges along the row, circular: edge i joins i and i + 1 (mod wp) */
            size_t ex = row_in && w > 1 ? w - 1 : 0;
            for (size_t i = 0; i + 1 < wp; i++) diff[i] = xr[i + 1] - xr[i];
            diff[wp - 1] = xr[0] - xr[wp - 1];
            if (ex) tv_dual_row(diff, a->dx + (k * h + y) * w, qx, ex, tx, al);
            for (size_t i = ex; i < wp; i++) qx[i] = diff[i];
            rr[0] += rd * (qx[wp - 1] - qx[0]);
            for (size_t i = 1; i < wp; i++) rr[i] += rd * (qx[i - 1] - qx[i]);
            /* y edges from this row to the next */
            size_t ey = y + 1 < h ? w : 0;
            for (size_t i = 0; i < wp; i++) diff[i] = xn[i] - xr[i];
            if (ey) tv_dual_row(diff, a->dy + (k * h + y) * w, qrow, ey, ty, al);
            for (size_t i = ey; i < wp; i++) qrow[i] = diff[i];
            for (size_t i = 0; i < wp; i++) rr[i] += rd * (qprev[i] - qrow[i]);
            float *tmp = qprev;
            qprev = qrow;
            qrow = tmp;
            /* t edges: from this frame to the next (forward differences, no wrap) */
            float *qtr = qt + y * wp;
            if (k + 1 == n) {
                for (size_t i = 0; i < wp; i++) rr[i] += rt * qtr[i];
                continue;
            }
            const float *xt = xr + op->frame_floats;
            size_t et = row_in ? w : 0;
            for (size_t i = 0; i < wp; i++) diff[i] = xt[i] - xr[i];
            if (et) tv_dual_row(diff, a->dt + (k * h + y) * w, qrow, et, tt, al);
            for (size_t i = et; i < wp; i++) qrow[i] = diff[i];
            for (size_t i = 0; i < wp; i++) {
                rr[i] += rt * (qtr[i] - qrow[i]);
                qtr[i] = qrow[i];
            }
        }
        spec_forward(a, rhs, op->work + k * op->frame_floats);
    }
}

/* The right-hand side over all frames, split in frame blocks over the threads. */
static void rhs_all(admm *a)
{
    size_t n = a->op->n, plane = a->op->hp * a->op->wp;
    for (size_t i = 1; i < a->parts; i++) t_edge_q(a, n * i / a->parts, a->qt_start + i * plane);
    sci_parallel_for(a->op->threads, n, rhs_range, a);
    a->x_pending = 0;
}

/* Frequencies per block of the x-update: a block's N x FBLOCK complex spectra (16 KiB at
 * N = 32) and its scratch stay in cache through the three passes. */
enum { FBLOCK = 64 };

/* rho_t / rho_d (see the penalties in sci_solve2d_admm) */
#define RHO_T_SHARE 0.5

/* Pass 1 of the x-update at frame k for m frequencies: b' = B + ruP conj(H) R and the
 * forward sweeps y'_k = (b'_k + rho_t y'_{k-1}) e_k, g'_k = (c_k + rho_t g'_{k-1}) e_k with
 * e_k = 1 / (a + dk - rho_t^2 e_{k-1}), dk = rho_t x (the number of t neighbours), the
 * previous rows zero at k = 0. */
static inline void forward_step(const float *restrict h, const float *restrict rh, const float *restrict av,
                                const float *restrict bp, const float *restrict gp, const float *restrict ep,
                                float *restrict b, float *restrict g, float *restrict e, size_t m, float dk,
                                float r, float r2, float ruP)
{
    for (size_t q = 0; q < m; q++) {
        float hr = h[2 * q], hi = h[2 * q + 1], Rr = rh[2 * q], Ri = rh[2 * q + 1];
        float ek = 1.0f / (av[q] + dk - r2 * ep[q]);
        e[q] = ek;
        b[2 * q] = (b[2 * q] + ruP * (hr * Rr + hi * Ri) + r * bp[2 * q]) * ek;
        b[2 * q + 1] = (b[2 * q + 1] + ruP * (hr * Ri - hi * Rr) + r * bp[2 * q + 1]) * ek;
        g[2 * q] = (hr + r * gp[2 * q]) * ek;
        g[2 * q + 1] = (-hi + r * gp[2 * q + 1]) * ek;
    }
}

/* The x-update over frequencies [f0, f1) of the spatial spectra in op->work (r2c in space).
 * Per spatial frequency the system along t is
 *   (A0 + ruP2 c c^H) x = b',   A0 = a I + rho_t T,   b'_k = B_k + ruP c_k R,
 * with a = rho_w + rho_d (Lx + Ly), T = D_t^T D_t the tridiagonal [1 2 ... 2 1] Laplacian of
 * the forward differences without wrap, c_k = conj(H_k) / P and R the data split's spectrum.
 * A0 is tridiagonal, real and diagonally dominant (a >= rho_w = 2 rho_d = 4 rho_t against
 * 2 rho_t off the diagonal), so Thomas' algorithm solves it in place in O(N) without
 * pivoting, in float; Sherman-Morrison adds the rank one: x = y - g ruP2 (c^H y) / (1 +
 * ruP2 c^H g), y = A0^-1 b', g = A0^-1 c. Solving along t directly replaces the DCT-II /
 * DCT-III pair along t around a diagonal solve (the same system, diagonalised), which cost
 * a copy to scratch and two transforms of the volume per iteration (analysis/video.md
 * "Speed").
 * Pass 1 forms b' and runs the forward sweeps of y (in op->work) and g (scratch); pass 2
 * the back substitutions with c^H y and c^H g; pass 3 the rank-one correction, scaled 1/P
 * for the c2r. a->rhat holds R on entry and c^H x (M x's spectrum, scaled) on return. */
SCI_HOT_CLONES static void solve_range(size_t f0, size_t f1, void *data)
{
    admm *a = data;
    sc_video_op *op = a->op;
    size_t n = op->n, ff = op->frame_floats;
    double Pd = (double)op->wp * (double)op->hp;
    float ruP = (float)(a->rho_u * Pd), ruP2 = (float)(a->rho_u * Pd * Pd), invP = (float)(1.0 / Pd);
    float r = (float)a->rho_t, r2 = r * r;
    float *rhat = a->rhat;
    const float *table = a->htab;
    float *es = a->solve_buf + sci_parallel_part(op->threads, op->fc, f0) * 3 * n * FBLOCK;
    float *gs = es + n * FBLOCK;
    float av[FBLOCK], sr[FBLOCK], si[FBLOCK], sg[FBLOCK], zero[2 * FBLOCK] = {0};
    for (size_t fb = f0; fb < f1; fb += FBLOCK) {
        size_t m = f1 - fb < FBLOCK ? f1 - fb : FBLOCK;
        const float *rh = rhat + 2 * fb;
        for (size_t q = 0; q < m; q++) av[q] = (float)(a->rho_w + a->rho_d * a->lxy[fb + q]);
        for (size_t k = 0; k < n; k++) {
            float *b = op->work + k * ff + 2 * fb, *g = gs + 2 * k * FBLOCK, *e = es + k * FBLOCK;
            float dk = r * (float)((k > 0) + (k + 1 < n));
            forward_step(table + k * ff + 2 * fb, rh, av, k ? b - ff : zero, k ? g - 2 * FBLOCK : zero,
                         k ? e - FBLOCK : zero, b, g, e, m, dk, r, r2, ruP);
        }
        for (size_t q = 0; q < m; q++) sr[q] = si[q] = sg[q] = 0;
        for (size_t k = n; k-- > 0;) {
            const float *h = table + k * ff + 2 * fb, *e = es + k * FBLOCK;
            float *b = op->work + k * ff + 2 * fb, *g = gs + 2 * k * FBLOCK;
            if (k + 1 < n) {
                const float *bn = b + ff, *gn = g + 2 * FBLOCK;
                for (size_t q = 0; q < m; q++) {
                    float re = r * e[q];
                    b[2 * q] += re * bn[2 * q];
                    b[2 * q + 1] += re * bn[2 * q + 1];
                    g[2 * q] += re * gn[2 * q];
                    g[2 * q + 1] += re * gn[2 * q + 1];
                }
            }
            for (size_t q = 0; q < m; q++) {
                float hr = h[2 * q], hi = h[2 * q + 1];
                sr[q] += hr * b[2 * q] - hi * b[2 * q + 1];
                si[q] += hr * b[2 * q + 1] + hi * b[2 * q];
                sg[q] += hr * g[2 * q] - hi * g[2 * q + 1];
            }
        }
        for (size_t q = 0; q < m; q++) {
            float inv = 1.0f / (1.0f + ruP2 * sg[q]);
            sr[q] *= inv;
            si[q] *= inv;
            rhat[2 * (fb + q)] = sr[q];
            rhat[2 * (fb + q) + 1] = si[q];
            sr[q] *= ruP2;
            si[q] *= ruP2;
        }
        for (size_t k = 0; k < n; k++) {
            float *b = op->work + k * ff + 2 * fb;
            const float *g = gs + 2 * k * FBLOCK;
            for (size_t q = 0; q < m; q++) {
                float gr = g[2 * q], gi = g[2 * q + 1];
                b[2 * q] = (b[2 * q] - (gr * sr[q] - gi * si[q])) * invP;
                b[2 * q + 1] = (b[2 * q + 1] - (gr * si[q] + gi * sr[q])) * invP;
            }
        }
    }
}

/* w = prox(x + d) on the sensor grid, d the w split's dual (from its prox input), without
 * touching it. */
static void current_w(const admm *a, float *out)
{
    const sc_video_op *op = a->op;
    float mu = (float)(a->p->lambda_l1 / a->rho_w);
    for (size_t k = 0; k < op->n; k++)
        for (size_t y = 0; y < op->h; y++) {
            const float *x = a->x + k * op->frame_floats + y * op->wr;
            const float *d = a->dw + k * op->frame_floats + y * op->wr;
            float *o = out + (k * op->h + y) * op->w;
            for (size_t i = 0; i < op->w; i++) {
                float zp = d[i] - mu > 0 ? d[i] - mu : 0.0f;
                float v = x[i] + (d[i] - zp) - mu;
                o[i] = v > 0 ? v : 0.0f;
            }
        }
}

static void data_update(admm *a)
{
    const sc_video_op *op = a->op;
    double ru = a->rho_u, al = a->alpha;
    for (size_t y = 0; y < op->hp; y++)
        for (size_t i = 0; i < op->wp; i++) {
            size_t idx = y * op->wr + i;
            double v = al * a->mx[idx] + (1 - al) * a->u[idx] + a->eta[idx];
            double u = (y < op->h && i < op->w) ? (2.0 * a->image[y * op->w + i] + ru * v) / (2.0 + ru)
                                                 : v;
            a->u[idx] = (float)u;
            a->eta[idx] = (float)(v - u);
        }
}

static void admm_free(admm *a, float *mframe)
{
    sci_fftw_lock();
    if (a->c2r_volume) fftwf_destroy_plan(a->c2r_volume);
    for (size_t c = 0; c < ALIGN_CLASSES; c++) {
        fftwf_plan pl[] = {a->fp[c].r2c, a->fp[c].rows_r2c, a->fp[c].cols_fwd, a->fp[c].cols_inv, a->fp[c].rows_c2r};
        for (size_t i = 0; i < sizeof pl / sizeof pl[0]; i++)
            if (pl[i]) fftwf_destroy_plan(pl[i]);
    }
    sci_fftw_unlock();
    fftwf_free(a->rhs_frames), fftwf_free(a->rframe), fftwf_free(a->dframe);
    free(a->htab_own);
    free(a->x);
    free(a->dw), free(a->dx), free(a->u), free(a->lxy), free(a->qt_start);
    free(a->rhs_buf), free(a->solve_buf), free(mframe);
}

/* ADMM's own plans, made once per solve (FFTW_ESTIMATE, as the operator's): one frame's rhs
 * -> its spectrum (out of place, from the frame buffer in cache), and all spectra -> x (out
 * of place: the old x is dead once the rhs is built, and FFTW's in-place 2-d transforms
 * copy through scratch, 3.4 ms for the pair against 2.8 out of place, analysis/video.md
 * "Speed"). Transposed: rows r2c with their output scattered to columns, then the columns
 * in place (contiguous), and back. The per-frame plans once per alignment class present
 * (the rhs buffers and the data frame's buffers are all of class 0, as op->work and x). */
static int make_plans(admm *a)
{
    sc_video_op *op = a->op;
    size_t ff = op->frame_floats, wc = op->wp / 2 + 1;
    int n2[2] = {(int)op->hp, (int)op->wp};
    int rembed[2] = {(int)op->hp, (int)op->wr}, cembed[2] = {(int)op->hp, (int)wc};
    int rdist = (int)ff, cdist = (int)op->fc;
    unsigned flags = FFTW_ESTIMATE;
    int aw = fftwf_alignment_of(op->work);
    if (aw != 0 || fftwf_alignment_of(a->x) != aw || fftwf_alignment_of(a->rhs_frames) != aw ||
        (a->transposed && (fftwf_alignment_of(a->rframe) != aw || fftwf_alignment_of(a->dframe) != aw)))
        flags |= FFTW_UNALIGNED; /* not expected: all come from aligned allocators */
    int threads_ok = sci_lib_fftwf_threads();
    int ok = 1;
    sci_fftw_lock();
    for (size_t k = 0; k < op->n && ok; k++) {
        float *wk = op->work + k * ff, *xk = a->x + k * ff;
        struct frame_plans *fp = &a->fp[(size_t)fftwf_alignment_of(wk) / 8 % ALIGN_CLASSES];
        if (fp->r2c || fp->rows_r2c) continue; /* this class has its plans */
        fftwf_complex *w = (fftwf_complex *)wk;
        if (!a->transposed) {
            fp->r2c = fftwf_plan_many_dft_r2c(2, n2, 1, a->rhs_frames, rembed, 1, rdist, w, cembed, 1, cdist, flags);
            ok = fp->r2c != NULL;
        } else {
            fftwf_iodim row = {(int)op->wp, 1, (int)op->hp}, rows = {(int)op->hp, (int)op->wr, 1};
            fftwf_iodim col = {(int)op->hp, 1, 1}, cols = {(int)wc, (int)op->hp, (int)op->hp};
            fftwf_iodim irow = {(int)op->wp, (int)op->hp, 1}, irows = {(int)op->hp, 1, (int)op->wr};
            fp->rows_r2c = fftwf_plan_guru_dft_r2c(1, &row, 1, &rows, a->rhs_frames, w, flags);
            fp->cols_fwd = fftwf_plan_guru_dft(1, &col, 1, &cols, w, w, FFTW_FORWARD, flags);
            fp->cols_inv = fftwf_plan_guru_dft(1, &col, 1, &cols, w, w, FFTW_BACKWARD, flags);
            fp->rows_c2r = fftwf_plan_guru_dft_c2r(1, &irow, 1, &irows, w, xk, flags);
            ok = fp->rows_r2c && fp->cols_fwd && fp->cols_inv && fp->rows_c2r;
        }
    }
    if (ok && !a->transposed) {
        if (threads_ok) fftwf_plan_with_nthreads((int)op->threads);
        a->c2r_volume = fftwf_plan_many_dft_c2r(2, n2, (int)op->n, (fftwf_complex *)op->work, cembed, 1, cdist,
                                                a->x, rembed, 1, rdist, flags);
        if (threads_ok) fftwf_plan_with_nthreads(1);
        ok = a->c2r_volume != NULL;
    }
    sci_fftw_unlock();
    return ok;
}

/* The kernels' spectra in the transposed layout, and every frequency's Lx + Ly in the
 * layout used. */
static void layout_tables(admm *a)
{
    const sc_video_op *op = a->op;
    size_t wc = op->wp / 2 + 1, hp = op->hp, ff = op->frame_floats;
    if (a->transposed)
        for (size_t k = 0; k < op->n; k++)
            for (size_t fy = 0; fy < hp; fy++)
                for (size_t fx = 0; fx < wc; fx++) {
                    const float *src = op->table + k * ff + 2 * (fy * wc + fx);
                    float *dst = a->htab_own + k * ff + 2 * (fx * hp + fy);
                    dst[0] = src[0], dst[1] = src[1];
                }
    for (size_t f = 0; f < op->fc; f++) {
        size_t fx = a->transposed ? f / hp : f % wc, fy = a->transposed ? f % hp : f / wc;
        double sx = sin(SC_PI * (double)fx / (double)op->wp);
        double sy = sin(SC_PI * (double)fy / (double)op->hp);
        a->lxy[f] = 4 * (sx * sx + sy * sy);
    }
}

sc_status sci_solve2d_admm(sc_video_op *op, const float *frame, const sc_solve2d_params *p,
                          sc_solve2d_result *out, double t0, sc_error *err)
{
    return sci_solve2d_admm_layout(op, frame, p, out, t0, sci_admm_transposed(op->frame_floats), err);
}

/* The iteration's working blocks and plans; on failure they are freed. */
static sc_status admm_alloc(admm *a, float **mframe_out, sc_error *err)
{
    sc_video_op *op = a->op;
    size_t n = op->n, s = op->w * op->h, ff = op->frame_floats;
    a->x = sci_alloc_large(n * ff, sizeof(float));
    a->dw = sci_calloc_large(n * ff, sizeof(float));
    a->dx = sci_calloc_large(3 * n * s, sizeof(float));
    a->u = calloc(3 * ff, sizeof(float));
    a->lxy = malloc(op->fc * sizeof(double));
    a->solve_buf = malloc(sci_parallel_parts(op->threads, op->fc) * 3 * n * FBLOCK * sizeof(float));
    a->parts = sci_parallel_parts(op->threads, n);
    a->qt_start = malloc(a->parts * op->hp * op->wp * sizeof(float));
    a->rhs_buf = malloc(a->parts * (4 * op->wr + op->hp * op->wp) * sizeof(float));
    a->rhs_stride = (ff + 15) / 16 * 16;
    a->rhs_frames = fftwf_malloc(a->parts * a->rhs_stride * sizeof(float));
    if (a->transposed) {
        a->htab_own = sci_alloc_large(n * ff, sizeof(float));
        a->rframe = fftwf_malloc(ff * sizeof(float));
        a->dframe = fftwf_malloc(ff * sizeof(float));
    }
    a->htab = a->transposed ? a->htab_own : op->table;
    a->rhat = a->transposed ? a->rframe : op->frame;
    float *mframe = malloc(s * sizeof(float));
    if (!a->x || !a->dw || !a->dx || !a->u || !a->lxy || !a->solve_buf || !a->qt_start || !a->rhs_buf || !a->rhs_frames ||
        !mframe || (a->transposed && (!a->htab_own || !a->rframe || !a->dframe))) {
        admm_free(a, mframe);
        *mframe_out = NULL;
        return sc_error_set(err, SC_ERR_NOMEM, "ADMM: out of memory");
    }
    if (!make_plans(a)) {
        admm_free(a, mframe);
        *mframe_out = NULL;
        return sc_error_set(err, SC_ERR_NUMERIC, "ADMM: FFTW could not make a plan");
    }
    *mframe_out = mframe;
    return SC_OK;
}

/* The penalties of the splits, scaled to the operator. */
static void set_penalties(admm *a, const sc_solve2d_params *p, sc_solve2d_result *out)
{
    const sc_video_op *op = a->op;
    size_t n = op->n;
    /* Penalties: rho_u on the data term's curvature (2) and rho_d on the mean per-frame
     * share of M^T M's largest eigenvalue, L / (2N), both times s; the data and the
     * non-negativity splits get twice that. Measured on analysis/video.md's scene
     * (over-relaxed, s = 0.02), against all four at the base value: 100 iterations 32.13
     * dB (objective 0.5961) instead of 32.06 (0.5991), 200 iterations 32.19 dB (0.5922)
     * instead of 32.13 (0.5933); x 4 instead of x 2: 32.13 dB at 100; rho_d x 2 as well
     * (the same as s = 0.04): 32.07 dB at 100. The t differences (weight lambda_t N, a
     * third of lambda_tv with the defaults) get half of rho_d: PSNR / objective at 80, 120
     * and 140 iterations 32.114 / 0.599052, 32.177 / 0.594577, 32.185 / 0.59354 against
     * 32.068 / 0.599327, 32.157 / 0.594586, 32.175 / 0.593573 with rho_d (a quarter: 32.137,
     * 32.183, 32.187 dB but objective 0.594764 at 120, above; x 2: 32.11 dB at 120). */
    double scale = p->rho > 0 ? p->rho : 0.02; /* tuned with the scale-free default weights (tests/test_solve2d: 0.01..0.05 within 0.5 %) */
    a->rho_d = scale * op->lipschitz / (2.0 * (double)n);
    a->rho_u = 2.0 * 2.0 * scale;
    a->rho_w = 2.0 * a->rho_d;
    a->rho_t = RHO_T_SHARE * a->rho_d;
    out->rho = a->rho_d;
    a->alpha = (float)(p->relaxation > 0 ? p->relaxation : SC_SOLVE2D_RELAXATION);
}

/* The x-update: FFT in space, per frequency the solve along t, back. */
static void x_update(admm *a, size_t it)
{
    sc_video_op *op = a->op;
    const sc_solve2d_params *p = a->p;
    size_t n = op->n, ff = op->frame_floats;
    if (!a->transposed) {
        for (size_t i = 0; i < ff; i++) op->frame[i] = a->u[i] - a->eta[i];
        fftwf_execute(op->r2c_frame);
        sci_parallel_for(op->threads, op->fc, solve_range, a);
        fftwf_execute(op->c2r_frame);
        memcpy(a->mx, op->frame, ff * sizeof(float));
        fftwf_execute(a->c2r_volume); /* op->work -> x */
    } else {
        for (size_t i = 0; i < ff; i++) a->dframe[i] = a->u[i] - a->eta[i];
        spec_forward(a, a->dframe, a->rframe);
        sci_parallel_for(op->threads, op->fc, solve_range, a);
        spec_inverse(a, a->rframe, a->dframe);
        memcpy(a->mx, a->dframe, ff * sizeof(float));
        /* op->work -> x, now where the objective is evaluated (it reads x), else within
         * the next rhs pass (one part: the parts' t edges read x before it) */
        int check = it % p->check_every == 0 || it == p->max_iterations;
        if (check || a->parts > 1) sci_parallel_for(op->threads, n, inverse_range, a);
        else a->x_pending = 1;
    }
}

sc_status sci_solve2d_admm_layout(sc_video_op *op, const float *frame, const sc_solve2d_params *p,
                                  sc_solve2d_result *out, double t0, int transposed, sc_error *err)
{
    size_t n = op->n, s = op->w * op->h, ff = op->frame_floats;
    admm a = {.op = op, .p = p, .image = frame, .transposed = transposed};
    float *mframe;
    sc_status st = admm_alloc(&a, &mframe, err);
    if (st)
        return st;
    memset(a.x, 0, n * ff * sizeof(float));
    a.dy = a.dx + n * s;
    a.dt = a.dy + n * s;
    a.eta = a.u + ff;
    a.mx = a.eta + ff;
    layout_tables(&a);
    set_penalties(&a, p, out);
    for (size_t y = 0; y < op->h; y++)
        for (size_t i = 0; i < op->w; i++) a.u[y * op->wr + i] = frame[y * op->w + i];

    double prev_obj = INFINITY, data = 0, obj;
    current_w(&a, out->video);
    obj = sci_solve2d_eval(op, frame, out->video, p, mframe, &data);
    st = sci_solve2d_trace_push(out, 0, obj, data, t0, err);
    prev_obj = obj;
    size_t it = 0;
    while (st == SC_OK && it < p->max_iterations) {
        it++;
        rhs_all(&a); /* and its spectra, in op->work */
        x_update(&a, it);
        data_update(&a);
        if (it % p->check_every == 0 || it == p->max_iterations) {
            current_w(&a, out->video);
            obj = sci_solve2d_eval(op, frame, out->video, p, mframe, &data);
            st = sci_solve2d_trace_push(out, it, obj, data, t0, err);
            if (st == SC_OK && sci_solve2d_should_stop(p, out, prev_obj, obj, it, t0)) break;
            prev_obj = obj;
        }
    }
    out->iterations = it;
    if (st == SC_OK && out->trace[out->trace_count - 1].iteration != it) {
        current_w(&a, out->video);
        obj = sci_solve2d_eval(op, frame, out->video, p, mframe, &data);
        st = sci_solve2d_trace_push(out, it, obj, data, t0, err);
    }
    admm_free(&a, mframe);
    return st;
}
