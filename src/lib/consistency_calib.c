/* Consistency of the calibration: stationary lobes, the frame's size, the lobe radius. */
#include <spincam/consistency.h>

#include <math.h>
#include <stdlib.h>

#include "internal/polar.h"

#define DEG (M_PI / 180.0)
/* Lobes fainter than this over the noise are not judged: their half maximum would sit
 * within a few sigma of the background and noise would cross it. */
#define JUDGE_SNR 20.0
/* The lobes' width along their arc (the calibration's angular FWHM, measured on the lobe
 * averaged over its radial band) is judged from 10 x noise: its half maximum then sits
 * 5 sigma over the background, which noise crosses on one sample in 3 million. A frame
 * taken while the grating spun spreads each lobe's light over its arc, so its lobes are
 * faint: at 20 x noise the frames of a multi-lamp capture went unjudged. */
#define ACROSS_JUDGE_SNR 10.0
/* Widest a stationary lobe may be across its arc: a focused lens images the source in a
 * few px; 24 px allows a badly defocused one. A spinning frame's arcs are tens to
 * hundreds of px long. */
#define STATIONARY_MAX_ACROSS_PX 24.0
/* Lit stretches a stationary lobe's ring may show within +-44 deg: the lobe, and a
 * neighbour's order or a structured (astigmatic) spot split in two. */
#define STATIONARY_MAX_RUNS 3

/* Mean of the kernel over radii r-1, r, r+1 at display angle a (degrees); 0 off it. */
static double ring_value(const sc_psf *p, double r, double a_deg, int *valid)
{
    double s = 0, v;
    int c = 0;
    for (int dr = -1; dr <= 1; dr++) {
        double rr = r + dr;
        if (sci_polar_sample_point(&p->kernel, p->kernel_cx + rr * cos(a_deg * DEG),
                                  p->kernel_cy - rr * sin(a_deg * DEG), &v)) {
            s += v;
            c++;
        }
    }
    *valid = c > 0;
    return c ? s / c : 0;
}

/* Width at half maximum of a profile walking out from its peak ipk. */
static double half_width(const double *v, size_t n, size_t ipk, double step)
{
    double half = 0.5 * v[ipk];
    size_t lo = ipk, hi = ipk;
    while (lo > 0 && v[lo - 1] >= half)
        lo--;
    while (hi + 1 < n && v[hi + 1] >= half)
        hi++;
    return (double)(hi - lo + 1) * step;
}

void sc_lobe_shape_measure(const sc_psf *p, sc_lobe_shape *out)
{
    out->judged = 0;
    out->lit_runs = 0;
    out->radial_fwhm_px = out->lit_arc_px = out->lit_arc_deg = out->stationary_max_px = 0;
    int k = -1;
    for (size_t q = 0; q < p->lobe_count && q < SC_PSF_MAX_LOBES && k < 0; q++)
        if (p->lobe_measured[q])
            k = (int)q;
    if (k < 0 || !p->kernel.data || !(p->lobe_radius_px[k] > 2) || !(p->noise_dn > 0))
        return;
    double r = p->lobe_radius_px[k], a0 = p->lobe_angle_deg[k];
    /* Along the arc: +-44 deg (inside the 90 deg period), half a pixel of arc a step. */
    double step = fmin(0.05, 0.5 / r / DEG);
    size_t nt = (size_t)(88.0 / step) + 1;
    double *t = malloc(nt * sizeof *t);
    unsigned char *tv = malloc(nt);
    if (!t || !tv) {
        free(t);
        free(tv);
        return;
    }
    size_t ipk = 0, nvalid = 0;
    for (size_t j = 0; j < nt; j++) {
        int ok;
        t[j] = ring_value(p, r, a0 - 44.0 + (double)j * step, &ok);
        tv[j] = (unsigned char)ok;
        nvalid += ok;
        if (ok && t[j] > t[ipk])
            ipk = j;
    }
    double lit = 0;
    size_t runs = 0;
    for (size_t j = 0; j < nt; j++) {
        int on = tv[j] && t[j] >= 0.5 * t[ipk];
        lit += on;
        /* a stretch counts from 2 steps on: one sample over half maximum is noise */
        runs += on && j + 1 < nt && tv[j + 1] && t[j + 1] >= 0.5 * t[ipk] &&
                (j == 0 || !(tv[j - 1] && t[j - 1] >= 0.5 * t[ipk]));
    }
    double apk = a0 - 44.0 + (double)ipk * step;
    free(t);
    free(tv);
    if (nvalid < nt / 2 || !(p->lobe_snr >= JUDGE_SNR))
        return;
    /* Across the arc at the peak angle: from half the radius to 1.5x, 0.25 px steps. */
    double rs = 0.25, r0 = 0.5 * r;
    size_t nr = (size_t)(r / rs) + 1, ir = 0;
    double *rv = calloc(nr, sizeof *rv);
    if (!rv)
        return;
    for (size_t i = 0; i < nr; i++) {
        double v;
        rv[i] = sci_polar_sample_point(&p->kernel, p->kernel_cx + (r0 + (double)i * rs) * cos(apk * DEG),
                                      p->kernel_cy - (r0 + (double)i * rs) * sin(apk * DEG), &v) ? v : 0;
        /* the peak nearest the lobe radius: within +-25 % of it */
        double rr = r0 + (double)i * rs;
        if (fabs(rr - r) <= 0.25 * r && rv[i] > rv[ir])
            ir = i;
    }
    out->radial_fwhm_px = half_width(rv, nr, ir, rs);
    free(rv);
    out->lit_arc_deg = lit * step;
    out->lit_runs = runs;
    out->lit_arc_px = out->lit_arc_deg * DEG * r;
    out->stationary_max_px = 3.0 * (3.0 * out->radial_fwhm_px + 4.0);
    out->judged = 1;
}

sc_status sc_calibration_check_stationary(const sc_calibration *cal, const char *name, sc_error *err)
{
    if (!name)
        name = "calibration image";
    for (size_t i = 0; i < cal->count; i++) {
        sc_lobe_shape s;
        sc_lobe_shape_measure(&cal->psfs[i], &s);
        /* A stationary lobe is one spot on its ring; a flickering source's arcs, swept,
         * are dashed: several separate lit stretches. */
        if (s.judged && s.lit_runs >= STATIONARY_MAX_RUNS + 1)
            return sc_error_set(err, SC_ERR_INVALID,
                                "%s looks like a frame taken while the grating spun: the lobe ring of "
                                "the source at (%.1f, %.1f) is lit in %zu separate stretches over %.1f "
                                "deg (dashed arcs of a flickering light), but a stationary "
                                "calibration's lobe is one spot: calibrate from an image taken with "
                                "the grating stopped at angle 0 (swapped the frame and --psf?)",
                                name, cal->psfs[i].x, cal->psfs[i].y, s.lit_runs, s.lit_arc_deg);
        if (s.judged && s.lit_arc_px > s.stationary_max_px)
            return sc_error_set(err, SC_ERR_INVALID,
                                "%s looks like a frame taken while the grating spun: the lobes of the "
                                "source at (%.1f, %.1f) are lit along %.1f deg (%.0f px) of arc, but a "
                                "stationary calibration's lobes are spots (at most %.0f px along the arc "
                                "for lobes %.1f px wide): calibrate from an image taken with the "
                                "grating stopped at angle 0 (swapped the frame and --psf?)",
                                name, cal->psfs[i].x, cal->psfs[i].y, s.lit_arc_deg, s.lit_arc_px,
                                s.stationary_max_px, s.radial_fwhm_px);
        /* The arc test needs the ring inside the kernel crop; the lobes' own angular width
         * does not: a stationary lobe is the lens image of the source (a few px across the
         * arc, a broadband one streaked radially, not along the arc). */
        const sc_psf *p = &cal->psfs[i];
        double r = p->lobe_radius_px[0];
        for (size_t k = 0; k < p->lobe_count && k < SC_PSF_MAX_LOBES; k++)
            if (p->lobe_measured[k]) {
                r = p->lobe_radius_px[k];
                break;
            }
        double across_px = p->angular_fwhm_deg * DEG * r;
        if (p->lobe_snr >= ACROSS_JUDGE_SNR && across_px > STATIONARY_MAX_ACROSS_PX)
            return sc_error_set(err, SC_ERR_INVALID,
                                "%s looks like a frame taken while the grating spun: the lobes of the "
                                "source at (%.1f, %.1f) are %.2f deg (%.0f px) wide along their arc at "
                                "radius %.0f px, but a stationary calibration's lobes are spots (at most "
                                "%.0f px): calibrate from an image taken with the grating stopped at "
                                "angle 0 (swapped the frame and --psf?)",
                                name, p->x, p->y, p->angular_fwhm_deg, across_px, r,
                                STATIONARY_MAX_ACROSS_PX);
    }
    return SC_OK;
}

sc_status sc_calibration_check_frame_size(const sc_calibration *cal, const sc_image *frame,
                                          sc_error *err)
{
    if (!cal->image_width || !cal->image_height)
        return SC_OK;
    /* DESIGN.md: the calibration image may be a crop holding one source's DC spot and
     * lobes; its one PSF then serves every source, wherever the crop was cut. */
    int calibration_crop = cal->count == 1 && cal->image_width <= frame->width &&
                           cal->image_height <= frame->height;
    if (!calibration_crop && (frame->width != cal->image_width || frame->height != cal->image_height))
        return sc_error_set(err, SC_ERR_INVALID,
                            "the frame is %zux%zu but the calibration image is %zux%zu: positions and "
                            "lobe radii only compare on the same sensor area; calibrate from an image "
                            "of the same camera with the same size (region of interest, binning), or "
                            "crop frame and calibration image alike",
                            frame->width, frame->height, cal->image_width, cal->image_height);
    return SC_OK;
}

double sc_lobe_radius_tolerance_px(const sc_psf *p)
{
    sc_lobe_shape s;
    sc_lobe_shape_measure(p, &s);
    double w = s.radial_fwhm_px > 0 ? s.radial_fwhm_px : p->r_max_px - p->r_min_px;
    return fmax(2.0, 0.5 * w + 1.5);
}

sc_status sc_lobe_radius_check(double r_cal_px, double r_frame_px, double tol_px, sc_error *err)
{
    if (!(r_frame_px > 0))
        return sc_error_set(err, SC_ERR_INVALID,
                            "no lobe ring in the frame within 0.5-1.35x the "
                            "calibration's lobe radius (%.1f px) about this point: it is not a source's "
                            "DC spot (a saturated arc?), or the calibration comes from another lens or "
                            "another colour of light; give the DC spot's position, or calibrate with "
                            "the same lens and the same source", r_cal_px);
    if (fabs(r_frame_px - r_cal_px) > tol_px)
        return sc_error_set(err, SC_ERR_INVALID,
                            "the lobes in the frame lie at radius %.1f px, the "
                            "calibration's at %.1f px (%+.1f %%, tolerance %.1f px): the lobe radius "
                            "does not match: other lens or other colour of light; calibrate with the "
                            "same lens (focal length) and the same source",
                            r_frame_px, r_cal_px, 100.0 * (r_frame_px / r_cal_px - 1.0), tol_px);
    return SC_OK;
}
