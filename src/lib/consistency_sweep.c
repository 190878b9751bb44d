/* Consistency of a source's lobes in the frame with the calibration and the rotation
 * options: the ring's radius, then the lit arc against rpm x exposure. */
#include <spincam/consistency.h>

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "internal/polar.h"
#include "internal/other_light.h"
#include "internal/frame_check.h"
#include "internal/solve1d_mask.h"

#define DEG (M_PI / 180.0)

/* Which of the other sources' light the folded profile leaves out. */
enum { LEAVE_NONE, LEAVE_DC, LEAVE_DC_AND_ORDERS };

typedef struct ring_geom {
    double x, y, a0, period, bg;
    const sci_other_light *ol; /* the frame's other sources' light (nol of them) */
    size_t nol;
    int leave;                 /* LEAVE_* */
} ring_geom;

/* Is the sample at radius r, display angle a (deg) about the source on light g leaves
 * out? Another source's DC spot; with LEAVE_DC_AND_ORDERS its orders too, swept over the
 * whole period (the start angle is not known yet): the recovery's own masks
 * (other_light.c). */
static int left_out(const ring_geom *g, double r, double a)
{
    if (g->leave == LEAVE_NONE || g->nol == 0)
        return 0;
    int code = sci_on_other_light(g->ol, g->nol, g->x + r * cos(a * DEG), g->y - r * sin(a * DEG), 0.0, g->period,
                                  g->period);
    return code && (g->leave == LEAVE_DC_AND_ORDERS || MASK_CODE_IS_DC(code));
}

/* The mean radius and lobe-0 angle of the calibrated lobes. */
static int lobe_geometry(const sc_psf *psf, double *rpk, double *a0)
{
    double r = 0;
    int n = 0, qref = -1;
    for (size_t q = 0; q < psf->lobe_count && q < 4; q++)
        if (psf->lobe_measured[q]) {
            r += psf->lobe_radius_px[q];
            n++;
            if (qref < 0)
                qref = (int)q;
        }
    if (!n || !(psf->period_deg > 0))
        return 0;
    *rpk = r / n;
    *a0 = psf->lobe_angle_deg[qref] - (double)qref * psf->period_deg;
    return 1;
}

/* Folded profile: out[i * n + j] = the least, over the quadrants on the sensor, of the
 * background-subtracted frame at radius r0 + i dr and angle a0 + q P + j P / n; NaN where
 * no quadrant is on it. Light that is not 90 deg periodic (another source's DC spot or
 * arcs crossing this ring) shows in one quadrant only and is suppressed where another
 * quadrant is on the sensor. Where only one is (a lamp near a corner, one lobe on the
 * sensor), nothing suppresses it: the other sources' light g leaves out (the recovery's
 * masks) is left out there, NaN with held 1 (when held is not NULL). */
static sc_status folded(const sc_image *frame, const ring_geom *g, double r0, double dr, size_t nr,
                        size_t n, double *out, unsigned char *held, sc_error *err)
{
    size_t nfull = 4 * n;
    double *buf = malloc(nr * nfull * sizeof *buf);
    unsigned char *valid = malloc(nr * nfull);
    if (!buf || !valid) {
        free(buf);
        free(valid);
        return sc_error_set(err, SC_ERR_NOMEM, "out of memory");
    }
    sci_polar_resample(frame, g->x, g->y, r0, dr, nr, g->a0, g->period / (double)n, nfull, buf, valid);
    for (size_t i = 0; i < nr; i++)
        for (size_t j = 0; j < n; j++) {
            double m = INFINITY;
            size_t on = 0, q1 = 0;
            for (size_t q = 0; q < 4; q++) {
                size_t k = i * nfull + q * n + j;
                if (valid[k]) {
                    on++;
                    q1 = q;
                    m = fmin(m, buf[k] - g->bg);
                }
            }
            /* one quadrant alone: nothing to suppress another lamp's light by */
            int out_of_it = on == 1 && left_out(g, r0 + (double)i * dr,
                                                g->a0 + (double)(q1 * n + j) * g->period / (double)n);
            out[i * n + j] = isfinite(m) && !out_of_it ? m : NAN;
            if (held)
                held[i * n + j] = out_of_it;
        }
    free(buf);
    free(valid);
    return SC_OK;
}

/* Radius of the lobe ring between r0 and r0 + (nr - 1) dr: the peak of the folded
 * profile's mean over angle, averaged over the lobe's radial width (width_px: a broad
 * band is found as surely as the recovery, which reads all its radii), parabola-refined;
 * 0 when the peak is at the band's edge or does not stand 5 sigma (of that mean) out of
 * the band's lowest level. */
static sc_status ring_radius(const sc_image *frame, const ring_geom *g, double r0, double dr,
                             size_t nr, double sigma, double width_px, double *radius, sc_error *err)
{
    const size_t n = 180; /* 0.5 deg over the period: arcs are wide, a ring is found */
    *radius = 0;
    double *f = malloc(nr * n * sizeof *f), *m = malloc(nr * sizeof *m), *a = malloc(nr * sizeof *a);
    if (!f || !m || !a) {
        free(f);
        free(m);
        free(a);
        return sc_error_set(err, SC_ERR_NOMEM, "out of memory");
    }
    sc_status st = folded(frame, g, r0, dr, nr, n, f, NULL, err);
    for (size_t i = 0; i < nr && !st; i++) {
        double s = 0;
        size_t c = 0;
        for (size_t j = 0; j < n; j++)
            if (!isnan(f[i * n + j])) {
                s += f[i * n + j];
                c++;
            }
        m[i] = c >= n / 4 ? s / (double)c : NAN;
    }
    long half = (long)fmax(0.0, floor(0.5 * width_px / dr));
    size_t ipk = 0;
    double lo = INFINITY;
    int any = 0;
    for (size_t i = 0; i < nr && !st; i++) {
        double s = 0;
        long c = 0;
        for (long k = (long)i - half; k <= (long)i + half; k++)
            if (k >= 0 && k < (long)nr && !isnan(m[k])) {
                s += m[k];
                c++;
            }
        a[i] = c == 2 * half + 1 ? s / (double)c : NAN;
        if (isnan(a[i]))
            continue;
        if (!any || a[i] > a[ipk])
            ipk = i;
        lo = fmin(lo, a[i]);
        any = 1;
    }
    double noise = 5.0 * sigma / sqrt((double)n * fmax(1.0, (double)(2 * half + 1) * dr));
    if (!st && any && ipk > 0 && ipk + 1 < nr && !isnan(a[ipk - 1]) && !isnan(a[ipk + 1]) &&
        a[ipk] - lo > noise) {
        double c = a[ipk - 1] - 2 * a[ipk] + a[ipk + 1];
        double frac = c < 0 ? fmax(-0.5, fmin(0.5, 0.5 * (a[ipk - 1] - a[ipk + 1]) / c)) : 0;
        *radius = r0 + ((double)ipk + frac) * dr;
    }
    free(f);
    free(m);
    free(a);
    return st;
}

/* Fills the NaN entries of the circular profile p (n, some known) linearly between the
 * nearest known entries either side. */
static void bridge_unknown(double *p, size_t n)
{
    size_t first = n;
    for (size_t j = 0; j < n && first == n; j++)
        if (!isnan(p[j]))
            first = j;
    if (first == n)
        return;
    for (size_t k = 1; k <= n; k++) {
        size_t j = (first + k) % n;
        if (!isnan(p[j]))
            continue;
        size_t a = (j + n - 1) % n, len = 0; /* p[a] known: filled or known before */
        while (len < n && isnan(p[(j + len) % n]))
            len++;
        double va = p[a], vb = p[(j + len) % n];
        for (size_t t = 0; t < len; t++)
            p[(j + t) % n] = va + (vb - va) * (double)(t + 1) / (double)(len + 1);
    }
}

/* Lit arc at radius r (5 radii about it, 1 px of arc a step); *unknown set when the
 * other light g leaves out left under half the period to read. */
static sc_status lit_arc(const sc_image *frame, const ring_geom *g, double r, double sigma,
                         sc_arc_facts *out, int *unknown, sc_error *err)
{
    *unknown = 0;
    const size_t nr = 5;
    size_t n = (size_t)lround(g->period * DEG * r);
    if (n < 16)
        n = 16;
    double d = g->period / (double)n;
    out->step_deg = d;
    out->lit_arc_deg = 0;
    out->fills_period = 0;
    out->longest_dark_deg = 0;
    double *f = malloc(nr * n * sizeof *f), *p = malloc(n * sizeof *p);
    unsigned char *dark = malloc(n), *held = malloc(nr * n);
    sc_status st = (!f || !p || !dark || !held) ? sc_error_set(err, SC_ERR_NOMEM, "out of memory")
                                                : folded(frame, g, r - 2.0, 1.0, nr, n, f, held, err);
    if (st)
        goto done;
    size_t known = 0;
    for (size_t j = 0; j < n; j++) {
        double s = 0;
        size_t c = 0;
        int on_other = 0;
        for (size_t i = 0; i < nr; i++) {
            if (!isnan(f[i * n + j])) {
                s += f[i * n + j];
                c++;
            }
            on_other |= held[i * n + j];
        }
        /* off the sensor: dark; wholly on other light: neither lit nor dark (NaN) */
        p[j] = c ? s / (double)c : on_other ? NAN : 0;
        known += !isnan(p[j]);
    }
    /* The unknown bins are bridged from the known ones either side; with under half the
     * period known, nothing is said. */
    if (2 * known < n) {
        *unknown = 1;
        goto done;
    }
    bridge_unknown(p, n);
    /* The bright level: the largest 3-sample mean (a single noisy sample is not it). */
    double bright = -INFINITY;
    for (size_t j = 0; j < n; j++)
        bright = fmax(bright, (p[(j + n - 1) % n] + p[j] + p[(j + 1) % n]) / 3.0);
    /* An arc fainter than 5 sigma a sample cannot be measured: say nothing about it. */
    if (!(bright > 5.0 * sigma))
        goto done;
    double level = 0.5 * bright;
    size_t ndark = 0;
    for (size_t j = 0; j < n; j++)
        ndark += dark[j] = p[j] < level;
    if (ndark == 0) {
        out->fills_period = 1;
        out->lit_arc_deg = g->period;
        goto done;
    }
    /* The gap: the longest circular dark run. */
    size_t gst = 0, glen = 0;
    for (size_t j = 0; j < n; j++) {
        if (!dark[j] || dark[(j + n - 1) % n])
            continue; /* runs start after a lit sample */
        size_t len = 0;
        while (len < n && dark[(j + len) % n])
            len++;
        if (len > glen) {
            glen = len;
            gst = j;
        }
    }
    size_t last = (gst + glen - 1) % n, before = (gst + n - 1) % n, after = (last + 1) % n;
    double x_fall = (double)gst - 1.0 + (p[before] - level) / fmax(p[before] - p[gst], 1e-300);
    double x_rise = (double)(gst + glen - 1) + (level - p[last]) / fmax(p[after] - p[last], 1e-300);
    double gap = fmax(0.0, x_rise - x_fall);
    out->lit_arc_deg = fmax(0.0, ((double)n - gap) * d);
    /* Off phases inside the arc: the longest other dark run. */
    size_t run = 0, best = 0;
    for (size_t k = 1; k <= n - glen; k++) {
        size_t j = (last + k) % n;
        run = dark[j] ? run + 1 : 0;
        best = run > best ? run : best;
    }
    out->longest_dark_deg = (double)best * d;
done:
    free(f);
    free(p);
    free(dark);
    free(held);
    return st;
}

/* The arc facts with the light of nol other sources ol left out: their DC spots from the
 * ring's radius, their DC spots and orders from the lit arc (only their DC spots where
 * that leaves under half the period: two lamps of one colour close by share their rings). */
static sc_status arc_facts(const sc_image *frame, const sc_psf *psf, double x, double y, double background,
                           double sigma, const sci_other_light *ol, size_t nol, sc_arc_facts *out, sc_error *err)
{
    memset(out, 0, sizeof *out);
    double rpk, a0;
    if (!lobe_geometry(psf, &rpk, &a0))
        return SC_OK;
    ring_geom g = {x, y, a0, psf->period_deg, background, ol, nol, LEAVE_DC};
    /* Near the calibration's radius first (cheap); the wide band only when not there. */
    /* Radial steps of a quarter of the tolerance (the parabola then places the peak to a
     * small fraction of it), at least 0.5 px for narrow lobes. */
    double tol = sc_lobe_radius_tolerance_px(psf), half = fmax(16.0, 4.0 * tol);
    double step = fmax(0.5, 0.25 * tol), width = 2.0 * (tol - 1.5); /* the radial FWHM */
    sc_status st = ring_radius(frame, &g, rpk - half, step, (size_t)(2.0 * half / step) + 1, sigma,
                               width, &out->radius_px, err);
    if (!st && !(out->radius_px > 0)) {
        /* the averaging window needs half a lobe width beyond each end */
        double r0 = fmax(1.0, 0.5 * rpk - width), r1 = 1.35 * rpk + width;
        st = ring_radius(frame, &g, r0, 1.0, (size_t)(r1 - r0) + 1, sigma, width, &out->radius_px, err);
    }
    if (st)
        return st;
    /* The arc is read where the frame's ring is, or at the calibration's radius. */
    double r = out->radius_px > 0 ? out->radius_px : rpk;
    double keep = out->radius_px;
    int unknown;
    g.leave = LEAVE_DC_AND_ORDERS;
    st = lit_arc(frame, &g, r, sigma, out, &unknown, err);
    if (!st && unknown) {
        g.leave = LEAVE_DC;
        st = lit_arc(frame, &g, r, sigma, out, &unknown, err);
    }
    out->radius_px = keep;
    return st;
}

sc_status sc_arc_facts_measure(const sc_image *frame, const sc_psf *psf, double x, double y,
                               double background, double sigma, sc_arc_facts *out, sc_error *err)
{
    return arc_facts(frame, psf, x, y, background, sigma, NULL, 0, out, err);
}

sc_status sc_frame_check_source(const sc_image *frame, const sc_psf *psf, double x, double y,
                                const sc_rotation *rot, int start_given, double background,
                                double sigma, sc_error *err)
{
    return sci_frame_check_source_among(frame, psf, x, y, rot, start_given, background, sigma, NULL, NULL, 0, err);
}

sc_status sci_frame_check_source_among(const sc_image *frame, const sc_psf *psf, double x, double y,
                                       const sc_rotation *rot, int start_given, double background, double sigma,
                                       const sc_calibration *cal, const sc_point *others, size_t n_others,
                                       sc_error *err)
{
    double rpk, a0;
    if (!lobe_geometry(psf, &rpk, &a0))
        return SC_OK;
    size_t nol = 0;
    sci_other_light *ol = cal && n_others ? sci_other_lights(cal, others, n_others, x, y, &nol) : NULL;
    if (cal && n_others && !ol)
        return sc_error_set(err, SC_ERR_NOMEM, "out of memory");
    sc_arc_facts f;
    sc_status st = arc_facts(frame, psf, x, y, background, sigma, ol, nol, &f, err);
    free(ol);
    if (st)
        return st;
    const double P = psf->period_deg, W = psf->angular_fwhm_deg, S = sc_rotation_sweep_deg(rot);
    const double d = f.step_deg, A = f.lit_arc_deg, E = rot->exposure_s, R = rot->rpm;
    const double stationary = 3.0 * W + 2.0 * d, tol = W + 2.0 * d + 0.03 * fmin(S, P);
    const double e_fit_ms = P / (6.0 * R) * 1e3;
    double rtol = sc_lobe_radius_tolerance_px(psf);
    int radius_ok = f.radius_px > 0 && fabs(f.radius_px - rpk) <= rtol;
    /* Stationary lobes in the frame: spots where arcs of S deg should be. */
    if (A > 0 && A <= stationary && S > stationary + tol)
        return sc_error_set(err, SC_ERR_INVALID,
                            "the lobes in the frame are stationary (lit over %.2f "
                            "deg, like the calibration's %.2f deg wide spots) where --rpm %g and "
                            "--exposure %g ms sweep %.4g deg: this looks like a calibration image, "
                            "not a frame taken while the grating spun (swapped the frame and --psf?), "
                            "or the light is not a point source",
                            A, W, R, E * 1e3, S);
    if (!radius_ok)
        return sc_lobe_radius_check(rpk, f.radius_px, rtol, err);
    /* A dark run inside the arc half as long as the gap: the gap might be an off phase. */
    int gap_sure = f.fills_period || f.longest_dark_deg < 0.5 * (P - A);
    if (S > P) {
        /* Past the period the arcs overlap (brighter where they do), so an arc measured
         * there is named only when a sure gap bounds it. */
        char arcs[96] = "the arcs in the frame show no gap between the sweep's ends";
        if (!(A > 0))
            snprintf(arcs, sizeof arcs, "no arc stands out of the noise to check them against");
        else if (!f.fills_period && gap_sure)
            snprintf(arcs, sizeof arcs, "the arcs in the frame span %.2f deg", A);
        return sc_error_set(err, SC_ERR_INVALID,
                            "--rpm %g and --exposure %g ms sweep %.4g deg, past the PSF's %.0f deg "
                            "period, where the lobes overlap themselves and the exposure's start and "
                            "end cannot be told apart; %s: check both options (a number without a "
                            "unit is seconds or rpm); at %g rpm the largest exposure that fits is "
                            "%.4g ms", R, E * 1e3, S, P, arcs, R, e_fit_ms);
    }
    if (!(A > 0))
        return SC_OK; /* no arc to measure: the recovery's own notes tell */
    if (gap_sure && A > S + tol)
        return sc_error_set(err, SC_ERR_INVALID,
                            "--rpm %g and --exposure %g ms sweep %.4g deg, but the arcs in the frame "
                            "span %.2f deg (tolerance %.2f deg): check both options (the grating turns "
                            "%.4g times faster, or the exposure is that much longer, than they say)",
                            R, E * 1e3, S, A, tol, A / S);
    double short_tol = tol + 2.0 * f.longest_dark_deg;
    if (!start_given && A < S - short_tol)
        return sc_error_set(err, SC_ERR_INVALID,
                            "--rpm %g and --exposure %g ms sweep %.4g deg, but the arcs in the frame "
                            "span %.2f deg (tolerance %.2f deg): check both options; if the light was "
                            "off for part of the exposure (a flash, a slow PWM), give --start-angle "
                            "to place the sweep", R, E * 1e3, S, A, short_tol);
    return SC_OK;
}
