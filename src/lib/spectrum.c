/* The spectrum context (FFTW plan cache), the Hann amplitude spectrum with its noise
 * floor, and FFT low-pass filtering. */
/* M_PI and M_LN2 are X/Open. */
#define _XOPEN_SOURCE 700
#include <spincam/spectrum.h>

#include <fftw3.h>
#include <gsl/gsl_sort.h>
#include <gsl/gsl_statistics_double.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "internal/lib_init.h"

#define PLAN_CACHE 8

/* One transform size: aligned buffers and the plans that use them. */
typedef struct plan_entry {
    size_t n;
    double *real;          /* n */
    fftw_complex *cplx;    /* n/2 + 1 */
    fftw_plan r2c, c2r;
} plan_entry;

struct sc_spectrum_context {
    plan_entry entry[PLAN_CACHE];
    size_t next_evict;
};

sc_status sc_spectrum_context_new(sc_spectrum_context **ctx, sc_error *err)
{
    sci_lib_init();
    *ctx = calloc(1, sizeof **ctx);
    if (!*ctx)
        return sc_error_set(err, SC_ERR_NOMEM, "out of memory for the spectrum context");
    return SC_OK;
}

static void entry_clear(plan_entry *e)
{
    sci_fftw_lock();
    if (e->r2c)
        fftw_destroy_plan(e->r2c);
    if (e->c2r)
        fftw_destroy_plan(e->c2r);
    sci_fftw_unlock();
    fftw_free(e->real);
    fftw_free(e->cplx);
    memset(e, 0, sizeof *e);
}

void sc_spectrum_context_free(sc_spectrum_context *ctx)
{
    if (!ctx)
        return;
    for (size_t i = 0; i < PLAN_CACHE; i++)
        entry_clear(&ctx->entry[i]);
    free(ctx);
}

/* The cached plans for size n, planned on first use. FFTW_ESTIMATE: one-shot CLI runs
 * of a few thousand points would spend longer measuring than transforming. */
static plan_entry *plans_for(sc_spectrum_context *ctx, size_t n, sc_error *err)
{
    for (size_t i = 0; i < PLAN_CACHE; i++)
        if (ctx->entry[i].n == n)
            return &ctx->entry[i];
    plan_entry *e = &ctx->entry[ctx->next_evict];
    ctx->next_evict = (ctx->next_evict + 1) % PLAN_CACHE;
    entry_clear(e);
    e->real = fftw_alloc_real(n);
    e->cplx = fftw_alloc_complex(n / 2 + 1);
    if (!e->real || !e->cplx) {
        entry_clear(e);
        sc_error_set(err, SC_ERR_NOMEM, "out of memory for a %zu-point FFT", n);
        return NULL;
    }
    sci_fftw_lock();
    e->r2c = fftw_plan_dft_r2c_1d((int)n, e->real, e->cplx, FFTW_ESTIMATE);
    e->c2r = fftw_plan_dft_c2r_1d((int)n, e->cplx, e->real, FFTW_ESTIMATE);
    sci_fftw_unlock();
    if (!e->r2c || !e->c2r) {
        entry_clear(e);
        sc_error_set(err, SC_ERR_NUMERIC, "FFTW could not plan a %zu-point transform", n);
        return NULL;
    }
    e->n = n;
    return e;
}

static double hann(size_t i, size_t n)
{
    /* Periodic-free symmetric form over the samples; n == 1 degenerates to 1. */
    return n > 1 ? 0.5 - 0.5 * cos(2.0 * M_PI * (double)i / (double)(n - 1)) : 1.0;
}

static double signal_mean(const double *x, size_t n)
{
    return gsl_stats_mean(x, 1, n);
}

double sc_spectrum_amplitude_at(const double *x, size_t n, double mean, double fs, double f_hz)
{
    double re = 0, im = 0, wsum = 0;
    double step = 2.0 * M_PI * f_hz / fs;
    for (size_t i = 0; i < n; i++) {
        double w = hann(i, n);
        double v = (x[i] - mean) * w;
        re += v * cos(step * (double)i);
        im -= v * sin(step * (double)i);
        wsum += w;
    }
    return wsum > 0 ? 2.0 * hypot(re, im) / wsum : 0.0;
}

/* Robust noise floor: per block of bins, the median of |A|^2 over ln 2 (the median of an
 * Exp(1) variable is ln 2 of its mean), linearly interpolated between block centres.
 * Blocks are wide enough that a few spectral lines do not move their median. */
static void local_floor(const double *amp, size_t bins, double *floor_out)
{
    size_t blocks = bins >= 256 ? 16 : bins >= 64 ? 4 : 1;
    size_t width = bins / blocks;
    double centre[16], level[16];
    double *tmp = malloc(width * sizeof *tmp);
    for (size_t b = 0; b < blocks; b++) {
        size_t lo = b * width;
        size_t w = width;
        if (tmp) {
            for (size_t i = 0; i < w; i++)
                tmp[i] = amp[lo + i] * amp[lo + i];
            gsl_sort(tmp, 1, w);
            level[b] = gsl_stats_median_from_sorted_data(tmp, 1, w) / M_LN2;
        } else {
            level[b] = 0;
        }
        centre[b] = (double)lo + 0.5 * (double)w;
    }
    free(tmp);
    for (size_t k = 0; k < bins; k++) {
        double v;
        if (blocks == 1 || (double)k <= centre[0]) {
            v = level[0];
        } else if ((double)k >= centre[blocks - 1]) {
            v = level[blocks - 1];
        } else {
            size_t b = (size_t)(((double)k - centre[0]) / (double)width);
            if (b >= blocks - 1)
                b = blocks - 2;
            double u = ((double)k - centre[b]) / (centre[b + 1] - centre[b]);
            v = level[b] + u * (level[b + 1] - level[b]);
        }
        floor_out[k] = v;
    }
}

sc_status sc_spectrum_compute(sc_spectrum_context *ctx, const double *x, size_t n, double fs,
                              double noise_sigma, double pfa, sc_spectrum *out, sc_error *err)
{
    memset(out, 0, sizeof *out);
    if (n < 8)
        return sc_error_set(err, SC_ERR_NODATA, "a spectrum needs at least 8 samples (got %zu)", n);
    if (!(fs > 0) || !isfinite(fs))
        return sc_error_set(err, SC_ERR_INVALID, "sample rate must be positive and finite");
    if (!(pfa > 0 && pfa < 1))
        pfa = 1e-3;
    size_t np = SC_SPECTRUM_PAD * n;
    plan_entry *e = plans_for(ctx, np, err);
    if (!e)
        return err ? err->status : SC_ERR_NOMEM;
    double mean = signal_mean(x, n);
    double wsum = 0, w2sum = 0;
    for (size_t i = 0; i < n; i++) {
        double w = hann(i, n);
        e->real[i] = (x[i] - mean) * w;
        wsum += w;
        w2sum += w * w;
    }
    for (size_t i = n; i < np; i++)
        e->real[i] = 0;
    fftw_execute(e->r2c);

    out->bins = np / 2 + 1;
    out->bin_hz = fs / (double)np;
    out->sample_rate_hz = fs;
    out->n = n;
    out->mean = mean;
    out->amplitude = malloc(out->bins * sizeof *out->amplitude);
    out->noise_power = malloc(out->bins * sizeof *out->noise_power);
    if (!out->amplitude || !out->noise_power) {
        sc_spectrum_free(out);
        return sc_error_set(err, SC_ERR_NOMEM, "out of memory for a spectrum of %zu bins", np);
    }
    for (size_t k = 0; k < out->bins; k++)
        out->amplitude[k] = 2.0 * hypot(e->cplx[k][0], e->cplx[k][1]) / wsum;
    /* White noise of std s gives E|X_k|^2 = s^2 sum w^2, i.e. amplitude power
     * 4 s^2 sum w^2 / (sum w)^2 per bin. */
    double white_power = noise_sigma > 0 ? 4.0 * noise_sigma * noise_sigma * w2sum / (wsum * wsum) : 0;
    out->noise_sigma = noise_sigma > 0 ? noise_sigma : 0;
    out->white_noise_amplitude = sqrt(white_power);
    local_floor(out->amplitude, out->bins, out->noise_power);
    for (size_t k = 0; k < out->bins; k++)
        if (out->noise_power[k] < white_power)
            out->noise_power[k] = white_power;
    /* n/2 independent (unpadded) bins searched. */
    out->detect_threshold = log((0.5 * (double)n) / pfa);
    return SC_OK;
}

void sc_spectrum_free(sc_spectrum *s)
{
    if (!s)
        return;
    free(s->amplitude);
    free(s->noise_power);
    s->amplitude = s->noise_power = NULL;
    s->bins = 0;
}

sc_status sc_spectrum_lowpass(sc_spectrum_context *ctx, const double *x, size_t n, double fs,
                              double cutoff_hz, double *out, sc_error *err)
{
    if (n < 2)
        return sc_error_set(err, SC_ERR_NODATA, "low-pass needs at least 2 samples");
    plan_entry *e = plans_for(ctx, n, err);
    if (!e)
        return err ? err->status : SC_ERR_NOMEM;
    memcpy(e->real, x, n * sizeof *x);
    fftw_execute(e->r2c);
    size_t bins = n / 2 + 1;
    for (size_t k = 0; k < bins; k++) {
        if ((double)k * fs / (double)n > cutoff_hz)
            e->cplx[k][0] = e->cplx[k][1] = 0;
    }
    fftw_execute(e->c2r); /* unnormalised: scale by 1/n */
    for (size_t i = 0; i < n; i++)
        out[i] = e->real[i] / (double)n;
    return SC_OK;
}
