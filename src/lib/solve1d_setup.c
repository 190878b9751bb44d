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
#include "internal/alloc_large.h"
#include "internal/lib_init.h"

void polar_apply_normal(polar_problem *p, const double *x, double *out)
{
    memcpy(p->buf, x, p->n * sizeof *x);
    fftw_execute_dft_r2c(p->fwd, p->buf, p->spec);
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
    free(p->G_frame);
    free(p->h);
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

/* A listed point within the snap radius of this source is this source: a position given
 * by hand is moved to the DC spot (sc_source_snap), the list keeps it as typed. */
static int is_self(const polar_setup_options *o, double fx, double fy, double bx, double by)
{
    return hypot(bx - fx, by - fy) < sc_source_snap_radius(sc_calibration_for(o->cal, fx, fy));
}

/* Another source's light as this source's rows see it: its DC spot and, for each order
 * it has (first, (1, 1), (2, 0)), the radial band it lands in, swept like every source's
 * orders over the grating angles of the exposure. */
typedef struct other_light {
    double x, y;
    double lobe0_deg;      /* its lobe 0's angle at grating angle 0 */
    double fwhm_deg;       /* its lobes' angular width */
    double band[3][2];     /* per order, radii from its DC spot, px */
    int present[3];        /* the order is there (the first always) */
} other_light;

static const double order_offset_deg[3] = {0.0, 45.0, 0.0};
static const double order_norm[3] = {1.0, M_SQRT2, 2.0}; /* |(m, n)| */

/* A higher order's level over the calibration's noise from which it is light to mask:
 * the 3 sigma the lobe bands are cut at. */
#define ORDER_SEEN_SNR 3.0

/* Does the lamp pb have order k (1: (1, 1), 2: (2, 0))? Seen in the calibration where it
 * lands on the image; else predicted from the grating's order ratios: a double-axis
 * grating gives (m, n) the efficiency e_m e_n, so (1, 1) over (1, 0) is e1 / e0, one first
 * order's light over the DC spot's, and (2, 0) over (1, 0), e2 / e1, is no more than that
 * for efficiencies that fall off at least geometrically; the order's dispersion over
 * sqrt 2 or 2 times the radius only lowers it further. Without that ratio, masked. */
static int order_present(const sc_psf *pb, int k)
{
    if (k == 1 && pb->cross_order_ratio > 0) /* its radius was measured */
        return 1;
    if (pb->orders_looked & (1 << (k - 1)))
        return (k == 1 ? pb->cross_order_snr : pb->second_order_snr) >= ORDER_SEEN_SNR;
    if (pb->first_order_ratio > 0)
        return pb->lobe_snr * pb->first_order_ratio >= ORDER_SEEN_SNR;
    return 1;
}

static other_light *other_lights(const polar_setup_options *o, double fx, double fy, size_t *count)
{
    *count = 0;
    other_light *ol = malloc((o->n_others ? o->n_others : 1) * sizeof *ol);
    if (!ol)
        return NULL;
    /* the bands are already where the light stands out of the noise; 6 px for the blur */
    const double m = 6.0;
    for (size_t b = 0; b < o->n_others; b++) {
        double bx = o->others[b].x, by = o->others[b].y;
        if (is_self(o, fx, fy, bx, by))
            continue;
        const sc_psf *pb = sc_calibration_for(o->cal, bx, by);
        other_light *l = &ol[(*count)++];
        l->x = bx;
        l->y = by;
        l->lobe0_deg = pb->lobe_angle_deg[0];
        l->fwhm_deg = pb->angular_fwhm_deg;
        double rpk = 0;
        int nm = 0;
        for (size_t q = 0; q < pb->lobe_count && q < 4; q++)
            if (pb->lobe_measured[q]) {
                rpk += pb->lobe_radius_px[q];
                nm++;
            }
        rpk = nm ? rpk / nm : 0;
        double s = pb->sin_diffraction;
        double f = s > 0 && s < 0.7 && rpk > 0 ? rpk / tan(asin(s)) : 0;
        for (int k = 0; k < 3; k++) {
            l->present[k] = k == 0 || order_present(pb, k);
            if (f > 0) {
                l->band[k][0] = sci_order_radius(f, pb->r_min_px, order_norm[k]) - m;
                l->band[k][1] = sci_order_radius(f, pb->r_max_px, order_norm[k]) + m;
            } else {
                double lo, hi;
                sci_order_radius_bounds(k, &lo, &hi);
                l->band[k][0] = lo * pb->r_min_px - m;
                l->band[k][1] = hi * pb->r_max_px + m;
            }
        }
    }
    return ol;
}

/* Which light masks a sample, 1 + 4 b + k for order k of other source b (k = 3 its DC
 * spot), in a byte: 1 to 254 (the last shared by the sources past the 63rd). */
static int other_light_code(size_t b, size_t k)
{
    size_t c = 1 + 4 * b + k;
    return c < MASK_CODE_MANY ? (int)c : MASK_CODE_MANY;
}

/* Is the frame pixel (px, py) on another source's light (the code of that light, 0 if
 * not): its DC spot, or one of its
 * first, (1, 1) or (2, 0) orders swept over the grating angles [lo, lo + sweep] (relative to the
 * lobe 0 angle at grating angle 0, as every source shares the grating)?
 * (2, 1) and (1, 2) are left out: e2 e1 of the light, spread over 2.2x the radius and
 * its dispersion, some 1/40 of a first order's level per pixel. */
static int on_other_light(const other_light *ol, size_t nol, double px, double py, double lo, double sweep,
                          double P)
{
    for (size_t b = 0; b < nol; b++) {
        const other_light *l = &ol[b];
        double dx = px - l->x, dy = py - l->y, rb = hypot(dx, dy);
        if (rb < 15.0)
            return other_light_code(b, 3);
        double w = l->fwhm_deg + (4.0 / fmax(rb, 1.0)) * 180.0 / M_PI;
        double rel = atan2(-dy, dx) * 180.0 / M_PI - l->lobe0_deg - lo;
        for (size_t k = 0; k < 3; k++) {
            if (!l->present[k] || rb < l->band[k][0] || rb > l->band[k][1])
                continue;
            double x = fmod(fmod(rel - order_offset_deg[k], P) + P, P);
            if (x <= sweep + w || x >= P - w)
                return other_light_code(b, k);
        }
    }
    return 0;
}

#define MIN_KERNEL_ROW_SNR 10.0

/* Each kernel row's lobe peak (within +-half samples of the lobe at n/2) over the
 * calibration's noise in kernel units: the brightest row's peak is the lobe's brightest
 * pixel, lobe_snr times that noise. */
static void kernel_row_snr(const double *K, size_t nr, size_t n, size_t half, double lobe_snr, double *snr)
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
    for (size_t i = 0; i < nr; i++)
        snr[i] = sigma > 0 ? snr[i] / sigma : HUGE_VAL;
}

static int has_others(const polar_setup_options *o, double fx, double fy)
{
    for (size_t b = 0; b < o->n_others; b++)
        if (!is_self(o, fx, fy, o->others[b].x, o->others[b].y))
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
 * image edge or a mask cuts off alike at neighbouring radii (the power at the top of the
 * band is not all noise: white40k_cw's kernel, cut by the image corner, holds real power
 * there). The floor is its weighted power's median over the upper half of the band, where
 * the lobe's curvature across radii is smallest; rows without both neighbours are left
 * out. Adjacent radii share interpolated pixels, so this under- rather than over-states
 * the noise. */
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
    for (size_t m = nf / 2; m < nf; m++)
        work[c++] = acc[m] * wsum / wused; /* scaled to every row's weight */
    gsl_sort(work, 1, c);
    return gsl_stats_median_from_sorted_data(work, 1, c);
}

sc_status polar_problem_build(const sc_image *frame, double fx, double fy, const sc_psf *psf,
                              const sc_rotation *rot, const polar_setup_options *o,
                              polar_problem *p, polar_setup_info *info, sc_error *err)
{
    memset(p, 0, sizeof *p);
    memset(info, 0, sizeof *info);
    const double P = psf->period_deg;
    double sweep = sc_rotation_sweep_deg(rot);
    double rpk = 0;
    int nmeas = 0, qref = -1;
    for (size_t q = 0; q < psf->lobe_count && q < 4; q++)
        if (psf->lobe_measured[q]) {
            rpk += psf->lobe_radius_px[q];
            nmeas++;
            if (qref < 0)
                qref = (int)q;
        }
    if (nmeas == 0)
        return sc_error_set(err, SC_ERR_NODATA, "the calibration has no measured lobe");
    rpk /= nmeas;
    /* Default angular step: one pixel of arc at the lobes' peak radius. */
    double dphi = o->samples ? sweep / (double)o->samples : (180.0 / M_PI) / rpk;
    size_t n = (size_t)lround(P / dphi);
    if (n < 8)
        n = 8;
    n += n & 1;
    dphi = P / (double)n;
    size_t nwin = (size_t)lround(fmin(sweep, P) / dphi);
    if (nwin < 2)
        nwin = 2;
    if (nwin > n)
        nwin = n;
    p->n = n;
    p->nf = n / 2 + 1;
    p->dphi_deg = dphi;
    p->lobe_fwhm_deg = psf->angular_fwhm_deg;
    p->nwin = nwin;
    info->sweep_exceeds_period = sweep > P;
    info->usable_fraction = 1.0;

    /* A broadband source's first orders span a wide band; beyond sqrt(2) r_min its
     * (1, 1) orders, 45 deg away, share the radii: stop just short of them. */
    size_t r0 = (size_t)floor(psf->r_min_px);
    size_t r1 = (size_t)ceil(fmin(psf->r_max_px, 1.38 * psf->r_min_px));
    size_t nr = r1 - r0 + 1, nfull = 4 * n;
    double a0 = psf->lobe_angle_deg[qref] - (double)qref * P; /* lobe 0's angle */
    /* Coarse pass for the rotation window: every third radius is enough to see the arc. */
    const size_t rstep = 3;
    size_t nrc = (nr + rstep - 1) / rstep;
    size_t nbig = nr > nrc ? nr : nrc;
    /* The working arrays below, all sized by the sample count and the radial band, are
     * checked against the memory limit before any is allocated. */
    double stride_est = (double)((n / 2 + 1 + 3) & ~(size_t)3);
    double need_bytes = (double)nbig * nfull * (sizeof(double) + 1) + (double)nr * n * (sizeof(double) + 1) +
                  8.0 * nr * stride_est * sizeof(fftw_complex) + 16.0 * n * sizeof(double) +
                  (has_others(o, fx, fy) ? 4.0 * nr * n * (sizeof(double) + 2) : 0.0);
    if (o->max_bytes && need_bytes > (double)o->max_bytes)
        return sc_error_set(err, SC_ERR_LIMIT,
                            "%zu angular samples per period over a %zu px radial band need %.0f MiB, over "
                            "the memory limit of %.0f MiB (fewer --samples, or --max-memory raises it)",
                            n, nr, need_bytes / 1048576.0, (double)o->max_bytes / 1048576.0);
    double *F = sci_alloc_large(nbig * nfull, sizeof *F);
    unsigned char *Fv = sci_alloc_large(nbig * nfull, 1);
    double *prof = calloc(n, sizeof *prof);
    size_t *profc = calloc(n, sizeof *profc), *profv = calloc(n, sizeof *profv);
    unsigned char *allv = malloc(nfull);
    size_t nol = 0;
    other_light *ol = other_lights(o, fx, fy, &nol);
    if (!F || !Fv || !prof || !profc || !profv || !allv || !ol) {
        free(ol);
        free(profv);
        free(F);
        free(Fv);
        free(prof);
        free(profc);
        free(allv);
        return sc_error_set(err, SC_ERR_NOMEM, "out of memory");
    }
    sci_polar_resample(frame, fx, fy, (double)r0, (double)rstep, nrc, a0, dphi, nfull, F, Fv);
    for (size_t i = 0; i < nrc; i++)
        for (size_t j = 0; j < nfull; j++)
            if (Fv[i * nfull + j]) {
                prof[j % n] += F[i * nfull + j] - o->background;
                profc[j % n]++;
            }
    for (size_t j = 0; j < n; j++)
        prof[j] = profc[j] ? prof[j] / (double)profc[j] : 0;
    /* Rotation window: the lit arc on the folded profile, unless the start is given.
     * x[m] is the light at grating angle m dphi relative to lobe 0 at angle 0. */
    size_t win0 = best_window(prof, n, nwin);
    /* Other sources' light would pull the window towards their arcs: once a first window
     * says which grating angles were swept, drop the samples on their light and look
     * again (twice: the second window moves the light they cast only slightly). */
    /* The frame's start angle, when its sources agreed on one, says where the others'
     * orders were swept better than this source's first window. */
    int frame_start = o->frame_start_given && !o->start_angle_given;
    double frame_lo = rot->direction == SC_CCW ? o->frame_start_deg : o->frame_start_deg - (double)nwin * dphi;
    for (size_t j = 0; j < n; j++)
        profv[j] = profc[j];
    for (int again = 0; again < 2 && has_others(o, fx, fy); again++) {
        memset(prof, 0, n * sizeof *prof);
        memset(profc, 0, n * sizeof *profc);
        double lo = frame_start ? frame_lo : ((double)win0 - 0.5) * dphi;
        for (size_t j = 0; j < nfull; j++) {
            double ang = (a0 + (double)j * dphi) * M_PI / 180.0, ca = cos(ang), sa = sin(ang);
            for (size_t i = 0; i < nrc; i++) {
                if (!Fv[i * nfull + j])
                    continue;
                double r = (double)r0 + (double)(i * rstep);
                if (on_other_light(ol, nol, fx + r * ca, fy - r * sa, lo, (double)nwin * dphi, P))
                    continue;
                prof[j % n] += F[i * nfull + j] - o->background;
                profc[j % n]++;
            }
        }
        for (size_t j = 0; j < n; j++)
            prof[j] = profc[j] ? prof[j] / (double)profc[j] : 0;
        win0 = best_window(prof, n, nwin);
    }
    /* Sub-sample position: a parabola through the window energy at win0 - 1, win0, win0 + 1
     * (clamped to half a sample: a plateau, as with a waveform dark at the ends, gives no
     * better). Profile sample j is the bin centred at j dphi, so the window's edge sits
     * half a sample before its first sample. */
    double e[3];
    for (int d = -1; d <= 1; d++) {
        double sum = 0;
        for (size_t j = 0; j < nwin; j++)
            sum += prof[wrap_index((long)win0 + d + (long)j, n)];
        e[d + 1] = sum;
    }
    double curv = e[0] - 2 * e[1] + e[2], frac = 0;
    if (curv < 0)
        frac = fmax(-0.5, fmin(0.5, 0.5 * (e[0] - e[2]) / curv));
    double lo_deg = ((double)win0 + frac - 0.5) * dphi;
    if (o->start_angle_given) {
        lo_deg = rot->direction == SC_CCW ? rot->start_angle_deg : rot->start_angle_deg - (double)nwin * dphi;
        win0 = wrap_index(lround(lo_deg / dphi), n);
    }
    info->start_angle_deg = rot->direction == SC_CCW ? lo_deg : lo_deg + (double)nwin * dphi;
    info->start_angle_deg = fmod(info->start_angle_deg + 180.0 * P, P);
    if (info->start_angle_deg > P / 2)
        info->start_angle_deg -= P;
    /* Lit contrast: mean profile inside the window minus outside, a check that the arc
     * was found at all. */
    double inside = 0, outside = 0;
    for (size_t j = 0; j < n; j++) {
        if (((j + n - win0) % n) < nwin)
            inside += prof[j];
        else
            outside += prof[j];
    }
    info->arc_contrast = inside / (double)nwin - (n > nwin ? outside / (double)(n - nwin) : 0);
    /* The lit arc's own extent, between the half-level crossings that bound the longest
     * dark run of the folded profile (sub-sample by linear interpolation; the lobe blur is
     * symmetric, so half-level crossings sit on the arc's true ends). */
    double lit_lo = 0;
    if (info->arc_contrast > 0) {
        unsigned char *dark = malloc(n);
        if (dark) {
            /* half the bright level (90th percentile inside the window): a waveform's
             * mean would put the crossings out in the blur tails of a low-duty wave */
            double *w = malloc(nwin * sizeof *w);
            double bright = inside / (double)nwin;
            if (w) {
                for (size_t j = 0; j < nwin; j++)
                    w[j] = prof[wrap_index((long)win0 + (long)j, n)];
                gsl_sort(w, 1, nwin);
                bright = gsl_stats_quantile_from_sorted_data(w, 1, nwin, 0.9);
                free(w);
            }
            double level = 0.5 * bright;
            for (size_t j = 0; j < n; j++)
                dark[j] = prof[j] < level;
            /* Dark runs inside the window as long as the gap between the sweep's ends
             * make the window's position ambiguous. */
            long ist, ilen;
            longest_run(dark, (long)win0 + 2, (long)(win0 + nwin) - 2, n, &ist, &ilen);
            info->start_ambiguous = !o->start_angle_given && (double)ilen >= 0.8 * (double)(n - nwin);
            long st, len;
            longest_run(dark, 0, (long)(2 * n), n, &st, &len);
            /* the dark run must hold the gap between the sweep's ends, not an off phase
             * of the light inside the arc */
            long gap_mid = (long)win0 + (long)nwin + (long)(n - nwin) / 2;
            int holds_gap = len > 0 && ((gap_mid - st) % (long)n + (long)n) % (long)n < len;
            if (holds_gap && len < (long)n) {
                double pf = prof[wrap_index(st - 1, n)], pd = prof[wrap_index(st, n)];
                double x_fall = (double)(st - 1) + (pf - level) / fmax(pf - pd, 1e-300);
                long last = st + len - 1; /* last dark sample */
                double qd = prof[wrap_index(last, n)], ql = prof[wrap_index(last + 1, n)];
                double x_rise = (double)last + (level - qd) / fmax(ql - qd, 1e-300);
                /* Refine each end at half of its own edge height (the light just inside
                 * the end, beyond the blur): a sine's ends sit anywhere on its swing. */
                long k0 = (long)ceil(2.0 * psf->angular_fwhm_deg / dphi) + 1;
                double hr = 0, hf = 0, rlo = INFINITY, rhi = -INFINITY, flo = INFINITY, fhi = -INFINITY;
                for (long k = 0; k < 4; k++) {
                    double a = prof[wrap_index((long)floor(x_rise) + k0 + k, n)];
                    double b = prof[wrap_index((long)ceil(x_fall) - k0 - k, n)];
                    hr += a / 4.0;
                    hf += b / 4.0;
                    rlo = fmin(rlo, a);
                    rhi = fmax(rhi, a);
                    flo = fmin(flo, b);
                    fhi = fmax(fhi, b);
                }
                /* only where the light inside the end is steady and bright: a short
                 * on-phase there would put the "edge" at the wrong place */
                if (!(hr >= 0.5 * bright && rhi - rlo <= 0.2 * hr))
                    hr = 2.0 * level;
                if (!(hf >= 0.5 * bright && fhi - flo <= 0.2 * hf))
                    hf = 2.0 * level;
                for (long j = (long)floor(x_rise) - k0; j < (long)floor(x_rise) + k0; j++) {
                    double a = prof[wrap_index(j, n)], b = prof[wrap_index(j + 1, n)];
                    if (a < 0.5 * hr && b >= 0.5 * hr) {
                        x_rise = (double)j + (0.5 * hr - a) / fmax(b - a, 1e-300);
                        break;
                    }
                }
                for (long j = (long)ceil(x_fall) + k0; j > (long)ceil(x_fall) - k0; j--) {
                    double a = prof[wrap_index(j, n)], b = prof[wrap_index(j - 1, n)];
                    if (a < 0.5 * hf && b >= 0.5 * hf) {
                        x_fall = (double)j - (0.5 * hf - a) / fmax(b - a, 1e-300);
                        break;
                    }
                }
                double arc = x_fall - x_rise;
                arc = fmod(fmod(arc, (double)n) + (double)n, (double)n);
                /* Only ends read on samples clear of the other sources' light: where most
                 * of a bin's samples are crossed, its level is the few left, or theirs. */
                int ends_clear = 1;
                for (long d = -k0; d <= k0; d++) {
                    size_t a = wrap_index((long)floor(x_rise) + d, n), b = wrap_index((long)floor(x_fall) + d, n);
                    ends_clear &= 2 * profc[a] >= profv[a] && 2 * profc[b] >= profv[b];
                }
                info->lit_arc_deg = ends_clear ? arc * dphi : 0.0;
                info->lit_arc_crossed = !ends_clear;
                lit_lo = x_rise * dphi;
            }
            free(dark);
        }
    }
    /* A motor a little faster than --rpm says (slow drift) lights an arc longer than the
     * nominal sweep, and that arc is then the measured sweep: use it for the window and
     * the time axis. A shorter lit arc proves nothing (the light may be off at an end). */
    info->speed_scale = 1.0;
    double fwhm = psf->angular_fwhm_deg;
    if (!o->start_angle_given && info->lit_arc_deg > sweep + fmax(1.5 * dphi, 0.5 * fwhm) &&
        info->lit_arc_deg < 1.03 * sweep && info->lit_arc_deg < P - 2 * dphi) {
        info->speed_scale = info->lit_arc_deg / sweep;
        nwin = (size_t)lround(info->lit_arc_deg / dphi);
        p->nwin = nwin;
        lo_deg = lit_lo;
        info->start_angle_deg = rot->direction == SC_CCW ? lo_deg : lo_deg + (double)nwin * dphi;
        info->start_angle_deg = fmod(info->start_angle_deg + 180.0 * P, P);
        if (info->start_angle_deg > P / 2)
            info->start_angle_deg -= P;
    }

    info->own_start_angle_deg = info->start_angle_deg;
    if (o->frame_start_given && !o->start_angle_given && info->speed_scale == 1.0) {
        double s0 = o->frame_start_deg;
        /* on the period this source's own window lies on: the rows are read per lobe */
        double lo_frame = rot->direction == SC_CCW ? s0 : s0 - (double)nwin * dphi;
        lo_deg += fmod(fmod(lo_frame - lo_deg, P) + 1.5 * P, P) - 0.5 * P;
        info->start_angle_deg = fmod(fmod(s0, P) + P, P);
        if (info->start_angle_deg > P / 2)
            info->start_angle_deg -= P;
        info->frame_start_used = 1;
    }
    if (o->window_only) {
        free(F);
        free(Fv);
        free(prof);
        free(profc);
        free(allv);
        free(ol);
        free(profv);
        return SC_OK;
    }
    /* Put the window in the middle of the circle, its edges on sample boundaries: x[m]
     * is the light of the bin [psi_ref + m dphi, psi_ref + (m + 1) dphi), and the frame is
     * read again at the bin centres, every radius of the band. */
    p->win0 = (n - nwin) / 2;
    p->psi_ref_deg = lo_deg - (double)p->win0 * dphi;
    info->window_lo_deg = lo_deg;
    info->window_n = nwin;
    sci_polar_resample_fine(frame, fx, fy, (double)r0, 1.0, nr, a0 + p->psi_ref_deg + 0.5 * dphi, dphi, nfull, F, Fv);
    for (size_t i = 0; i < nr * nfull; i++)
        F[i] = Fv[i] ? F[i] - o->background : 0;
    /* Samples on another source's light: flagged 1 + its code (on the sensor, not this
     * source's light). */
    if (has_others(o, fx, fy)) {
        /* the whole row: the fit reads the dark gap between the sweep's ends too */
        size_t nw = nwin, on = 0, crossed = 0;
        for (size_t q = 0; q < 4; q++)
            for (size_t j = 0; j < n; j++) {
                double ang = (a0 + p->psi_ref_deg + ((double)(q * n + j) + 0.5) * dphi) * M_PI / 180.0;
                double ca = cos(ang), sa = sin(ang);
                for (size_t i = 0; i < nr; i++) {
                    unsigned char *v = &Fv[i * nfull + q * n + j];
                    if (!*v)
                        continue;
                    double r = (double)(r0 + i);
                    on++;
                    int code = on_other_light(ol, nol, fx + r * ca, fy - r * sa, lo_deg, (double)nw * dphi, P);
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

    /* Which part of the window lies on the sensor: samples valid at every radius. */
    size_t margin = (size_t)ceil(3.0 * psf->angular_fwhm_deg / dphi) + 2;
    memset(allv, 1, nfull);
    for (size_t i = 0; i < nr; i++)
        for (size_t j = 0; j < nfull; j++)
            allv[j] &= Fv[i * nfull + j] != 0;
    long lo = (long)p->win0 - (long)margin, hi = (long)(p->win0 + nwin + margin);
    long sub0 = (long)p->win0, subn = 0;
    int full = 0;
    for (size_t q = 0; q < 4 && !full; q++) {
        long st, len;
        longest_run(allv, (long)(q * n) + lo, (long)(q * n) + hi, nfull, &st, &len);
        full = len == hi - lo;
        if (full)
            break;
        /* Shrink the run by the blur margin where the sensor edge cuts it. */
        long a = st - (long)(q * n), b = a + len;
        if (a > lo)
            a += (long)margin;
        if (b < hi)
            b -= (long)margin;
        if (a < (long)p->win0)
            a = (long)p->win0;
        if (b > (long)(p->win0 + nwin))
            b = (long)(p->win0 + nwin);
        if (b - a > subn) {
            subn = b - a;
            sub0 = a;
        }
    }
    if (!full) {
        long need = (long)fmax(16.0, 0.05 * (double)nwin);
        info->best_lobe_valid_fraction = (double)(subn > 0 ? subn : 0) / (double)nwin;
        if (subn < need) {
            free(F);
            free(Fv);
            free(prof);
            free(profc);
            free(allv);
            free(ol);
            free(profv);
            return SC_OK; /* rows = 0: the caller refuses with the coverage */
        }
        p->win0 = (size_t)sub0;
        p->nwin = (size_t)subn;
        info->usable_fraction = (double)subn / (double)nwin;
    } else {
        info->best_lobe_valid_fraction = 1.0;
    }
    p->G = calloc(p->nf, sizeof *p->G);
    p->G_frame = calloc(p->nf, sizeof *p->G_frame);
    p->h = calloc(n, sizeof *p->h);
    p->b = fftw_alloc_complex(p->nf);
    p->buf = fftw_alloc_real(n);
    p->spec = fftw_alloc_complex(p->nf);
    double *K = sci_alloc_large(nr * n, sizeof *K);
    double *Ksnr = malloc(nr * sizeof *Ksnr);
    unsigned char *Kv = sci_alloc_large(nr * n, 1);
    double *kb = fftw_alloc_real(n);
    row_spectra *rows = calloc(4 * nr, sizeof *rows);
    masked_row *mrows = has_others(o, fx, fy) ? calloc(4 * nr, sizeof *mrows) : NULL;
    double *mdata = mrows ? sci_alloc_large(4 * nr * n, sizeof *mdata) : NULL;
    unsigned char *mclear = mrows ? sci_alloc_large(2 * 4 * nr * n, 1) : NULL;
    /* Every row's two spectra in one block (one allocation, huge pages when large); the
     * stride keeps each spectrum 64-byte aligned like the FFTW plan's own arrays. */
    size_t stride = (p->nf + 3) & ~(size_t)3;
    fftw_complex *spectra = sci_alloc_large(2 * 4 * nr * stride, sizeof *spectra);
    fftw_complex *hh = fftw_alloc_complex(p->nf), *X = fftw_alloc_complex(p->nf);
    sc_status result = SC_OK;
    if (!p->G || !p->G_frame || !p->h || !p->b || !p->buf || !p->spec || !K || !Ksnr || !Kv || !kb || !rows || !spectra || !hh ||
        !X || (has_others(o, fx, fy) && (!mrows || !mdata || !mclear))) {
        result = sc_error_set(err, SC_ERR_NOMEM, "out of memory");
        goto done;
    }
    sci_fftw_lock();
    p->fwd = fftw_plan_dft_r2c_1d((int)n, p->buf, p->spec, FFTW_ESTIMATE);
    p->inv = fftw_plan_dft_c2r_1d((int)n, p->spec, p->buf, FFTW_ESTIMATE);
    sci_fftw_unlock();
    int kernel_of = -1; /* which lobe's kernel K holds */
    /* Samples on another source's light get zero weight (never mixed in): a row that has
     * some is kept for its clear samples, fitted jointly with the rest (solve1d_mask.c). */
    size_t nmasked = 0;
    for (size_t q = 0; q < 4; q++) {
        /* The kernel of lobe q, or of the first measured lobe (the PSF's symmetry). */
        size_t qk = (q < psf->lobe_count && psf->lobe_measured[q]) ? q : (size_t)qref;
        int kernel_ready = kernel_of == (int)qk;
        size_t used_here = 0;
        for (size_t i = 0; i < nr; i++) {
            const unsigned char *Fvr = Fv + i * nfull;
            size_t bad = 0, crossed = 0;
            for (long j = (long)p->win0 - (long)margin; j < (long)(p->win0 + p->nwin + margin); j++)
                bad += !Fvr[wrap_index((long)(q * n) + j, nfull)];
            for (size_t j = 0; j < n; j++)
                crossed += Fvr[q * n + j] >= 2;
            if (bad)
                continue;
            if (!kernel_ready) {
                /* k[d] at angle offset d dphi, d in (-n/2, n/2]: sample from kc - n/2 dphi. */
                sci_polar_resample_fine(&psf->kernel, psf->kernel_cx, psf->kernel_cy, (double)r0, 1.0, nr,
                                  psf->lobe_angle_deg[qk] - (double)(n / 2) * dphi, dphi, n, K, Kv);
                kernel_of = (int)qk;
                kernel_ready = 1;
                kernel_row_snr(K, nr, n, (size_t)ceil(4.0 * psf->angular_fwhm_deg / dphi) + 3, psf->lobe_snr, Ksnr);
            }
            /* A kernel row barely over the calibration's noise adds that noise's flat
             * spectrum to |K(m)|^2 and so damps every fast component: leave it out. */
            if (Ksnr[i] < MIN_KERNEL_ROW_SNR) {
                info->faint_rows++;
                continue;
            }
            double ksum = 0;
            for (size_t j = 0; j < n; j++) {
                kb[wrap_index((long)j - (long)(n / 2), n)] = K[i * n + j];
                ksum += K[i * n + j];
            }
            if (!(ksum > 0))
                continue;
            row_spectra *rs = &rows[p->rows];
            rs->K = spectra + 2 * p->rows * stride;
            rs->D = rs->K + stride;
            rs->ksum = ksum;
            rs->masked = crossed > 0;
            rs->lobe = q;
            rs->radius = i;
            for (size_t j = 0; j < n; j++)
                p->buf[j] = Fvr[q * n + j] >= 2 ? 0 : F[i * nfull + q * n + j];
            if (crossed) {
                masked_row *mr = &mrows[nmasked];
                mr->d = mdata + nmasked * n;
                mr->clear = mclear + 2 * nmasked * n;
                mr->who = mr->clear + n;
                for (size_t j = 0; j < n; j++) {
                    mr->d[j] = F[i * nfull + q * n + j];
                    mr->who[j] = Fvr[q * n + j] >= 2 ? (unsigned char)(Fvr[q * n + j] - 1) : 0;
                    mr->clear[j] = !mr->who[j];
                }
                nmasked++;
                info->crossed_rows++;
            }
            fftw_execute_dft_r2c(p->fwd, kb, rs->K);
            fftw_execute_dft_r2c(p->fwd, p->buf, rs->D);
            p->rows++;
            used_here++;
        }
        info->lobes_used += used_here > 0;
    }
    /* Rows wholly clear of the other sources' light, where there are any, read the whole
     * sweep without any of it: the crossed rows are left out (their clear samples border
     * light the masks bound only roughly). Without such rows the crossed ones are read on
     * their clear samples. */
    if (p->rows > nmasked && nmasked > 0) {
        size_t kept = 0;
        for (size_t r = 0; r < p->rows; r++)
            if (!rows[r].masked)
                rows[kept++] = rows[r];
        p->rows = kept;
        info->crossed_rows_dropped = nmasked;
        info->crossed_weighted_fraction = info->crossed_fraction;
        info->crossing_kept_fraction = 1.0;
        nmasked = 0;
    }
    if (p->rows > 0 && nmasked > 0) {
        for (size_t r = 0, k = 0; r < p->rows; r++)
            if (rows[r].masked) {
                mrows[k].K = rows[r].K;
                mrows[k].D = rows[r].D;
                k++;
            }
        if ((result = masked_rows_solve(p, rows, mrows, nmasked, 1.0 / sqrt(o->row_weight), info, err)))
            goto done;
    }
    if (p->rows == 0)
        goto done;
    /* Weights: one pass with the frame's noise, then each row's own residual variance
     * (Parseval over its spectrum), which holds the shot noise of its lit pixels. */
    for (int pass = 0; pass < 2; pass++) {
        double gmax = 0;
        if (pass == 1) {
            for (size_t m = 0; m < p->nf; m++)
                gmax = fmax(gmax, p->G[m]);
            for (size_t m = 0; m < p->nf; m++)
                X[m] = p->b[m] / (p->G[m] + 1e-6 * gmax + 1e-300);
        }
        if (pass == 1)
            memcpy(p->G_frame, p->G, p->nf * sizeof *p->G);
        memset(p->G, 0, p->nf * sizeof *p->G);
        memset(p->b, 0, p->nf * sizeof *p->b);
        memset(hh, 0, p->nf * sizeof *hh);
        double wsum = 0;
        for (size_t r = 0; r < p->rows; r++) {
            const row_spectra *rs = &rows[r];
            double w = o->row_weight;
            if (pass == 1) {
                double e2 = 0;
                for (size_t m = 0; m < p->nf; m++) {
                    double mult = (m == 0 || m == p->nf - 1) ? 1.0 : 2.0;
                    fftw_complex d = rs->D[m] - rs->K[m] * X[m];
                    e2 += mult * (creal(d) * creal(d) + cimag(d) * cimag(d));
                }
                double var = e2 / ((double)n * (double)n);
                w = 1.0 / fmax(var, 0.25 / o->row_weight);
            }
            rows[r].weight = w;
            for (size_t m = 0; m < p->nf; m++) {
                double a = creal(rs->K[m]), c = cimag(rs->K[m]);
                p->G[m] += w * (a * a + c * c);
                p->b[m] += w * conj(rs->K[m]) * rs->D[m];
                hh[m] += w * rs->ksum * rs->K[m];
            }
            wsum += w * rs->ksum * rs->ksum;
        }
        /* The kernel is the calibration image's lobe with its noise: |K|^2 carries that
         * noise's power on top of the lobe's, while b = sum w K' D holds only the lobe's
         * (the kernel's noise is independent of the frame's). So b / G returns a
         * component at m with G_lobe(m) / G(m) of its amplitude: on the paper rig
         * (calibration averaged over 16 exposures) a 300 kHz sine came back at 0.88, 1.05
         * with a noise-free calibration (issue 12). The recovery keeps G (dividing by the
         * difference would amplify the noise where the lobe is below it); the floor is
         * kept for the transfer the probes and the limit measure. */
        if (pass == 1) {
            double *acc = malloc(2 * p->nf * sizeof *acc);
            if (acc)
                p->kernel_noise_floor = kernel_noise_floor(rows, p->rows, p->nf, acc, acc + p->nf);
            free(acc);
        }
        if (pass == 1 && wsum > 0) {
            for (size_t m = 0; m < p->nf; m++)
                p->spec[m] = hh[m] / wsum / (double)n;
            fftw_execute_dft_c2r(p->inv, p->spec, p->h);
        }
    }
done:
    free(spectra);
    free(rows);
    free(mrows);
    free(mdata);
    free(mclear);
    free(F);
    free(Fv);
    free(prof);
    free(profc);
    free(allv);
    free(ol);
    free(profv);
    free(K);
    free(Ksnr);
    free(Kv);
    fftw_free(kb);
    fftw_free(hh);
    fftw_free(X);
    if (result)
        polar_problem_free(p);
    return result;
}
