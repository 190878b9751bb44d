/* Building the polar problem of one source: resampling the frame and the calibrated
 * kernel about their DC spots, estimating the rotation window from the lit arc, and
 * accumulating the diagonal normal equations over the usable (lobe, radius) rows. */
#include <gsl/gsl_sort.h>
#include <gsl/gsl_statistics_double.h>
#include <spincam/consistency.h>

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "internal/calib_internal.h"
#include "internal/polar.h"
#include "internal/solve1d_setup.h"
#include "internal/solve1d_mask.h"
#include "internal/other_light.h"
#include "internal/solve1d_kernels.h"
#include "internal/solve1d_start.h"
#include "internal/alloc_large.h"
#include "internal/lib_init.h"

void polar_apply_normal(polar_problem *p, const double *x, double *out)
{
    memcpy(p->buf, x, p->n * sizeof *x);
    fftw_execute_dft_r2c(p->fwd, p->buf, p->spec);
    if (p->G_over_n)
        for (size_t m = 0; m < p->nf; m++)
            p->spec[m] *= p->G_over_n[m];
    else
        for (size_t m = 0; m < p->nf; m++)
            p->spec[m] *= p->G[m] / (double)p->n;
    fftw_execute_dft_c2r(p->inv, p->spec, out);
}

void polar_filter_b(polar_problem *p, const double *H, double *out)
{
    for (size_t m = 0; m < p->nf; m++)
        p->spec[m] = p->b[m] * (H ? H[m] : 1.0) / (double)p->n;
    fftw_execute_dft_c2r(p->inv, p->spec, out);
}

void polar_problem_free(polar_problem *p)
{
    sci_fftw_lock();
    if (p->fwd)
        fftw_destroy_plan(p->fwd);
    if (p->inv)
        fftw_destroy_plan(p->inv);
    sci_fftw_unlock();
    fftw_free(p->buf);
    fftw_free(p->spec);
    fftw_free(p->b);
    free(p->G);
    free(p->G_over_n);
    free(p->G_frame);
    free(p->h);
    fftw_free(p->lobe_D);
    fftw_free(p->lobe_K);
    memset(p, 0, sizeof *p);
}

static size_t wrap_index(long i, size_t n)
{
    long m = i % (long)n;
    return (size_t)(m < 0 ? m + (long)n : m);
}

/* The window of nwin samples whose circular sum of profile F is largest. */
static size_t best_window(const double *F, size_t n, size_t nwin)
{
    double s = 0;
    for (size_t j = 0; j < nwin; j++)
        s += F[j % n];
    double best = s;
    size_t arg = 0;
    for (size_t j = 1; j < n; j++) {
        s += F[(j + nwin - 1) % n] - F[j - 1];
        if (s > best) {
            best = s;
            arg = j;
        }
    }
    return arg;
}

/* Longest run of set flags in v[lo, hi) (indices mod n): start and length. */
static void longest_run(const unsigned char *v, long lo, long hi, size_t n, long *start, long *len)
{
    long best = 0, bs = lo, cur = 0, cs = lo;
    for (long j = lo; j < hi; j++) {
        if (v[wrap_index(j, n)]) {
            if (cur == 0)
                cs = j;
            if (++cur > best) {
                best = cur;
                bs = cs;
            }
        } else {
            cur = 0;
        }
    }
    *start = bs;
    *len = best;
}

#define MIN_KERNEL_ROW_SNR 10.0

/* Each kernel row's lobe peak (within +-half samples of the lobe at n/2) over the
 * calibration's noise in kernel units: the brightest row's peak is the lobe's brightest
 * pixel, lobe_snr times that noise. */
static void kernel_row_snr(const double *K, size_t nr, size_t n, size_t half, double lobe_snr, double model_noise,
                           double *snr)
{
    double top = 0;
    for (size_t i = 0; i < nr; i++) {
        double peak = 0;
        for (size_t j = n / 2 > half ? n / 2 - half : 0; j < n && j <= n / 2 + half; j++)
            peak = fmax(peak, K[i * n + j]);
        snr[i] = peak;
        top = fmax(top, peak);
    }
    double sigma = lobe_snr > 0 && top > 0 ? top / lobe_snr : 0;
    /* A modelled kernel (psf_smooth.c) no longer carries the calibration's per-pixel
     * noise: what is left in a row is the noise its model kept (kernel_model_noise, in
     * kernel units), so a row is judged against that. Judged against the pixels' noise,
     * every row of a calibration whose brightest lobe pixel stands under
     * MIN_KERNEL_ROW_SNR sigmas (lobe SNR 8.3: ~5 sigma of its own noise, issue 12 point
     * 6) was left out, and the recovery refused a source whose arc was wholly on the
     * sensor ("no lobe arc lies wholly on the sensor (at best 100 %)"). */
    if (model_noise > 0 && top > 0)
        sigma = model_noise;
    for (size_t i = 0; i < nr; i++)
        snr[i] = sigma > 0 ? snr[i] / sigma : HUGE_VAL;
}

static int has_others(const polar_setup_options *o, double fx, double fy)
{
    for (size_t b = 0; b < o->n_others; b++)
        if (!sci_is_self(o->cal, fx, fy, o->others[b].x, o->others[b].y))
            return 1;
    return 0;
}

typedef struct row_spectra {
    fftw_complex *K, *D; /* nf each */
    double ksum;
    size_t lobe, radius; /* which lobe q and radius index i the row is */
    double weight;       /* its weight in the normal equations */
    int masked;          /* some of its samples lie on another source's light */
} row_spectra;

/* A signal sample whose rows keep less than this share of its information on clear
 * samples is lost: its value would be the noise of the few clear ones, or nothing. */
#define MIN_CLEAR_COVERAGE 0.1
/* Less of the sweep than this left clear of the other sources' light is refused. */
#define MIN_CLEAR_SWEEP 0.25
/* Another source's light under this share of a row's own peak is let in (a bias of that
 * order at most, where masking would lose the samples). */
#define MAX_OTHER_LIGHT 0.03

/* The rows with masked samples: the fit to the clear samples fills them in, and the
 * window keeps the longest run of signal samples that clear samples see. */
static sc_status masked_rows_solve(polar_problem *p, const row_spectra *rows, masked_row *mrows, size_t nmasked,
                                   double sigma, polar_setup_info *info, sc_error *err)
{
    size_t nf = p->nf, n = p->n;
    double *x = malloc(n * sizeof *x);
    double *G_all = calloc(nf, sizeof *G_all), *G_clean = calloc(nf, sizeof *G_clean);
    double *cov = malloc(n * sizeof *cov);
    unsigned char *seen = malloc(n);
    fftw_complex *b_clean = fftw_alloc_complex(nf);
    sc_status st = SC_OK;
    if (!x || !G_all || !G_clean || !cov || !seen || !b_clean) {
        st = sc_error_set(err, SC_ERR_NOMEM, "out of memory");
        goto done;
    }
    memset(b_clean, 0, nf * sizeof *b_clean);
    for (size_t r = 0; r < p->rows; r++)
        for (size_t m = 0; m < nf; m++) {
            double a = creal(rows[r].K[m]), c = cimag(rows[r].K[m]);
            G_all[m] += a * a + c * c;
            if (!rows[r].masked) {
                G_clean[m] += a * a + c * c;
                b_clean[m] += conj(rows[r].K[m]) * rows[r].D[m];
            }
        }
    /* the support: the whole sweep window (and a sample either side for its fraction) */
    long s0 = (long)((n - info->window_n) / 2) - 1;
    /* Fit, then let in the lights too faint to matter, and again while that changes
     * something (each fit sees more, so judges more lights). */
    size_t released = 0, total_released = 0;
    for (int round = 0; round < 3 && (round == 0 || released); round++) {
        if ((st = polar_mask_fit(p, G_clean, b_clean, G_all, mrows, nmasked, s0, info->window_n + 2, x,
                                 &info->crossing_iterations, err)) ||
            (st = polar_mask_coverage(p, G_all, mrows, nmasked, cov, err)))
            goto done;
        if (round < 2 && (st = polar_mask_release(p, x, cov, mrows, nmasked, MAX_OTHER_LIGHT, sigma, &released, err)))
            goto done;
        total_released += released;
    }
    info->crossed_weighted_fraction = info->lobe_samples
                                          ? fmax(0.0, (double)info->crossed_samples - (double)total_released) /
                                                (double)info->lobe_samples
                                          : 0.0;
    if ((st = polar_mask_refill(p, x, mrows, nmasked, err)))
        goto done;
    size_t lost = 0;
    for (size_t j = 0; j < n; j++)
        seen[j] = cov[j] >= MIN_CLEAR_COVERAGE;
    for (size_t j = 0; j < p->nwin; j++)
        lost += !seen[p->win0 + j];
    info->crossing_unseen_fraction = (double)lost / (double)p->nwin;
    if (lost) {
        long st0, len;
        longest_run(seen, (long)p->win0, (long)(p->win0 + p->nwin), n, &st0, &len);
        info->crossing_kept_fraction = (double)len / (double)p->nwin;
        info->crossing_needed_fraction = MIN_CLEAR_SWEEP;
        if ((double)len < fmax(16.0, MIN_CLEAR_SWEEP * (double)p->nwin)) {
            info->crossing_refused = 1;
        } else {
            p->win0 = (size_t)st0;
            p->nwin = (size_t)len;
        }
    } else {
        info->crossing_kept_fraction = 1.0;
    }
done:
    free(x);
    free(G_all);
    free(G_clean);
    free(cov);
    free(seen);
    fftw_free(b_clean);
    return st;
}

/* The calibration noise's power in G per frequency, from the rows themselves: a lobe's
 * profile changes slowly with radius (its spectrum profile), the noise of one radius is
 * its own. The second difference across radii, K_i - (K_{i-1} + K_{i+1}) / 2, keeps the
 * noise (1.5 times its power, for independent rows) and cancels the lobe, and what the
 * image edge or a mask cuts off alike at neighbouring radii. The floor is its weighted
 * power's median over the lower half of the band (DC left out); rows without both
 * neighbours are left out. With the rows cut to the lobe's support (kernel_support_cut)
 * the noise left is that of ~35 samples, and in the upper half the second difference
 * over-states it: the Lanczos-read noise at high angular frequency alternates across
 * radii too, which the second difference amplifies past 1.5. On the paper rig
 * (test_levels_sim's calibration) it rose from 6.5e-10 in the lower half to 1.1e-9 near
 * fs/2, where G less G from the noise-free calibration of the same seed (each scaled to
 * its G(0)) says 6e-10 to 9e-10 from fs/4 to 0.85 fs/2, falling to 2e-10 at fs/2: the
 * lower half's median (6.8e-10) matches, the upper half's (9.3e-10) over-stated it. */
static double kernel_noise_floor(const row_spectra *rows, size_t nrows, size_t nf, double *acc, double *work)
{
    size_t used = 0;
    double wsum = 0, wused = 0;
    for (size_t m = 0; m < nf; m++)
        acc[m] = 0;
    for (size_t r = 0; r < nrows; r++) {
        wsum += rows[r].weight;
        if (r == 0 || r + 1 >= nrows || rows[r - 1].lobe != rows[r].lobe || rows[r + 1].lobe != rows[r].lobe ||
            rows[r - 1].radius + 1 != rows[r].radius || rows[r + 1].radius != rows[r].radius + 1)
            continue;
        for (size_t m = 0; m < nf; m++) {
            fftw_complex d = rows[r].K[m] - 0.5 * (rows[r - 1].K[m] + rows[r + 1].K[m]);
            acc[m] += rows[r].weight * (creal(d) * creal(d) + cimag(d) * cimag(d)) / 1.5;
        }
        used++;
        wused += rows[r].weight;
    }
    if (used < 4 || !(wused > 0))
        return 0;
    size_t c = 0;
    for (size_t m = 1; m < nf / 2; m++)
        work[c++] = acc[m] * wsum / wused; /* scaled to every row's weight */
    gsl_sort(work, 1, c);
    return gsl_stats_median_from_sorted_data(work, 1, c);
}

/* The radial band stops short of sqrt(2) r_min: beyond it a broadband source's (1, 1)
 * orders, 45 deg away, share the radii of its first orders. */
#define BAND_STOP_RATIO 1.38
/* The coarse pass for the rotation window reads every third radius: enough to see the arc. */
#define COARSE_RADIUS_STEP 3
/* Searches of the window with the other sources' light left out: the second moves the
 * light they cast only slightly. */
#define OTHER_LIGHT_PASSES 2
/* The window's sub-sample shift, at most half a sample (a plateau, as with a waveform
 * dark at the ends, gives no better). */
#define SUBSAMPLE_CLAMP 0.5
/* The arc's bright level: this quantile of the profile inside the window (a waveform's
 * mean would put the half-level crossings out in the blur tails of a low-duty wave). */
#define ARC_BRIGHT_QUANTILE 0.9
/* The arc's ends are where the profile crosses half its level. */
#define ARC_HALF_LEVEL 0.5
/* A dark run inside the window this long, relative to the gap between the sweep's ends,
 * makes the window's position ambiguous. */
#define AMBIGUOUS_DARK_RUN 0.8
/* An end is refined on the light just inside it, past the lobe blur (this many FWHM and
 * one sample), read on ARC_END_SAMPLES samples; only where that light is bright (this
 * share of the arc's level) and steady (its spread within this share of its mean). */
#define ARC_END_BLUR_FWHM 2.0
#define ARC_END_SAMPLES 4
#define ARC_END_MIN_BRIGHT 0.5
#define ARC_END_MAX_SPREAD 0.2
/* A lit arc longer than the sweep by more than 1.5 samples or half a lobe FWHM (the
 * blur), and under 3 % longer, is a motor a little faster than --rpm says. */
#define FAST_MOTOR_MIN_SAMPLES 1.5
#define FAST_MOTOR_MIN_FWHM 0.5
#define FAST_MOTOR_MAX_RATIO 1.03
/* The sensor edge blurs a lobe this many FWHM (and two samples) into the window. */
#define EDGE_MARGIN_FWHM 3.0
/* A window cut by the sensor edge must keep this much of the sweep to be read. */
#define MIN_CUT_WINDOW_SAMPLES 16.0
#define MIN_CUT_WINDOW_FRACTION 0.05
/* A kernel row's peak is looked for within this many FWHM (and three samples) of its lobe. */
#define KERNEL_PEAK_HALF_FWHM 4.0
/* The first pass's estimate b / G has a ridge of this share of G's peak. */
#define FIRST_PASS_RIDGE 1e-6
/* A row's residual variance is floored at this share of one frame sample's noise variance. */
#define MIN_ROW_VARIANCE 0.25
/* Periods round the circle (lobes of the double-axis grating). */
#define LOBES 4

/* The sampling of one source's problem, fixed by the calibration and the rotation. */
typedef struct polar_grid {
    double P;      /* the PSF's period, deg */
    double sweep;  /* the nominal sweep of the exposure, deg */
    double dphi;   /* the angular step, deg */
    double a0;     /* lobe 0's display angle at grating angle 0 */
    size_t n;      /* samples per period */
    size_t nwin;   /* samples of the sweep */
    size_t r0, nr; /* the radial band: radii r0 .. r0 + nr - 1 */
    size_t nfull;  /* samples round the circle */
    size_t nrc;    /* radii of the coarse pass */
    size_t qref;   /* the first measured lobe */
    double rpk;    /* the measured lobes' mean peak radius, px */
} polar_grid;

/* The frame read about the source, and the folded profile the window is found on. */
typedef struct window_work {
    double *F;             /* the coarse pass's polar samples, radius-major, nfull per radius */
    sci_kernel_cache *blocks; /* F and Fv are its working blocks (not freed here); NULL: own */
    double *band_row;      /* n: one row of the band (band_row_read) */
    unsigned char *Fv;     /* 1 on the sensor; 2 + code on another source's light */
    double *prof;          /* n: the folded profile */
    size_t *profc;         /* n: samples in each bin */
    size_t *profv;         /* n: those before the other sources' light was left out */
    unsigned char *allv;   /* nfull: on the sensor at every radius */
    sci_other_light *ol;
    size_t nol;
    int others;            /* the frame has other sources */
    double *band_cs;       /* 2 nfull: cos and sin of the band's sample angles */
    const sc_image *frame; /* the frame the band is read from, about (fx, fy) */
    double fx, fy, background;
} window_work;

/* The kernel rows and the spectra of the rows used. */
typedef struct rows_work {
    double *K;             /* nr x n: the kernel of one lobe (K_own's or the cache's) */
    double *Ksnr;          /* nr: each kernel row's peak over the calibration's noise */
    double *K_own, *Ksnr_own; /* without a cache */
    sci_kernel_lobe *lobe; /* the cache's entry K is, else NULL */
    sci_kernel_cache *cache;
    unsigned char *Kv;
    double *kb;            /* n: one kernel row, centred at index 0 */
    row_spectra *rows;
    masked_row *mrows;     /* with other sources: rows with samples on their light */
    double *mdata;
    unsigned char *mclear;
    size_t stride;         /* of one spectrum in spectra */
    fftw_complex *spectra; /* every row's kernel and data spectra */
    fftw_complex *hh, *X;  /* nf each: the impulse response's sum, the first estimate */
} rows_work;

static sc_status grid_choose(const sc_psf *psf, const sc_rotation *rot, const polar_setup_options *o,
                             polar_grid *g, sc_error *err)
{
    g->P = psf->period_deg;
    g->sweep = sc_rotation_sweep_deg(rot);
    double rpk = 0;
    int nmeas = 0, qref = -1;
    for (size_t q = 0; q < psf->lobe_count && q < LOBES; q++)
        if (psf->lobe_measured[q]) {
            rpk += psf->lobe_radius_px[q];
            nmeas++;
            if (qref < 0)
                qref = (int)q;
        }
    if (nmeas == 0)
        return sc_error_set(err, SC_ERR_NODATA, "the calibration has no measured lobe");
    rpk /= nmeas;
    g->rpk = rpk;
    /* Default angular step: one pixel of arc at the lobes' peak radius. */
    double dphi = o->samples ? g->sweep / (double)o->samples : (180.0 / M_PI) / rpk;
    size_t n = (size_t)lround(g->P / dphi);
    if (n < 8)
        n = 8;
    n += n & 1;
    dphi = g->P / (double)n;
    size_t nwin = (size_t)lround(fmin(g->sweep, g->P) / dphi);
    if (nwin < 2)
        nwin = 2;
    if (nwin > n)
        nwin = n;
    g->n = n;
    g->dphi = dphi;
    g->nwin = nwin;
    g->qref = (size_t)qref;
    g->r0 = (size_t)floor(psf->r_min_px);
    size_t r1 = (size_t)ceil(fmin(psf->r_max_px, BAND_STOP_RATIO * psf->r_min_px));
    g->nr = r1 - g->r0 + 1;
    g->nfull = LOBES * n;
    g->nrc = (g->nr + COARSE_RADIUS_STEP - 1) / COARSE_RADIUS_STEP;
    g->a0 = psf->lobe_angle_deg[qref] - (double)qref * g->P;
    return SC_OK;
}

/* The working arrays, all sized by the sample count and the radial band, are checked
 * against the memory limit before any is allocated. */
static sc_status memory_check(const polar_grid *g, const polar_setup_options *o, int others, sc_error *err)
{
    size_t n = g->n, nr = g->nr, nfull = g->nfull;
    size_t nbig = nr > g->nrc ? nr : g->nrc;
    double stride_est = (double)((n / 2 + 1 + 3) & ~(size_t)3);
    double need_bytes = (double)nbig * nfull * (sizeof(double) + 1) + (double)nr * n * (sizeof(double) + 1) +
                  8.0 * nr * stride_est * sizeof(fftw_complex) + 16.0 * n * sizeof(double) +
                  (others ? 4.0 * nr * n * (sizeof(double) + 2) : 0.0);
    if (o->max_bytes && need_bytes > (double)o->max_bytes)
        return sc_error_set(err, SC_ERR_LIMIT,
                            "%zu angular samples per period over a %zu px radial band need %.0f MiB, over "
                            "the memory limit of %.0f MiB (fewer --samples, or --max-memory raises it)",
                            n, nr, need_bytes / 1048576.0, (double)o->max_bytes / 1048576.0);
    return SC_OK;
}

static void window_work_free(window_work *w)
{
    if (!w->blocks) {
        free(w->F);
        free(w->Fv);
    }
    free(w->prof);
    free(w->profc);
    free(w->profv);
    free(w->allv);
    free(w->ol);
    free(w->band_cs);
    free(w->band_row);
    memset(w, 0, sizeof *w);
}

static sc_status window_work_alloc(window_work *w, const polar_grid *g, const polar_setup_options *o, double fx,
                                   double fy, int others, sc_error *err)
{
    size_t n = g->n, nfull = g->nfull, nbig = g->nr > g->nrc ? g->nr : g->nrc;
    memset(w, 0, sizeof *w);
    w->others = others;
    w->blocks = o->kernels;
    w->F = w->blocks ? sci_kernel_cache_work(w->blocks, SCI_WORK_COARSE, g->nrc * nfull, sizeof *w->F)
                     : sci_alloc_large(g->nrc * nfull, sizeof *w->F);
    w->Fv = w->blocks ? sci_kernel_cache_work(w->blocks, SCI_WORK_FLAGS, nbig * nfull, 1)
                      : sci_alloc_large(nbig * nfull, 1);
    w->prof = calloc(n, sizeof *w->prof);
    w->profc = calloc(n, sizeof *w->profc);
    w->profv = calloc(n, sizeof *w->profv);
    w->allv = malloc(nfull);
    w->ol = sci_other_lights(o->cal, o->others, o->n_others, fx, fy, &w->nol);
    w->band_cs = malloc(2 * nfull * sizeof *w->band_cs);
    w->band_row = malloc(n * sizeof *w->band_row);
    if (!w->F || !w->Fv || !w->prof || !w->profc || !w->profv || !w->allv || !w->ol || !w->band_cs ||
        !w->band_row) {
        window_work_free(w);
        return sc_error_set(err, SC_ERR_NOMEM, "out of memory");
    }
    return SC_OK;
}

/* The profile's bins as means of their counted samples. */
static void profile_normalise(double *prof, const size_t *profc, size_t n)
{
    for (size_t j = 0; j < n; j++)
        prof[j] = profc[j] ? prof[j] / (double)profc[j] : 0;
}

/* The coarse pass: every COARSE_RADIUS_STEP-th radius, folded onto one period, and the
 * lit window on it. x[m] is the light at grating angle m dphi relative to lobe 0 at 0. */
static size_t window_first(const sc_image *frame, double fx, double fy, const polar_grid *g,
                           const polar_setup_options *o, window_work *w)
{
    size_t n = g->n, nfull = g->nfull;
    sci_polar_resample(frame, fx, fy, (double)g->r0, (double)COARSE_RADIUS_STEP, g->nrc, g->a0, g->dphi, nfull,
                       w->F, w->Fv);
    /* sample j = q n + k of the circle folds onto k (no division per sample; the same
     * order of additions as a loop over j) */
    for (size_t i = 0; i < g->nrc; i++)
        for (size_t q = 0; q < LOBES; q++) {
            const double *F = w->F + i * nfull + q * n;
            const unsigned char *v = w->Fv + i * nfull + q * n;
            for (size_t k = 0; k < n; k++)
                if (v[k]) {
                    w->prof[k] += F[k] - o->background;
                    w->profc[k]++;
                }
        }
    profile_normalise(w->prof, w->profc, n);
    return best_window(w->prof, n, g->nwin);
}

/* One fold of the coarse samples leaving out those on the other sources' light swept
 * from lo. */
static void profile_without_others(double fx, double fy, const polar_grid *g, const polar_setup_options *o,
                                   double lo, window_work *w)
{
    size_t n = g->n, nfull = g->nfull;
    memset(w->prof, 0, n * sizeof *w->prof);
    memset(w->profc, 0, n * sizeof *w->profc);
    for (size_t j = 0; j < nfull; j++) {
        double ang = (g->a0 + (double)j * g->dphi) * M_PI / 180.0, ca = cos(ang), sa = sin(ang);
        for (size_t i = 0; i < g->nrc; i++) {
            if (!w->Fv[i * nfull + j])
                continue;
            double r = (double)g->r0 + (double)(i * COARSE_RADIUS_STEP);
            if (sci_on_other_light(w->ol, w->nol, fx + r * ca, fy - r * sa, lo, (double)g->nwin * g->dphi, g->P))
                continue;
            w->prof[j % n] += w->F[i * nfull + j] - o->background;
            w->profc[j % n]++;
        }
    }
    profile_normalise(w->prof, w->profc, n);
}

/* Other sources' light would pull the window towards their arcs: once a first window
 * says which grating angles were swept, drop the samples on their light and look again.
 * The frame's start angle, when its sources agreed on one, says where the others' orders
 * were swept better than this source's first window. */
static size_t window_without_others(double fx, double fy, const polar_grid *g, const sc_rotation *rot,
                                    const polar_setup_options *o, size_t win0, window_work *w)
{
    size_t n = g->n, nwin = g->nwin;
    int frame_start = o->frame_start_given && !o->start_angle_given;
    double frame_lo = rot->direction == SC_CCW ? o->frame_start_deg : o->frame_start_deg - (double)nwin * g->dphi;
    for (size_t j = 0; j < n; j++)
        w->profv[j] = w->profc[j];
    for (int again = 0; again < OTHER_LIGHT_PASSES && w->others; again++) {
        double lo = frame_start ? frame_lo : ((double)win0 - 0.5) * g->dphi;
        profile_without_others(fx, fy, g, o, lo, w);
        win0 = best_window(w->prof, n, nwin);
    }
    return win0;
}

/* The window's lower edge, deg: a parabola through the window energy at win0 - 1, win0,
 * win0 + 1 gives its sub-sample position. Profile sample j is the bin centred at j dphi,
 * so the window's edge sits half a sample before its first sample. */
static double window_edge(const double *prof, const polar_grid *g, size_t win0)
{
    double e[3];
    for (int d = -1; d <= 1; d++) {
        double sum = 0;
        for (size_t j = 0; j < g->nwin; j++)
            sum += prof[wrap_index((long)win0 + d + (long)j, g->n)];
        e[d + 1] = sum;
    }
    double curv = e[0] - 2 * e[1] + e[2], frac = 0;
    if (curv < 0)
        frac = fmax(-SUBSAMPLE_CLAMP, fmin(SUBSAMPLE_CLAMP, 0.5 * (e[0] - e[2]) / curv));
    return ((double)win0 + frac - 0.5) * g->dphi;
}

/* The start angle of a window of nwin samples from lo_deg, in (-P/2, P/2]. */
static double window_start_angle(double lo_deg, size_t nwin, double dphi, const sc_rotation *rot, double P)
{
    double a = rot->direction == SC_CCW ? lo_deg : lo_deg + (double)nwin * dphi;
    a = fmod(a + 180.0 * P, P);
    if (a > P / 2)
        a -= P;
    return a;
}

/* Lit contrast: the mean profile inside the window minus outside, a check that the arc
 * was found at all; *inside gets the sum inside. */
static double arc_contrast(const double *prof, size_t n, size_t nwin, size_t win0, double *inside)
{
    double in = 0, outside = 0;
    for (size_t j = 0; j < n; j++) {
        if (((j + n - win0) % n) < nwin)
            in += prof[j];
        else
            outside += prof[j];
    }
    *inside = in;
    return in / (double)nwin - (n > nwin ? outside / (double)(n - nwin) : 0);
}

/* The arc's bright level (ARC_BRIGHT_QUANTILE inside the window; the mean when no
 * memory). */
static double arc_bright_level(const double *prof, size_t n, size_t nwin, size_t win0, double inside)
{
    double *w = malloc(nwin * sizeof *w);
    double bright = inside / (double)nwin;
    if (w) {
        for (size_t j = 0; j < nwin; j++)
            w[j] = prof[wrap_index((long)win0 + (long)j, n)];
        gsl_sort(w, 1, nwin);
        bright = gsl_stats_quantile_from_sorted_data(w, 1, nwin, ARC_BRIGHT_QUANTILE);
        free(w);
    }
    return bright;
}

/* The edge height at one end: the mean of the ARC_END_SAMPLES samples from 'from' on
 * (step +1 or -1) when that light is bright and steady, else the arc's own level. */
static double arc_end_height(const double *prof, size_t n, long from, long step, double bright, double level)
{
    double h = 0, lo = INFINITY, hi = -INFINITY;
    for (long k = 0; k < ARC_END_SAMPLES; k++) {
        double a = prof[wrap_index(from + step * k, n)];
        h += a / (double)ARC_END_SAMPLES;
        lo = fmin(lo, a);
        hi = fmax(hi, a);
    }
    /* only where the light inside the end is steady and bright: a short on-phase there
     * would put the "edge" at the wrong place */
    if (!(h >= ARC_END_MIN_BRIGHT * bright && hi - lo <= ARC_END_MAX_SPREAD * h))
        h = 2.0 * level;
    return h;
}

/* The first crossing of half of h going from dark to light, over 'count' samples from
 * 'from' in direction step; x when there is none. */
static double arc_end_crossing(const double *prof, size_t n, long from, long step, long count, double h, double x)
{
    for (long s = 0, j = from; s < count; s++, j += step) {
        double a = prof[wrap_index(j, n)], b = prof[wrap_index(j + step, n)];
        if (a < ARC_HALF_LEVEL * h && b >= ARC_HALF_LEVEL * h)
            return (double)j + (double)step * ((ARC_HALF_LEVEL * h - a) / fmax(b - a, 1e-300));
    }
    return x;
}

/* Only ends read on samples clear of the other sources' light: where most of a bin's
 * samples are crossed, its level is the few left, or theirs. */
static int arc_ends_clear(const window_work *w, size_t n, double x_rise, double x_fall, long k0)
{
    int clear = 1;
    for (long d = -k0; d <= k0; d++) {
        size_t a = wrap_index((long)floor(x_rise) + d, n), b = wrap_index((long)floor(x_fall) + d, n);
        clear &= 2 * w->profc[a] >= w->profv[a] && 2 * w->profc[b] >= w->profv[b];
    }
    return clear;
}

/* The lit arc's own extent, between the half-level crossings that bound the longest dark
 * run of the folded profile (sub-sample by linear interpolation; the lobe blur is
 * symmetric, so half-level crossings sit on the arc's true ends): info's lit arc and
 * ambiguity; *lit_lo its lower end, deg. */
static void lit_arc_measure(const window_work *w, const polar_grid *g, size_t win0, double inside, double fwhm,
                            const polar_setup_options *o, polar_setup_info *info, double *lit_lo,
                            double *dark_level)
{
    size_t n = g->n, nwin = g->nwin;
    const double *prof = w->prof;
    unsigned char *dark = malloc(n);
    if (!dark)
        return;
    double bright = arc_bright_level(prof, n, nwin, win0, inside);
    double level = ARC_HALF_LEVEL * bright;
    *dark_level = level;
    for (size_t j = 0; j < n; j++)
        dark[j] = prof[j] < level;
    /* Dark runs inside the window as long as the gap between the sweep's ends make the
     * window's position ambiguous. */
    long ist, ilen;
    longest_run(dark, (long)win0 + 2, (long)(win0 + nwin) - 2, n, &ist, &ilen);
    info->start_ambiguous = !o->start_angle_given && (double)ilen >= AMBIGUOUS_DARK_RUN * (double)(n - nwin);
    long st, len;
    longest_run(dark, 0, (long)(2 * n), n, &st, &len);
    free(dark);
    /* the dark run must hold the gap between the sweep's ends, not an off phase of the
     * light inside the arc */
    long gap_mid = (long)win0 + (long)nwin + (long)(n - nwin) / 2;
    int holds_gap = len > 0 && ((gap_mid - st) % (long)n + (long)n) % (long)n < len;
    if (!holds_gap || len >= (long)n)
        return;
    double pf = prof[wrap_index(st - 1, n)], pd = prof[wrap_index(st, n)];
    double x_fall = (double)(st - 1) + (pf - level) / fmax(pf - pd, 1e-300);
    long last = st + len - 1; /* last dark sample */
    double qd = prof[wrap_index(last, n)], ql = prof[wrap_index(last + 1, n)];
    double x_rise = (double)last + (level - qd) / fmax(ql - qd, 1e-300);
    /* Refine each end at half of its own edge height (the light just inside the end,
     * beyond the blur): a sine's ends sit anywhere on its swing. */
    long k0 = (long)ceil(ARC_END_BLUR_FWHM * fwhm / g->dphi) + 1;
    double hr = arc_end_height(prof, n, (long)floor(x_rise) + k0, 1, bright, level);
    double hf = arc_end_height(prof, n, (long)ceil(x_fall) - k0, -1, bright, level);
    x_rise = arc_end_crossing(prof, n, (long)floor(x_rise) - k0, 1, 2 * k0, hr, x_rise);
    x_fall = arc_end_crossing(prof, n, (long)ceil(x_fall) + k0, -1, 2 * k0, hf, x_fall);
    double arc = x_fall - x_rise;
    arc = fmod(fmod(arc, (double)n) + (double)n, (double)n);
    int ends_clear = arc_ends_clear(w, n, x_rise, x_fall, k0);
    info->lit_arc_deg = ends_clear ? arc * g->dphi : 0.0;
    info->lit_arc_crossed = !ends_clear;
    *lit_lo = x_rise * g->dphi;
}

/* A motor a little faster than --rpm says (slow drift) lights an arc longer than the
 * nominal sweep, and that arc is then the measured sweep: use it for the window and the
 * time axis. A shorter lit arc proves nothing (the light may be off at an end). */
static void fast_motor_apply(polar_grid *g, const sc_rotation *rot, const polar_setup_options *o, double fwhm,
                             double lit_lo, double *lo_deg, polar_setup_info *info)
{
    info->speed_scale = 1.0;
    double lit = info->lit_arc_deg, sweep = g->sweep, dphi = g->dphi;
    if (o->start_angle_given || !(lit > sweep + fmax(FAST_MOTOR_MIN_SAMPLES * dphi, FAST_MOTOR_MIN_FWHM * fwhm)) ||
        !(lit < FAST_MOTOR_MAX_RATIO * sweep) || !(lit < g->P - 2 * dphi))
        return;
    info->speed_scale = lit / sweep;
    g->nwin = (size_t)lround(lit / dphi);
    *lo_deg = lit_lo;
    info->start_angle_deg = window_start_angle(*lo_deg, g->nwin, dphi, rot, g->P);
}

/* A dark run this much shorter than the gap (samples, or lobe FWHM) may still hold it: the
 * half-level crossings move by noise and by the blur of a short on-phase. */
#define CUT_SLACK_SAMPLES 2.0
#define CUT_SLACK_FWHM 0.5
/* The comb fit's harmonics reach this over the lobe FWHM (cycles per sample): a Gaussian
 * blur leaves a tenth of a component there, beyond it the profile holds mostly noise. */
#define COMB_BLUR_LIMIT 0.8
/* ... and stop short of the Nyquist frequency, where a sine column vanishes on the samples
 * and the comb's Gram matrix would be singular. */
#define COMB_MAX_FREQ 0.45

/* An ambiguous start: every dark run that can hold the gap is tried as the cut where the
 * record's time wraps; the one whose record one periodic signal fits best is used (the gap
 * in its middle). Found when it clearly beats the runner-up, else the cuts close to it
 * are listed for the analysis to compare. */
static void start_cut_choose(const window_work *w, const polar_grid *g, const sc_rotation *rot, double fwhm,
                             double level, double *lo_deg, polar_setup_info *info)
{
    sci_start_cut cuts[SCI_START_CUTS_MAX];
    double fw = fwhm / g->dphi;
    size_t trim = (size_t)ceil(fw) + 1;
    double slack = fmax(CUT_SLACK_SAMPLES, CUT_SLACK_FWHM * fw);
    double f_lim = fmin(COMB_MAX_FREQ, COMB_BLUR_LIMIT / fmax(fw, 1.0));
    size_t k = sci_start_cuts(w->prof, w->profc, g->n, g->nwin, level, slack, trim, f_lim, cuts, SCI_START_CUTS_MAX);
    sc_start_cuts *s = &info->start_search;
    s->spread_fundamental_hz = s->spread_percent_flicker = s->spread_flicker_index = s->spread_svm = NAN;
    s->cuts = k;
    if (k == 0)
        return;
    /* A run with unseen bins (another source's light, the sensor edge) has no known
     * extent to centre the gap in: the lit-arc window stays where it is when it lies in
     * that run (its gap next to the seen light). */
    double lo_old = *lo_deg / g->dphi, n = (double)g->n;
    double in_run = fmod(fmod(lo_old - cuts[0].run_lo, n) + n, n);
    int keep = cuts[0].unseen && in_run <= cuts[0].run_hi - cuts[0].run_lo + slack;
    if (!keep)
        *lo_deg = cuts[0].lo * g->dphi;
    info->start_angle_deg = window_start_angle(*lo_deg, g->nwin, g->dphi, rot, g->P);
    /* kept off-centre, the gap may lie anywhere in the run's room */
    s->halfwidth_deg = (keep ? 2.0 : 1.0) * cuts[0].halfwidth * g->dphi;
    double r0 = cuts[0].residual, r1 = k > 1 ? cuts[1].residual : INFINITY;
    if (k == 1)
        s->margin = INFINITY; /* one dark run holds the gap: nothing to tell apart */
    else if (!isfinite(r0))
        s->margin = 1.0; /* no record could be fitted: no evidence either way */
    else
        s->margin = r0 > 0 ? r1 / r0 : (r1 > 0 ? INFINITY : 1.0);
    s->found = !(s->margin < SCI_START_CLEAR_RATIO);
    if (s->found) {
        info->start_ambiguous = 0;
        return;
    }
    for (size_t i = 1; i < k && s->alternatives < SC_START_ALTERNATIVES_MAX; i++)
        if (!isfinite(r0) || cuts[i].residual < SCI_START_CLEAR_RATIO * r0)
            s->alternative_deg[s->alternatives++] =
                window_start_angle(cuts[i].lo * g->dphi, g->nwin, g->dphi, rot, g->P);
}

/* The frame's start angle, where its sources agreed on one, replaces this source's own:
 * the window moves to the period this source's own window lies on (the rows are read
 * per lobe). */
static void frame_start_apply(const polar_grid *g, const sc_rotation *rot, const polar_setup_options *o,
                              double *lo_deg, polar_setup_info *info)
{
    info->own_start_angle_deg = info->start_angle_deg;
    if (!o->frame_start_given || o->start_angle_given || info->speed_scale != 1.0)
        return;
    double P = g->P, s0 = o->frame_start_deg;
    double lo_frame = rot->direction == SC_CCW ? s0 : s0 - (double)g->nwin * g->dphi;
    /* The frame's angle is known only modulo the period, but the window's edge labels the
     * lobes: lobe q's band starts at its calibrated direction plus lo, so lo is kept in the
     * period window_edge gives, [-dphi / 2, P - dphi / 2), as a source read on its own arc
     * would have it. Moving the own edge to the nearest equivalent of the frame's instead
     * put it a period out when the own edge was off: in multi-red-near-green the blue
     * lamp's own edge sat at 54.0 deg, the frame's at 6.3, lo became 96.3, every lobe's
     * light was read with the next lobe's kernel (radii 294 vs 286 px) and the other
     * lights' masks (flagged on the rows used) missed green's: FI 0.378 for 0.5. */
    double half = 0.5 * g->dphi;
    *lo_deg = lo_frame - P * floor((lo_frame + half) / P);
    /* the frame's sources had clear arcs: this source's own ambiguity no longer matters */
    info->start_ambiguous = 0;
    memset(&info->start_search, 0, sizeof info->start_search);
    info->start_angle_deg = fmod(fmod(s0, P) + P, P);
    if (info->start_angle_deg > P / 2)
        info->start_angle_deg -= P;
    info->frame_start_used = 1;
}

/* The rotation window: its lower edge *lo_deg and (in g) its length, and info's start
 * angle, contrast, lit arc and speed. */
static void window_estimate(const sc_image *frame, double fx, double fy, const sc_psf *psf, const sc_rotation *rot,
                            const polar_setup_options *o, polar_grid *g, window_work *w, double *lo_deg,
                            polar_setup_info *info)
{
    size_t win0 = window_first(frame, fx, fy, g, o, w);
    win0 = window_without_others(fx, fy, g, rot, o, win0, w);
    *lo_deg = window_edge(w->prof, g, win0);
    if (o->start_angle_given) {
        *lo_deg = rot->direction == SC_CCW ? rot->start_angle_deg
                                           : rot->start_angle_deg - (double)g->nwin * g->dphi;
        win0 = wrap_index(lround(*lo_deg / g->dphi), g->n);
    }
    info->start_angle_deg = window_start_angle(*lo_deg, g->nwin, g->dphi, rot, g->P);
    double inside;
    info->arc_contrast = arc_contrast(w->prof, g->n, g->nwin, win0, &inside);
    double lit_lo = 0, dark_level = 0;
    if (info->arc_contrast > 0)
        lit_arc_measure(w, g, win0, inside, psf->angular_fwhm_deg, o, info, &lit_lo, &dark_level);
    if (info->start_ambiguous)
        start_cut_choose(w, g, rot, psf->angular_fwhm_deg, dark_level, lo_deg, info);
    fast_motor_apply(g, rot, o, psf->angular_fwhm_deg, lit_lo, lo_deg, info);
    frame_start_apply(g, rot, o, lo_deg, info);
}

/* The band: the frame about the source at the bin centres, every radius; here which
 * samples lie on the sensor. Its values are read only on the rows used (band_row_read):
 * most of the circle is another lobe's or off the sensor, and faint kernel rows are left
 * out. */
static void band_read(const sc_image *frame, double fx, double fy, const polar_grid *g, const polar_setup_options *o,
                      double psi_ref_deg, window_work *w)
{
    sci_polar_angles(g->a0 + psi_ref_deg + 0.5 * g->dphi, g->dphi, g->nfull, w->band_cs);
    sci_polar_on_image(frame, fx, fy, (double)g->r0, 1.0, g->nr, w->band_cs, g->nfull, w->Fv);
    w->frame = frame;
    w->fx = fx;
    w->fy = fy;
    w->background = o->background;
}

/* Row (q, i) of the band into w->band_row, less the background (0 off the sensor): the
 * values sci_polar_resample_fine gives there. */
static const double *band_row_read(const window_work *w, const polar_grid *g, size_t q, size_t i)
{
    size_t n = g->n;
    const unsigned char *v = w->Fv + i * g->nfull + q * n;
    double *row = w->band_row;
    sci_polar_arc_fine(w->frame, w->fx, w->fy, (double)g->r0 + (double)i * 1.0, w->band_cs + 2 * q * n, n, row);
    for (size_t j = 0; j < n; j++)
        row[j] = v[j] ? row[j] - w->background : 0;
    return row;
}

/* Samples on another source's light: flagged 1 + its code (on the sensor, not this
 * source's light); the whole row, as the fit reads the dark gap between the sweep's
 * ends too. */
static void band_flag_others(double fx, double fy, const polar_grid *g, double psi_ref_deg, double lo_deg,
                             window_work *w, polar_setup_info *info)
{
    size_t n = g->n, nr = g->nr, nfull = g->nfull, on = 0, crossed = 0;
    for (size_t q = 0; q < LOBES; q++)
        for (size_t j = 0; j < n; j++) {
            double ang = (g->a0 + psi_ref_deg + ((double)(q * n + j) + 0.5) * g->dphi) * M_PI / 180.0;
            double ca = cos(ang), sa = sin(ang);
            for (size_t i = 0; i < nr; i++) {
                unsigned char *v = &w->Fv[i * nfull + q * n + j];
                if (!*v)
                    continue;
                double r = (double)(g->r0 + i);
                on++;
                int code = sci_on_other_light(w->ol, w->nol, fx + r * ca, fy - r * sa, lo_deg,
                                          (double)g->nwin * g->dphi, g->P);
                if (code) {
                    *v = (unsigned char)(1 + code);
                    crossed++;
                }
            }
        }
    info->crossed_fraction = on ? (double)crossed / (double)on : 0;
    info->lobe_samples = on;
    info->crossed_samples = crossed;
}

/* The longest part of the window on the sensor at every radius of one lobe, shrunk by
 * the blur margin where the sensor edge cuts it: [*sub0, *sub0 + *subn) when longer than
 * the best so far; 1 when the lobe holds the whole window and its margins. */
static int lobe_window_on_sensor(const unsigned char *allv, const polar_grid *g, size_t q, size_t win0,
                                 size_t margin, long *sub0, long *subn)
{
    long lo = (long)win0 - (long)margin, hi = (long)(win0 + g->nwin + margin);
    long st, len;
    longest_run(allv, (long)(q * g->n) + lo, (long)(q * g->n) + hi, g->nfull, &st, &len);
    if (len == hi - lo)
        return 1;
    long a = st - (long)(q * g->n), b = a + len;
    if (a > lo)
        a += (long)margin;
    if (b < hi)
        b -= (long)margin;
    if (a < (long)win0)
        a = (long)win0;
    if (b > (long)(win0 + g->nwin))
        b = (long)(win0 + g->nwin);
    if (b - a > *subn) {
        *subn = b - a;
        *sub0 = a;
    }
    return 0;
}

/* Which part of the window lies on the sensor (samples valid at every radius): p's
 * window cut to it; 0 when too little is left to read. */
static int window_on_sensor(polar_problem *p, const polar_grid *g, size_t margin, window_work *w,
                            polar_setup_info *info)
{
    size_t nr = g->nr, nfull = g->nfull;
    memset(w->allv, 1, nfull);
    for (size_t i = 0; i < nr; i++)
        for (size_t j = 0; j < nfull; j++)
            w->allv[j] &= w->Fv[i * nfull + j] != 0;
    long sub0 = (long)p->win0, subn = 0;
    for (size_t q = 0; q < LOBES; q++)
        if (lobe_window_on_sensor(w->allv, g, q, p->win0, margin, &sub0, &subn)) {
            info->best_lobe_valid_fraction = 1.0;
            return 1;
        }
    long need = (long)fmax(MIN_CUT_WINDOW_SAMPLES, MIN_CUT_WINDOW_FRACTION * (double)g->nwin);
    info->best_lobe_valid_fraction = (double)(subn > 0 ? subn : 0) / (double)g->nwin;
    if (subn < need)
        return 0;
    p->win0 = (size_t)sub0;
    p->nwin = (size_t)subn;
    info->usable_fraction = (double)subn / (double)g->nwin;
    return 1;
}

static void rows_work_free(rows_work *rw)
{
    if (!rw->cache)
        free(rw->spectra);
    free(rw->rows);
    free(rw->mrows);
    free(rw->mdata);
    free(rw->mclear);
    free(rw->K_own);
    free(rw->Ksnr_own);
    free(rw->Kv);
    fftw_free(rw->kb);
    fftw_free(rw->hh);
    fftw_free(rw->X);
    memset(rw, 0, sizeof *rw);
}

/* p's arrays and the rows' working arrays; 0 when any is missing (out of memory). With a
 * cache the kernel rows are its own. */
static int rows_work_alloc(polar_problem *p, const polar_grid *g, int others, sci_kernel_cache *cache,
                           rows_work *rw)
{
    size_t n = g->n, nr = g->nr;
    memset(rw, 0, sizeof *rw);
    p->G = calloc(p->nf, sizeof *p->G);
    p->G_frame = calloc(p->nf, sizeof *p->G_frame);
    p->h = calloc(n, sizeof *p->h);
    p->b = fftw_alloc_complex(p->nf);
    p->buf = fftw_alloc_real(n);
    p->spec = fftw_alloc_complex(p->nf);
    rw->cache = cache;
    rw->K = rw->K_own = cache ? NULL : sci_alloc_large(nr * n, sizeof *rw->K);
    rw->Ksnr = rw->Ksnr_own = cache ? NULL : malloc(nr * sizeof *rw->Ksnr);
    rw->Kv = sci_alloc_large(nr * n, 1);
    rw->kb = fftw_alloc_real(n);
    rw->rows = calloc(LOBES * nr, sizeof *rw->rows);
    rw->mrows = others ? calloc(LOBES * nr, sizeof *rw->mrows) : NULL;
    rw->mdata = rw->mrows ? sci_alloc_large(LOBES * nr * n, sizeof *rw->mdata) : NULL;
    rw->mclear = rw->mrows ? sci_alloc_large(2 * LOBES * nr * n, 1) : NULL;
    /* Every row's two spectra in one block (one allocation, huge pages when large); the
     * stride keeps each spectrum 64-byte aligned like the FFTW plan's own arrays. */
    rw->stride = (p->nf + 3) & ~(size_t)3;
    rw->spectra = cache ? sci_kernel_cache_work(cache, SCI_WORK_SPECTRA, 2 * LOBES * nr * rw->stride,
                                                sizeof *rw->spectra)
                        : sci_alloc_large(2 * LOBES * nr * rw->stride, sizeof *rw->spectra);
    rw->hh = fftw_alloc_complex(p->nf);
    rw->X = fftw_alloc_complex(p->nf);
    return p->G && p->G_frame && p->h && p->b && p->buf && p->spec && (cache || (rw->K && rw->Ksnr)) && rw->Kv && rw->kb &&
           rw->rows && rw->spectra && rw->hh && rw->X && (!others || (rw->mrows && rw->mdata && rw->mclear));
}

/* Half the width of a kernel row's lobe support, in the calibration's measured angular
 * FWHM: a lobe holds its light within +-2 FWHM (a Gaussian is at 1.5e-5 of its peak there);
 * the rest of the 90 deg period the row spans (~1850 samples against a ~2.5-sample FWHM on
 * the paper rig) is the calibration image's noise and background error (white40k_cw: -4.4
 * % of the lobe's sum, over-subtracted). Read with the row, that noise acts on
 * the light as a random convolution: its shifted copies of the sweep window's edges give
 * the recovered record a slowly wandering phase, i.e. a frequency error (17x the frame's
 * Cramer-Rao bound at 3000 e-, 3x at 300 e-; analysis/flicker-crb-frames.md). 6 FWHM
 * keeps the lobe's tails and whatever of its skirt the sensor's blur adds. */
#define KERNEL_SUPPORT_HALF_FWHM 6.0
/* ... and this many samples more (a lobe under a sample wide still keeps its neighbours). */
#define KERNEL_SUPPORT_PAD 2.0

/* Row i's support half-width, samples: the FWHM measured at the lobes' peak radius spans
 * the same pixels, so more degrees, at a smaller radius. */
static double kernel_support_half(const sc_psf *psf, const polar_grid *g, size_t i)
{
    double rpk = g->rpk, r = (double)g->r0 + (double)i;
    double fw = psf->angular_fwhm_deg / g->dphi;
    return KERNEL_SUPPORT_HALF_FWHM * fw * (r > 0 && rpk > r ? rpk / r : 1.0) + KERNEL_SUPPORT_PAD;
}

/* Every kernel row zeroed outside its lobe's support (the lobe at n / 2). A modelled
 * kernel (psf_smooth.c, faint calibrations) is left whole: its error is the model's, not
 * white noise along the arc, and its transfer (model_noise_floor, the limit's halved
 * tolerance) was measured on the whole rows; cut, the faint rig's full-depth sine at 0.9 x
 * the then higher limit read 0.91 of its depth (PF 94 %). */
static void kernel_support_cut(const sc_psf *psf, const polar_grid *g, double *K)
{
    if (psf->kernel_model_noise > 0)
        return;
    size_t n = g->n;
    for (size_t i = 0; i < g->nr; i++) {
        double half = kernel_support_half(psf, g, i);
        for (size_t j = 0; j < n; j++)
            if (fabs((double)j - (double)(n / 2)) > half)
                K[i * n + j] = 0;
    }
}

/* The kernel of lobe qk, k[d] at angle offset d dphi, d in (-n/2, n/2] (sampled from
 * kc - n/2 dphi), and each row's peak over the calibration's noise: from the cache when it
 * holds them (read into it when not); 0 when out of memory. */
static int kernel_lobe_read(const sc_psf *psf, const polar_grid *g, size_t qk, rows_work *rw)
{
    size_t n = g->n;
    double angle = psf->lobe_angle_deg[qk];
    rw->lobe = NULL;
    if (rw->cache) {
        sci_kernel_lobe *e = sci_kernel_cache_find(rw->cache, psf, qk, n, g->dphi, angle, g->r0, g->nr);
        int fresh = !e;
        if (fresh && !(e = sci_kernel_cache_add(rw->cache, psf, qk, n, g->dphi, angle, g->r0, g->nr)))
            return 0;
        rw->lobe = e;
        rw->K = e->K;
        rw->Ksnr = e->snr;
        if (!fresh)
            return 1;
    }
    sci_polar_resample_fine(&psf->kernel, psf->kernel_cx, psf->kernel_cy, (double)g->r0, 1.0, g->nr,
                            angle - (double)(n / 2) * g->dphi, g->dphi, n, rw->K, rw->Kv);
    kernel_row_snr(rw->K, g->nr, n, (size_t)ceil(KERNEL_PEAK_HALF_FWHM * psf->angular_fwhm_deg / g->dphi) + 3,
                   psf->lobe_snr, psf->kernel_model_noise, rw->Ksnr);
    kernel_support_cut(psf, g, rw->K);
    return 1;
}

/* Kernel row i centred at index 0, transformed, into *K (the cache's when it has one,
 * else into 'into'), and its sum: once per cached row. */
static double kernel_row_spectrum(polar_problem *p, const polar_grid *g, size_t i, rows_work *rw,
                                  fftw_complex *into, fftw_complex **K)
{
    size_t n = g->n;
    sci_kernel_lobe *e = rw->lobe;
    if (e) {
        *K = e->spectra + i * e->stride;
        if (e->have[i])
            return e->sum[i];
    } else {
        *K = into;
    }
    double ksum = 0;
    for (size_t j = 0; j < n; j++) {
        rw->kb[wrap_index((long)j - (long)(n / 2), n)] = rw->K[i * n + j];
        ksum += rw->K[i * n + j];
    }
    if (ksum > 0)
        fftw_execute_dft_r2c(p->fwd, rw->kb, *K);
    if (e) {
        e->sum[i] = ksum;
        e->have[i] = 1;
    }
    return ksum;
}

/* Row (q, i) of the frame is usable when the window and its margins lie on the sensor;
 * *crossed gets its samples on other sources' light. */
static int row_on_sensor(const unsigned char *Fvr, const polar_problem *p, const polar_grid *g, size_t q,
                         size_t margin, size_t *crossed)
{
    size_t bad = 0, c = 0, span = p->nwin + 2 * margin;
    /* the index wrapped once, then stepped (a division per sample was ~2 % of a batch) */
    size_t at = wrap_index((long)(q * g->n) + (long)p->win0 - (long)margin, g->nfull);
    for (size_t j = 0; j < span; j++) {
        bad += !Fvr[at];
        if (++at == g->nfull)
            at = 0;
    }
    for (size_t j = 0; j < g->n; j++)
        c += Fvr[q * g->n + j] >= 2;
    *crossed = c;
    return bad == 0;
}

/* Row (q, i) of the frame with kernel row i: its two spectra, and, when crossed by other
 * sources' light, its masked row. 0 when the kernel row holds no light. */
static int row_add(polar_problem *p, const polar_grid *g, const window_work *w, size_t q, size_t i, size_t crossed,
                   rows_work *rw, size_t *nmasked, polar_setup_info *info)
{
    size_t n = g->n, nfull = g->nfull;
    const unsigned char *Fvr = w->Fv + i * nfull;
    row_spectra *rs = &rw->rows[p->rows];
    double ksum = kernel_row_spectrum(p, g, i, rw, rw->spectra + 2 * p->rows * rw->stride, &rs->K);
    if (!(ksum > 0))
        return 0;
    const double *Fr = band_row_read(w, g, q, i);
    rs->D = rw->spectra + 2 * p->rows * rw->stride + rw->stride;
    rs->ksum = ksum;
    rs->masked = crossed > 0;
    rs->lobe = q;
    rs->radius = i;
    for (size_t j = 0; j < n; j++)
        p->buf[j] = Fvr[q * n + j] >= 2 ? 0 : Fr[j];
    if (crossed) {
        masked_row *mr = &rw->mrows[*nmasked];
        mr->d = rw->mdata + *nmasked * n;
        mr->clear = rw->mclear + 2 * *nmasked * n;
        mr->who = mr->clear + n;
        for (size_t j = 0; j < n; j++) {
            mr->d[j] = Fr[j];
            mr->who[j] = Fvr[q * n + j] >= 2 ? (unsigned char)(Fvr[q * n + j] - 1) : 0;
            mr->clear[j] = !mr->who[j];
        }
        (*nmasked)++;
        info->crossed_rows++;
    }
    fftw_execute_dft_r2c(p->fwd, p->buf, rs->D);
    p->rows++;
    return 1;
}

/* The usable (lobe, radius) rows with their spectra. Samples on another source's light
 * get zero weight (never mixed in): a row that has some is kept for its clear samples,
 * fitted jointly with the rest (solve1d_mask.c). */
static int rows_collect(polar_problem *p, const polar_grid *g, const sc_psf *psf, size_t margin,
                        const window_work *w, rows_work *rw, size_t *nmasked, polar_setup_info *info)
{
    int kernel_of = -1; /* which lobe's kernel K holds */
    *nmasked = 0;
    for (size_t q = 0; q < LOBES; q++) {
        /* The kernel of lobe q, or of the first measured lobe (the PSF's symmetry). */
        size_t qk = (q < psf->lobe_count && psf->lobe_measured[q]) ? q : g->qref;
        size_t used_here = 0;
        for (size_t i = 0; i < g->nr; i++) {
            size_t crossed;
            if (!row_on_sensor(w->Fv + i * g->nfull, p, g, q, margin, &crossed))
                continue;
            if (kernel_of != (int)qk) {
                if (!kernel_lobe_read(psf, g, qk, rw))
                    return 0;
                kernel_of = (int)qk;
            }
            /* A kernel row barely over the calibration's noise adds that noise's flat
             * spectrum to |K(m)|^2 and so damps every fast component: leave it out. */
            if (rw->Ksnr[i] < MIN_KERNEL_ROW_SNR) {
                info->faint_rows++;
                continue;
            }
            used_here += (size_t)row_add(p, g, w, q, i, crossed, rw, nmasked, info);
        }
        info->lobes_used += used_here > 0;
    }
    return 1;
}

/* Rows wholly clear of the other sources' light, where there are any, read the whole
 * sweep without any of it: the crossed rows are left out (their clear samples border
 * light the masks bound only roughly). Without such rows the crossed ones are read on
 * their clear samples. */
static sc_status crossed_rows_resolve(polar_problem *p, rows_work *rw, size_t nmasked, const polar_setup_options *o,
                                      polar_setup_info *info, sc_error *err)
{
    row_spectra *rows = rw->rows;
    if (p->rows > nmasked && nmasked > 0) {
        size_t kept = 0;
        for (size_t r = 0; r < p->rows; r++)
            if (!rows[r].masked)
                rows[kept++] = rows[r];
        p->rows = kept;
        info->crossed_rows_dropped = nmasked;
        info->crossed_weighted_fraction = info->crossed_fraction;
        info->crossing_kept_fraction = 1.0;
        return SC_OK;
    }
    if (p->rows == 0 || nmasked == 0)
        return SC_OK;
    for (size_t r = 0, k = 0; r < p->rows; r++)
        if (rows[r].masked) {
            rw->mrows[k].K = rows[r].K;
            rw->mrows[k].D = rows[r].D;
            k++;
        }
    return masked_rows_solve(p, rows, rw->mrows, nmasked, 1.0 / sqrt(o->row_weight), info, err);
}

/* The first estimate X = b / G (a ridge of FIRST_PASS_RIDGE of G's peak). */
static void first_estimate(const polar_problem *p, fftw_complex *X)
{
    double gmax = 0;
    for (size_t m = 0; m < p->nf; m++)
        gmax = fmax(gmax, p->G[m]);
    for (size_t m = 0; m < p->nf; m++)
        X[m] = p->b[m] / (p->G[m] + FIRST_PASS_RIDGE * gmax + 1e-300);
}

/* A row's weight: the frame's noise, or (reweighted) its own residual variance against
 * X (Parseval over its spectrum), floored at MIN_ROW_VARIANCE of the frame's. */
static double row_weight(const polar_problem *p, const row_spectra *rs, const fftw_complex *X, double frame_weight)
{
    if (!X)
        return frame_weight;
    double e2 = 0;
    for (size_t m = 0; m < p->nf; m++) {
        double mult = (m == 0 || m == p->nf - 1) ? 1.0 : 2.0;
        fftw_complex d = rs->D[m] - rs->K[m] * X[m];
        e2 += mult * (creal(d) * creal(d) + cimag(d) * cimag(d));
    }
    double var = e2 / ((double)p->n * (double)p->n);
    return 1.0 / fmax(var, MIN_ROW_VARIANCE / frame_weight);
}

/* G, b and the impulse response's sum over the rows with their weights; the weighted
 * square of the kernel sums is returned. */
static double normal_accumulate(polar_problem *p, rows_work *rw, const fftw_complex *X, double frame_weight)
{
    memset(p->G, 0, p->nf * sizeof *p->G);
    memset(p->b, 0, p->nf * sizeof *p->b);
    memset(rw->hh, 0, p->nf * sizeof *rw->hh);
    double wsum = 0;
    for (size_t r = 0; r < p->rows; r++) {
        row_spectra *rs = &rw->rows[r];
        double w = row_weight(p, rs, X, frame_weight);
        rs->weight = w;
        for (size_t m = 0; m < p->nf; m++) {
            double a = creal(rs->K[m]), c = cimag(rs->K[m]);
            p->G[m] += w * (a * a + c * c);
            p->b[m] += w * conj(rs->K[m]) * rs->D[m];
            rw->hh[m] += w * rs->ksum * rs->K[m];
        }
        wsum += w * rs->ksum * rs->ksum;
    }
    return wsum;
}

/* Weights: one pass with the frame's noise, then each row's own residual variance, which
 * holds the shot noise of its lit pixels.
 * The kernel is the calibration image's lobe with its noise: |K|^2 carries that noise's
 * power on top of the lobe's, while b = sum w K' D holds only the lobe's (the kernel's
 * noise is independent of the frame's). So b / G returns a component at m with
 * G_lobe(m) / G(m) of its amplitude: on the paper rig (calibration averaged over 16
 * exposures) a 300 kHz sine came back at 0.88, 1.05 with a noise-free calibration (issue
 * 12). The recovery keeps G (dividing by the difference would amplify the noise where the
 * lobe is below it); the floor is kept for the transfer the probes and the limit
 * measure. */
/* Each lobe's rows summed across radii with their weights, D and K apart: a component
 * every radius sees with the same phase (the lobe's angular profile hardly changes with
 * radius) adds up coherently in D - K X, noise and the calibration's kernel noise do not
 * (sc_signal_residual_peak). Rows with masked samples are left out (their D has holes). */
static void lobe_sums(polar_problem *p, const rows_work *rw)
{
    p->lobe_D = fftw_alloc_complex(LOBES * p->nf);
    p->lobe_K = fftw_alloc_complex(LOBES * p->nf);
    if (!p->lobe_D || !p->lobe_K)
        return; /* the residual is then not available; the recovery does not need it */
    memset(p->lobe_D, 0, LOBES * p->nf * sizeof *p->lobe_D);
    memset(p->lobe_K, 0, LOBES * p->nf * sizeof *p->lobe_K);
    size_t used[LOBES] = {0};
    for (size_t r = 0; r < p->rows; r++) {
        const row_spectra *rs = &rw->rows[r];
        if (rs->masked || rs->lobe >= LOBES)
            continue;
        fftw_complex *d = p->lobe_D + rs->lobe * p->nf, *k = p->lobe_K + rs->lobe * p->nf;
        for (size_t m = 0; m < p->nf; m++) {
            d[m] += rs->weight * rs->D[m];
            k[m] += rs->weight * rs->K[m];
        }
        used[rs->lobe]++;
    }
    /* pack the lobes that have rows */
    for (size_t q = 0; q < LOBES; q++)
        if (used[q]) {
            if (p->lobes != q) {
                memcpy(p->lobe_D + p->lobes * p->nf, p->lobe_D + q * p->nf, p->nf * sizeof *p->lobe_D);
                memcpy(p->lobe_K + p->lobes * p->nf, p->lobe_K + q * p->nf, p->nf * sizeof *p->lobe_K);
            }
            p->lobes++;
        }
}

static void normal_equations(polar_problem *p, rows_work *rw, const polar_setup_options *o)
{
    normal_accumulate(p, rw, NULL, o->row_weight);
    first_estimate(p, rw->X);
    memcpy(p->G_frame, p->G, p->nf * sizeof *p->G);
    double wsum = normal_accumulate(p, rw, rw->X, o->row_weight);
    /* G is final: the solvers apply A hundreds of times (the same quotients each time) */
    if ((p->G_over_n = malloc(p->nf * sizeof *p->G_over_n)))
        for (size_t m = 0; m < p->nf; m++)
            p->G_over_n[m] = p->G[m] / (double)p->n;
    lobe_sums(p, rw);
    double *acc = malloc(2 * p->nf * sizeof *acc);
    if (acc)
        p->kernel_noise_floor = kernel_noise_floor(rw->rows, p->rows, p->nf, acc, acc + p->nf);
    free(acc);
    if (wsum > 0) {
        for (size_t m = 0; m < p->nf; m++)
            p->spec[m] = rw->hh[m] / wsum / (double)p->n;
        fftw_execute_dft_c2r(p->inv, p->spec, p->h);
    }
}

/* A modelled kernel (psf_smooth.c) is smooth across radii, so the floor above does not see
 * the noise its model kept, which is common to all radii and white along the arc: per
 * frequency it adds n sigma^2 to each row's |K|^2 (sigma = psf->kernel_model_noise), the
 * rows' weights summed. Without it the limit rose to fs/2 while the recovery returned
 * 0.017 of a sine's depth near it (issue 12). */
static void model_noise_floor(polar_problem *p, const rows_work *rw, const sc_psf *psf)
{
    if (!(psf->kernel_model_noise > 0))
        return;
    double wsum = 0;
    for (size_t r = 0; r < p->rows; r++)
        wsum += rw->rows[r].weight;
    p->kernel_modelled = 1;
    double floor_model = (double)p->n * psf->kernel_model_noise * psf->kernel_model_noise * wsum;
    if (isfinite(floor_model))
        p->kernel_noise_floor = fmax(p->kernel_noise_floor, floor_model);
}

/* The rows and the normal equations of a problem whose window is set. */
static sc_status rows_build(polar_problem *p, const polar_grid *g, const sc_psf *psf, const polar_setup_options *o,
                            size_t margin, const window_work *w, polar_setup_info *info, sc_error *err)
{
    rows_work rw;
    sc_status result = SC_OK;
    if (!rows_work_alloc(p, g, w->others, o->kernels, &rw)) {
        result = sc_error_set(err, SC_ERR_NOMEM, "out of memory");
        goto done;
    }
    sci_fftw_lock();
    p->fwd = fftw_plan_dft_r2c_1d((int)g->n, p->buf, p->spec, FFTW_ESTIMATE);
    p->inv = fftw_plan_dft_c2r_1d((int)g->n, p->spec, p->buf, FFTW_ESTIMATE);
    sci_fftw_unlock();
    size_t nmasked;
    if (!rows_collect(p, g, psf, margin, w, &rw, &nmasked, info)) {
        result = sc_error_set(err, SC_ERR_NOMEM, "out of memory");
        goto done;
    }
    if ((result = crossed_rows_resolve(p, &rw, nmasked, o, info, err)))
        goto done;
    if (p->rows > 0) {
        normal_equations(p, &rw, o);
        model_noise_floor(p, &rw, psf);
    }
done:
    rows_work_free(&rw);
    return result;
}

sc_status polar_problem_build(const sc_image *frame, double fx, double fy, const sc_psf *psf,
                              const sc_rotation *rot, const polar_setup_options *o,
                              polar_problem *p, polar_setup_info *info, sc_error *err)
{
    memset(p, 0, sizeof *p);
    memset(info, 0, sizeof *info);
    polar_grid g = {0};
    sc_status st = grid_choose(psf, rot, o, &g, err);
    if (st)
        return st;
    p->n = g.n;
    p->nf = g.n / 2 + 1;
    p->dphi_deg = g.dphi;
    p->lobe_fwhm_deg = psf->angular_fwhm_deg;
    p->nwin = g.nwin;
    info->sweep_exceeds_period = g.sweep > g.P;
    info->usable_fraction = 1.0;
    int others = has_others(o, fx, fy);
    window_work w;
    if ((st = memory_check(&g, o, others, err)) || (st = window_work_alloc(&w, &g, o, fx, fy, others, err)))
        return st;
    double lo_deg;
    window_estimate(frame, fx, fy, psf, rot, o, &g, &w, &lo_deg, info);
    p->nwin = g.nwin;
    if (o->window_only) {
        window_work_free(&w);
        return SC_OK;
    }
    /* Put the window in the middle of the circle, its edges on sample boundaries: x[m]
     * is the light of the bin [psi_ref + m dphi, psi_ref + (m + 1) dphi). */
    p->win0 = (g.n - g.nwin) / 2;
    p->psi_ref_deg = lo_deg - (double)p->win0 * g.dphi;
    info->window_lo_deg = lo_deg;
    info->window_n = g.nwin;
    band_read(frame, fx, fy, &g, o, p->psi_ref_deg, &w);
    if (others)
        band_flag_others(fx, fy, &g, p->psi_ref_deg, lo_deg, &w, info);
    size_t margin = (size_t)ceil(EDGE_MARGIN_FWHM * psf->angular_fwhm_deg / g.dphi) + 2;
    /* rows = 0 when too little lies on the sensor: the caller refuses with the coverage */
    if (window_on_sensor(p, &g, margin, &w, info))
        st = rows_build(p, &g, psf, o, margin, &w, info, err);
    window_work_free(&w);
    if (st)
        polar_problem_free(p);
    return st;
}
