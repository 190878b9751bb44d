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

/* A candidate must rise this far over the background's noise to be tested at all. */
#define CANDIDATE_SIGMAS 30.0
/* A DC spot's half radius: compact, or a wider plateau when clipped. */
#define SPOT_MAX_HALF_RADIUS 20.0
#define CLIPPED_SPOT_MAX_HALF_RADIUS 60.0
/* Longer than wide by more than this: a streak, not a spot. */
#define SPOT_MAX_ELONGATION 2.0
/* An arc fragment's light carries on around it: a spot's ring holds under this share of it. */
#define SPOT_RING_MAX_SHARE 0.5
/* Arcs a DC spot can have: lit over the noise by this many sigmas (a mean of ~180 minima
 * of 4), dimmer than the spot (a clipped spot's true peak is unknown: a bright white
 * LED's swept arcs reach 62 % of the clipped level), and alike in every quarter. */
#define STAR_MIN_SIGMAS 2.0
#define STAR_MAX_SHARE 0.5
#define STAR_MAX_SHARE_CLIPPED 0.98
#define STAR_MIN_QUALITY 0.5
/* On another source's arcs, a DC spot outshines them by this factor. */
#define SPOT_OVER_ARCS 3.0

/* What the frame-only search works with: the background, its noise, the candidates'
 * threshold and the radii arcs of any colour can sit at. */
typedef struct {
    const sc_image *frame;
    const sc_calibration *cal;
    double bg, floor_sigma, r_lo, r_hi;
    float maxv;
} find_ctx;

typedef enum { CAND_SOURCE, CAND_ON_ARCS, CAND_AT_EDGE, CAND_STREAK, CAND_STARLESS } cand_verdict;

static sc_status find_ctx_init(const sc_image *frame, const sc_calibration *cal, find_ctx *c, sc_error *err)
{
    double sigma;
    sc_status st = sc_calibration_check_frame_size(cal, frame, err);
    if (!st)
        st = sci_image_background(frame, &c->bg, &sigma, err);
    if (st)
        return st;
    c->frame = frame;
    c->cal = cal;
    c->maxv = sci_image_max(frame);
    c->floor_sigma = fmax(sigma, 1e-6 * fabs(c->maxv - c->bg) + 1e-30);
    /* Arcs of a colour the calibration lacks sit at its radii scaled by the wavelength
     * ratio: visible light spans under a factor 2. */
    c->r_lo = INFINITY;
    c->r_hi = 0;
    for (size_t s = 0; s < cal->count; s++) {
        c->r_lo = fmin(c->r_lo, cal->psfs[s].r_min_px);
        c->r_hi = fmax(c->r_hi, cal->psfs[s].r_max_px);
    }
    c->r_lo = fmax(8.0, 0.5 * c->r_lo);
    c->r_hi = 2.0 * c->r_hi;
    return SC_OK;
}

/* Marks the disc of radius rr about (px, py) as handled. */
static void mark_seen(unsigned char *seen, size_t w, size_t h, size_t px, size_t py, double rr)
{
    for (long yy = (long)floor((double)py - rr); yy <= (long)ceil((double)py + rr); yy++)
        for (long xx = (long)floor((double)px - rr); xx <= (long)ceil((double)px + rr); xx++)
            if (xx >= 0 && yy >= 0 && xx < (long)w && yy < (long)h &&
                (xx - (long)px) * (xx - (long)px) + (yy - (long)py) * (yy - (long)py) <= rr * rr)
                seen[(size_t)yy * w + (size_t)xx] = 1;
}

/* The spot's own shape: compact, whole on the image, round, standing alone. */
static int spot_shape(const find_ctx *c, size_t px, size_t py, double cx, double cy, double hr, int clipped,
                      double peak, cand_verdict *why)
{
    const sc_image *f = c->frame;
    if (hr > (clipped ? CLIPPED_SPOT_MAX_HALF_RADIUS : SPOT_MAX_HALF_RADIUS)) {
        *why = CAND_STREAK;
        return 0;
    }
    /* Cut by the image edge: no centre to trust, and most often a streak leaving it. */
    double edge = fmin(fmin(cx, cy), fmin((double)f->width - 1 - cx, (double)f->height - 1 - cy));
    if (edge < hr + 3.0) {
        *why = CAND_AT_EDGE;
        return 0;
    }
    if (elongation(f, px, py, c->bg, (long)ceil(2.0 * hr + 3.0)) > SPOT_MAX_ELONGATION) {
        *why = CAND_STREAK;
        return 0;
    }
    if (annulus_max(f, c->bg, cx, cy, 2.0 * hr + 4.0, 2.0 * hr + 8.0) > SPOT_RING_MAX_SHARE * peak) {
        *why = CAND_ON_ARCS;
        return 0;
    }
    return 1;
}

/* The candidate's star of arcs and its place on the sources found so far: *why says
 * whether it is a source. */
static sc_status spot_star(const find_ctx *c, const sc_point *pts, size_t found, double cx, double cy, double rr,
                           int clipped, double peak, cand_verdict *why, sc_error *err)
{
    /* Light on the lobe bands of a source already found is its arcs, unless it is a
     * spot far brighter than they are there. */
    int lobe = 0;
    double arc = 0;
    for (size_t s2 = 0; s2 < found; s2++) {
        const sc_psf *psf = sc_calibration_for(c->cal, pts[s2].x, pts[s2].y);
        if (in_lobe_bands(psf, cx - pts[s2].x, cy - pts[s2].y)) {
            lobe = 1;
            arc = fmax(arc, arc_level(c->frame, c->bg, pts[s2].x, pts[s2].y, cx, cy, rr));
        }
    }
    double level, radius, quality;
    sc_status st = frame_star(c->frame, c->bg, cx, cy, c->r_lo, c->r_hi, &level, &radius, &quality, err);
    if (st)
        return st;
    /* Only arcs clipped as well say a clipped spot is no DC spot (the spot then rejected
     * and an arc fragment near the image edge taken for the source). */
    int star = level > STAR_MIN_SIGMAS * c->floor_sigma &&
               level < (clipped ? STAR_MAX_SHARE_CLIPPED : STAR_MAX_SHARE) * peak &&
               (quality < 0 || quality > STAR_MIN_QUALITY);
    /* On another source's arcs: a DC spot there outshines them (steady light in a few
     * pixels), a fragment of them is as bright as they are. With a clipped spot, only arcs
     * clipped as well say it is theirs (scene (f) of test_acc_multi: a red LED's clipped
     * DC spot, 4074 DN, on a green LED's arcs, 2294 DN at their brightest there, was taken
     * for a fragment of them). */
    int outshines = clipped ? arc < STAR_MAX_SHARE_CLIPPED * peak : peak > SPOT_OVER_ARCS * arc;
    *why = lobe && !(star && outshines) ? CAND_ON_ARCS : (star ? CAND_SOURCE : CAND_STARLESS);
    return SC_OK;
}

static sc_status sources_find_noted(const sc_image *frame, const sc_calibration *cal, sc_point **points,
                                 size_t *count, sc_notes *notes, sc_error *err)
{
    *points = NULL;
    *count = 0;
    if (!cal || cal->count == 0)
        return sc_error_set(err, SC_ERR_INVALID, "no calibration");
    find_ctx c;
    sc_status st = find_ctx_init(frame, cal, &c, err);
    if (st)
        return st;
    size_t w = frame->width, h = frame->height;
    sci_peak *pk = NULL;
    size_t np = 0;
    if ((st = sci_image_local_maxima(frame, (float)(c.bg + CANDIDATE_SIGMAS * c.floor_sigma), &pk, &np, err)))
        return st;
    sc_point *pts = calloc(MAX_SOURCES, sizeof *pts);
    unsigned char *seen = sci_calloc_large(w * h, 1); /* pixels of spots already handled */
    if (!pts || !seen) {
        free(pk);
        free(pts);
        free(seen);
        return sc_error_set(err, SC_ERR_NOMEM, "out of memory");
    }
    size_t found = 0, tally[CAND_STARLESS + 1] = {0}, tests = 0;
    for (size_t k = 0; k < np && k < MAX_PEAKS && found < MAX_SOURCES; k++) {
        size_t px = pk[k].i % w, py = pk[k].i / w;
        if (seen[pk[k].i])
            continue;
        double cx, cy, hr;
        sci_spot_centroid(frame, px, py, c.bg, &cx, &cy, &hr);
        double rr = 3.0 * hr + 6.0;
        mark_seen(seen, w, h, px, py, rr);
        int clipped = pk[k].v >= c.maxv;
        double peak = pk[k].v - c.bg;
        cand_verdict why;
        if (spot_shape(&c, px, py, cx, cy, hr, clipped, peak, &why)) {
            if (tests == MAX_STAR_TESTS)
                break;
            tests++;
            if ((st = spot_star(&c, pts, found, cx, cy, rr, clipped, peak, &why, err)))
                break;
        }
        if (why == CAND_SOURCE)
            pts[found++] = (sc_point){.x = cx, .y = cy};
        tally[why]++;
    }
    free(pk);
    free(seen);
    if (st) {
        free(pts);
        return st;
    }
    if (notes && (tally[CAND_ON_ARCS] || tally[CAND_AT_EDGE] || tally[CAND_STREAK] || tally[CAND_STARLESS]))
        sc_notes_add(notes, "frame-only source search: %zu found; candidates rejected: %zu on the arcs of a "
                     "brighter source, %zu cut by the image edge, %zu streaks, %zu without a star of arcs",
                     found, tally[CAND_ON_ARCS], tally[CAND_AT_EDGE], tally[CAND_STREAK], tally[CAND_STARLESS]);
    if (found == 0) {
        free(pts);
        return sc_error_set(err, SC_ERR_NODATA, "no point source found (nothing rises 30 sigma above "
                            "the background %.4g +- %.3g DN with a star of arcs around it)", c.bg, c.floor_sigma);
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
    float frame_max = sci_image_max(frame);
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
