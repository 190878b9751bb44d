/* A faint lobe found by the grating's structure (issue 12 point 6): summed along its ray.
 *
 * The coarse search (psf_lobes.c) reads a lobe as the mean of 9 half-degree bins about its
 * direction; at the lobes' radius (~1100 px on the white40k_cw rig) a bin is 10 px of arc
 * and the lobe 2-3 px wide, so that mean holds a ninth of the lobe's light: with the
 * brightest lobe pixel at 5 sigma of its own noise it missed the lobe on 3 of 12
 * calibration images, which were refused. The star test has already put the lobes on the
 * lattice's rays at one radius (psf_star.c): here the pixels along the ray, over the
 * star's band, are summed in columns one px apart across it (the lobe is radial: every
 * wavelength lands on the ray), and the best pair of adjacent columns is the statistic,
 * over the noise of its pixels. The same statistic on control rays off the lattice (no
 * first order lies there at these radii: the cross orders are at ~1.4 r, the (2, 1) ones
 * at ~2.2 r) is the image's own null, so a structured background cannot pass as a lobe. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "internal/calib_internal.h"

/* Columns either side of the ray (px): a lattice angle off by 0.15 deg at 1100 px. */
#define MATCH_HALF_COLUMNS 3
/* Control rays, this many degrees apart either side of the ray, MATCH_CONTROLS each side. */
#define MATCH_CONTROL_STEP_DEG 4.0
#define MATCH_CONTROLS 9
/* A lobe: its statistic this many sigmas of its pixels' noise, and this many of the
 * control rays' spread over their mean (the best of 2 x MATCH_HALF_COLUMNS pairs of
 * pure noise averages ~1.3 with a spread ~0.6: 6 sigmas, 1e-9 a ray for white noise). */
#define MATCH_MIN_Z 6.0
#define MATCH_NULL_SIGMAS 6.0
/* The radial profile's smoothing half-width (px) and its extent's threshold (sigmas of
 * the smoothed profile's noise) and bridged gap (px). */
#define MATCH_SMOOTH_PX 3
#define MATCH_EXTENT_SIGMAS 3.0
#define MATCH_EXTENT_GAP_PX 8

/* The column sums of the ray at display angle phi over radii [ra, rb] (nearest pixels:
 * their noise stays independent), less bg, other sources' light and off-image pixels left
 * out; the best adjacent pair's statistic and its first column. */
static double ray_statistic(const sc_image *work, double bg, const unsigned char *others, double cx, double cy,
                            double phi_deg, double ra, double rb, double sigma, int *col)
{
    enum { NC = 2 * MATCH_HALF_COLUMNS + 1 };
    double S[NC] = {0}, N[NC] = {0};
    double a = phi_deg * M_PI / 180.0, ca = cos(a), sa = sin(a);
    for (double r = ra; r <= rb; r += 1.0)
        for (int t = -MATCH_HALF_COLUMNS; t <= MATCH_HALF_COLUMNS; t++) {
            long x = lround(cx + r * ca + t * sa), y = lround(cy - r * sa + t * ca);
            if (x < 0 || y < 0 || x >= (long)work->width || y >= (long)work->height)
                continue;
            size_t i = (size_t)y * work->width + (size_t)x;
            if (others && others[i])
                continue;
            S[t + MATCH_HALF_COLUMNS] += work->data[i] - bg;
            N[t + MATCH_HALF_COLUMNS] += 1;
        }
    double best = -INFINITY;
    *col = 0;
    for (int c = 0; c + 1 < NC; c++) {
        double n = N[c] + N[c + 1];
        if (n < 1)
            continue;
        double z = (S[c] + S[c + 1]) / (sigma * sqrt(n));
        if (z > best) {
            best = z;
            *col = c - MATCH_HALF_COLUMNS;
        }
    }
    return best;
}

/* The statistic of the control rays off the lattice, 2 * MATCH_CONTROLS of them: the
 * null distribution a real lobe must stand out of. Returns the number of finite ones. */
static int control_statistics(const sc_image *work, double bg, const unsigned char *others, double cx, double cy,
                              double phi_deg, double ra, double rb, double sigma, double *mean, double *sd)
{
    double s1 = 0, s2 = 0;
    int nc = 0;
    for (int k = 1; k <= MATCH_CONTROLS; k++)
        for (int sgn = -1; sgn <= 1; sgn += 2) {
            int cc;
            double z = ray_statistic(work, bg, others, cx, cy, phi_deg + sgn * k * MATCH_CONTROL_STEP_DEG, ra, rb,
                                     sigma, &cc);
            if (!isfinite(z))
                continue;
            s1 += z;
            s2 += z * z;
            nc++;
        }
    if (nc > 0) {
        *mean = s1 / nc;
        *sd = sqrt(fmax(s2 / nc - *mean * *mean, 0));
    }
    return nc;
}

/* The radial profile P of the pair of columns col, col + 1 along the ray, from r0 one
 * pixel a step; v[i] says both columns' pixels were on the sensor and unmasked. */
static void column_profile(const sc_image *work, double bg, const unsigned char *others, double cx, double cy,
                           double phi_deg, int col, double r0, size_t nr, double *P, unsigned char *v)
{
    double a = phi_deg * M_PI / 180.0, ca = cos(a), sa = sin(a);
    for (size_t i = 0; i < nr; i++) {
        double r = r0 + (double)i;
        int n = 0;
        for (int t = col; t <= col + 1; t++) {
            long x = lround(cx + r * ca + t * sa), y = lround(cy - r * sa + t * ca);
            if (x < 0 || y < 0 || x >= (long)work->width || y >= (long)work->height)
                continue;
            size_t j = (size_t)y * work->width + (size_t)x;
            if (others && others[j])
                continue;
            P[i] += work->data[j] - bg;
            n++;
        }
        v[i] = n == 2;
        P[i] = n ? P[i] / n : 0;
    }
}

/* P smoothed over MATCH_SMOOTH_PX either side into Q; returns the index of Q's peak
 * inside the band [ra, rb]. */
static size_t smoothed_peak(const double *P, const unsigned char *v, size_t nr, double r0, double ra, double rb,
                            double *Q)
{
    double best = -INFINITY;
    size_t ib = 0;
    for (size_t i = 0; i < nr; i++) {
        double s = 0;
        int n = 0;
        for (long d = -MATCH_SMOOTH_PX; d <= MATCH_SMOOTH_PX; d++) {
            long j = (long)i + d;
            if (j >= 0 && j < (long)nr && v[j]) {
                s += P[j];
                n++;
            }
        }
        Q[i] = n ? s / n : 0;
        double r = r0 + (double)i;
        if (r >= ra && r <= rb && v[i] && Q[i] > best) {
            best = Q[i];
            ib = i;
        }
    }
    return ib;
}

/* The lobe's extent either side of the peak ib: the last samples over thr before a gap
 * of more than MATCH_EXTENT_GAP_PX. */
static void profile_extent(const double *Q, const unsigned char *v, size_t nr, size_t ib, double thr, size_t *lo,
                           size_t *hi)
{
    *lo = ib;
    *hi = ib;
    for (size_t i = ib, gap = 0; i-- > 0;) {
        if (v[i] && Q[i] > thr) {
            *lo = i;
            gap = 0;
        } else if (++gap > MATCH_EXTENT_GAP_PX) {
            break;
        }
    }
    for (size_t i = ib + 1, gap = 0; i < nr; i++) {
        if (v[i] && Q[i] > thr) {
            *hi = i;
            gap = 0;
        } else if (++gap > MATCH_EXTENT_GAP_PX) {
            break;
        }
    }
}

int sci_lobe_match(const sc_image *work, double bg, const unsigned char *others, double cx, double cy,
                   double phi_deg, double ra, double rb, double sigma, sci_lobe_matched *out)
{
    memset(out, 0, sizeof *out);
    if (!(rb > ra + 2) || !(sigma > 0))
        return 0;
    int col;
    out->z = ray_statistic(work, bg, others, cx, cy, phi_deg, ra, rb, sigma, &col);
    int nc = control_statistics(work, bg, others, cx, cy, phi_deg, ra, rb, sigma, &out->null_mean, &out->null_sd);
    if (!isfinite(out->z) || nc < 4)
        return 0;
    out->present = out->z >= MATCH_MIN_Z && out->z >= out->null_mean + MATCH_NULL_SIGMAS * out->null_sd;
    if (!out->present)
        return 1;
    /* the radial profile of the best pair of columns, smoothed: its peak and extent */
    double r0 = 0.55 * ra, r1 = 1.75 * rb;
    size_t nr = (size_t)(r1 - r0) + 1;
    double *P = calloc(nr, sizeof *P), *Q = calloc(nr, sizeof *Q);
    unsigned char *v = calloc(nr, 1);
    if (!P || !Q || !v) {
        free(P);
        free(Q);
        free(v);
        out->present = 0;
        return 0;
    }
    column_profile(work, bg, others, cx, cy, phi_deg, col, r0, nr, P, v);
    size_t ib = smoothed_peak(P, v, nr, r0, ra, rb, Q), lo, hi;
    double thr = MATCH_EXTENT_SIGMAS * sigma / sqrt(2.0 * (2 * MATCH_SMOOTH_PX + 1));
    profile_extent(Q, v, nr, ib, thr, &lo, &hi);
    out->column_px = col + 0.5;
    out->r_peak_px = r0 + (double)ib;
    out->r_lo_px = r0 + (double)lo;
    out->r_hi_px = r0 + (double)hi;
    free(P);
    free(Q);
    free(v);
    return 1;
}
