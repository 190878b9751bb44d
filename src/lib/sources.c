/* Finding the point sources of a frame.
 *
 * By default they are the calibration's own sources (the same rig: a source may have moved
 * a few px; each is re-centroided on the frame). Frame-only detection, when asked for or
 * when no calibrated source is seen, takes the compact spots above the detection threshold,
 * brightest first, and keeps one only if its star is there: arcs 90 deg apart at one
 * radius (the lattice of the grating, swept). Arc fragments, streaks and spots cut by the
 * image edge are never sources. */
#include <spincam/consistency.h>
#include <spincam/solve1d.h>

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "internal/calib_internal.h"
#include "internal/polar.h"
#include "internal/alloc_large.h"

#define MAX_SOURCES 32
#define MAX_PEAKS 4096
#define MAX_STAR_TESTS 64
#define STAR_NPHI 720 /* 0.5 deg bins around the circle */

void sc_source_options_init(sc_source_options *o)
{
    o->frame_only = 0;
    o->max_shift_px = 6.0;
}

static int in_lobe_bands(const sc_psf *psf, double dx, double dy)
{
    double r = hypot(dx, dy);
    /* first orders sweep the band [r_min, r_max]; second orders lie ~1.4x and 2x out */
    return (r >= psf->r_min_px - 8 && r <= psf->r_max_px + 8) ||
           (r >= 1.3 * psf->r_min_px && r <= 2.2 * psf->r_max_px);
}

/* Axis ratio (>= 1) of the pixels above half the peak within +-win px of (px, py): a DC
 * spot is round, a lobe streak or an arc is long. */
static double elongation(const sc_image *img, size_t px, size_t py, double bg, long win)
{
    double half = bg + 0.5 * (img->data[py * img->width + px] - bg);
    double sw = 0, sx = 0, sy = 0, sxx = 0, syy = 0, sxy = 0;
    for (long y = (long)py - win; y <= (long)py + win; y++)
        for (long x = (long)px - win; x <= (long)px + win; x++) {
            if (x < 0 || y < 0 || x >= (long)img->width || y >= (long)img->height)
                continue;
            double v = img->data[(size_t)y * img->width + (size_t)x];
            if (!(v > half))
                continue;
            double dx = (double)(x - (long)px), dy = (double)(y - (long)py);
            sw += 1;
            sx += dx;
            sy += dy;
            sxx += dx * dx;
            syy += dy * dy;
            sxy += dx * dy;
        }
    if (sw < 3)
        return 1.0;
    double mx = sx / sw, my = sy / sw;
    double a = sxx / sw - mx * mx + 1.0 / 12, c = syy / sw - my * my + 1.0 / 12, b = sxy / sw - mx * my;
    double t = 0.5 * (a + c), d = sqrt(fmax(0.25 * (a - c) * (a - c) + b * b, 0));
    return sqrt((t + d) / fmax(t - d, 1e-12));
}

/* The brightest pixel of the annulus [r0, r1] about (cx, cy), minus bg: an arc carries on
 * past a fragment of it, while the light around a DC spot falls away. */
static double annulus_max(const sc_image *img, double bg, double cx, double cy, double r0, double r1)
{
    double m = -INFINITY;
    for (long y = (long)floor(cy - r1); y <= (long)ceil(cy + r1); y++)
        for (long x = (long)floor(cx - r1); x <= (long)ceil(cx + r1); x++) {
            if (x < 0 || y < 0 || x >= (long)img->width || y >= (long)img->height)
                continue;
            double d = hypot((double)x - cx, (double)y - cy);
            if (d >= r0 && d <= r1)
                m = fmax(m, img->data[(size_t)y * img->width + (size_t)x] - bg);
        }
    return m;
}

/* The brightest light of the source at (ax, ay) on its ring through (cx, cy), away from
 * the candidate there (beyond `keep` px of it): the level of its arcs at that radius. */
static double arc_level(const sc_image *frame, double bg, double ax, double ay, double cx, double cy, double keep)
{
    double r = hypot(cx - ax, cy - ay), m = 0, v;
    size_t steps = (size_t)ceil(2.0 * M_PI * r);
    for (size_t k = 0; k < steps; k++) {
        double a = 2.0 * M_PI * (double)k / (double)steps;
        double x = ax + r * cos(a), y = ay - r * sin(a);
        if (hypot(x - cx, y - cy) <= keep || !sci_polar_sample_point(frame, x, y, &v))
            continue;
        m = fmax(m, v - bg);
    }
    return m;
}

/* The frame's star of a candidate DC spot: for radii r_lo..r_hi (2 px steps), the
 * angular profile folded onto 90 deg by its dimmest quarter (min over the four 90-deg
 * rotations, on-image samples only), averaged over the quarter. A DC spot's four arcs
 * are the same arc turned by 90 deg, so its best radius lights all quarters at once;
 * an arc fragment sees its source's DC spot and other light in one quarter only. */
static sc_status frame_star(const sc_image *frame, double bg, double cx, double cy, double r_lo, double r_hi,
                            double *level, double *radius, double *quality, sc_error *err)
{
    *level = 0;
    *radius = 0;
    *quality = 0;
    double *ring = malloc(STAR_NPHI * sizeof *ring);
    unsigned char *ok = malloc(STAR_NPHI);
    if (!ring || !ok) {
        free(ring);
        free(ok);
        return sc_error_set(err, SC_ERR_NOMEM, "out of memory");
    }
    double best = -INFINITY, best2 = -INFINITY, r2 = 0, q2 = 0;
    for (double r = r_lo; r <= r_hi; r += 2.0) {
        if (sci_polar_resample(frame, cx, cy, r, 1.0, 1, 0.0, 360.0 / STAR_NPHI, STAR_NPHI, ring, ok) == 0)
            continue;
        double s = 0, s2 = 0, sm = 0;
        size_t c = 0, c2 = 0;
        for (size_t j = 0; j < STAR_NPHI / 4; j++) {
            double m = INFINITY, mean = 0;
            int lit = 0;
            for (size_t k = 0; k < 4; k++) {
                size_t q = j + k * (STAR_NPHI / 4);
                if (ok[q]) {
                    m = fmin(m, ring[q] - bg);
                    mean += ring[q] - bg;
                    lit++;
                }
            }
            if (lit) {
                s += m;
                c++;
            }
            if (lit >= 2) {
                s2 += m;
                sm += mean / lit;
                c2++;
            }
        }
        /* Where two quarters or more are on the image their likeness is the evidence;
         * a radius with one quarter only (near a corner) is the fallback. */
        if (c2 >= STAR_NPHI / 16 && s2 / (double)c2 > best2) {
            best2 = s2 / (double)c2;
            r2 = r;
            q2 = sm > 0 ? s2 / sm : 0;
        }
        if (c >= STAR_NPHI / 16 && s / (double)c > best) {
            best = s / (double)c;
            *radius = r;
        }
    }
    /* the single-quarter reading wins where it is far brighter (the arcs near a corner
     * are where only one quarter is on the image) */
    if (isfinite(best2) && best2 > 0 && q2 > 0.5 && !(best > 2.0 * best2)) {
        best = best2;
        *radius = r2;
        *quality = q2;
    } else {
        *quality = -1;
    }
    *level = isfinite(best) ? best : 0;
    free(ring);
    free(ok);
    return SC_OK;
}

static sc_status sources_find_noted(const sc_image *frame, const sc_calibration *cal, sc_point **points,
                                 size_t *count, sc_notes *notes, sc_error *err)
{
    *points = NULL;
    *count = 0;
    if (!cal || cal->count == 0)
        return sc_error_set(err, SC_ERR_INVALID, "no calibration");
    double bg, sigma;
    sc_status st = sc_calibration_check_frame_size(cal, frame, err);
    if (!st)
        st = sci_image_background(frame, &bg, &sigma, err);
    if (st)
        return st;
    size_t w = frame->width, h = frame->height, n = w * h;
    const float *d = frame->data;
    float maxv = -INFINITY;
    for (size_t i = 0; i < n; i++)
        if (d[i] > maxv)
            maxv = d[i];
    double floor_sigma = fmax(sigma, 1e-6 * fabs(maxv - bg) + 1e-30);
    float thr = (float)(bg + 30.0 * floor_sigma);
    /* Arcs of a colour the calibration lacks sit at its radii scaled by the wavelength
     * ratio: visible light spans under a factor 2. */
    double r_lo = INFINITY, r_hi = 0;
    for (size_t s = 0; s < cal->count; s++) {
        r_lo = fmin(r_lo, cal->psfs[s].r_min_px);
        r_hi = fmax(r_hi, cal->psfs[s].r_max_px);
    }
    r_lo = fmax(8.0, 0.5 * r_lo);
    r_hi = 2.0 * r_hi;
    sci_peak *pk = NULL;
    size_t np = 0;
    if ((st = sci_image_local_maxima(frame, thr, &pk, &np, err)))
        return st;
    sc_point *pts = calloc(MAX_SOURCES, sizeof *pts);
    unsigned char *seen = sci_calloc_large(n, 1); /* pixels of spots already handled */
    if (!pts || !seen) {
        free(pk);
        free(pts);
        free(seen);
        return sc_error_set(err, SC_ERR_NOMEM, "out of memory");
    }
    size_t found = 0, on_arcs = 0, at_edge = 0, streaks = 0, starless = 0, tests = 0;
    for (size_t c = 0; c < np && c < MAX_PEAKS && found < MAX_SOURCES; c++) {
        size_t px = pk[c].i % w, py = pk[c].i / w;
        if (seen[pk[c].i])
            continue;
        double cx, cy, hr;
        sci_spot_centroid(frame, px, py, bg, &cx, &cy, &hr);
        double rr = 3.0 * hr + 6.0;
        for (long yy = (long)floor((double)py - rr); yy <= (long)ceil((double)py + rr); yy++)
            for (long xx = (long)floor((double)px - rr); xx <= (long)ceil((double)px + rr); xx++)
                if (xx >= 0 && yy >= 0 && xx < (long)w && yy < (long)h &&
                    (xx - (long)px) * (xx - (long)px) + (yy - (long)py) * (yy - (long)py) <= rr * rr)
                    seen[(size_t)yy * w + (size_t)xx] = 1;
        /* A DC spot is compact; a clipped one may be a wide plateau. */
        int clipped = pk[c].v >= maxv;
        if (hr > (clipped ? 60.0 : 20.0)) {
            streaks++;
            continue;
        }
        /* Cut by the image edge: no centre to trust, and most often a streak leaving it. */
        double edge = fmin(fmin(cx, cy), fmin((double)w - 1 - cx, (double)h - 1 - cy));
        if (edge < hr + 3.0) {
            at_edge++;
            continue;
        }
        if (elongation(frame, px, py, bg, (long)ceil(2.0 * hr + 3.0)) > 2.0) {
            streaks++;
            continue;
        }
        double peak = pk[c].v - bg;
        /* An arc fragment's light carries on around it: a DC spot stands alone. */
        if (annulus_max(frame, bg, cx, cy, 2.0 * hr + 4.0, 2.0 * hr + 8.0) > 0.5 * peak) {
            on_arcs++;
            continue;
        }
        /* Light on the lobe bands of a source already found is its arcs, unless it is a
         * spot far brighter than they are there. */
        int lobe = 0;
        double arc = 0;
        for (size_t s2 = 0; s2 < found; s2++) {
            const sc_psf *psf = sc_calibration_for(cal, pts[s2].x, pts[s2].y);
            if (in_lobe_bands(psf, cx - pts[s2].x, cy - pts[s2].y)) {
                lobe = 1;
                arc = fmax(arc, arc_level(frame, bg, pts[s2].x, pts[s2].y, cx, cy, rr));
            }
        }
        double level, radius, quality;
        if (tests == MAX_STAR_TESTS)
            break;
        tests++;
        if ((st = frame_star(frame, bg, cx, cy, r_lo, r_hi, &level, &radius, &quality, err))) {
            free(pk);
            free(pts);
            free(seen);
            return st;
        }
        /* its arcs lit over the noise (a mean of ~180 minima of 4), dimmer than it, and
         * alike in every quarter on the image. A clipped spot's true peak is unknown: a
         * bright white LED's swept arcs reach 62 % of the clipped level of its DC spot
         * (which was then rejected and an arc fragment near the image edge taken for the
         * source), so only arcs clipped as well say it is no DC spot. */
        int star = level > 2.0 * floor_sigma && level < (clipped ? 0.98 : 0.5) * peak &&
                   (quality < 0 || quality > 0.5);
        /* On another source's arcs: a DC spot there outshines them (steady light in a few
         * pixels), a fragment of them is as bright as they are. A clipped spot's true peak
         * is unknown: with its star, only arcs clipped as well say it is theirs (scene (f)
         * of test_acc_multi: a red LED's clipped DC spot, 4074 DN, on a green LED's arcs,
         * 2294 DN at their brightest there, was taken for a fragment of them). */
        int outshines = clipped ? arc < 0.98 * peak : peak > 3.0 * arc;
        if (lobe && !(star && outshines)) {
            on_arcs++;
            continue;
        }
        if (!star) {
            starless++;
            continue;
        }
        pts[found].x = cx;
        pts[found].y = cy;
        found++;
    }
    free(pk);
    free(seen);
    if (notes && (on_arcs || at_edge || streaks || starless))
        sc_notes_add(notes, "frame-only source search: %zu found; candidates rejected: %zu on the arcs of a "
                     "brighter source, %zu cut by the image edge, %zu streaks, %zu without a star of arcs",
                     found, on_arcs, at_edge, streaks, starless);
    if (found == 0) {
        free(pts);
        return sc_error_set(err, SC_ERR_NODATA, "no point source found (nothing rises 30 sigma above "
                            "the background %.4g +- %.3g DN with a star of arcs around it)", bg, floor_sigma);
    }
    *points = pts;
    *count = found;
    return SC_OK;
}

sc_status sc_sources_find(const sc_image *frame, const sc_calibration *cal, sc_point **points,
                          size_t *count, sc_error *err)
{
    return sources_find_noted(frame, cal, points, count, NULL, err);
}

/* A frame spot with saturated pixels has lost its top, and its half-maximum centroid is
 * off by up to 0.15 px (white40k_cw: 120.35 for 120.2), which warps the time axis; the
 * calibration, exposed below saturation, measured the same static source (DESIGN.md: same
 * camera and source position): within a pixel its position stands. An unsaturated frame
 * spot is placed by fitting the calibration's spot to it. */
static int spot_saturated(const sc_image *frame, double cx, double cy, float frame_max);

void sci_source_place(const sc_image *frame, const sc_psf *p, float frame_max, double *cx, double *cy)
{
    if (spot_saturated(frame, *cx, *cy, frame_max)) {
        if (!p->dc_saturated && hypot(*cx - p->x, *cy - p->y) <= 1.0) {
            *cx = p->x;
            *cy = p->y;
        }
    } else {
        sci_spot_refine(frame, p, frame_max, cx, cy);
    }
}

/* Any pixel within 3 px of (cx, cy) at the frame's maximum (within 2 %). */
static int spot_saturated(const sc_image *frame, double cx, double cy, float frame_max)
{
    for (long y = lround(cy) - 3; y <= lround(cy) + 3; y++)
        for (long x = lround(cx) - 3; x <= lround(cx) + 3; x++)
            if (x >= 0 && y >= 0 && x < (long)frame->width && y < (long)frame->height &&
                frame->data[(size_t)y * frame->width + (size_t)x] >= 0.98f * frame_max)
                return 1;
    return 0;
}

sc_status sc_sources_select(const sc_image *frame, const sc_calibration *cal, const sc_source_options *opts,
                            sc_point **points, size_t *count, sc_notes *notes, sc_error *err)
{
    sc_source_options defaults;
    if (!opts) {
        sc_source_options_init(&defaults);
        opts = &defaults;
    }
    *points = NULL;
    *count = 0;
    if (!cal || cal->count == 0)
        return sc_error_set(err, SC_ERR_INVALID, "no calibration");
    if (opts->frame_only)
        return sources_find_noted(frame, cal, points, count, notes, err);
    double bg, sigma;
    sc_status st = sci_image_background(frame, &bg, &sigma, err);
    if (st)
        return st;
    sc_point *pts = calloc(cal->count, sizeof *pts);
    if (!pts)
        return sc_error_set(err, SC_ERR_NOMEM, "out of memory");
    size_t found = 0;
    long win = (long)ceil(opts->max_shift_px);
    float frame_max = -INFINITY;
    for (size_t i = 0; i < frame->width * frame->height; i++)
        frame_max = frame->data[i] > frame_max ? frame->data[i] : frame_max;
    double thr = 30.0 * fmax(sigma, 1.0 / sqrt(12.0));
    for (size_t s = 0; s < cal->count; s++) {
        const sc_psf *p = &cal->psfs[s];
        long x0 = lround(p->x), y0 = lround(p->y);
        long bx = -1, by = -1;
        float bv = -INFINITY;
        for (long y = y0 - win; y <= y0 + win; y++)
            for (long x = x0 - win; x <= x0 + win; x++) {
                if (x < 0 || y < 0 || x >= (long)frame->width || y >= (long)frame->height)
                    continue;
                float v = frame->data[(size_t)y * frame->width + (size_t)x];
                if (v > bv) {
                    bv = v;
                    bx = x;
                    by = y;
                }
            }
        double cx = 0, cy = 0, hr = 0;
        if (bx >= 0 && bv - bg > thr)
            sci_spot_centroid(frame, (size_t)bx, (size_t)by, bg, &cx, &cy, &hr);
        if (bx < 0 || !(bv - bg > thr) || hypot(cx - p->x, cy - p->y) > opts->max_shift_px) {
            if (notes)
                sc_notes_add(notes, "the calibrated source at (%.1f, %.1f) is not in the frame (no spot 30 sigma "
                             "over the background within %.0f px)", p->x, p->y, opts->max_shift_px);
            continue;
        }
        sci_source_place(frame, p, frame_max, &cx, &cy);
        pts[found].x = cx;
        pts[found].y = cy;
        found++;
    }
    if (found == 0) {
        free(pts);
        if (notes)
            sc_notes_add(notes, "none of the %zu calibrated source%s is in the frame: sources found in the frame "
                         "alone", cal->count, cal->count == 1 ? "" : "s");
        return sources_find_noted(frame, cal, points, count, notes, err);
    }
    *points = pts;
    *count = found;
    return SC_OK;
}
