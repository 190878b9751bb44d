/* The recovery model kept with a signal: probe sinusoids pushed through the same recovery
 * (method, weights, kernel, noise) measure its amplitude transfer and resolvable limit. */
/* M_PI is X/Open. */
#define _XOPEN_SOURCE 700
#include <spincam/solve1d.h>

#include <gsl/gsl_multifit.h>
#include <gsl/gsl_randist.h>
#include <gsl/gsl_rng.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "solve1d_setup.h"
#include "solve1d_tv.h"

struct sc_recovery_model {
    polar_problem p;    /* the source's polar problem (kernel spectrum G, plans) */
    sc_method method;
    double lambda;      /* the Wiener regulariser (also the tv start) */
    tv_params tp;
    double level;       /* mean recovered level: the probes' mean */
    size_t trim;        /* samples left out at each end of the window */
    double *noise_amp;  /* nf: sqrt of the noise spectrum of beta the frame's noise gives */
};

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
    *out = m;
    return SC_OK;
}

void recovery_model_free(struct sc_recovery_model *m)
{
    if (!m)
        return;
    polar_problem_free(&m->p);
    free(m->noise_amp);
    free(m);
}

/* A sample is the light integrated over its interval, not the light at an instant: a
 * sinusoid of u cycles per sample keeps sin(pi u) / (pi u) of its amplitude. */
static double sample_box(double u)
{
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
               linear_compensation(p, m->method, m->lambda, k + i);
    return ((1 - w) * t[0] + w * t[1]) * sample_box(cycles_per_sample);
}

/* Least-squares amplitude of a sinusoid of known frequency (with a mean) over x[lo, hi). */
static sc_status fit_amplitude(const double *x, size_t lo, size_t hi, double omega, double *amp,
                               sc_error *err)
{
    size_t n = hi - lo;
    gsl_matrix *X = gsl_matrix_alloc(n, 3), *cov = gsl_matrix_alloc(3, 3);
    gsl_vector *y = gsl_vector_alloc(n), *c = gsl_vector_alloc(3);
    gsl_multifit_linear_workspace *ws = gsl_multifit_linear_alloc(n, 3);
    sc_status st = SC_OK;
    if (!X || !cov || !y || !c || !ws) {
        st = sc_error_set(err, SC_ERR_NOMEM, "out of memory for a probe fit");
        goto out;
    }
    for (size_t j = 0; j < n; j++) {
        double ph = omega * (double)(lo + j);
        gsl_matrix_set(X, j, 0, 1.0);
        gsl_matrix_set(X, j, 1, cos(ph));
        gsl_matrix_set(X, j, 2, sin(ph));
        gsl_vector_set(y, j, x[lo + j]);
    }
    double chi2;
    if (gsl_multifit_linear(X, y, c, cov, &chi2, ws)) {
        st = sc_error_set(err, SC_ERR_NUMERIC, "the probe fit failed");
        goto out;
    }
    *amp = hypot(gsl_vector_get(c, 1), gsl_vector_get(c, 2));
out:
    gsl_matrix_free(X);
    gsl_matrix_free(cov);
    gsl_vector_free(y);
    gsl_vector_free(c);
    gsl_multifit_linear_free(ws);
    return st;
}

/* The tv recovery of a probe: x = level (1 + depth box cos) on the window, beta = A x plus
 * noise of the frame's spectrum (a fixed seed, so that probes differ only in frequency),
 * the same Wiener start, tv solve and refit. */
static sc_status tv_probe(struct sc_recovery_model *m, double cycles_per_sample, double depth,
                          double *ratio, sc_error *err)
{
    polar_problem *p = &m->p;
    size_t n = p->n;
    double *buf = calloc(3 * n, sizeof *buf);
    gsl_rng *rng = gsl_rng_alloc(gsl_rng_mt19937);
    if (!buf || !rng) {
        free(buf);
        gsl_rng_free(rng);
        return sc_error_set(err, SC_ERR_NOMEM, "out of memory for a transfer probe");
    }
    gsl_rng_set(rng, 1789);
    double *x = buf, *beta = buf + n, *noise = buf + 2 * n;
    double omega = 2 * M_PI * cycles_per_sample, a = depth * sample_box(cycles_per_sample);
    for (size_t j = 0; j < p->nwin; j++)
        x[p->win0 + j] = m->level * (1.0 + a * cos(omega * (double)(p->win0 + j) + 0.3));
    polar_apply_normal(p, x, beta);
    for (size_t j = 0; j < n; j++)
        p->buf[j] = gsl_ran_gaussian_ziggurat(rng, 1.0);
    fftw_execute_dft_r2c(p->fwd, p->buf, p->spec);
    for (size_t k = 0; k < p->nf; k++)
        p->spec[k] *= m->noise_amp[k] / (double)n;
    fftw_execute_dft_c2r(p->inv, p->spec, noise);
    for (size_t j = 0; j < n; j++)
        beta[j] += noise[j];
    /* Wiener start, as the recovery's */
    memcpy(p->buf, beta, n * sizeof *beta);
    fftw_execute_dft_r2c(p->fwd, p->buf, p->spec);
    for (size_t k = 0; k < p->nf; k++)
        p->spec[k] *= 1.0 / ((p->G[k] + m->lambda) * (double)n);
    fftw_execute_dft_c2r(p->inv, p->spec, x);
    for (size_t j = 0; j < n; j++) {
        int in = j >= p->win0 && j < p->win0 + p->nwin;
        x[j] = in && x[j] > 0 ? x[j] : 0;
    }
    tv_stats stats;
    sc_status st = tv_solve(p, beta, &m->tp, x, &stats, err);
    if (st == SC_OK)
        st = tv_debias(p, beta, x, err);
    double amp = 0;
    if (st == SC_OK)
        st = fit_amplitude(x, p->win0 + m->trim, p->win0 + p->nwin - m->trim, omega, &amp, err);
    if (st == SC_OK)
        *ratio = amp / (m->level * depth);
    free(buf);
    gsl_rng_free(rng);
    return st;
}

sc_status sc_signal_transfer(const sc_signal *sig, double f_hz, double depth, double *transfer,
                             sc_error *err)
{
    if (!sig || !sig->model)
        return sc_error_set(err, SC_ERR_INVALID, "the signal carries no recovery model to probe");
    if (!(f_hz >= 0) || !(depth > 0) || !isfinite(f_hz) || !isfinite(depth))
        return sc_error_set(err, SC_ERR_INVALID, "a transfer probe needs f >= 0 and depth > 0");
    struct sc_recovery_model *m = sig->model;
    double u = f_hz / sig->sample_rate_hz;
    if (u > 0.5)
        u = 0.5;
    if (m->method != SC_METHOD_TV) {
        *transfer = linear_probe(m, u);
        return SC_OK;
    }
    return tv_probe(m, u, depth > 1 ? 1 : depth, transfer, err);
}

/* The limit: the first frequency from 0 up where the transfer leaves 1 +- tolerance. The
 * linear methods scan every bin; tv bisects on a few probes (its transfer falls with
 * frequency: the probes at 0 and fs/2 bracket the crossing). */
sc_status sc_signal_resolvable(const sc_signal *sig, double tolerance, double *limit_hz,
                               sc_error *err)
{
    enum { BISECTIONS = 7 };
    if (!sig || !sig->model)
        return sc_error_set(err, SC_ERR_INVALID, "the signal carries no recovery model to probe");
    struct sc_recovery_model *m = sig->model;
    double fs = sig->sample_rate_hz, nyq = 0.5 * fs;
    if (m->method != SC_METHOD_TV) {
        const polar_problem *p = &m->p;
        double prev = 0;
        for (size_t k = 1; k < p->nf; k++) {
            double f = fs * (double)k / (double)p->n;
            double t = linear_probe(m, (double)k / (double)p->n);
            if (fabs(t - 1) > tolerance) {
                *limit_hz = prev;
                return SC_OK;
            }
            prev = fmin(f, nyq);
        }
        *limit_hz = nyq;
        return SC_OK;
    }
    double t;
    sc_status st = sc_signal_transfer(sig, nyq, 1.0, &t, err);
    if (st)
        return st;
    if (fabs(t - 1) <= tolerance) {
        *limit_hz = nyq;
        return SC_OK;
    }
    double lo = 0, hi = nyq;
    for (int i = 0; i < BISECTIONS; i++) {
        double mid = 0.5 * (lo + hi);
        if ((st = sc_signal_transfer(sig, mid, 1.0, &t, err)))
            return st;
        if (fabs(t - 1) <= tolerance)
            lo = mid;
        else
            hi = mid;
    }
    *limit_hz = lo;
    return SC_OK;
}
