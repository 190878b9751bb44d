/* Consistency of a whole frame with the calibration and the rotation, for callers that
 * analyse the frame rather than one source (the video reconstruction). */
#include <spincam/consistency.h>

#include <math.h>
#include <stdlib.h>
#include <spincam/solve1d.h>

#include "internal/calib_internal.h"
#include "internal/frame_check.h"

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
        /* a spot the finder took that is no DC spot (no 30 sigma peak) is not checked */
        if (sc_source_snap(frame, cal, bg, sigma, &x, &y, &notes, &none) == SC_OK)
            st = sci_frame_check_source_among(frame, sc_calibration_for(cal, x, y), x, y, rot, start_given, bg,
                                              sigma, cal, pts, n, err);
        sc_notes_free(&notes);
        if (st)
            sc_error_prefix(err, "source at (%.1f, %.1f)", x, y);
    }
    free(pts);
    return st;
}
