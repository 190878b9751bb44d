/* Finding the point sources of a frame: compact DC spots that are not the light of an
 * already-found source's lobes. One pass collects the local maxima above the detection
 * threshold; they are then taken brightest first. */
#include <spincam/consistency.h>
#include <spincam/solve1d.h>

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "calib_internal.h"
#include "alloc_large.h"

#define MAX_SOURCES 32
#define MAX_PEAKS 4096

static int in_lobe_bands(const sc_psf *psf, double dx, double dy)
{
    double r = hypot(dx, dy);
    /* first orders sweep the band [r_min, r_max]; second orders lie ~1.4x and 2x out */
    return (r >= psf->r_min_px - 8 && r <= psf->r_max_px + 8) ||
           (r >= 1.3 * psf->r_min_px && r <= 2.2 * psf->r_max_px);
}

sc_status sc_sources_find(const sc_image *frame, const sc_calibration *cal, sc_point **points,
                          size_t *count, sc_error *err)
{
    *points = NULL;
    *count = 0;
    if (!cal || cal->count == 0)
        return sc_error_set(err, SC_ERR_INVALID, "no calibration");
    double bg, sigma;
    sc_status st = sc_calibration_check_frame_size(cal, frame, err);
    if (!st)
        st = sc_image_background(frame, &bg, &sigma, err);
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
    sc_peak *pk = NULL;
    size_t np = 0;
    if ((st = sc_image_local_maxima(frame, thr, &pk, &np, err)))
        return st;
    sc_point *pts = calloc(MAX_SOURCES, sizeof *pts);
    unsigned char *seen = sc_calloc_large(n, 1); /* pixels of spots already handled */
    if (!pts || !seen) {
        free(pk);
        free(pts);
        free(seen);
        return sc_error_set(err, SC_ERR_NOMEM, "out of memory");
    }
    size_t found = 0;
    for (size_t c = 0; c < np && c < MAX_PEAKS && found < MAX_SOURCES; c++) {
        size_t px = pk[c].i % w, py = pk[c].i / w;
        if (seen[pk[c].i])
            continue;
        /* light on the lobe bands of a source already found: no centroid needed */
        int lobe = 0;
        for (size_t s2 = 0; s2 < found && !lobe; s2++) {
            const sc_psf *psf = sc_calibration_for(cal, pts[s2].x, pts[s2].y);
            lobe = in_lobe_bands(psf, (double)px - pts[s2].x, (double)py - pts[s2].y);
        }
        if (lobe)
            continue;
        double cx, cy, hr;
        sc_spot_centroid(frame, px, py, bg, &cx, &cy, &hr);
        double rr = 3.0 * hr + 6.0;
        for (long yy = (long)floor((double)py - rr); yy <= (long)ceil((double)py + rr); yy++)
            for (long xx = (long)floor((double)px - rr); xx <= (long)ceil((double)px + rr); xx++)
                if (xx >= 0 && yy >= 0 && xx < (long)w && yy < (long)h &&
                    (xx - (long)px) * (xx - (long)px) + (yy - (long)py) * (yy - (long)py) <= rr * rr)
                    seen[(size_t)yy * w + (size_t)xx] = 1;
        for (size_t s2 = 0; s2 < found; s2++) {
            const sc_psf *psf = sc_calibration_for(cal, pts[s2].x, pts[s2].y);
            lobe |= in_lobe_bands(psf, cx - pts[s2].x, cy - pts[s2].y);
        }
        /* A DC spot is compact; a clipped one may be a wide plateau. */
        int clipped = pk[c].v >= maxv;
        if (lobe || hr > (clipped ? 60.0 : 20.0))
            continue;
        pts[found].x = cx;
        pts[found].y = cy;
        found++;
    }
    free(pk);
    free(seen);
    if (found == 0) {
        free(pts);
        return sc_error_set(err, SC_ERR_NODATA, "no point source found (nothing rises 30 sigma above "
                            "the background %.4g +- %.3g DN)", bg, floor_sigma);
    }
    *points = pts;
    *count = found;
    return SC_OK;
}
