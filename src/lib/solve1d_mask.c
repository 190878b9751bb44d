/* Zero weight for the samples of the polar problem that lie on another source's light:
 * a least-squares fit to the clear samples alone, and the masked samples refilled with it. */
#include <gsl/gsl_sort.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "internal/solve1d_mask.h"

/* out (n) = IFFT(A .* X) for spectra A, X (nf); A NULL means 1. */
static void spectrum_product_to_time(polar_problem *p, const fftw_complex *A, const fftw_complex *X, double *out)
{
    for (size_t m = 0; m < p->nf; m++)
        p->spec[m] = (A ? A[m] : 1.0) * X[m] / (double)p->n;
    fftw_execute_dft_c2r(p->inv, p->spec, p->buf);
    memcpy(out, p->buf, p->n * sizeof *out);
}

static void time_to_spectrum(polar_problem *p, const double *x, fftw_complex *X)
{
    memcpy(p->buf, x, p->n * sizeof *x);
    fftw_execute_dft_r2c(p->fwd, p->buf, p->spec);
    memcpy(X, p->spec, p->nf * sizeof *X);
}

sc_status polar_mask_coverage(polar_problem *p, const double *G_all, const masked_row *mr, size_t nm,
                              double *cov, sc_error *err)
{
    size_t n = p->n, nf = p->nf;
    double *k2 = fftw_alloc_real(n), *u = fftw_alloc_real(n);
    fftw_complex *S = fftw_alloc_complex(nf), *U = fftw_alloc_complex(nf), *C = fftw_alloc_complex(nf);
    if (!k2 || !u || !S || !U || !C) {
        fftw_free(k2);
        fftw_free(u);
        fftw_free(S);
        fftw_free(U);
        fftw_free(C);
        return sc_error_set(err, SC_ERR_NOMEM, "out of memory");
    }
    /* A sample's information from one row is sum_j k[j - m]^2 over that row's samples j:
     * the part on masked samples is the correlation of k^2 with the mask's complement. */
    memset(C, 0, nf * sizeof *C);
    for (size_t r = 0; r < nm; r++) {
        spectrum_product_to_time(p, NULL, mr[r].K, k2);
        for (size_t j = 0; j < n; j++) {
            k2[j] *= k2[j];
            u[j] = mr[r].clear[j] ? 0.0 : 1.0;
        }
        time_to_spectrum(p, k2, S);
        time_to_spectrum(p, u, U);
        for (size_t m = 0; m < nf; m++)
            C[m] += conj(S[m]) * U[m];
    }
    spectrum_product_to_time(p, NULL, C, cov);
    double total = 0; /* sum over rows and lags of k^2 (Parseval, the r2c half twice) */
    for (size_t m = 0; m < nf; m++)
        total += ((m == 0 || (n % 2 == 0 && m == nf - 1)) ? 1.0 : 2.0) * G_all[m];
    total /= (double)n;
    for (size_t j = 0; j < n; j++)
        cov[j] = total > 0 ? fmin(1.0, fmax(0.0, 1.0 - cov[j] / total)) : 0.0;
    fftw_free(k2);
    fftw_free(u);
    fftw_free(S);
    fftw_free(U);
    fftw_free(C);
    return SC_OK;
}

typedef struct mask_work {
    polar_problem *p;
    const double *G_clean;
    const masked_row *mr;
    size_t nm;
    const unsigned char *in; /* n: the support */
    double ridge;
    fftw_complex *X, *T, *acc;
    double *kx;
} mask_work;

/* out = S N S x + ridge x on the support S, N the normal operator of the clear samples. */
static void masked_normal(mask_work *w, const double *x, double *out)
{
    polar_problem *p = w->p;
    size_t n = p->n, nf = p->nf;
    time_to_spectrum(p, x, w->X);
    for (size_t m = 0; m < nf; m++)
        w->acc[m] = w->G_clean[m] * w->X[m];
    for (size_t r = 0; r < w->nm; r++) {
        spectrum_product_to_time(p, w->mr[r].K, w->X, w->kx);
        for (size_t j = 0; j < n; j++)
            w->kx[j] = w->mr[r].clear[j] ? w->kx[j] : 0.0;
        time_to_spectrum(p, w->kx, w->T);
        for (size_t m = 0; m < nf; m++)
            w->acc[m] += conj(w->mr[r].K[m]) * w->T[m];
    }
    spectrum_product_to_time(p, NULL, w->acc, out);
    for (size_t j = 0; j < n; j++)
        out[j] = w->in[j] ? out[j] + w->ridge * x[j] : 0.0;
}

/* The preconditioner: the inverse of the unmasked operator scaled by the mean coverage
 * (a circulant), restricted to the support. */
static void precondition(mask_work *w, const double *G_pre, const double *y, double *out)
{
    polar_problem *p = w->p;
    time_to_spectrum(p, y, w->T);
    for (size_t m = 0; m < p->nf; m++)
        w->T[m] /= G_pre[m];
    spectrum_product_to_time(p, NULL, w->T, out);
    for (size_t j = 0; j < p->n; j++)
        out[j] = w->in[j] ? out[j] : 0.0;
}

static double dot(const double *a, const double *b, size_t n)
{
    double s = 0;
    for (size_t j = 0; j < n; j++)
        s += a[j] * b[j];
    return s;
}

#define MASK_CG_MAX_ITERATIONS 60
#define MASK_CG_TOLERANCE 1e-4

sc_status polar_mask_fit(polar_problem *p, const double *G_clean, const fftw_complex *b_clean,
                         const double *G_all, const masked_row *mr, size_t nm, long s0, size_t sn,
                         double *x, size_t *iterations, sc_error *err)
{
    size_t n = p->n, nf = p->nf;
    *iterations = 0;
    mask_work w = {p, G_clean, mr, nm, NULL, 0, NULL, NULL, NULL, NULL};
    unsigned char *in = calloc(n, 1);
    double *vec = fftw_alloc_real(6 * n), *G_pre = malloc(nf * sizeof *G_pre);
    w.X = fftw_alloc_complex(nf);
    w.T = fftw_alloc_complex(nf);
    w.acc = fftw_alloc_complex(nf);
    sc_status st = SC_OK;
    if (!in || !vec || !G_pre || !w.X || !w.T || !w.acc) {
        st = sc_error_set(err, SC_ERR_NOMEM, "out of memory");
        goto done;
    }
    double *r = vec, *z = vec + n, *d = vec + 2 * n, *q = vec + 3 * n, *b = vec + 4 * n;
    w.kx = vec + 5 * n;
    for (size_t j = 0; j < sn && j < n; j++)
        in[(size_t)(((s0 + (long)j) % (long)n + (long)n) % (long)n)] = 1;
    w.in = in;
    /* A ridge far under the signal's own scale: it only keeps samples no clear row sees
     * (left out by the caller) from running off. */
    double gmax = 0, gsum_all = 0, gsum_clear = 0;
    for (size_t m = 0; m < nf; m++)
        gmax = fmax(gmax, G_all[m]);
    w.ridge = 1e-6 * gmax;
    /* rhs: the clear rows' b plus the masked rows' clear samples correlated with K */
    for (size_t m = 0; m < nf; m++)
        w.acc[m] = b_clean[m];
    for (size_t k = 0; k < nm; k++) {
        for (size_t j = 0; j < n; j++)
            w.kx[j] = mr[k].clear[j] ? mr[k].d[j] : 0.0;
        time_to_spectrum(p, w.kx, w.T);
        for (size_t m = 0; m < nf; m++)
            w.acc[m] += conj(mr[k].K[m]) * w.T[m];
    }
    spectrum_product_to_time(p, NULL, w.acc, b);
    for (size_t j = 0; j < n; j++)
        b[j] = in[j] ? b[j] : 0.0;
    /* mean share of the information kept, for the preconditioner's scale */
    for (size_t m = 0; m < nf; m++) {
        gsum_all += G_all[m];
        gsum_clear += G_clean[m];
    }
    double kept = gsum_all > 0 ? gsum_clear / gsum_all : 0;
    for (size_t k = 0; k < nm; k++) {
        size_t c = 0;
        for (size_t j = 0; j < n; j++)
            c += mr[k].clear[j];
        double rowshare = 0;
        for (size_t m = 0; m < nf; m++)
            rowshare += creal(mr[k].K[m]) * creal(mr[k].K[m]) + cimag(mr[k].K[m]) * cimag(mr[k].K[m]);
        kept += gsum_all > 0 ? rowshare / gsum_all * (double)c / (double)n : 0;
    }
    for (size_t m = 0; m < nf; m++)
        G_pre[m] = fmax(kept, 0.05) * G_all[m] + w.ridge + 1e-3 * gmax;
    /* Preconditioned conjugate gradients from x = 0. */
    memset(x, 0, n * sizeof *x);
    memcpy(r, b, n * sizeof *r);
    double bn = sqrt(dot(b, b, n));
    if (!(bn > 0))
        goto done;
    precondition(&w, G_pre, r, z);
    memcpy(d, z, n * sizeof *d);
    double rz = dot(r, z, n);
    for (size_t it = 0; it < MASK_CG_MAX_ITERATIONS; it++) {
        masked_normal(&w, d, q);
        double dq = dot(d, q, n);
        if (!(dq > 0))
            break;
        double alpha = rz / dq;
        for (size_t j = 0; j < n; j++) {
            x[j] += alpha * d[j];
            r[j] -= alpha * q[j];
        }
        *iterations = it + 1;
        if (sqrt(dot(r, r, n)) < MASK_CG_TOLERANCE * bn)
            break;
        precondition(&w, G_pre, r, z);
        double rz_new = dot(r, z, n);
        double beta = rz_new / rz;
        rz = rz_new;
        for (size_t j = 0; j < n; j++)
            d[j] = z[j] + beta * d[j];
    }
done:
    free(in);
    fftw_free(vec);
    free(G_pre);
    fftw_free(w.X);
    fftw_free(w.T);
    fftw_free(w.acc);
    return st;
}

sc_status polar_mask_refill(polar_problem *p, const double *x, masked_row *mr, size_t nm, sc_error *err)
{
    size_t n = p->n;
    fftw_complex *X = fftw_alloc_complex(p->nf);
    double *kx = fftw_alloc_real(n);
    if (!X || !kx) {
        fftw_free(X);
        fftw_free(kx);
        return sc_error_set(err, SC_ERR_NOMEM, "out of memory");
    }
    time_to_spectrum(p, x, X);
    for (size_t k = 0; k < nm; k++) {
        spectrum_product_to_time(p, mr[k].K, X, kx);
        for (size_t j = 0; j < n; j++)
            kx[j] = mr[k].clear[j] ? mr[k].d[j] : kx[j];
        time_to_spectrum(p, kx, mr[k].D);
    }
    fftw_free(X);
    fftw_free(kx);
    return SC_OK;
}

/* A sample's fit is trusted to measure the light over it from this share of its
 * information on clear samples. */
#define MIN_RELIABLE_COVERAGE 0.1
/* The other light's level is judged on its local mean over +-this many masked samples. */
#define LOCAL_HALF 4
/* and on the quantile of those means (its brighter parts, not its average) */
#define LEVEL_QUANTILE 0.9

/* The brightest masked row's peak of the fitted signal x. */
static double masked_peak(polar_problem *p, const fftw_complex *X, const masked_row *mr, size_t nm, double *kx)
{
    double peak = 0;
    for (size_t k = 0; k < nm; k++) {
        spectrum_product_to_time(p, mr[k].K, X, kx);
        for (size_t j = 0; j < p->n; j++)
            peak = fmax(peak, kx[j]);
    }
    return peak;
}

/* Each masked, reliably covered sample's local misfit over `peak`, less what its noise
 * alone would reach, into val[] with its mask code in code[] and counted per code.
 * Returns the number of samples judged. */
static size_t judge_masked_samples(polar_problem *p, const fftw_complex *X, const double *cov,
                                   const masked_row *mr, size_t nm, double sigma, double peak, double *kx, double *e,
                                   double *val, unsigned char *code, size_t *count)
{
    size_t n = p->n, nv = 0;
    for (size_t k = 0; k < nm; k++) {
        spectrum_product_to_time(p, mr[k].K, X, kx);
        for (size_t j = 0; j < n; j++)
            e[j] = mr[k].d[j] - kx[j];
        for (size_t j = 0; j < n; j++) {
            unsigned c = mr[k].who[j];
            if (!c || cov[j] < MIN_RELIABLE_COVERAGE)
                continue;
            double s = 0;
            size_t cnt = 0;
            for (long d = -LOCAL_HALF; d <= LOCAL_HALF; d++) {
                size_t i = (size_t)((((long)j + d) % (long)n + (long)n) % (long)n);
                if (mr[k].who[i] == c && cov[i] >= MIN_RELIABLE_COVERAGE) {
                    s += e[i];
                    cnt++;
                }
            }
            /* the local mean, less what its noise alone would reach at that quantile */
            double v = fabs(s / (double)cnt) - 1.3 * sigma / sqrt((double)cnt);
            val[nv] = v / peak;
            code[nv] = (unsigned char)c;
            count[c]++;
            nv++;
        }
    }
    return nv;
}

/* Which lights to let in: those (not a DC spot, with 16 samples or more) whose samples'
 * LEVEL_QUANTILE stays under rel. `sorted` has room for nv values, `start` for
 * MASK_CODE_MANY + 2 offsets. Returns 0 when out of memory. */
static int lights_to_release(const double *val, const unsigned char *code, size_t nv, const size_t *count,
                             size_t *start, double *sorted, double rel, unsigned char *let_in)
{
    for (unsigned c = 1; c <= MASK_CODE_MANY; c++)
        start[c + 1] = start[c] + count[c];
    size_t *fill = calloc(MASK_CODE_MANY + 1, sizeof *fill);
    if (!fill)
        return 0;
    for (size_t i = 0; i < nv; i++)
        sorted[start[code[i]] + fill[code[i]]++] = val[i];
    for (unsigned c = 1; c <= MASK_CODE_MANY; c++) {
        if (count[c] < 16 || MASK_CODE_IS_DC(c))
            continue;
        gsl_sort(sorted + start[c], 1, count[c]);
        double qv = sorted[start[c] + (size_t)floor(LEVEL_QUANTILE * (double)(count[c] - 1))];
        let_in[c] = qv < rel;
    }
    free(fill);
    return 1;
}

sc_status polar_mask_release(polar_problem *p, const double *x, const double *cov, masked_row *mr, size_t nm,
                             double rel, double sigma, size_t *released, sc_error *err)
{
    size_t n = p->n;
    *released = 0;
    size_t total = 0;
    for (size_t k = 0; k < nm; k++)
        for (size_t j = 0; j < n; j++)
            total += mr[k].who[j] != 0;
    fftw_complex *X = fftw_alloc_complex(p->nf);
    double *kx = fftw_alloc_real(n), *e = malloc(n * sizeof *e);
    /* per sample judged: its code and its local misfit over the row's peak, less noise */
    double *val = malloc((total ? total : 1) * sizeof *val);
    unsigned char *code = malloc(total ? total : 1);
    size_t *count = calloc(MASK_CODE_MANY + 1, sizeof *count), *start = calloc(MASK_CODE_MANY + 2, sizeof *start);
    double *sorted = malloc((total ? total : 1) * sizeof *sorted);
    sc_status st = SC_OK;
    if (!X || !kx || !e || !val || !code || !count || !start || !sorted) {
        st = sc_error_set(err, SC_ERR_NOMEM, "out of memory");
        goto done;
    }
    time_to_spectrum(p, x, X);
    /* The scale a light is judged against: the brightest masked row's peak, not each
     * row's own. In the least-squares fit light a on a row of peak k moves the signal by
     * about a k / sum(k^2) <= a / k_max of its level, so a / k_max bounds the bias it can
     * bring in. A row's own peak made the dim rows at a lobe band's edges (peaks a few
     * thousandths of the brightest, where their weight is as small) judge any faint light
     * as large: in scene (a) the red and white lamps' (2, 0) orders stayed masked on the
     * green lamp's rows (90th percentiles 4.6 % and 4.8 % of the row peaks, 1.8 % and
     * 1.1 % of the brightest), as did red's (1, 1) and blue's (2, 0) (60 % and 646 %;
     * 1.1 % and 2.3 %), and 74 % of its sweep was lost (the CLI read 2978.9 Hz for
     * 3 kHz; now the whole sweep, 2999.3 Hz). */
    double peak = masked_peak(p, X, mr, nm, kx);
    if (!(peak > 0))
        goto done;
    size_t nv = judge_masked_samples(p, X, cov, mr, nm, sigma, peak, kx, e, val, code, count);
    unsigned char let_in[MASK_CODE_MANY + 1] = {0};
    if (!lights_to_release(val, code, nv, count, start, sorted, rel, let_in))
        goto done;
    for (size_t k = 0; k < nm; k++)
        for (size_t j = 0; j < n; j++)
            if (mr[k].who[j] && let_in[mr[k].who[j]]) {
                mr[k].who[j] = 0;
                mr[k].clear[j] = 1;
                (*released)++;
            }
done:
    fftw_free(X);
    fftw_free(kx);
    free(e);
    free(val);
    free(code);
    free(count);
    free(start);
    free(sorted);
    return st;
}
