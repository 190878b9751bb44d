/* The recovery model kept with a signal: probe sinusoids pushed through the same recovery
 * (method, weights, kernel, noise) measure its amplitude transfer and resolvable limit. */
/* M_PI is X/Open. */
#define _XOPEN_SOURCE 700
#include <spincam/solve1d.h>

#include <gsl/gsl_errno.h>
#include <gsl/gsl_linalg.h>
#include <gsl/gsl_randist.h>
#include <gsl/gsl_rng.h>
#include <gsl/gsl_sort.h>
#include <gsl/gsl_statistics_double.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "internal/solve1d_setup.h"
#include "internal/solve1d_tv.h"

struct sc_recovery_model {
    polar_problem p;    /* the source's polar problem (kernel spectrum G, plans) */
    sc_method method;
    double lambda;      /* the Wiener regulariser (also the tv start) */
    tv_params tp;
    double level;       /* mean recovered level: the probes' mean */
    size_t trim;        /* samples left out at each end of the window */
    double *noise_amp;  /* nf: sqrt of the noise spectrum of beta the frame's noise gives */
    int kernel_resolved; /* the kernel's spectrum has died out by fs/2: no sample box */
    double *residual;   /* nf: the unexplained light's power over its noise (NULL: none) */
};

/* The share of G(m) that is the lobe's, not the calibration noise's: what a component at
 * m keeps of its amplitude in b / G. */
static double lobe_share(const polar_problem *p, size_t m)
{
    return p->G[m] > 0 ? fmax(p->G[m] - p->kernel_noise_floor, 0) / p->G[m] : 0;
}

double linear_transfer(const polar_problem *p, sc_method method, double lambda, size_t m)
{
    if (method == SC_METHOD_DIRECT)
        return p->G[0] > 0 ? p->G[m] / p->G[0] : 0;
    return p->G[m] / (p->G[m] + lambda);
}

double linear_compensation(const polar_problem *p, sc_method method, double lambda, size_t m)
{
    double t = linear_transfer(p, method, lambda, m);
    return t * SC_COMPENSATION_MAX_GAIN > 1.0 ? 1.0 / t : SC_COMPENSATION_MAX_GAIN;
}

sc_status recovery_model_new(polar_problem *p, sc_method method, double lambda,
                             const tv_params *tp, double level, size_t trim,
                             struct sc_recovery_model **out, sc_error *err)
{
    struct sc_recovery_model *m = calloc(1, sizeof *m);
    double *na = m ? malloc(p->nf * sizeof *na) : NULL;
    if (!m || !na) {
        free(m);
        free(na);
        return sc_error_set(err, SC_ERR_NOMEM, "out of memory for the recovery model");
    }
    m->p = *p;
    memset(p, 0, sizeof *p);
    m->method = method;
    m->lambda = lambda;
    m->tp = *tp;
    m->level = level;
    m->trim = trim;
    /* beta = sum_r w_r K_r' d_r: its noise has spectrum sum w_r^2 sigma_r^2 |K_r|^2, which
     * is G^2 / G_frame when the weights are a common multiple of the frame's 1/sigma^2. */
    for (size_t k = 0; k < m->p.nf; k++) {
        double gf = m->p.G_frame ? m->p.G_frame[k] : m->p.G[k];
        na[k] = gf > 0 ? m->p.G[k] / sqrt(gf) : sqrt(fmax(m->p.G[k], 0));
    }
    m->noise_amp = na;
    /* resolved: the lobe's FWHM spans two samples or more (a Gaussian lobe then keeps
     * < 3 % of its amplitude at fs/2, and its alias at 1 - u is negligible below 0.3 fs) */
    m->kernel_resolved = m->p.lobe_fwhm_deg >= 2.0 * m->p.dphi_deg;
    *out = m;
    return SC_OK;
}

void recovery_model_free(struct sc_recovery_model *m)
{
    if (!m)
        return;
    polar_problem_free(&m->p);
    free(m->noise_amp);
    free(m->residual);
    free(m);
}

/* What a sample holds of a sinusoid of u cycles per sample. The frame's arcs are the
 * light convolved with the lobe's continuous angular profile k; the model convolves the
 * samples with k read at the sample spacing. When k is resolved by that spacing (its
 * spectrum gone by fs/2, the default one sample per pixel of arc), both agree at every
 * frequency below fs/2 and a sample is the light's value at its instant: measured on the
 * noise-free paper rig, a full-depth sine comes back with 1.04 of its amplitude at
 * u = 0.25, not the 0.90 of an interval average. A coarser spacing (--samples) aliases
 * k; then the sample is taken as the interval's average, sin(pi u) / (pi u), a bound. */
static double sample_box(const struct sc_recovery_model *m, double u)
{
    if (m->kernel_resolved)
        return 1.0;
    return u > 0 ? sin(M_PI * u) / (M_PI * u) : 1.0;
}

/* The linear methods' compensated transfer, interpolated between bins, with the box. */
static double linear_probe(const struct sc_recovery_model *m, double cycles_per_sample)
{
    const polar_problem *p = &m->p;
    double u = cycles_per_sample * (double)p->n;
    size_t k = (size_t)floor(u);
    if (k + 1 >= p->nf)
        k = p->nf - 2;
    double w = u - (double)k, t[2];
    for (int i = 0; i < 2; i++)
        t[i] = linear_transfer(p, m->method, m->lambda, k + i) *
               linear_compensation(p, m->method, m->lambda, k + i) * lobe_share(p, k + i);
    /* Relative to the mean: the mean (m = 0) loses the kernel noise's share too, and
     * every level the report gives is relative to it. */
    double t0 = lobe_share(p, 0);
    return ((1 - w) * t[0] + w * t[1]) * sample_box(m, cycles_per_sample) / (t0 > 0 ? t0 : 1.0);
}

/* Least-squares amplitudes of sinusoids of known frequencies and the mean over x[lo, hi):
 * the normal equations (1 + 2k unknowns) by Cholesky, the basis by rotation recurrences. */
static sc_status fit_amplitudes(const double *x, size_t lo, size_t hi, size_t k, const double *omega,
                                double *amp, double *mean, sc_error *err)
{
    enum { MAXP = 1 + 2 * 32 };
    size_t n = hi - lo, p = 1 + 2 * k;
    if (n <= p || p > MAXP)
        return sc_error_set(err, SC_ERR_NODATA, "too few samples for a probe fit");
    gsl_matrix *M = gsl_matrix_calloc(p, p);
    gsl_vector *b = gsl_vector_calloc(p), *c = gsl_vector_alloc(p);
    sc_status st = SC_OK;
    if (!M || !b || !c) {
        st = sc_error_set(err, SC_ERR_NOMEM, "out of memory for a probe fit");
        goto out;
    }
    double cs[MAXP], sn[MAXP], dc[MAXP], ds[MAXP], row[MAXP];
    for (size_t i = 0; i < k; i++) {
        cs[i] = cos(omega[i] * (double)lo);
        sn[i] = sin(omega[i] * (double)lo);
        dc[i] = cos(omega[i]);
        ds[i] = sin(omega[i]);
    }
    for (size_t j = 0; j < n; j++) {
        row[0] = 1.0;
        for (size_t i = 0; i < k; i++) {
            row[1 + 2 * i] = cs[i];
            row[2 + 2 * i] = sn[i];
            double cn = cs[i] * dc[i] - sn[i] * ds[i];
            sn[i] = sn[i] * dc[i] + cs[i] * ds[i];
            cs[i] = cn;
        }
        double y = x[lo + j];
        for (size_t a = 0; a < p; a++) {
            *gsl_vector_ptr(b, a) += row[a] * y;
            for (size_t q = 0; q <= a; q++)
                *gsl_matrix_ptr(M, a, q) += row[a] * row[q];
        }
    }
    gsl_error_handler_t *old = gsl_set_error_handler_off();
    int bad = gsl_linalg_cholesky_decomp1(M) || gsl_linalg_cholesky_solve(M, b, c);
    gsl_set_error_handler(old);
    if (bad) {
        st = sc_error_set(err, SC_ERR_NUMERIC, "the probe fit is singular (frequencies too close)");
        goto out;
    }
    for (size_t i = 0; i < k; i++)
        amp[i] = hypot(gsl_vector_get(c, 1 + 2 * i), gsl_vector_get(c, 2 + 2 * i));
    *mean = gsl_vector_get(c, 0);
out:
    gsl_matrix_free(M);
    gsl_vector_free(b);
    gsl_vector_free(c);
    return st;
}

/* The tv recovery of a probe: x = level (1 + sum_i depth_i box_i cos(omega_i j + phase_i))
 * on the window, beta = A x plus noise of the frame's spectrum (a fixed seed, so that
 * probes differ only in their waveform), the same Wiener start, tv solve and refit; the
 * ratio of each component's recovered depth (amplitude over the recovered mean, as every
 * level of the report is relative to the mean, which the kernel's noise lowers too) to
 * its true one. */
static sc_status tv_probe(struct sc_recovery_model *m, size_t k, const double *u,
                          const double *depth, const double *phase, double *ratio, sc_error *err)
{
    polar_problem *p = &m->p;
    size_t n = p->n;
    double *buf = calloc(3 * n + 2 * k, sizeof *buf);
    gsl_rng *rng = gsl_rng_alloc(gsl_rng_mt19937);
    if (!buf || !rng) {
        free(buf);
        gsl_rng_free(rng);
        return sc_error_set(err, SC_ERR_NOMEM, "out of memory for a transfer probe");
    }
    gsl_rng_set(rng, 1789);
    double *x = buf, *beta = buf + n, *noise = buf + 2 * n, *omega = buf + 3 * n, *amp = omega + k;
    for (size_t i = 0; i < k; i++)
        omega[i] = 2 * M_PI * u[i];
    for (size_t j = 0; j < p->nwin; j++) {
        double v = 1.0;
        for (size_t i = 0; i < k; i++)
            v += depth[i] * sample_box(m, u[i]) * cos(omega[i] * (double)(p->win0 + j) + phase[i]);
        x[p->win0 + j] = m->level * v;
    }
    /* the frame's b holds the lobe's part of G only (see lobe_share) */
    memcpy(p->buf, x, n * sizeof *x);
    fftw_execute_dft_r2c(p->fwd, p->buf, p->spec);
    for (size_t q = 0; q < p->nf; q++)
        p->spec[q] *= p->G[q] * lobe_share(p, q) / (double)n;
    fftw_execute_dft_c2r(p->inv, p->spec, beta);
    for (size_t j = 0; j < n; j++)
        p->buf[j] = gsl_ran_gaussian_ziggurat(rng, 1.0);
    fftw_execute_dft_r2c(p->fwd, p->buf, p->spec);
    for (size_t q = 0; q < p->nf; q++)
        p->spec[q] *= m->noise_amp[q] / (double)n;
    fftw_execute_dft_c2r(p->inv, p->spec, noise);
    for (size_t j = 0; j < n; j++)
        beta[j] += noise[j];
    /* Wiener start, as the recovery's */
    memcpy(p->buf, beta, n * sizeof *beta);
    fftw_execute_dft_r2c(p->fwd, p->buf, p->spec);
    for (size_t q = 0; q < p->nf; q++)
        p->spec[q] *= 1.0 / ((p->G[q] + m->lambda) * (double)n);
    fftw_execute_dft_c2r(p->inv, p->spec, x);
    for (size_t j = 0; j < n; j++) {
        int in = j >= p->win0 && j < p->win0 + p->nwin;
        x[j] = in && x[j] > 0 ? x[j] : 0;
    }
    tv_stats stats;
    sc_status st = tv_solve(p, beta, &m->tp, x, &stats, err);
    if (st == SC_OK)
        st = tv_debias(p, beta, x, err);
    double mean = 0;
    if (st == SC_OK)
        st = fit_amplitudes(x, p->win0 + m->trim, p->win0 + p->nwin - m->trim, k, omega, amp, &mean, err);
    if (st == SC_OK && !(mean > 0))
        st = sc_error_set(err, SC_ERR_NUMERIC, "a transfer probe's recovered mean is not positive");
    for (size_t i = 0; st == SC_OK && i < k; i++)
        ratio[i] = amp[i] / (mean * depth[i]);
    free(buf);
    gsl_rng_free(rng);
    return st;
}

sc_status sc_signal_transfer_waveform(const sc_signal *sig, size_t k, const double *f_hz,
                                      const double *depth, const double *phase_rad,
                                      double *transfer, sc_error *err)
{
    enum { MAX_COMPONENTS = 32 };
    if (!sig || !sig->model)
        return sc_error_set(err, SC_ERR_INVALID, "the signal carries no recovery model to probe");
    if (k == 0 || k > MAX_COMPONENTS)
        return sc_error_set(err, SC_ERR_INVALID, "a transfer probe takes 1 to %d components", MAX_COMPONENTS);
    double u[MAX_COMPONENTS], d[MAX_COMPONENTS], sum = 0;
    for (size_t i = 0; i < k; i++) {
        if (!(f_hz[i] >= 0) || !(depth[i] > 0) || !isfinite(f_hz[i]) || !isfinite(depth[i]) ||
            !isfinite(phase_rad[i]))
            return sc_error_set(err, SC_ERR_INVALID, "a transfer probe needs f >= 0 and depth > 0");
        u[i] = fmin(f_hz[i] / sig->sample_rate_hz, 0.5);
        d[i] = depth[i];
        sum += depth[i];
    }
    /* light is not negative: scale an over-deep waveform to full depth */
    for (size_t i = 0; sum > 1 && i < k; i++)
        d[i] /= sum;
    struct sc_recovery_model *m = sig->model;
    if (m->method != SC_METHOD_TV) {
        for (size_t i = 0; i < k; i++)
            transfer[i] = linear_probe(m, u[i]);
        return SC_OK;
    }
    return tv_probe(m, k, u, d, phase_rad, transfer, err);
}

sc_status sc_signal_transfer(const sc_signal *sig, double f_hz, double depth, double *transfer,
                             sc_error *err)
{
    double phase = 0.3;
    return sc_signal_transfer_waveform(sig, 1, &f_hz, &depth, &phase, transfer, err);
}

/* tv's limit is found on the grid of LIMIT_CELLS cells of fs/2 (what BISECTIONS halvings of
 * [0, fs/2] reach) and interpolated inside its cell. */
enum { BISECTIONS = 5, LIMIT_CELLS = 1 << BISECTIONS };

/* The frequency of grid boundary g (0..LIMIT_CELLS) as halving [0, nyq] towards it gives
 * it: the same double a bisection probes there, so that the probe is the same. */
static double grid_hz(int g, double nyq)
{
    int lo = 0, hi = LIMIT_CELLS;
    double flo = 0, fhi = nyq;
    while (g != lo && g != hi) {
        int mid = (lo + hi) / 2;
        double fmid = 0.5 * (flo + fhi);
        if (g >= mid)
            lo = mid, flo = fmid;
        else
            hi = mid, fhi = fmid;
    }
    return g == lo ? flo : fhi;
}

/* The margin tolerance - |T - 1| of a full-depth probe at grid boundary g (>= 0 passes). */
static sc_status grid_margin(const sc_signal *sig, int g, double nyq, double tolerance, double *margin,
                             sc_error *err)
{
    double t;
    sc_status st = sc_signal_transfer(sig, grid_hz(g, nyq), 1.0, &t, err);
    *margin = tolerance - fabs(t - 1);
    return st;
}

/* One probe at grid boundary g narrows the bracket lo (passes, margin *mlo) .. hi (fails). */
static sc_status narrow(const sc_signal *sig, int g, double nyq, double tolerance, int *lo, int *hi,
                        double *mlo, double *mhi, sc_error *err)
{
    double m;
    sc_status st = grid_margin(sig, g, nyq, tolerance, &m, err);
    if (st)
        return st;
    if (m >= 0)
        *lo = g, *mlo = m;
    else
        *hi = g, *mhi = m;
    return SC_OK;
}

/* Steps of one cell from the middle before halving what is left: tv's limit lies within
 * two cells of fs/4 on every rig measured (0.46-0.58 of fs/2: the paper rig's 8 frames
 * of bench-batch, the three samples), so the walk ends in 2-3 probes, against halving's 5. */
#define LIMIT_WALK_STEPS 3

/* The cell [lo, lo + 1] of the grid where the margin crosses from >= 0 to < 0, given the
 * bracket 0 .. LIMIT_CELLS (LIMIT_CELLS taken as failing, not probed: *mhi NAN until a
 * boundary below fails): a probe at the middle (halving's first), then up to
 * LIMIT_WALK_STEPS one cell at a time towards the crossing, then halving of what is left.
 * Where the margin falls with frequency (tv's transfer does: measured at every boundary
 * on the paper rig and white40k_cw) the cell is the one halving finds, with the same probes
 * at its ends (the same frequencies, grid_hz), so the limit is the same double. */
static sc_status crossing_cell(const sc_signal *sig, double nyq, double tolerance, int *lo, int *hi,
                               double *mlo, double *mhi, sc_error *err)
{
    int mid = (*lo + *hi) / 2;
    sc_status st = narrow(sig, mid, nyq, tolerance, lo, hi, mlo, mhi, err);
    int up = *lo == mid; /* the middle passed: the crossing is above it */
    for (int step = 0; st == SC_OK && step < LIMIT_WALK_STEPS && *hi - *lo > 1; step++) {
        int lo0 = *lo, hi0 = *hi;
        st = narrow(sig, up ? *lo + 1 : *hi - 1, nyq, tolerance, lo, hi, mlo, mhi, err);
        if (up ? *hi != hi0 : *lo != lo0)
            break; /* the step crossed: the cell is found */
    }
    while (st == SC_OK && *hi - *lo > 1)
        st = narrow(sig, (*lo + *hi) / 2, nyq, tolerance, lo, hi, mlo, mhi, err);
    return st;
}

#define MODELLED_KERNEL_TOLERANCE_SHARE 0.5
/* The limit: the first frequency from 0 up where the transfer leaves 1 +- tolerance. The
 * linear methods scan every bin; tv bisects on a few probes (its transfer falls with
 * frequency: the probes at 0 and fs/2 bracket the crossing). */
sc_status sc_signal_resolvable(const sc_signal *sig, double tolerance, double *limit_hz,
                               sc_error *err)
{
    if (!sig || !sig->model)
        return sc_error_set(err, SC_ERR_INVALID, "the signal carries no recovery model to probe");
    struct sc_recovery_model *m = sig->model;
    double fs = sig->sample_rate_hz, nyq = 0.5 * fs;
    if (m->method != SC_METHOD_TV) {
        /* A modelled kernel (psf_smooth.c) carries an error the closed form cannot see:
         * its lobes read back a little weaker at high frequency than the frame's, so the
         * recovery over-amplifies there (white40k rig, calibration lobes ~10 sigma: wiener
         * gave a full-depth sine's depth 1.12 at 0.9 x the limit with the whole tolerance,
         * 1.09 with half). That error takes half the tolerance. tv's probes keep the whole
         * (1.09 there; halved, its limit fell where its own bias is the larger: 0.79). */
        if (m->p.kernel_modelled)
            tolerance *= MODELLED_KERNEL_TOLERANCE_SHARE;
        const polar_problem *p = &m->p;
        double prev = 0;
        for (size_t k = 1; k < p->nf; k++) {
            double f = fs * (double)k / (double)p->n;
            double t = linear_probe(m, (double)k / (double)p->n);
            /* wiener's closed form misses a loss the frame has beyond the calibration
             * (the paper rig at 300 kHz: 0.882 measured, 0.921 predicted; direct's
             * matches, 0.998 for 0.977). Its absolute transfer (the mean's kernel-noise
             * loss kept) bounds that loss from below, so wiener's stated limit also
             * requires it within the tolerance: conservative, never optimistic. */
            double t_abs = m->method == SC_METHOD_WIENER ? t * lobe_share(p, 0) : t;
            if (fabs(t - 1) > tolerance || fabs(t_abs - 1) > tolerance) {
                *limit_hz = prev;
                return SC_OK;
            }
            prev = fmin(f, nyq);
        }
        *limit_hz = nyq;
        return SC_OK;
    }
    /* margins: tolerance - |T - 1|, >= 0 passes (0 Hz does by definition); the last cell
     * is split by linear interpolation of the margin. fs/2 is probed last, only when
     * every boundary below passed: halving probed it first, to return fs/2 when it
     * passes, but where the margin falls with frequency a boundary below that fails
     * says it does not (and its tv solve, far off the signal, was the slowest probe). */
    int lo = 0, hi = LIMIT_CELLS;
    double mlo = tolerance, mhi = NAN;
    sc_status st = crossing_cell(sig, nyq, tolerance, &lo, &hi, &mlo, &mhi, err);
    if (st)
        return st;
    if (hi == LIMIT_CELLS) {
        double t;
        if ((st = sc_signal_transfer(sig, nyq, 1.0, &t, err)))
            return st;
        if (fabs(t - 1) <= tolerance) {
            *limit_hz = nyq;
            return SC_OK;
        }
        mhi = tolerance - fabs(t - 1);
    }
    double flo = grid_hz(lo, nyq), fhi = grid_hz(hi, nyq);
    *limit_hz = flo + (fhi - flo) * mlo / (mlo - mhi);
    return SC_OK;
}

/* Per lobe q and bin m, R_q(m) = sum_r w_r (D_r(m) - K_r(m) X(m)) over the lobe's radii:
 * the light the recovered x leaves in the frame, summed coherently across radii. An
 * unresolved flicker (which the regularised x leaves out) is seen by every radius with
 * the lobe's phase and adds up; noise and the calibration's kernel noise do not. The
 * lobes' powers are summed; the component's depth (amplitude over the recovered mean) is
 * their least-squares fit sum K' R / sum |K|^2 against the kernel sums. */
sc_status recovery_model_residual(struct sc_recovery_model *m, const double *x, sc_error *err)
{
    polar_problem *p = &m->p;
    if (!p->lobes)
        return SC_OK;
    size_t nf = p->nf;
    double *res = calloc(2 * nf, sizeof *res);
    fftw_complex *num = calloc(nf, sizeof *num);
    double *den = calloc(nf, sizeof *den);
    if (!res || !num || !den) {
        free(res);
        free(num);
        free(den);
        return sc_error_set(err, SC_ERR_NOMEM, "out of memory for the residual spectrum");
    }
    memcpy(p->buf, x, p->n * sizeof *x);
    fftw_execute_dft_r2c(p->fwd, p->buf, p->spec);
    double x0 = creal(p->spec[0]);
    for (size_t q = 0; q < p->lobes; q++) {
        const fftw_complex *d = p->lobe_D + q * nf, *k = p->lobe_K + q * nf;
        for (size_t i = 0; i < nf; i++) {
            fftw_complex r = d[i] - k[i] * p->spec[i];
            res[i] += creal(r) * creal(r) + cimag(r) * cimag(r);
            num[i] += conj(k[i]) * r;
            den[i] += creal(k[i]) * creal(k[i]) + cimag(k[i]) * cimag(k[i]);
        }
    }
    /* the window of nwin samples: a sinusoid of amplitude a over it has |X| = a nwin / 2 */
    double scale = x0 > 0 ? 2.0 / x0 : 0;
    for (size_t i = 0; i < nf; i++)
        res[nf + i] = den[i] > 0 ? cabs(num[i]) / den[i] * scale : 0;
    free(num);
    free(den);
    free(m->residual);
    m->residual = res;
    return SC_OK;
}

/* The local background of the residual power: its median over this many bins either
 * side (a flicker's line spans ~n / nwin bins; the background falls with frequency, from
 * the recovery's own misfit near the limit, so it is judged locally). */
#define RESIDUAL_LOCAL_BINS 24
/* The line itself (and its window leakage) is left out of its background. */
#define RESIDUAL_GAP_BINS 3

sc_status sc_signal_residual_peak(const sc_signal *sig, double f_lo_hz, double *score, double *f_hz,
                                  double *depth, sc_error *err)
{
    *score = 0;
    *f_hz = 0;
    *depth = 0;
    if (!sig || !sig->model)
        return sc_error_set(err, SC_ERR_INVALID, "the signal carries no recovery model to read its residual");
    if (!sig->model->residual)
        return sc_error_set(err, SC_ERR_NODATA, "the recovery kept no rows clear of other light to read its "
                            "residual on");
    const struct sc_recovery_model *m = sig->model;
    const polar_problem *p = &m->p;
    const double *res = m->residual, *amp = m->residual + p->nf;
    double fs = sig->sample_rate_hz;
    /* bins 1 .. nf - 2: DC and fs/2 are real-valued, another distribution */
    size_t k0 = (size_t)ceil(f_lo_hz / fs * (double)p->n), last = p->nf - 2;
    if (k0 < 1)
        k0 = 1;
    if (k0 > last)
        return SC_OK; /* nothing above f_lo: nothing flagged */
    double work[2 * RESIDUAL_LOCAL_BINS];
    for (size_t k = k0; k <= last; k++) {
        size_t c = 0;
        for (long j = (long)k - RESIDUAL_LOCAL_BINS; j <= (long)k + RESIDUAL_LOCAL_BINS; j++)
            if (j >= 1 && j <= (long)last && labs(j - (long)k) > RESIDUAL_GAP_BINS)
                work[c++] = res[j];
        if (c < 8)
            continue;
        gsl_sort(work, 1, c);
        /* the median of an exponential of mean mu is mu ln 2 */
        double bgm = gsl_stats_median_from_sorted_data(work, 1, c) / M_LN2;
        double s = bgm > 0 ? res[k] / bgm : 0;
        if (s > *score) {
            *score = s;
            *f_hz = fs * (double)k / (double)p->n;
            *depth = amp[k];
        }
    }
    return SC_OK;
}
