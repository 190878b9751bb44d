/* Finding the point sources of a frame: compact DC spots that are not the light of an
 * already-found source's lobes. */
#include <spincam/solve1d.h>

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "calib_internal.h"

#define MAX_SOURCES 32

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
    sc_status st = sc_image_background(frame, &bg, &sigma, err);
    if (st)
        return st;
    size_t n = frame->width * frame->height;
    float maxv = -INFINITY;
    for (size_t i = 0; i < n; i++)
        if (frame->data[i] > maxv)
            maxv = frame->data[i];
    double quant = (!frame->is_float && frame->bits_per_sample) ? 1.0 / sqrt(12.0) : 0.0;
    double floor_sigma = fmax(fmax(sigma, quant), 1e-6 * fabs(maxv - bg) + 1e-30);
    unsigned char *mask = calloc(n, 1);
    sc_point *pts = calloc(MAX_SOURCES, sizeof *pts);
    if (!mask || !pts) {
        free(mask);
        free(pts);
        return sc_error_set(err, SC_ERR_NOMEM, "out of memory");
    }
    size_t found = 0;
    for (int cand = 0; cand < 4 * MAX_SOURCES && found < MAX_SOURCES; cand++) {
        float best = -INFINITY;
        size_t bi = (size_t)-1;
        for (size_t i = 0; i < n; i++)
            if (!mask[i] && frame->data[i] > best) {
                best = frame->data[i];
                bi = i;
            }
        if (bi == (size_t)-1 || best - bg < 30.0 * floor_sigma)
            break;
        size_t px = bi % frame->width, py = bi / frame->width;
        double cx, cy, hr;
        sc_spot_centroid(frame, px, py, bg, &cx, &cy, &hr);
        int lobe = 0;
        for (size_t s = 0; s < found; s++) {
            const sc_psf *psf = sc_calibration_for(cal, pts[s].x, pts[s].y);
            lobe |= in_lobe_bands(psf, cx - pts[s].x, cy - pts[s].y);
        }
        double r = 3.0 * hr + 6.0;
        for (long y = (long)(py - (py > (size_t)r ? (size_t)r : py)); y <= (long)py + (long)r && y < (long)frame->height; y++)
            for (long x = (long)px - (long)r; x <= (long)px + (long)r; x++)
                if (x >= 0 && x < (long)frame->width)
                    mask[(size_t)y * frame->width + (size_t)x] = 1;
        if (lobe || hr > 20.0)
            continue;
        pts[found].x = cx;
        pts[found].y = cy;
        found++;
    }
    free(mask);
    if (found == 0) {
        free(pts);
        return sc_error_set(err, SC_ERR_NODATA, "no point source found (nothing rises 30 sigma above "
                            "the background %.4g +- %.3g DN)", bg, floor_sigma);
    }
    *points = pts;
    *count = found;
    return SC_OK;
}
