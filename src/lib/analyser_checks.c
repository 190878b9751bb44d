/* The analyser's checks of its calibration, of the rotation's sweep and of the frame's
 * saturation. */
#include <math.h>
#include <spincam/analyser.h>

#include "internal/analyser_internal.h"

/* A DC spot whose centre lies this close to the calibration image's border is cut off:
 * its centre, and so every lobe radius and angle, cannot be trusted. */
#define BORDER_PX 3.0
/* The lobes must move this many pixels along their arc during the exposure to carry a
 * signal of more than a few samples. */
#define MIN_ARC_PX 8.0
/* Integer images clip in a plateau: this many pixels at exactly the maximum. A real
 * optical peak is never flat to the last bit. */
#define MIN_CLIPPED_PIXELS 3
/* Another source's clipped DC spot lies within this radius of its centre. */
#define OTHER_DC_RADIUS_PX 15.0

/* Lobes off the image are normal (a source near a corner of a long-focal-length rig): the
 * calibration infers them from the PSF's period. A cut-off DC spot is not. */
sc_status analyser_check_calibration(const sc_calibration *cal, const char *name, sc_notes *notes,
                                     sc_error *err)
{
    size_t cut = 0;
    for (size_t i = 0; i < cal->count; i++) {
        const sc_psf *p = &cal->psfs[i];
        double d = fmin(fmin(p->x, p->y), fmin((double)cal->image_width - 1 - p->x,
                                               (double)cal->image_height - 1 - p->y));
        if (cal->image_width && d < BORDER_PX) {
            cut++;
            if (sc_notes_add(notes, "%s: the source at (%.1f, %.1f) is cut off by the image border", name,
                             p->x, p->y))
                return sc_error_set(err, SC_ERR_NOMEM, "out of memory");
        }
    }
    if (cal->count && cut == cal->count)
        return sc_error_set(err, SC_ERR_INVALID, "%s: every source is cut off by the image border: calibrate "
                                                 "from an image that holds the whole DC spot and its lobes", name);
    return SC_OK;
}

sc_status sc_analyser_check_sweep(const sc_calibration *cal, const sc_rotation *rot, sc_error *err)
{
    double sweep_deg = 6.0 * rot->rpm * rot->exposure_s, r = 0;
    for (size_t i = 0; i < cal->count; i++)
        r = fmax(r, cal->psfs[i].r_max_px);
    double arc_px = sweep_deg * M_PI / 180.0 * r;
    if (r > 0 && arc_px < MIN_ARC_PX)
        return sc_error_set(err, SC_ERR_INVALID, "--rpm %g with --exposure %g s sweeps %.3g deg: the lobes "
                            "(radius %.0f px) move %.2g px, too little to recover a signal (check both options)",
                            rot->rpm, rot->exposure_s, sweep_deg, r, arc_px);
    return SC_OK;
}

double analyser_saturation_level(const sc_image *frame)
{
    if (frame->is_float)
        return 0;
    /* One pass, the maximum and how many pixels hold it: a new maximum restarts the count
     * (both branches are rare, so the scan runs at the memory's pace rather than a
     * compare chain's). */
    size_t n = frame->width * frame->height, at = 0;
    float maxv = -INFINITY;
    for (size_t i = 0; i < n; i++) {
        float v = frame->data[i];
        if (v > maxv) {
            maxv = v;
            at = 1;
        } else if (v == maxv) {
            at++;
        }
    }
    return at >= MIN_CLIPPED_PIXELS && maxv > 0 ? maxv : 0;
}

/* The DC spot inside the band may saturate harmlessly: only the band counts. */
size_t analyser_saturated_lobe_pixels(const sc_image *frame, double level, const sc_calibration *cal,
                                      double x, double y, const sc_point *others, size_t n_others)
{
    if (!(level > 0))
        return 0;
    const sc_psf *psf = sc_calibration_for(cal, x, y);
    double r0 = psf->r_min_px, r1 = psf->r_max_px;
    long y0 = (long)floor(y - r1), y1 = (long)ceil(y + r1), x0 = (long)floor(x - r1), x1 = (long)ceil(x + r1);
    size_t count = 0;
    /* The level test first: clipped pixels are rare, so the radius is seldom needed. */
    for (long v = y0 < 0 ? 0 : y0; v <= y1 && v < (long)frame->height; v++)
        for (long u = x0 < 0 ? 0 : x0; u <= x1 && u < (long)frame->width; u++) {
            if (!(frame->data[(size_t)v * frame->width + (size_t)u] >= level))
                continue;
            double r = hypot((double)u - x, (double)v - y);
            /* another source's clipped DC spot on this one's band is not this one's light */
            int other_dc = 0;
            for (size_t k = 0; k < n_others && !other_dc; k++)
                other_dc = hypot((double)u - others[k].x, (double)v - others[k].y) < OTHER_DC_RADIUS_PX &&
                           hypot(others[k].x - x, others[k].y - y) >= 1.0;
            count += r >= r0 && r <= r1 && !other_dc;
        }
    return count;
}
