/* A faint calibration's lobes as the DC spot's own tangential profile times the lobe's
 * radial (spectrum) profile (issue 12 point 6).
 *
 * Every wavelength of a first-order lobe is the lens's image of the point source, the DC
 * spot's, moved out along the lobe's ray: the lobe is the DC spot smeared radially by the
 * spectrum. Across the ray (tangentially) it therefore has the DC spot's profile, and the
 * DC spot is bright where the lobes are faint (a ~300 DN spot against lobes of ~2 DN: a
 * calibration whose brightest lobe pixel is 5 sigma of its noise). The model is
 * K(r, t) = T(r) d(t - t0): d the DC spot's tangential profile (a Gaussian of its second
 * moment along the tangent, the pixel's width included), t0 the streak's offset from the
 * measured lobe angle (the matched filter d summed over the whole band: the whole streak,
 * not one radius), and T(r) the matched-filter amplitude at each radius. The angular
 * profile carries no noise; T's noise only scales a kernel row, which rescales the
 * recovered signal by one common factor (every row has the same shape) and leaves its
 * frequencies and its levels' ratios (percent flicker, flicker index) alone. The low-rank
 * model (psf_smooth.c) instead keeps its angular factor's noise over the whole 90 deg
 * period: percent flicker +17 points at a lobe SNR of 10 on tests/scenes/acc-faintcal5.json
 * seed 3. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "internal/calib_internal.h"

/* The solver's radial band stops here (solve1d_setup.c's BAND_STOP_RATIO, as psf_smooth.c). */
#define SEP_BAND_STOP_RATIO 1.38
/* The DC spot's moment is taken within this many of its half-maximum radii (+ px). */
#define SEP_DC_HALF_RADII 4.0
#define SEP_DC_PAD_PX 2.0
/* The lobe's tangential profile is read and written within this many of its sigmas. */
#define SEP_SUPPORT_SIGMAS 4.0
/* The streak's offset is searched within +-this many px, SEP_OFFSET_STEP apart. */
#define SEP_OFFSET_SPAN_PX 2.0
#define SEP_OFFSET_STEP_PX 0.02
/* A DC spot narrower than this (px) is not a resolved profile to model the lobes on. */
#define SEP_MIN_SIGMA_PX 0.3

static double wrap180(double a)
{
    a = fmod(a + 180.0, 360.0);
    if (a < 0)
        a += 360.0;
    return a - 180.0;
}

/* The DC spot's second moment along unit vector (ex, ey) about the kernel's centre. */
static double dc_sigma_along(const sc_psf *p, double radius, double ex, double ey)
{
    size_t w = p->kernel.width, h = p->kernel.height;
    double sw = 0, s2 = 0;
    for (long y = (long)floor(p->kernel_cy - radius); y <= (long)ceil(p->kernel_cy + radius); y++)
        for (long x = (long)floor(p->kernel_cx - radius); x <= (long)ceil(p->kernel_cx + radius); x++) {
            if (x < 0 || y < 0 || x >= (long)w || y >= (long)h)
                continue;
            double dx = (double)x - p->kernel_cx, dy = (double)y - p->kernel_cy;
            if (dx * dx + dy * dy > radius * radius)
                continue;
            double v = p->kernel.data[(size_t)y * w + (size_t)x], t = dx * ex + dy * ey;
            sw += v;
            s2 += v * t * t;
        }
    return sw > 0 && s2 > 0 ? sqrt(s2 / sw) : 0;
}

/* One lobe's model written over its quarter of the band [r0, r1]: 1 when written. */
static int lobe_model(sc_psf *p, const unsigned char *zeroed, size_t q, double sig, double r0, double r1,
                      double *resid2, double *count)
{
    size_t w = p->kernel.width, h = p->kernel.height;
    double a = p->lobe_angle_deg[q] * M_PI / 180.0, ca = cos(a), sa = sin(a);
    /* radial (cos a, -sin a) and tangential (sin a, cos a) unit vectors in pixel coordinates */
    double ux = ca, uy = -sa, ex = sa, ey = ca;
    size_t nb = (size_t)(r1 - r0) + 1;
    enum { NOFF = (int)(2 * SEP_OFFSET_SPAN_PX / SEP_OFFSET_STEP_PX) + 1 };
    double *score = calloc(NOFF, sizeof *score), *num = calloc(nb, sizeof *num), *den = calloc(nb, sizeof *den);
    if (!score || !num || !den) {
        free(score);
        free(num);
        free(den);
        return -1;
    }
    double tmax = SEP_SUPPORT_SIGMAS * sig + SEP_OFFSET_SPAN_PX, inv2 = 1.0 / (2.0 * sig * sig);
    /* pass 1: the streak's tangential offset t0, the matched filter over every radius */
    for (size_t y = 0; y < h; y++)
        for (size_t x = 0; x < w; x++) {
            size_t i = y * w + x;
            if (zeroed && zeroed[i])
                continue;
            double dx = (double)x - p->kernel_cx, dy = (double)y - p->kernel_cy;
            double r = dx * ux + dy * uy, t = dx * ex + dy * ey;
            if (r < r0 || r > r1 || fabs(t) > tmax)
                continue;
            double v = p->kernel.data[i];
            for (int k = 0; k < NOFF; k++) {
                double d = t - (-SEP_OFFSET_SPAN_PX + SEP_OFFSET_STEP_PX * k);
                score[k] += v * exp(-d * d * inv2);
            }
        }
    int kb = 0;
    for (int k = 1; k < NOFF; k++)
        if (score[k] > score[kb])
            kb = k;
    double t0 = -SEP_OFFSET_SPAN_PX + SEP_OFFSET_STEP_PX * kb;
    if (kb > 0 && kb + 1 < NOFF) {
        double c = score[kb - 1] - 2 * score[kb] + score[kb + 1];
        if (c < 0)
            t0 += SEP_OFFSET_STEP_PX * 0.5 * (score[kb - 1] - score[kb + 1]) / c;
    }
    free(score);
    /* pass 2: T(r), the least-squares amplitude of d(t - t0) at each radius (1 px bins) */
    double tsup = SEP_SUPPORT_SIGMAS * sig;
    for (size_t y = 0; y < h; y++)
        for (size_t x = 0; x < w; x++) {
            size_t i = y * w + x;
            if (zeroed && zeroed[i])
                continue;
            double dx = (double)x - p->kernel_cx, dy = (double)y - p->kernel_cy;
            double r = hypot(dx, dy), t = dx * ex + dy * ey - t0;
            if (dx * ux + dy * uy <= 0 || r < r0 || r > r1 || fabs(t) > tsup)
                continue;
            size_t b = (size_t)lround(r - r0);
            if (b >= nb)
                continue;
            double d = exp(-t * t * inv2);
            num[b] += p->kernel.data[i] * d;
            den[b] += d * d;
        }
    int any = 0;
    for (size_t b = 0; b < nb; b++) {
        num[b] = den[b] > 0 ? fmax(num[b] / den[b], 0.0) : 0;
        any |= num[b] > 0;
    }
    /* pass 3: written over the lobe's quarter of the band, the residual kept */
    for (size_t y = 0; any && y < h; y++)
        for (size_t x = 0; x < w; x++) {
            size_t i = y * w + x;
            if (zeroed && zeroed[i])
                continue;
            double dx = (double)x - p->kernel_cx, dy = (double)y - p->kernel_cy, r = hypot(dx, dy);
            double off = wrap180(atan2(-dy, dx) * (180.0 / M_PI) - p->lobe_angle_deg[q]);
            if (fabs(off) >= 0.5 * p->period_deg || r < r0 || r > r1)
                continue;
            double fb = r - r0;
            size_t b = (size_t)fb;
            if (b + 1 >= nb)
                b = nb >= 2 ? nb - 2 : 0;
            double wb = fmin(fmax(fb - (double)b, 0.0), 1.0);
            double T = nb >= 2 ? (1 - wb) * num[b] + wb * num[b + 1] : num[0];
            double t = dx * ex + dy * ey - t0;
            double m = fabs(t) <= tsup && dx * ux + dy * uy > 0 ? T * exp(-t * t * inv2) : 0;
            double e = p->kernel.data[i] - m;
            *resid2 += e * e;
            *count += 1;
            p->kernel.data[i] = (float)m;
        }
    free(num);
    free(den);
    return any;
}

sc_status sci_psf_separable_kernel(sc_psf *p, const unsigned char *zeroed, double dc_half_radius, int *done,
                                   sc_error *err)
{
    enum { L = SC_PSF_GRATING_LOBES };
    *done = 0;
    if (p->dc_saturated || p->lobe_count != L || !(p->period_deg > 0) || !p->kernel.data)
        return SC_OK;
    double r0 = floor(p->r_min_px), r1 = ceil(fmin(p->r_max_px, SEP_BAND_STOP_RATIO * p->r_min_px));
    if (r1 - r0 < 2)
        return SC_OK;
    size_t w = p->kernel.width, h = p->kernel.height;
    float *keep = malloc(w * h * sizeof *keep);
    if (!keep)
        return sc_error_set(err, SC_ERR_NOMEM, "out of memory for the kernel's model");
    memcpy(keep, p->kernel.data, w * h * sizeof *keep);
    double dc_r = SEP_DC_HALF_RADII * dc_half_radius + SEP_DC_PAD_PX;
    double resid2 = 0, count = 0;
    int fitted = 0, bad = 0;
    for (size_t q = 0; q < L && !bad; q++) {
        if (!p->lobe_measured[q])
            continue;
        double a = p->lobe_angle_deg[q] * M_PI / 180.0;
        double sig = dc_sigma_along(p, dc_r, sin(a), cos(a));
        if (!(sig >= SEP_MIN_SIGMA_PX)) {
            bad = 1;
            break;
        }
        int rc = lobe_model(p, zeroed, q, sig, r0, r1, &resid2, &count);
        if (rc < 0) {
            memcpy(p->kernel.data, keep, w * h * sizeof *keep);
            free(keep);
            return sc_error_set(err, SC_ERR_NOMEM, "out of memory for the kernel's model");
        }
        bad = rc == 0;
        fitted += rc > 0;
    }
    double band = 0;
    const double rmin2 = p->r_min_px * p->r_min_px, rmax2 = p->r_max_px * p->r_max_px;
    for (size_t y = 0; y < h && fitted && !bad; y++)
        for (size_t x = 0; x < w; x++) {
            double dx = (double)x - p->kernel_cx, dy = (double)y - p->kernel_cy, rr = dx * dx + dy * dy;
            if (p->kernel.data[y * w + x] > 0 && rr >= rmin2 && rr <= rmax2)
                band += p->kernel.data[y * w + x];
        }
    if (bad || !fitted || !(band > 0) || !isfinite(band) || !(count > 0)) {
        memcpy(p->kernel.data, keep, w * h * sizeof *keep);
        free(keep);
        return SC_OK;
    }
    free(keep);
    for (size_t i = 0; i < w * h; i++)
        p->kernel.data[i] = (float)(p->kernel.data[i] / band);
    /* The noise the model keeps, as a per-sample noise of a kernel row: T's error is the
     * pixels' noise through the matched filter, sigma^2 / sum d^2, spread as d^2 over the
     * row, so sigma^2 per row in all, sigma^2 / n per sample of the n samples (1 px of arc
     * each at the band's radius) of the period. sigma: the residual's rms. */
    double n = p->period_deg * M_PI / 180.0 * 0.5 * (r0 + r1);
    p->kernel_model_noise = sqrt(resid2 / count) / sqrt(n) / band;
    *done = 1;
    return SC_OK;
}
