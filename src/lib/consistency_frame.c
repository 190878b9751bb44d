/* Consistency of a whole frame with the calibration and the rotation, for callers that
 * analyse the frame rather than one source (the video reconstruction). */
#include <spincam/consistency.h>

#include <math.h>
#include <stdlib.h>
#include <spincam/solve1d.h>

#include "internal/calib_internal.h"
#include "internal/frame_check.h"

/* The half-window, in px, over which a DC spot's shape is measured: past a saturated
 * spot's plateau (radius 4.4 px on the default fixture) and a streak's first tens of px. */
#define SPOT_SHAPE_HALF_WINDOW 24
/* Longest / shortest axis of the pixels over half the spot's peak beyond which the spot is
 * a streak: a point source's DC spot does not turn with the grating, so at rest it is the
 * lens's round spot, saturated or not (1.00 on the default fixture, whose spot is a 4.4 px
 * saturated disk); the simulator's ball, moving 106 px over an 88-degree sweep, 6.1. */
#define STREAK_MIN_ELONGATION 3.0
/* The spot's peak is sought within this of the snapped centre (a saturated plateau's
 * centre need not be its brightest pixel). */
#define SPOT_PEAK_SEARCH_PX 2.0

/* Whether the DC spot at (x, y) is a streak: the light of a source that moved during the
 * exposure. Its arcs are not swept about one point, so the checks that read them from the
 * spot's centre (stationary lobes, the arcs' span against the sweep) do not apply: on a
 * ball over 88 degrees the lobe ring about a point of its path was lit over 17 degrees,
 * and it was refused as "stationary lobes". */
static int spot_is_streak(const sc_image *frame, double bg, double x, double y)
{
    size_t fx = 0, fy = 0;
    float peak = 0;
    if (!sci_brightest_near(frame, x, y, SPOT_PEAK_SEARCH_PX, &fx, &fy, &peak))
        return 0;
    double thr = bg + 0.5 * (peak - bg);
    double n = 0, mx = 0, my = 0, sxx = 0, syy = 0, sxy = 0;
    const long h = SPOT_SHAPE_HALF_WINDOW;
    for (long v = (long)fy - h; v <= (long)fy + h; v++)
        for (long u = (long)fx - h; u <= (long)fx + h; u++)
            if (u >= 0 && v >= 0 && u < (long)frame->width && v < (long)frame->height &&
                frame->data[(size_t)v * frame->width + (size_t)u] > thr) {
                n++;
                mx += (double)u;
                my += (double)v;
                sxx += (double)u * (double)u;
                syy += (double)v * (double)v;
                sxy += (double)u * (double)v;
            }
    if (n < 3)
        return 0;
    mx /= n;
    my /= n;
    sxx = sxx / n - mx * mx;
    syy = syy / n - my * my;
    sxy = sxy / n - mx * my;
    /* the second moments' principal axes */
    double tr = sxx + syy, det = sxx * syy - sxy * sxy;
    double l1 = 0.5 * tr + sqrt(fmax(0.25 * tr * tr - det, 0)), l2 = tr - l1;
    return l1 > STREAK_MIN_ELONGATION * STREAK_MIN_ELONGATION * fmax(l2, 1.0 / 12.0);
}

sc_status sc_frame_check(const sc_image *frame, const sc_calibration *cal, const sc_rotation *rot,
                         int start_given, sc_error *err)
{
    if (!cal || cal->count == 0)
        return sc_error_set(err, SC_ERR_INVALID, "no calibration");
    /* One calibrated source: its PSF serves the whole frame, whatever the size of the
     * image it came from (a PSF crop, as the video reconstruction takes); several: their
     * positions must be the frame's. */
    sc_calibration view = *cal;
    if (cal->count == 1)
        view.image_width = view.image_height = 0;
    cal = &view;
    sc_status st = sc_calibration_check_frame_size(cal, frame, err);
    if (st)
        return st;
    double bg, sigma;
    if ((st = sci_image_background(frame, &bg, &sigma, err)))
        return st;
    /* The weights the 1D recovery uses: quantisation noise at least, and a floor relative
     * to the peak for a noise-free frame. */
    float peak = sci_image_max(frame);
    double quant = (!frame->is_float && frame->bits_per_sample) ? 1.0 / sqrt(12.0) : 0.0;
    sigma = fmax(fmax(sigma, quant), 1e-6 * fabs(peak - bg));
    if (!(sigma > 0))
        return SC_OK; /* a constant frame: no source, nothing to compare */
    sc_point *pts = NULL;
    size_t n = 0;
    sc_error none;
    /* No point source (an extended scene): nothing the checks can compare. */
    if (sc_sources_select(frame, cal, NULL, &pts, &n, NULL, &none) != SC_OK)
        return SC_OK;
    for (size_t i = 0; i < n && !st; i++) {
        double x = pts[i].x, y = pts[i].y;
        sc_notes notes = {0};
        /* a spot the finder took that is no DC spot (no 30 sigma peak), or the streak of a
         * source that moved, is not checked */
        if (sc_source_snap(frame, cal, bg, sigma, &x, &y, &notes, &none) == SC_OK &&
            !spot_is_streak(frame, bg, x, y))
            st = sci_frame_check_source_among(frame, sc_calibration_for(cal, x, y), x, y, rot, start_given, bg,
                                              sigma, cal, pts, n, err);
        sc_notes_free(&notes);
        if (st)
            sc_error_prefix(err, "source at (%.1f, %.1f)", x, y);
    }
    free(pts);
    return st;
}
