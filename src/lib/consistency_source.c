/* --source consistency: a point given by hand must be a DC spot; it snaps to it. */
#include <spincam/consistency.h>

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <spincam/solve1d.h>

#include "internal/calib_internal.h"

/* The source finder's detection threshold, in noise sigmas above the background. */
#define DETECT_SIGMA 30.0

/* Brightest pixel within radius rad of (x, y); returns 0 when the disc misses the frame. */
int sci_brightest_near(const sc_image *f, double x, double y, double rad, size_t *bx, size_t *by, float *bv)
{
    long x0 = (long)floor(x - rad), x1 = (long)ceil(x + rad);
    long y0 = (long)floor(y - rad), y1 = (long)ceil(y + rad);
    int found = 0;
    for (long v = y0 < 0 ? 0 : y0; v <= y1 && v < (long)f->height; v++)
        for (long u = x0 < 0 ? 0 : x0; u <= x1 && u < (long)f->width; u++) {
            if (((double)u - x) * ((double)u - x) + ((double)v - y) * ((double)v - y) > rad * rad)
                continue;
            float val = f->data[(size_t)v * f->width + (size_t)u];
            if (!found || val > *bv) {
                *bv = val;
                *bx = (size_t)u;
                *by = (size_t)v;
                found = 1;
            }
        }
    return found;
}

double sc_source_snap_radius(const sc_psf *psf)
{
    return fmax(2.0, fmin(8.0, 0.25 * psf->r_min_px));
}

sc_status sc_source_snap(const sc_image *frame, const sc_calibration *cal, double background,
                         double sigma, double *x, double *y, sc_notes *notes, sc_error *err)
{
    const sc_psf *psf = sc_calibration_for(cal, *x, *y);
    /* A few pixels (a position read off a viewer), and far inside the first orders so a
     * lobe is never taken for the DC spot. */
    double snap = sc_source_snap_radius(psf);
    double thr = background + DETECT_SIGMA * sigma;
    size_t px = 0, py = 0;
    float v = 0;
    if (sci_brightest_near(frame, *x, *y, snap, &px, &py, &v) && v >= thr) {
        double cx, cy, hr;
        sci_spot_centroid(frame, px, py, background, &cx, &cy, &hr);
        sci_source_place(frame, psf, sci_image_max(frame), &cx, &cy);
        double moved = hypot(cx - *x, cy - *y);
        /* within a pixel the given position is as good as the centroid: keep it */
        if (moved > 1.0) {
            sc_notes_add(notes, "the source position (%.1f, %.1f) was moved %.1f px to the DC spot at "
                         "(%.1f, %.1f)", *x, *y, moved, cx, cy);
            *x = cx;
            *y = cy;
        }
        return SC_OK;
    }
    double sig_above = sigma > 0 ? ((double)v - background) / sigma : 0;
    char where[160] = "";
    /* Name the nearest source the finder sees (this is the error path: time is no issue). */
    sc_point *pts = NULL;
    size_t n = 0;
    sc_error ignored;
    if (sc_sources_find(frame, cal, &pts, &n, &ignored) == SC_OK && n > 0) {
        size_t best = 0;
        for (size_t i = 1; i < n; i++)
            if (hypot(pts[i].x - *x, pts[i].y - *y) < hypot(pts[best].x - *x, pts[best].y - *y))
                best = i;
        snprintf(where, sizeof where, "; the nearest source in the frame is at (%.1f, %.1f), %.0f px away",
                 pts[best].x, pts[best].y, hypot(pts[best].x - *x, pts[best].y - *y));
    }
    free(pts);
    return sc_error_set(err, SC_ERR_NODATA,
                        "no source at (%.1f, %.1f): nothing within %.0f px rises %.0f sigma above the "
                        "background (the brightest pixel there is %.1f sigma above it)%s: give the "
                        "position of a DC spot, or no position (every source is then found)",
                        *x, *y, snap, DETECT_SIGMA, sig_above, where);
}
