/* The calibration kernel's lobes without the calibration image's noise (issue 12 point 6).
 *
 * The raw kernel is the background-subtracted crop: every pixel carries the calibration's
 * noise, and a faint calibration (brightest lobe pixel ~5 sigma) moved the fundamental by
 * 0.7 % and the percent flicker by 20 points. A lobe is a streak whose angular profile
 * changes slowly with radius (its spectrum profile), so read in polar form (radius x
 * angle, the solver's own sampling: 1 px radially, 1 px of arc at the lobes' radius) it is
 * a matrix of low rank; the noise is spread over every singular value. Each lobe's matrix
 * (the 90 deg period about it, the radii the solver reads) is cut to the singular values
 * that stand over the noise's own (Gavish & Donoho's hard threshold for unknown noise,
 * omega(beta) times the median singular value) and written back to the kernel's pixels.
 *
 * Only this source's own pixels take the model: pixels the kernel zeroed (other sources'
 * light, saturated pixels) stay 0, and the polar samples whose interpolation touches them
 * (or leaves the crop) are missing data, filled by the model itself in a few passes (hard
 * impute), so a hole is neither smeared into the lobe nor fitted as light. */
#include <gsl/gsl_blas.h>
#include <gsl/gsl_eigen.h>
#include <gsl/gsl_errno.h>
#include <gsl/gsl_interp.h>
#include <gsl/gsl_sort.h>
#include <gsl/gsl_statistics_double.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "internal/calib_internal.h"
#include "internal/polar.h"

/* The solver's radial band stops here (solve1d_setup.c's BAND_STOP_RATIO): the model
 * covers the radii the recovery reads. */
#define SMOOTH_BAND_STOP_RATIO 1.38
/* Passes of the missing samples' fill. */
#define IMPUTE_PASSES 4
/* Half the Lanczos-4 stencil: a polar sample reads pixels within this many of it. */
#define STENCIL_HALF 4
/* Components kept at most (a lobe is a few; more is noise the threshold let through). */
#define MAX_RANK 24

typedef struct lobe_matrix {
    size_t nr, n;       /* radii x angles */
    double r0, a0, da;  /* first radius (px), first angle and step (deg) */
    double *A;          /* nr x n samples (missing ones filled) */
    unsigned char *ok;  /* nr x n: 1 measured, 0 missing */
    size_t rank;
    double s[MAX_RANK];
    double *U;          /* nr x rank */
    double *V;          /* n x rank */
    double resid2;      /* squared residual over the measured samples */
    size_t measured;
} lobe_matrix;

/* Gavish & Donoho (2014), the optimal hard threshold over the median singular value for
 * an m x n matrix of unknown white noise, beta = m / n <= 1 (their eq. for omega). */
static double gd_omega(double beta)
{
    return 0.56 * beta * beta * beta - 0.95 * beta * beta + 1.82 * beta + 1.43;
}

/* The truncated SVD of M->A from the eigen-decomposition of the smaller Gram matrix. */
static int lobe_svd(lobe_matrix *M, gsl_matrix *gram, gsl_vector *eval, gsl_matrix *evec,
                    gsl_eigen_symmv_workspace *ws)
{
    size_t nr = M->nr, n = M->n;
    gsl_matrix_const_view Av = gsl_matrix_const_view_array(M->A, nr, n);
    gsl_blas_dsyrk(CblasLower, CblasNoTrans, 1.0, &Av.matrix, 0.0, gram); /* A A' (nr x nr) */
    for (size_t i = 0; i < nr; i++)
        for (size_t j = 0; j < i; j++)
            gsl_matrix_set(gram, j, i, gsl_matrix_get(gram, i, j));
    if (gsl_eigen_symmv(gram, eval, evec, ws))
        return 0;
    gsl_eigen_symmv_sort(eval, evec, GSL_EIGEN_SORT_VAL_DESC);
    /* the median singular value of the whole matrix (nr <= n values) */
    double *sv = malloc(nr * sizeof *sv);
    if (!sv)
        return 0;
    for (size_t i = 0; i < nr; i++)
        sv[i] = sqrt(fmax(gsl_vector_get(eval, i), 0));
    double med = gsl_stats_median(sv, 1, nr); /* reorders sv */
    double tau = gd_omega((double)nr / (double)n) * med;
    size_t k = 0;
    while (k < MAX_RANK && k < nr && sqrt(fmax(gsl_vector_get(eval, k), 0)) > tau)
        k++;
    free(sv);
    M->rank = k;
    for (size_t j = 0; j < k; j++) {
        double s = sqrt(gsl_vector_get(eval, j));
        M->s[j] = s;
        for (size_t i = 0; i < nr; i++)
            M->U[i * MAX_RANK + j] = gsl_matrix_get(evec, i, j);
        /* v_j = A' u_j / s_j */
        for (size_t c = 0; c < n; c++) {
            double t = 0;
            for (size_t i = 0; i < nr; i++)
                t += M->A[i * n + c] * M->U[i * MAX_RANK + j];
            M->V[c * MAX_RANK + j] = t / s;
        }
    }
    return 1;
}

static double lobe_model_at(const lobe_matrix *M, size_t i, size_t c)
{
    double v = 0;
    for (size_t j = 0; j < M->rank; j++)
        v += M->s[j] * M->U[i * MAX_RANK + j] * M->V[c * MAX_RANK + j];
    return v;
}

/* Fit the low-rank model, the missing samples refilled from it each pass. */
static int lobe_fit(lobe_matrix *M)
{
    size_t nr = M->nr, n = M->n, missing = 0;
    for (size_t i = 0; i < nr * n; i++)
        missing += !M->ok[i];
    gsl_matrix *gram = gsl_matrix_alloc(nr, nr), *evec = gsl_matrix_alloc(nr, nr);
    gsl_vector *eval = gsl_vector_alloc(nr);
    gsl_eigen_symmv_workspace *ws = gsl_eigen_symmv_alloc(nr);
    int good = gram && evec && eval && ws;
    for (int pass = 0; good && pass < (missing ? IMPUTE_PASSES : 1); pass++) {
        good = lobe_svd(M, gram, eval, evec, ws);
        if (!good || M->rank == 0 || !missing)
            break;
        for (size_t i = 0; i < nr; i++)
            for (size_t c = 0; c < n; c++)
                if (!M->ok[i * n + c])
                    M->A[i * n + c] = lobe_model_at(M, i, c);
    }
    M->resid2 = 0;
    M->measured = 0;
    for (size_t i = 0; good && i < nr; i++)
        for (size_t c = 0; c < n; c++)
            if (M->ok[i * n + c]) {
                double d = M->A[i * n + c] - lobe_model_at(M, i, c);
                M->resid2 += d * d;
                M->measured++;
            }
    gsl_matrix_free(gram);
    gsl_matrix_free(evec);
    gsl_vector_free(eval);
    gsl_eigen_symmv_free(ws);
    return good;
}

/* The kernel's pixels a polar sample must not read: zeroed ones, dilated by the stencil. */
static unsigned char *stencil_mask(const sc_image *k, const unsigned char *zeroed)
{
    size_t w = k->width, h = k->height;
    unsigned char *m = calloc(w * h, 1);
    if (!m)
        return NULL;
    for (size_t y = 0; y < h; y++)
        for (size_t x = 0; x < w; x++) {
            if (!zeroed[y * w + x])
                continue;
            for (long dy = -STENCIL_HALF; dy <= STENCIL_HALF; dy++)
                for (long dx = -STENCIL_HALF; dx <= STENCIL_HALF; dx++) {
                    long xx = (long)x + dx, yy = (long)y + dy;
                    if (xx >= 0 && yy >= 0 && xx < (long)w && yy < (long)h)
                        m[(size_t)yy * w + (size_t)xx] = 1;
                }
        }
    return m;
}

/* Lobe q's polar matrix read from the kernel (Lanczos-4, as the solver reads it). */
static int lobe_read(const sc_psf *p, const unsigned char *bad, size_t q, double rpk, lobe_matrix *M)
{
    memset(M, 0, sizeof *M);
    double da = (180.0 / M_PI) / rpk;
    size_t n = (size_t)lround(p->period_deg / da);
    n += n & 1;
    da = p->period_deg / (double)n;
    double r0 = floor(p->r_min_px), r1 = ceil(fmin(p->r_max_px, SMOOTH_BAND_STOP_RATIO * p->r_min_px));
    if (r1 - r0 < 4 || n < 16)
        return 0;
    size_t nr = (size_t)(r1 - r0) + 1;
    if (nr > n)
        return 0; /* a band wider than the period's arc: not a streak */
    M->nr = nr;
    M->n = ++n; /* one more, so the period's far edge is inside the grid */
    M->r0 = r0;
    M->da = da;
    M->a0 = p->lobe_angle_deg[q] - 0.5 * p->period_deg;
    M->A = malloc(nr * n * sizeof *M->A);
    M->ok = malloc(nr * n);
    M->U = malloc(nr * MAX_RANK * sizeof *M->U);
    M->V = malloc(n * MAX_RANK * sizeof *M->V);
    if (!M->A || !M->ok || !M->U || !M->V)
        return 0;
    sci_polar_resample_fine(&p->kernel, p->kernel_cx, p->kernel_cy, r0, 1.0, nr, M->a0, da, n, M->A, M->ok);
    size_t w = p->kernel.width, h = p->kernel.height, good = 0;
    for (size_t i = 0; i < nr; i++)
        for (size_t c = 0; c < n; c++) {
            double r = r0 + (double)i, a = (M->a0 + da * (double)c) * (M_PI / 180.0);
            double x = p->kernel_cx + r * cos(a), y = p->kernel_cy - r * sin(a);
            long ix = lround(x), iy = lround(y);
            /* off the crop's interior (the fine reader goes bilinear there) or on a hole */
            int in = ix >= STENCIL_HALF && iy >= STENCIL_HALF && ix + STENCIL_HALF < (long)w &&
                     iy + STENCIL_HALF < (long)h;
            unsigned char *o = &M->ok[i * n + c];
            *o = *o && in && !(bad && bad[(size_t)iy * w + (size_t)ix]);
            if (!*o)
                M->A[i * n + c] = 0;
            good += *o;
        }
    return good >= nr * n / 2; /* too little of the lobe's period on the image to model */
}

static void lobe_free(lobe_matrix *M)
{
    free(M->A);
    free(M->ok);
    free(M->U);
    free(M->V);
}

/* Grid values of lobe M (nr x n, e.g. its model) written onto the kernel's pixels of its
 * quarter of the band: linear across radii (the lobe changes slowly with radius), a cubic
 * spline across angles (linear interpolation lowers a lobe a few samples wide by ~12 % at
 * 0.2 cycle/sample, which the recovery then over-compensates). add: added to out, else set.
 * Pixels off the grid or zeroed are left. 0 when out of memory. */
static double wrap_deg(double a);
static int grid_write(const sc_psf *p, const lobe_matrix *M, const double *grid, const unsigned char *zeroed,
                      double lobe_deg, float *out, int add)
{
    size_t nr = M->nr, n = M->n, w = p->kernel.width, h = p->kernel.height;
    double *xs = malloc(n * sizeof *xs);
    gsl_interp **ip = calloc(nr, sizeof *ip);
    gsl_interp_accel *acc = gsl_interp_accel_alloc();
    int good = xs && ip && acc;
    for (size_t c = 0; good && c < n; c++)
        xs[c] = (double)c;
    for (size_t i = 0; good && i < nr; i++)
        good = (ip[i] = gsl_interp_alloc(gsl_interp_cspline, n)) && !gsl_interp_init(ip[i], xs, grid + i * n, n);
    for (size_t y = 0; good && y < h; y++)
        for (size_t x = 0; x < w; x++) {
            if (zeroed && zeroed[y * w + x])
                continue;
            double dx = (double)x - p->kernel_cx, dy = (double)y - p->kernel_cy;
            double off = wrap_deg(atan2(-dy, dx) * (180.0 / M_PI) - lobe_deg);
            if (fabs(off) >= 0.5 * p->period_deg)
                continue;
            double fi = hypot(dx, dy) - M->r0, fc = (lobe_deg + off - M->a0) / M->da;
            if (fi < 0 || fc < 0 || fi > (double)(nr - 1) || fc > (double)(n - 1))
                continue;
            size_t i = (size_t)fi;
            if (i + 1 >= nr)
                i = nr - 2;
            double wi = fi - (double)i;
            double v = (1 - wi) * gsl_interp_eval(ip[i], xs, grid + i * n, fc, acc) +
                       wi * gsl_interp_eval(ip[i + 1], xs, grid + (i + 1) * n, fc, acc);
            out[y * w + x] = (float)(add ? out[y * w + x] + v : v);
        }
    for (size_t i = 0; ip && i < nr; i++)
        gsl_interp_free(ip[i]);
    free(ip);
    free(xs);
    gsl_interp_accel_free(acc);
    return good;
}

/* The solver reads the kernel's pixels back onto the grid (Lanczos-4): grid -> pixels ->
 * grid is a low-pass, and a kernel weaker at high frequency than the frame's lobe makes the
 * recovery over-amplify them (a sine's depth 1.19 at 0.2 fs on the white40k rig with a
 * faint calibration). A few fixed-point passes write the grid's misfit back, so the kernel
 * reads as the model. */
#define ROUND_TRIP_PASSES 8
static int round_trip_fix(const sc_psf *p, const lobe_matrix *M, const double *grid, const unsigned char *zeroed,
                          double lobe_deg, float *out)
{
    size_t nr = M->nr, n = M->n;
    double *R = malloc(nr * n * sizeof *R);
    unsigned char *v = malloc(nr * n);
    int good = R && v;
    sc_image img = p->kernel;
    img.data = out;
    for (int pass = 0; good && pass < ROUND_TRIP_PASSES; pass++) {
        sci_polar_resample_fine(&img, p->kernel_cx, p->kernel_cy, M->r0, 1.0, nr, M->a0, M->da, n, R, v);
        for (size_t i = 0; i < nr * n; i++)
            R[i] = v[i] && M->ok[i] ? grid[i] - R[i] : 0;
        good = grid_write(p, M, R, zeroed, lobe_deg, out, 1);
    }
    free(R);
    free(v);
    return good;
}

static double wrap_deg(double a)
{
    a = fmod(a + 180.0, 360.0);
    if (a < 0)
        a += 360.0;
    return a - 180.0;
}

/* The measured lobes' mean radius, 0 when none was measured. */
static double mean_lobe_radius(const sc_psf *p)
{
    double rpk = 0;
    int nm = 0;
    for (size_t q = 0; q < SC_PSF_GRATING_LOBES; q++)
        if (p->lobe_measured[q]) {
            rpk += p->lobe_radius_px[q];
            nm++;
        }
    return nm > 0 && rpk > 0 ? rpk / nm : 0;
}

/* What the low-rank fits of the measured lobes leave: the residual, its degrees of
 * freedom and the share of the rows the kept factors span. */
typedef struct {
    int have[SC_PSF_GRATING_LOBES];
    int fitted;
    size_t rank_max;
    double resid2, dof, kept_share;
} lobe_fits;

static void fit_lobes(const sc_psf *p, const unsigned char *bad, double rpk, lobe_matrix *M, lobe_fits *f)
{
    memset(f, 0, sizeof *f);
    gsl_error_handler_t *old = gsl_set_error_handler_off();
    for (size_t q = 0; q < SC_PSF_GRATING_LOBES; q++) {
        memset(&M[q], 0, sizeof M[q]);
        if (!p->lobe_measured[q])
            continue;
        if (!lobe_read(p, bad, q, rpk, &M[q]) || !lobe_fit(&M[q]) || M[q].rank == 0)
            continue;
        f->have[q] = 1;
        f->fitted++;
        f->rank_max = M[q].rank > f->rank_max ? M[q].rank : f->rank_max;
        double k = (double)M[q].rank;
        f->resid2 += M[q].resid2;
        f->dof += (double)M[q].measured - k * ((double)M[q].nr + (double)M[q].n - k);
        f->kept_share += k / (double)M[q].nr;
    }
    gsl_set_error_handler(old);
}

/* Writes each fitted lobe's model over its pixels of out; 0 when out of memory. */
static int write_lobe_models(sc_psf *p, const lobe_matrix *M, const int *have, const unsigned char *zeroed, float *out)
{
    int wrote = 1;
    for (size_t q = 0; wrote && q < SC_PSF_GRATING_LOBES; q++) {
        if (!have[q])
            continue;
        size_t nn = M[q].nr * M[q].n;
        double *grid = malloc(nn * sizeof *grid);
        wrote = grid != NULL;
        for (size_t i = 0; wrote && i < M[q].nr; i++)
            for (size_t c = 0; c < M[q].n; c++)
                grid[i * M[q].n + c] = lobe_model_at(&M[q], i, c);
        wrote = wrote && grid_write(p, &M[q], grid, zeroed, p->lobe_angle_deg[q], out, 0) &&
                round_trip_fix(p, &M[q], grid, zeroed, p->lobe_angle_deg[q], out);
        free(grid);
    }
    return wrote;
}

/* The sum of out's positive pixels inside the kernel's band [r_min, r_max]. */
static double band_sum(const sc_psf *p, const float *out)
{
    size_t w = p->kernel.width, h = p->kernel.height;
    double band = 0;
    const double rmin2 = p->r_min_px * p->r_min_px, rmax2 = p->r_max_px * p->r_max_px;
    for (size_t y = 0; y < h; y++)
        for (size_t x = 0; x < w; x++) {
            double dx = (double)x - p->kernel_cx, dy = (double)y - p->kernel_cy, r2 = dx * dx + dy * dy;
            if (out[y * w + x] > 0 && r2 >= rmin2 && r2 <= rmax2)
                band += out[y * w + x];
        }
    return band;
}

static void free_lobes(lobe_matrix *M)
{
    for (size_t q = 0; q < SC_PSF_GRATING_LOBES; q++)
        lobe_free(&M[q]);
}

sc_status sci_psf_smooth_kernel(sc_psf *p, const unsigned char *zeroed, size_t *rank_out, sc_error *err)
{
    enum { L = SC_PSF_GRATING_LOBES };
    *rank_out = 0;
    if (p->lobe_count != L || !(p->period_deg > 0) || !p->kernel.data)
        return SC_OK;
    double rpk = mean_lobe_radius(p);
    if (!(rpk > 0))
        return SC_OK;
    unsigned char *bad = zeroed ? stencil_mask(&p->kernel, zeroed) : NULL;
    if (zeroed && !bad)
        return sc_error_set(err, SC_ERR_NOMEM, "out of memory for the kernel's model");
    lobe_matrix M[L];
    lobe_fits f;
    fit_lobes(p, bad, rpk, M, &f);
    free(bad);
    if (!f.fitted || !(f.dof > 0)) {
        free_lobes(M);
        return SC_OK;
    }
    /* write the model back over this source's pixels of the modelled lobes' band */
    size_t w = p->kernel.width, h = p->kernel.height;
    float *out = malloc(w * h * sizeof *out);
    if (out)
        memcpy(out, p->kernel.data, w * h * sizeof *out);
    if (!out || !write_lobe_models(p, M, f.have, zeroed, out)) {
        free(out);
        free_lobes(M);
        return sc_error_set(err, SC_ERR_NOMEM, "out of memory for the kernel's model");
    }
    /* the band sums to 1 again, as kernel_extract left it */
    double band = band_sum(p, out);
    int finite = isfinite(band) && band > 0;
    for (size_t i = 0; finite && i < w * h; i++)
        finite = isfinite(out[i]);
    if (finite) {
        for (size_t i = 0; i < w * h; i++)
            p->kernel.data[i] = (float)(out[i] / band);
        /* What noise the model keeps: the residual's per-sample variance (the noise of
         * the polar samples), times the share of it rank-k radial factors project back
         * into the rows (k / nr, white along the arc and common to all radii, so the
         * solver's second difference across radii cannot see it). */
        double sigma2 = f.resid2 / f.dof;
        p->kernel_model_noise = sqrt(sigma2 * f.kept_share / (double)f.fitted) / band;
        *rank_out = f.rank_max;
    }
    free(out);
    free_lobes(M);
    return SC_OK;
}
