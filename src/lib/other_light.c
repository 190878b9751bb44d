/* Other sources' light as one source's recovery sees it: their DC spots and the orders each
 * has, swept over the exposure's grating angles (the masks of solve1d_setup.c and of the
 * frame check's lit-arc profile, consistency_sweep.c). */
#include <math.h>
#include <stdlib.h>

#include <spincam/consistency.h>

#include "internal/calib_internal.h"
#include "internal/other_light.h"
#include "internal/solve1d_mask.h"

/* A listed point within the snap radius of this source is this source: a position given
 * by hand is moved to the DC spot (sc_source_snap), the list keeps it as typed. */
int sci_is_self(const sc_calibration *cal, double fx, double fy, double bx, double by)
{
    return hypot(bx - fx, by - fy) < sc_source_snap_radius(sc_calibration_for(cal, fx, fy));
}


static const double order_offset_deg[3] = {0.0, 45.0, 0.0};
static const double order_norm[3] = {1.0, M_SQRT2, 2.0}; /* |(m, n)| */

/* A higher order's level over the calibration's noise from which it is light to mask:
 * the 3 sigma the lobe bands are cut at. */
#define ORDER_SEEN_SNR 3.0

/* Does the lamp pb have order k (1: (1, 1), 2: (2, 0))? Seen in the calibration where it
 * lands on the image; else predicted from the grating's order ratios: a double-axis
 * grating gives (m, n) the efficiency e_m e_n, so (1, 1) over (1, 0) is e1 / e0, one first
 * order's light over the DC spot's, and (2, 0) over (1, 0), e2 / e1, is no more than that
 * for efficiencies that fall off at least geometrically; the order's dispersion over
 * sqrt 2 or 2 times the radius only lowers it further. Without that ratio, masked. */
static int order_present(const sc_psf *pb, int k)
{
    if (k == 1 && pb->cross_order_ratio > 0) /* its radius was measured */
        return 1;
    if (pb->orders_looked & (1 << (k - 1)))
        return (k == 1 ? pb->cross_order_snr : pb->second_order_snr) >= ORDER_SEEN_SNR;
    if (pb->first_order_ratio > 0)
        return pb->lobe_snr * pb->first_order_ratio >= ORDER_SEEN_SNR;
    return 1;
}

sci_other_light *sci_other_lights(const sc_calibration *cal, const sc_point *others, size_t n_others, double fx,
                                  double fy, size_t *count)
{
    *count = 0;
    sci_other_light *ol = malloc((n_others ? n_others : 1) * sizeof *ol);
    if (!ol)
        return NULL;
    /* the bands are already where the light stands out of the noise; 6 px for the blur */
    const double m = 6.0;
    for (size_t b = 0; b < n_others; b++) {
        double bx = others[b].x, by = others[b].y;
        if (sci_is_self(cal, fx, fy, bx, by))
            continue;
        const sc_psf *pb = sc_calibration_for(cal, bx, by);
        sci_other_light *l = &ol[(*count)++];
        l->x = bx;
        l->y = by;
        l->lobe0_deg = pb->lobe_angle_deg[0];
        l->fwhm_deg = pb->angular_fwhm_deg;
        double rpk = 0;
        int nm = 0;
        for (size_t q = 0; q < pb->lobe_count && q < 4; q++)
            if (pb->lobe_measured[q]) {
                rpk += pb->lobe_radius_px[q];
                nm++;
            }
        rpk = nm ? rpk / nm : 0;
        double s = pb->sin_diffraction;
        double f = s > 0 && s < 0.7 && rpk > 0 ? rpk / tan(asin(s)) : 0;
        for (int k = 0; k < 3; k++) {
            l->present[k] = k == 0 || order_present(pb, k);
            if (f > 0) {
                l->band[k][0] = sci_order_radius(f, pb->r_min_px, order_norm[k]) - m;
                l->band[k][1] = sci_order_radius(f, pb->r_max_px, order_norm[k]) + m;
            } else {
                double lo, hi;
                sci_order_radius_bounds(k, &lo, &hi);
                l->band[k][0] = lo * pb->r_min_px - m;
                l->band[k][1] = hi * pb->r_max_px + m;
            }
        }
    }
    return ol;
}

/* Which light masks a sample, 1 + 4 b + k for order k of other source b (k = 3 its DC
 * spot), in a byte: 1 to 254 (the last shared by the sources past the 63rd). */
static int other_light_code(size_t b, size_t k)
{
    size_t c = 1 + 4 * b + k;
    return c < MASK_CODE_MANY ? (int)c : MASK_CODE_MANY;
}

/* Is the frame pixel (px, py) on another source's light (the code of that light, 0 if
 * not): its DC spot, or one of its
 * first, (1, 1) or (2, 0) orders swept over the grating angles [lo, lo + sweep] (relative to the
 * lobe 0 angle at grating angle 0, as every source shares the grating)?
 * (2, 1) and (1, 2) are left out: e2 e1 of the light, spread over 2.2x the radius and
 * its dispersion, some 1/40 of a first order's level per pixel. */
int sci_on_other_light(const sci_other_light *ol, size_t nol, double px, double py, double lo, double sweep,
                          double P)
{
    for (size_t b = 0; b < nol; b++) {
        const sci_other_light *l = &ol[b];
        double dx = px - l->x, dy = py - l->y, rb = hypot(dx, dy);
        if (rb < 15.0)
            return other_light_code(b, 3);
        double w = l->fwhm_deg + (4.0 / fmax(rb, 1.0)) * 180.0 / M_PI;
        double rel = atan2(-dy, dx) * 180.0 / M_PI - l->lobe0_deg - lo;
        for (size_t k = 0; k < 3; k++) {
            if (!l->present[k] || rb < l->band[k][0] || rb > l->band[k][1])
                continue;
            double x = fmod(fmod(rel - order_offset_deg[k], P) + P, P);
            if (x <= sweep + w || x >= P - w)
                return other_light_code(b, k);
        }
    }
    return 0;
}

