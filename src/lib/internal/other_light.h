/* Other sources' light in a frame, as one source's samples must leave it out (internal;
 * other_light.c): the recovery's crossing masks and the frame check's lit arc. */
#ifndef SPINCAM_OTHER_LIGHT_H
#define SPINCAM_OTHER_LIGHT_H

#include <stddef.h>
#include <spincam/psf.h>
#include <spincam/solve1d.h>

/* Another source's light as this source's rows see it: its DC spot and, for each order
 * it has (first, (1, 1), (2, 0)), the radial band it lands in, swept like every source's
 * orders over the grating angles of the exposure. */
typedef struct sci_other_light {
    double x, y;
    double lobe0_deg;      /* its lobe 0's angle at grating angle 0 */
    double fwhm_deg;       /* its lobes' angular width */
    double band[3][2];     /* per order, radii from its DC spot, px */
    int present[3];        /* the order is there (the first always) */
} sci_other_light;

/* A listed point (bx, by) within the snap radius of the source at (fx, fy) is that
 * source: a position given by hand is moved to the DC spot (sc_source_snap), the list
 * keeps it as typed. */
int sci_is_self(const sc_calibration *cal, double fx, double fy, double bx, double by);
/* The lights of the listed sources other than the one at (fx, fy), each with the
 * calibration at its position (malloc'd, *count of them; NULL when out of memory). */
sci_other_light *sci_other_lights(const sc_calibration *cal, const sc_point *others, size_t n_others, double fx,
                                  double fy, size_t *count);
/* The code of the light (1 + 4 b + k: order k of light b, k = 3 its DC spot; see
 * solve1d_mask.h) the frame pixel (px, py) lies on, 0 if none, with the orders swept over
 * grating angles [lo, lo + sweep] deg of the period P. */
int sci_on_other_light(const sci_other_light *ol, size_t nol, double px, double py, double lo, double sweep,
                       double P);

#endif
