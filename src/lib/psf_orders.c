/* Which of a lamp's higher orders are there (issue 11): the cross orders (1, 1) and the
 * second orders (2, 0) are looked for where the grating equation puts them, and one first
 * order's light is weighed against the DC spot's, so that where they could not be seen the
 * grating's order ratios predict them. Other lamps' crossing masks cover only the orders a
 * lamp has (solve1d_setup.c). */
#include <math.h>
#include <stddef.h>

#include "internal/calib_internal.h"
#include "internal/polar.h"

/* Radii (as multiples of the first order's) where an order of |(m, n)| = g lands when the
 * colour is unknown: from blue to red through a lens of 4 mm and up (the tangent stretches
 * the outer orders: (2, 0) of red at 2.5 r). Shared with the crossing masks. */
void sci_order_radius_bounds(int order, double *lo, double *hi)
{
    static const double b[3][2] = {{1.0, 1.0}, {1.41, 1.55}, {2.0, 2.6}};
    *lo = b[order][0];
    *hi = b[order][1];
}

/* The radius of order |(m, n)| = g for the light whose first order lands at r1, with the
 * focal length f in px: sin of the first-order angle s = r1 / hypot(r1, f), the order's
 * g s (grating equation), r = f tan(asin(g s)); evanescent orders land nowhere. */
double sci_order_radius(double f, double r1, double g)
{
    double gs = g * r1 / hypot(r1, f);
    return gs < 0.999 ? f * gs / sqrt(1.0 - gs * gs) : INFINITY;
}

/* The brightest 3-px across-ray mean (over bg) on the rays at angles a0 + 90 k (deg,
 * display) between radii lo and hi, on the image and clear of other sources' light;
 * *looked is set when that holds for at least half of one ray's radii (the rest may
 * hide the order under another lamp's light, which is masked there anyway). */
static double ray_peak(const sc_image *work, double bg, const unsigned char *others, double cx, double cy,
                       double a0_deg, double lo, double hi, int *looked)
{
    double best = 0;
    for (int k = 0; k < 4; k++) {
        double a = (a0_deg + 90.0 * k) * M_PI / 180.0, ca = cos(a), sa = sin(a), top = 0;
        size_t clear = 0, total = 0;
        for (double r = lo; r <= hi; r += 0.5) {
            double s = 0, t;
            int c = 0;
            total++;
            for (int o = -1; o <= 1; o++) {
                double x = cx + r * ca + o * sa, y = cy - r * sa + o * ca;
                if (!sci_polar_sample_point(work, x, y, &t) ||
                    (others && others[(size_t)lround(y) * work->width + (size_t)lround(x)]))
                    break;
                s += t - bg;
                c++;
            }
            if (c == 3) {
                clear++;
                top = fmax(top, s / 3.0);
            }
        }
        if (total && 2 * clear >= total) {
            *looked = 1;
            best = fmax(best, top);
        }
    }
    return best;
}

/* Sum over bg of the image on a 1-px grid inside the disc of radius R about (cx, cy), or
 * inside the strip along the ray at angle a (rad) from radius r0 to r1, half width w. */
static double disc_sum(const sc_image *work, double bg, double cx, double cy, double R)
{
    double s = 0, t;
    for (double dy = -R; dy <= R; dy += 1.0)
        for (double dx = -R; dx <= R; dx += 1.0)
            if (dx * dx + dy * dy <= R * R && sci_polar_sample_point(work, cx + dx, cy + dy, &t))
                s += t - bg;
    return s;
}

static double strip_sum(const sc_image *work, double bg, const unsigned char *others, double cx, double cy,
                        double a, double r0, double r1, double w, int *whole)
{
    double s = 0, t, ca = cos(a), sa = sin(a);
    *whole = 1;
    for (double r = r0; r <= r1; r += 1.0)
        for (double o = -w; o <= w; o += 1.0) {
            double x = cx + r * ca + o * sa, y = cy - r * sa + o * ca;
            if (!sci_polar_sample_point(work, x, y, &t) ||
                (others && others[(size_t)lround(y) * work->width + (size_t)lround(x)])) {
                *whole = 0;
                return 0;
            }
            s += t - bg;
        }
    return s;
}

void sci_psf_higher_orders(const sc_image *work, const unsigned char *others, double dc_radius, double sigma,
                           sc_psf *p)
{
    double bg = p->background_dn, rpk = 0;
    int nm = 0, k0 = -1;
    for (size_t k = 0; k < p->lobe_count && k < 4; k++)
        if (p->lobe_measured[k]) {
            rpk += p->lobe_radius_px[k];
            nm++;
            if (k0 < 0)
                k0 = (int)k;
        }
    if (!nm || !(sigma > 0))
        return;
    rpk /= nm;
    double lobe0 = p->lobe_angle_deg[k0] - 90.0 * k0;
    double s = p->sin_diffraction, f = s > 0 && s < 0.7 ? rpk / tan(asin(s)) : 0;
    const double margin = 3.0; /* px: the blur */
    for (int order = 1; order <= 2; order++) {
        double g = order == 1 ? M_SQRT2 : 2.0, lo, hi;
        if (f > 0) {
            lo = sci_order_radius(f, p->r_min_px, g);
            hi = sci_order_radius(f, p->r_max_px, g);
            if (!isfinite(lo)) { /* evanescent: the order is known to be absent */
                p->orders_looked |= 1 << (order - 1);
                continue;
            }
        } else {
            double blo, bhi;
            sci_order_radius_bounds(order, &blo, &bhi);
            lo = blo * p->r_min_px;
            hi = bhi * p->r_max_px;
        }
        hi = fmin(hi, 6000.0);
        int looked = 0;
        double peak = ray_peak(work, bg, others, p->x, p->y, lobe0 + (order == 1 ? 45.0 : 0.0),
                               fmax(lo - margin, 0.0), hi + margin, &looked);
        if (looked) {
            p->orders_looked |= 1 << (order - 1);
            *(order == 1 ? &p->cross_order_snr : &p->second_order_snr) = peak / sigma;
        }
    }
    /* One first order's light over the DC spot's (the grating's e1 / e0: a double-axis
     * grating's (m, n) carries e_m e_n, so (1, 1) over (1, 0) is that ratio too). A
     * clipped DC spot leaves it unknown. */
    if (p->dc_saturated)
        return;
    double dc = disc_sum(work, bg, p->x, p->y, dc_radius);
    double w = fmax(3.0, 1.5 * p->angular_fwhm_deg * M_PI / 180.0 * rpk);
    for (int k = 0; k < 4; k++) {
        if (!p->lobe_measured[k])
            continue;
        int whole;
        double lobe = strip_sum(work, bg, others, p->x, p->y, p->lobe_angle_deg[k] * M_PI / 180.0,
                                fmax(p->r_min_px - margin, dc_radius), p->r_max_px + margin, w, &whole);
        if (whole && dc > 0 && lobe > 0) {
            p->first_order_ratio = fmax(p->first_order_ratio, lobe / dc);
        }
    }
}
