/* Fundamental frequency: coarse peak of the padded Hann spectrum, refined by a
 * least-squares fit of a DC + K-harmonic model minimised over f (exact ML in white
 * Gaussian noise), with the Cramer-Rao bound of that model as its uncertainty. */
/* M_PI and M_LN2 are X/Open. */
#define _XOPEN_SOURCE 700
#include <spincam/spectrum.h>

#include <gsl/gsl_errno.h>
#include <gsl/gsl_linalg.h>
#include <gsl/gsl_machine.h>
#include <gsl/gsl_min.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "internal/lib_init.h"

/* Least-squares workspace for one model order. */
typedef struct harmonic_fit {
    const double *x;
    size_t n;
    double fs;
    size_t order;          /* K */
    const double *sqrt_w;  /* NULL or n row weights' square roots (weighted fit) */
    gsl_matrix *design;    /* n x (2K+1) */
    gsl_vector *tau, *y, *coef, *resid;
    gsl_matrix *gram;      /* (2K+1)^2 normal equations */
    double *sums;          /* weighted sums of cos / sin (k phi) and of x cos / sin (h phi) */
    double *cos1, *sin1;   /* n: cos / sin of the fundamental's phase at each sample */
    size_t evaluations;
    int failed;
} harmonic_fit;

static int fit_init(harmonic_fit *w, const double *x, size_t n, double fs, size_t order)
{
    memset(w, 0, sizeof *w);
    size_t p = 2 * order + 1;
    w->x = x;
    w->n = n;
    w->fs = fs;
    w->order = order;
    w->design = gsl_matrix_alloc(n, p);
    w->tau = gsl_vector_alloc(p);
    w->y = gsl_vector_alloc(n);
    w->coef = gsl_vector_alloc(p);
    w->resid = gsl_vector_alloc(n);
    w->gram = gsl_matrix_alloc(p, p);
    w->sums = malloc((2 * p + 2 * (order + 1)) * sizeof *w->sums);
    w->cos1 = malloc(n * sizeof *w->cos1);
    w->sin1 = malloc(n * sizeof *w->sin1);
    return w->design && w->tau && w->y && w->coef && w->resid && w->gram && w->sums && w->cos1 &&
           w->sin1;
}

static void fit_free(harmonic_fit *w)
{
    if (w->design)
        gsl_matrix_free(w->design);
    if (w->tau)
        gsl_vector_free(w->tau);
    if (w->y)
        gsl_vector_free(w->y);
    if (w->coef)
        gsl_vector_free(w->coef);
    if (w->resid)
        gsl_vector_free(w->resid);
    if (w->gram)
        gsl_matrix_free(w->gram);
    free(w->sums);
    free(w->cos1);
    free(w->sin1);
}

/* The RSS by QR of the n x (2K+1) design matrix: O(n K^2) per frequency, but stable
 * however few periods the record holds. */
static double fit_rss_qr(double f, harmonic_fit *w)
{
    double step = 2.0 * M_PI * f / w->fs;
    for (size_t i = 0; i < w->n; i++) {
        double r = w->sqrt_w ? w->sqrt_w[i] : 1.0;
        gsl_matrix_set(w->design, i, 0, r);
        for (size_t h = 1; h <= w->order; h++) {
            double ph = step * (double)h * (double)i;
            gsl_matrix_set(w->design, i, 2 * h - 1, r * cos(ph));
            gsl_matrix_set(w->design, i, 2 * h, r * sin(ph));
        }
        gsl_vector_set(w->y, i, r * w->x[i]);
    }
    if (gsl_linalg_QR_decomp(w->design, w->tau) != GSL_SUCCESS ||
        gsl_linalg_QR_lssolve(w->design, w->tau, w->y, w->coef, w->resid) != GSL_SUCCESS) {
        w->failed = 1;
        return HUGE_VAL;
    }
    double rss = 0;
    for (size_t i = 0; i < w->n; i++) {
        double r = gsl_vector_get(w->resid, i);
        rss += r * r;
    }
    return isfinite(rss) ? rss : HUGE_VAL;
}

/* Samples whose harmonic recurrences run side by side: each sample's chain of 2K complex
 * products is serial, but the samples' chains are independent, so a block of them keeps
 * the floating-point units busy. Every sum still adds the samples in index order, so the
 * sums are those of a sample-by-sample loop, bit for bit. */
#define FIT_BLOCK 8

/* The RSS by the normal equations, built in O(n K): every Gram entry of the harmonic basis
 * is a weighted sum of cos(k phi_i) or sin(k phi_i) for k = |h - g| or h + g, so 4K + 2
 * such sums (plus the 2K + 1 projections of x) give the whole (2K+1)^2 matrix; Cholesky
 * solves it. Returns NAN when the matrix is not positive definite (the caller falls back
 * to QR). */
static double fit_rss_gram(double f, harmonic_fit *w)
{
    size_t K = w->order, p = 2 * K + 1;
    double *sc = w->sums, *ss = w->sums + (2 * K + 1), *bc = w->sums + 2 * (2 * K + 1),
           *bs = w->sums + 2 * (2 * K + 1) + (K + 1);
    memset(w->sums, 0, (2 * (2 * K + 1) + 2 * (K + 1)) * sizeof *w->sums);
    double step = 2.0 * M_PI * f / w->fs;
    for (size_t i0 = 0; i0 < w->n; i0 += FIT_BLOCK) {
        size_t nb = w->n - i0 < FIT_BLOCK ? w->n - i0 : FIT_BLOCK;
        double c[FIT_BLOCK], s[FIT_BLOCK], c1[FIT_BLOCK], s1[FIT_BLOCK], wt[FIT_BLOCK], wx[FIT_BLOCK];
        for (size_t b = 0; b < nb; b++) {
            size_t i = i0 + b;
            /* Kept for the residual pass below: the phases cost more than the sums. */
            c1[b] = w->cos1[i] = cos(step * (double)i);
            s1[b] = w->sin1[i] = sin(step * (double)i);
            wt[b] = w->sqrt_w ? w->sqrt_w[i] * w->sqrt_w[i] : 1.0;
            wx[b] = wt[b] * w->x[i];
            c[b] = 1;
            s[b] = 0;
        }
        for (size_t k = 0; k <= 2 * K; k++) {
            /* in registers: through memory each add waited for the last one's store */
            double ac = sc[k], as = ss[k];
            for (size_t b = 0; b < nb; b++) {
                ac += wt[b] * c[b];
                as += wt[b] * s[b];
            }
            sc[k] = ac;
            ss[k] = as;
            if (k <= K) {
                double xc = bc[k], xs = bs[k];
                for (size_t b = 0; b < nb; b++) {
                    xc += wx[b] * c[b];
                    xs += wx[b] * s[b];
                }
                bc[k] = xc;
                bs[k] = xs;
            }
            for (size_t b = 0; b < nb; b++) {
                double cn = c[b] * c1[b] - s[b] * s1[b]; /* (c + i s) e^{i phi}: exact to ~k eps */
                s[b] = s[b] * c1[b] + c[b] * s1[b];
                c[b] = cn;
            }
        }
    }
    gsl_matrix *G = w->gram;
    gsl_matrix_set(G, 0, 0, sc[0]);
    gsl_vector_set(w->coef, 0, bc[0]);
    for (size_t h = 1; h <= K; h++) {
        gsl_matrix_set(G, 0, 2 * h - 1, sc[h]);
        gsl_matrix_set(G, 0, 2 * h, ss[h]);
        gsl_vector_set(w->coef, 2 * h - 1, bc[h]);
        gsl_vector_set(w->coef, 2 * h, bs[h]);
        for (size_t g = 1; g <= h; g++) {
            double cm = sc[h - g], cp = sc[h + g], sm = ss[h - g], sp = ss[h + g];
            gsl_matrix_set(G, 2 * h - 1, 2 * g - 1, 0.5 * (cm + cp)); /* cos h . cos g */
            gsl_matrix_set(G, 2 * h, 2 * g, 0.5 * (cm - cp));         /* sin h . sin g */
            gsl_matrix_set(G, 2 * h - 1, 2 * g, 0.5 * (sp - sm));     /* cos h . sin g */
            gsl_matrix_set(G, 2 * h, 2 * g - 1, 0.5 * (sp + sm));     /* sin h . cos g */
        }
    }
    /* Symmetric fill of the upper triangle from the lower (and the first row). */
    for (size_t i = 1; i < p; i++) {
        gsl_matrix_set(G, i, 0, gsl_matrix_get(G, 0, i));
        for (size_t j = i + 1; j < p; j++)
            gsl_matrix_set(G, i, j, gsl_matrix_get(G, j, i));
    }
    if (gsl_linalg_cholesky_decomp1(G) != GSL_SUCCESS ||
        gsl_linalg_cholesky_svx(G, w->coef) != GSL_SUCCESS)
        return NAN;
    /* The residual summed directly (sum w x^2 - b'c would cancel to ~1e-16 of sum w x^2,
     * enough to move the minimum of a noise-free fit by 1e-7 of a bin). */
    const double *cf = w->coef->data; /* gsl_vector_alloc: stride 1 */
    double rss = 0, c0 = cf[0];
    for (size_t i0 = 0; i0 < w->n; i0 += FIT_BLOCK) {
        size_t nb = w->n - i0 < FIT_BLOCK ? w->n - i0 : FIT_BLOCK;
        const double *c1 = w->cos1 + i0, *s1 = w->sin1 + i0;
        double c[FIT_BLOCK], s[FIT_BLOCK], model[FIT_BLOCK];
        for (size_t b = 0; b < nb; b++) {
            c[b] = c1[b];
            s[b] = s1[b];
            model[b] = c0;
        }
        for (size_t h = 1; h <= K; h++)
            for (size_t b = 0; b < nb; b++) {
                model[b] += cf[2 * h - 1] * c[b] + cf[2 * h] * s[b];
                double cn = c[b] * c1[b] - s[b] * s1[b];
                s[b] = s[b] * c1[b] + c[b] * s1[b];
                c[b] = cn;
            }
        for (size_t b = 0; b < nb; b++) {
            size_t i = i0 + b;
            double d = w->x[i] - model[b], wt = w->sqrt_w ? w->sqrt_w[i] * w->sqrt_w[i] : 1.0;
            rss += wt * d * d;
        }
    }
    return isfinite(rss) ? rss : NAN;
}

/* Residual sum of squares of the best DC + K harmonics model at fundamental f. The O(n K)
 * normal equations when the record holds at least two periods of f (the basis is then
 * well conditioned), else, or if Cholesky fails, QR. */
static double fit_rss(double f, void *param)
{
    harmonic_fit *w = param;
    w->evaluations++;
    if (f * (double)w->n / w->fs >= 2.0) {
        double rss = fit_rss_gram(f, w);
        if (!isnan(rss))
            return rss;
    }
    return fit_rss_qr(f, w);
}

/* The relative bracket width GSL's Brent reaches (its steps: sqrt(DBL_EPSILON) |x|). */
#define BRENT_REACH (4.0 * GSL_SQRT_DBL_EPSILON)

/* Minimises the RSS over [f0 - half, f0 + half]: a 17-point grid finds the basin (the
 * RSS of high orders has side minima about 1/(K T) apart), Brent polishes it. */
static double fit_minimise(harmonic_fit *w, double f0, double half)
{
    enum { GRID = 17, MOVES = 4 };
    double floor_f = 0.5 * w->fs / (double)w->n, ceil_f = 0.5 * w->fs / (double)w->order;
    double fg[GRID], rg[GRID];
    size_t best = 0;
    /* A grid whose least RSS is at its edge has not bracketed the minimum: it is moved to
     * centre on that edge (the coarse peak of a capture of a few periods can sit more than
     * the half-width off: multi-red-near-green seed 5, 3.5 periods of 4 kHz, stopped at the
     * edge 3592.2 Hz, fs / 34, where the RSS falls to 1.86e9 at 4000 from 6.1e9). */
    for (int move = 0; move <= MOVES; move++) {
        double lo = f0 - half, hi = f0 + half;
        if (lo < floor_f)
            lo = floor_f;
        if (hi > ceil_f)
            hi = ceil_f;
        if (!(hi > lo))
            return f0;
        best = 0;
        for (size_t i = 0; i < GRID; i++) {
            fg[i] = lo + (hi - lo) * (double)i / (GRID - 1);
            rg[i] = fit_rss(fg[i], w);
            if (rg[i] < rg[best])
                best = i;
        }
        int at_bound = (best == 0 && lo <= floor_f) || (best == GRID - 1 && hi >= ceil_f);
        if ((best != 0 && best != GRID - 1) || at_bound)
            break;
        f0 = fg[best];
    }
    if (best == 0 || best == GRID - 1)
        return fg[best];
    gsl_function fn = {fit_rss, w};
    gsl_min_fminimizer *m = gsl_min_fminimizer_alloc(gsl_min_fminimizer_brent);
    if (!m)
        return fg[best];
    double f = fg[best];
    if (gsl_min_fminimizer_set_with_values(m, &fn, fg[best], rg[best], fg[best - 1], rg[best - 1],
                                           fg[best + 1], rg[best + 1]) == GSL_SUCCESS) {
        for (int it = 0; it < 60; it++) {
            if (gsl_min_fminimizer_iterate(m) != GSL_SUCCESS)
                break;
            double a = gsl_min_fminimizer_x_lower(m), b = gsl_min_fminimizer_x_upper(m);
            f = gsl_min_fminimizer_x_minimum(m);
            /* 1e-7 of a bin (far below any CRB the data can reach), or the bracket GSL's
             * Brent can reach: it steps no closer than sqrt(eps) |f| to a point it has
             * evaluated, so its bracket stalls at ~2 sqrt(eps) |f| (2.7e-6 bins at 96 kHz)
             * and the next iterations (to the cap of 60) moved nothing the report prints. */
            if (gsl_min_test_interval(a, b, 1e-7 * w->fs / (double)w->n, BRENT_REACH) == GSL_SUCCESS)
                break;
        }
    }
    gsl_min_fminimizer_free(m);
    return f;
}

/* Largest padded-spectrum amplitude within +-PAD/2 bins of f, and its bin. */
static double local_peak(const sc_spectrum *s, double f, size_t *bin)
{
    long c = lround(f / s->bin_hz), half = SC_SPECTRUM_PAD / 2;
    double best = -1;
    for (long k = c - half; k <= c + half; k++) {
        if (k < 1 || (size_t)k >= s->bins)
            continue;
        if (s->amplitude[k] > best) {
            best = s->amplitude[k];
            *bin = (size_t)k;
        }
    }
    return best;
}

static int bin_detected(const sc_spectrum *s, size_t k)
{
    double a = s->amplitude[k];
    if (!(s->noise_power[k] > 0))
        return a > 1e-4 * fabs(s->mean) && a > 0;
    return a * a / s->noise_power[k] >= s->detect_threshold && a > 1e-4 * fabs(s->mean);
}

/* A sub-harmonic this strong against the peak is the true fundamental. */
#define SUBHARMONIC_MIN_SHARE 0.2
/* The Tukey window of a multi-harmonic fit tapers this share of the record at each end. */
#define TUKEY_TAPER 0.25

/* The coarse fundamental: the strongest detected bin, or a real sub-harmonic under it.
 * Returns 0 when nothing rises above the noise. */
static int coarse_peak(const sc_spectrum *spec, size_t n, double fs, double *f_out, double *peak_snr)
{
    size_t k_lo = (size_t)ceil(0.75 * SC_SPECTRUM_PAD);
    size_t peak = 0;
    double peak_amp = -1;
    for (size_t k = k_lo; k < spec->bins; k++) {
        if (spec->amplitude[k] > peak_amp && bin_detected(spec, k)) {
            peak_amp = spec->amplitude[k];
            peak = k;
        }
    }
    if (peak == 0)
        return 0;
    *peak_snr = spec->noise_power[peak] > 0 ? peak_amp * peak_amp / spec->noise_power[peak] : HUGE_VAL;
    double f = (double)peak * spec->bin_hz;
    /* A weaker, real sub-harmonic is the true fundamental (e.g. 50 Hz under a strong
     * 100 Hz line). */
    for (unsigned d = 3; d >= 2; d--) {
        double fc = f / d;
        /* within the Hann main lobe of the peak (+-2 bins of fs/n) a sub-harmonic cannot be
         * told from the peak's own leakage (a few periods in the capture) */
        if (fc < 0.75 * fs / (double)n || f - fc < 2.0 * fs / (double)n)
            continue;
        size_t kb = 0;
        double a = local_peak(spec, fc, &kb);
        if (a >= SUBHARMONIC_MIN_SHARE * peak_amp && kb && bin_detected(spec, kb)) {
            f = (double)kb * spec->bin_hz;
            break;
        }
    }
    *f_out = f;
    return 1;
}

/* Stage 2: which harmonics are real. Fit every candidate order at f and test each
 * amplitude against the noise of an LS amplitude estimate (E|a + ib|^2 = 4 s^2 / N).
 * *order gets the highest real one; significant[h] flags each. */
static int harmonics_significant(const double *x, size_t n, double fs, const sc_spectrum *spec, double f_max_hz,
                                 double f, size_t *order, int *significant, size_t *evals)
{
    double bin = fs / (double)n;
    size_t cand = 1;
    /* A harmonic within a bin of fs/2 has no independent sine and cosine on the sample
     * grid: its fit is degenerate (a 20 % sine once read as 100 % through it). */
    while (cand < SC_SPECTRUM_MAX_HARMONICS && (double)(cand + 1) * f < f_max_hz &&
           (double)(cand + 1) * f < 0.5 * fs - bin &&
           2 * (cand + 1) + 1 <= n / 4)
        cand++;
    *order = 1;
    significant[1] = 1;
    if (cand == 1)
        return 1;
    harmonic_fit w;
    if (!fit_init(&w, x, n, fs, cand)) {
        fit_free(&w);
        return 0;
    }
    double rss = fit_rss(f, &w);
    (*evals)++;
    double s2 = n > 2 * cand + 1 ? rss / (double)(n - 2 * cand - 1) : 0;
    if (spec->noise_sigma * spec->noise_sigma > s2)
        s2 = spec->noise_sigma * spec->noise_sigma;
    double c0 = fabs(gsl_vector_get(w.coef, 0));
    for (size_t h = 2; h <= cand; h++) {
        double a = gsl_vector_get(w.coef, 2 * h - 1), b = gsl_vector_get(w.coef, 2 * h);
        double p2 = a * a + b * b;
        if (p2 > 1e-8 * c0 * c0 && p2 * (double)n / (4.0 * s2) >= spec->detect_threshold) {
            significant[h] = 1;
            *order = h;
        }
    }
    fit_free(&w);
    return 1;
}

/* The square roots of a Tukey window's weights over n samples (cosine tapers over
 * TUKEY_TAPER of the record at each end); NULL when out of memory. */
static double *tukey_sqrt_weights(size_t n)
{
    double *sqrt_w = malloc(n * sizeof *sqrt_w);
    if (!sqrt_w)
        return NULL;
    for (size_t i = 0; i < n; i++) {
        double u = (double)i / (double)(n - 1), wt = 1.0;
        if (u < TUKEY_TAPER)
            wt = 0.5 - 0.5 * cos(M_PI * u / TUKEY_TAPER);
        else if (u > 1.0 - TUKEY_TAPER)
            wt = 0.5 - 0.5 * cos(M_PI * (1.0 - u) / TUKEY_TAPER);
        sqrt_w[i] = sqrt(wt);
    }
    return sqrt_w;
}

/* The harmonics of the final fit w at f into out, and the frequency's Cramer-Rao sigma
 * from the significant ones and the fit's residual (rss). */
static void fundamental_fill(const harmonic_fit *w, double f, double rss, size_t n, double fs, size_t order,
                             const int *significant, sc_fundamental *out)
{
    size_t p = 2 * order + 1;
    double sigma = n > p ? sqrt(rss / (double)(n - p)) : 0;
    double c0 = gsl_vector_get(w->coef, 0);
    double fisher = 0; /* sum_h h^2 A_h^2 / 2 */
    out->harmonic_count = order;
    for (size_t h = 1; h <= order; h++) {
        double a = gsl_vector_get(w->coef, 2 * h - 1), b = gsl_vector_get(w->coef, 2 * h);
        sc_harmonic *hh = &out->harmonics[h - 1];
        hh->order = (unsigned)h;
        hh->frequency_hz = (double)h * f;
        hh->amplitude = hypot(a, b);
        hh->relative_amplitude = c0 != 0 ? hh->amplitude / fabs(c0) : NAN;
        hh->phase_deg = atan2(-b, a) * 180.0 / M_PI;
        hh->significant = significant[h];
        if (significant[h])
            fisher += (double)(h * h) * hh->amplitude * hh->amplitude / 2.0;
    }
    double nn = (double)n;
    out->frequency_hz = f;
    out->residual_sigma = sigma;
    out->model_mean = c0;
    out->sigma_hz = fisher > 0 ? fs * sqrt(12.0 * sigma * sigma /
                                            (4.0 * M_PI * M_PI * nn * (nn * nn - 1.0) * fisher))
                               : NAN;
}

static sc_status fundamental(const double *x, size_t n, double fs, const sc_spectrum *spec,
                             double f_max_hz, sc_fundamental *out, sc_error *err)
{
    memset(out, 0, sizeof *out);
    out->frequency_hz = NAN;
    out->sigma_hz = NAN;
    out->residual_sigma = NAN;
    out->model_mean = spec->mean;
    if (!(f_max_hz > 0) || f_max_hz > 0.5 * fs)
        f_max_hz = 0.5 * fs;
    double f;
    if (!coarse_peak(spec, n, fs, &f, &out->peak_snr))
        return SC_OK; /* nothing above the noise */
    out->detected = 1;
    /* Stage 1: single-tone ML (unweighted) around the coarse peak: +-1 bin holds the
     * true frequency even when a peak of few periods is pulled by its DC-side image. */
    double bin = fs / (double)n;
    harmonic_fit w;
    if (!fit_init(&w, x, n, fs, 1)) {
        fit_free(&w);
        return sc_error_set(err, SC_ERR_NOMEM, "out of memory for the frequency fit");
    }
    f = fit_minimise(&w, f, bin);
    size_t evals = w.evaluations;
    fit_free(&w);
    size_t order = 1;
    int significant[SC_SPECTRUM_MAX_HARMONICS + 1] = {0};
    if (!harmonics_significant(x, n, fs, spec, f_max_hz, f, &order, significant, &evals))
        return sc_error_set(err, SC_ERR_NOMEM, "out of memory for the frequency fit");
    /* Stage 3: the fit with the K significant harmonics. Harmonics beyond K (square
     * waves have many) leak into a rectangular-window fit and bias f; with K > 1 the fit
     * is weighted by a Tukey window whose leakage falls much faster, for a small loss of
     * variance. A single tone keeps the exact, unweighted ML fit. */
    double *sqrt_w = NULL;
    if (order > 1 && !(sqrt_w = tukey_sqrt_weights(n)))
        return sc_error_set(err, SC_ERR_NOMEM, "out of memory for the frequency fit");
    if (!fit_init(&w, x, n, fs, order)) {
        fit_free(&w);
        free(sqrt_w);
        return sc_error_set(err, SC_ERR_NOMEM, "out of memory for the frequency fit");
    }
    w.sqrt_w = sqrt_w;
    if (order > 1)
        f = fit_minimise(&w, f, 0.5 * bin);
    evals += w.evaluations;
    /* Coefficients and residual of the final (unweighted) model at f. */
    w.sqrt_w = NULL;
    free(sqrt_w);
    double rss = fit_rss(f, &w);
    evals++;
    if (w.failed || !isfinite(rss)) {
        fit_free(&w);
        return sc_error_set(err, SC_ERR_NUMERIC, "the harmonic fit of the fundamental did not converge");
    }
    fundamental_fill(&w, f, rss, n, fs, order, significant, out);
    fit_free(&w);
    out->evaluations = evals;
    return SC_OK;
}

sc_status sc_spectrum_fundamental(const double *x, size_t n, double fs, const sc_spectrum *spec,
                                  double f_max_hz, sc_fundamental *out, sc_error *err)
{
    /* GSL's default handler aborts the process: the library turns it off once. */
    sci_lib_init();
    return fundamental(x, n, fs, spec, f_max_hz, out, err);
}
