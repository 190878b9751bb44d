/* The colour of a calibrated lamp from where its orders land (DESIGN.md's grating
 * equation): sin of the first-order diffraction angle, lambda / d, and the dominant
 * wavelength it gives (issue 11).
 *
 * Through a lens of focal length F px an order of direction sine t lands at F t /
 * sqrt(1 - t^2); the first orders carry t = alpha, the cross orders (1, 1) sqrt 2 alpha, the
 * second orders (2, 0) 2 alpha. Without F, a ratio of two radii sets alpha:
 *   (1, 1) / (1, 0): rho^2 = 2 (1 - alpha^2) / (1 - 2 alpha^2), 1.462 (465 nm) to 1.51 (625 nm);
 *   (2, 0) / (1, 0): rho^2 = 4 (1 - alpha^2) / (1 - 4 alpha^2), 2.23 to 2.52,
 * eight times as sensitive. The lens is one for every lamp, so the lamps that show both
 * orders give its focal length F (their weighted median), and every lamp's colour then comes
 * from its own second orders' radius r2 = F tan(asin(2 alpha)) (or, where other lamps' light
 * hides them, from its first orders'); the cross orders' ratio only where no lamp shows a
 * second order. The radii are the centroids of the half-maximum run about each order's peak
 * along its ray: the peak of a dispersed narrow-band streak 20-60 px long moves by pixels
 * with the noise, its centroid much less. A white phosphor LED's lobes peak on its blue
 * line: the wavelength is that line's. */
#include <math.h>
#include <stddef.h>
#include <string.h>

#include "internal/calib_internal.h"
#include "internal/polar.h"

/* Profiles along a ray: 0.5 px steps, 3 px across-ray means (+-1 px). */
#define RAY_STEP_PX 0.5
#define RAY_MAX_SAMPLES 4096
/* An order's radius is taken when its across-ray mean peaks this many sigmas over the noise. */
#define ORDER_MIN_SIGMAS 10.0
/* Where the orders are sought, as multiples of the first-order radius: (1, 1) from blue to
 * red through lenses of 4 mm and up (as the crossing masks' bounds, psf_orders.c), (2, 0)
 * up to alpha 0.42 (790 nm at 531 lines/mm; 2 alpha stays under 0.84, short of evanescence). */
#define CROSS_LO 1.40
#define CROSS_HI 1.75
#define SECOND_LO 2.0
#define SECOND_HI 3.3
/* The first order's own radius on its ray is sought within this share of the coarse one. */
#define FIRST_SHARE 0.25
/* Half-maximum runs bridge dips of up to this many samples (noise on a streak's flank). */
#define RUN_GAP_SAMPLES 4
/* Unreadable stretches up to this many samples (12 px) inside a profile are bridged. */
#define BRIDGE_MAX_SAMPLES 24

/* The 3-px across-ray mean over bg at radius r on the ray (ca, sa) about (cx, cy); 0 when
 * a sample is off the image or on other lamps' light. */
static int ray_mean(const sc_image *work, double bg, const unsigned char *others, double cx, double cy, double ca,
                    double sa, double r, double *v)
{
    double s = 0, t;
    for (int o = -1; o <= 1; o++) {
        double x = cx + r * ca + o * sa, y = cy - r * sa + o * ca;
        if (!sci_polar_sample_point(work, x, y, &t) ||
            (others && others[(size_t)lround(y) * work->width + (size_t)lround(x)]))
            return 0;
        s += t - bg;
    }
    *v = s / 3.0;
    return 1;
}

/* Another lamp's order crossing the ray masks a strip some 10 px wide; where one crosses a
 * dispersed order (20-60 px long) the order's profile is bridged across it, linearly
 * between the readable samples either side, up to BRIDGE_MAX_SAMPLES: the centroid needs
 * the whole half-maximum run, not every pixel of it. */
static void bridge_gaps(double *v, unsigned char *ok, size_t n)
{
    for (size_t i = 1; i < n; i++) {
        if (ok[i] || !ok[i - 1])
            continue;
        size_t j = i;
        while (j < n && !ok[j])
            j++;
        if (j < n && j - i <= BRIDGE_MAX_SAMPLES)
            for (size_t q = i; q < j; q++) {
                double t = (double)(q - i + 1) / (double)(j - i + 1);
                v[q] = (1.0 - t) * v[i - 1] + t * v[j];
                ok[q] = 1;
            }
        i = j;
    }
}

/* The radius of an order on the ray at angle a_deg between radii lo and hi: the centroid
 * of the half-maximum run about the profile's peak (the brightest readable sample). 0 when
 * the peak stands under ORDER_MIN_SIGMAS sigma or the run reaches the range's end or an
 * unreadable sample (off the image, another lamp's light): the order may be cut there and
 * its centroid biased. *peak gets the peak. */
static double order_on_ray(const sc_image *work, double bg, const unsigned char *others, double cx, double cy,
                           double a_deg, double lo, double hi, double sigma, double *peak)
{
    double v[RAY_MAX_SAMPLES];
    unsigned char ok[RAY_MAX_SAMPLES];
    double a = a_deg * M_PI / 180.0, ca = cos(a), sa = sin(a);
    size_t n = 0, ipk = 0;
    int any = 0;
    *peak = 0;
    for (double r = lo; r <= hi && n < RAY_MAX_SAMPLES; r += RAY_STEP_PX, n++)
        ok[n] = (unsigned char)ray_mean(work, bg, others, cx, cy, ca, sa, r, &v[n]);
    bridge_gaps(v, ok, n);
    for (size_t i = 0; i < n; i++)
        if (ok[i] && (!any || v[i] > v[ipk]))
            ipk = i, any = 1;
    if (!any || !(v[ipk] > ORDER_MIN_SIGMAS * sigma))
        return 0;
    double half = 0.5 * v[ipk];
    size_t i0 = ipk, i1 = ipk;
    for (size_t i = ipk, gap = 0;;) {
        if (i == 0 || !ok[i - 1])
            return 0;
        i--;
        if (v[i] > half)
            i0 = i, gap = 0;
        else if (++gap > RUN_GAP_SAMPLES)
            break;
    }
    for (size_t i = ipk, gap = 0;;) {
        if (i + 1 >= n || !ok[i + 1])
            return 0;
        i++;
        if (v[i] > half)
            i1 = i, gap = 0;
        else if (++gap > RUN_GAP_SAMPLES)
            break;
    }
    double sw = 0, sr = 0;
    for (size_t i = i0; i <= i1; i++)
        if (v[i] > half) {
            sw += v[i] - half;
            sr += (v[i] - half) * (lo + RAY_STEP_PX * (double)i);
        }
    *peak = v[ipk];
    return sw > 0 ? sr / sw : 0;
}

/* alpha from the radius ratio rho of order norm g (sqrt 2 or 2) over the first:
 * rho^2 (1 - g^2 a^2) = g^2 (1 - a^2), so a^2 = (rho^2 - g^2) / (g^2 (rho^2 - 1)). */
static double alpha_from_ratio(double rho, double g)
{
    double g2 = g * g, r2 = rho * rho;
    if (!(r2 > g2))
        return 0;
    return sqrt((r2 - g2) / (g2 * (r2 - 1.0)));
}

/* The peak radius of the brightest cross order (1, 1) near 45 deg from the lobes, between
 * CROSS_LO and CROSS_HI times the first-order radius rpk (0: none ORDER_MIN_SIGMAS over the
 * noise). Its ratio to rpk also tells the crossing masks the order is there
 * (solve1d_setup.c). */
static double cross_order_radius(const sc_image *work, double bg, const unsigned char *others, double cx,
                                 double cy, double lobe0_deg, double rpk, double sigma)
{
    double best = 0, rbest = 0;
    for (int k = 0; k < SC_PSF_GRATING_LOBES; k++) {
        double a = (lobe0_deg + 45.0 + 90.0 * k) * M_PI / 180.0, ca = cos(a), sa = sin(a);
        for (double r = CROSS_LO * rpk; r <= CROSS_HI * rpk; r += RAY_STEP_PX) {
            double v;
            if (ray_mean(work, bg, others, cx, cy, ca, sa, r, &v) && v > best) {
                best = v;
                rbest = r;
            }
        }
    }
    return best > ORDER_MIN_SIGMAS * sigma ? rbest : 0;
}

/* Along each measured lobe's ray: the first order's radius (its centroid, the coarse
 * radius rpk where another lamp's light hides it) and the second order's beyond it, their
 * ratio where both are seen; means weighted by the second order's peak squared (a
 * centroid's noise falls as the peak rises). */
static void second_orders(const sc_image *work, const unsigned char *others, double cx, double cy, double sigma,
                          const sc_psf *p, double rpk, sci_colour_radii *out)
{
    double w1 = 0, s1 = 0, wr = 0, sr = 0, w2 = 0, s2 = 0;
    for (size_t k = 0; k < p->lobe_count && k < SC_PSF_GRATING_LOBES; k++) {
        if (!p->lobe_measured[k])
            continue;
        double a = p->lobe_angle_deg[k], pk1, pk2;
        double r1 = order_on_ray(work, p->background_dn, others, cx, cy, a, (1.0 - FIRST_SHARE) * rpk,
                                 (1.0 + FIRST_SHARE) * rpk, sigma, &pk1);
        if (r1 > 0) {
            w1 += pk1 * pk1;
            s1 += pk1 * pk1 * r1;
        }
        double base = r1 > 0 ? r1 : rpk;
        double r2 = order_on_ray(work, p->background_dn, others, cx, cy, a, SECOND_LO * base, SECOND_HI * base,
                                 sigma, &pk2);
        if (!(r2 > 0))
            continue;
        w2 += pk2 * pk2;
        s2 += pk2 * pk2 * r2;
        if (r1 > 0) {
            wr += pk2 * pk2;
            sr += pk2 * pk2 * (r2 / r1);
        }
    }
    out->r1 = w1 > 0 ? s1 / w1 : rpk;
    out->r2 = w2 > 0 ? s2 / w2 : 0;
    out->r2_weight = w2;
    out->ratio = wr > 0 ? sr / wr : 0;
    out->ratio_weight = wr;
}

void sci_colour_radii_measure(const sc_image *work, const unsigned char *others, double cx, double cy, double sigma,
                          sc_psf *p, sci_colour_radii *out)
{
    memset(out, 0, sizeof *out);
    double rpk = 0;
    int nm = 0;
    double lobe0 = 0;
    for (size_t k = 0; k < p->lobe_count && k < SC_PSF_GRATING_LOBES; k++)
        if (p->lobe_measured[k]) {
            if (!nm)
                lobe0 = p->lobe_angle_deg[k] - 90.0 * (double)k;
            rpk += p->lobe_radius_px[k];
            nm++;
        }
    if (!nm)
        return;
    rpk /= nm;
    out->rpk = rpk;
    double r11 = cross_order_radius(work, p->background_dn, others, cx, cy, lobe0, rpk, sigma);
    if (r11 > 0)
        p->cross_order_ratio = r11 / rpk;
    second_orders(work, others, cx, cy, sigma, p, rpk, out);
    p->second_order_ratio = out->ratio;
}

/* The lens's focal length in px from the lamps whose first and second orders were both
 * seen: each ratio's alpha and first-order radius give F = r1 sqrt(1 - alpha^2) / alpha;
 * their weighted median (a lamp whose order was misread does not pull it). 0: none. */
double sci_colour_focal_px(const sci_colour_radii *r, size_t n)
{
    double total = 0;
    for (size_t i = 0; i < n; i++)
        if (alpha_from_ratio(r[i].ratio, 2.0) > 0)
            total += r[i].ratio_weight;
    if (!(total > 0))
        return 0;
    /* the smallest F whose cumulative weight (over the F no larger) reaches half */
    double best = 0;
    for (size_t i = 0; i < n; i++) {
        double ai = alpha_from_ratio(r[i].ratio, 2.0);
        if (!(ai > 0))
            continue;
        double fi = r[i].r1 * sqrt(1.0 - ai * ai) / ai, below = 0;
        for (size_t j = 0; j < n; j++) {
            double aj = alpha_from_ratio(r[j].ratio, 2.0);
            if (aj > 0 && r[j].r1 * sqrt(1.0 - aj * aj) / aj <= fi)
                below += r[j].ratio_weight;
        }
        if (below >= 0.5 * total && (!(best > 0) || fi < best))
            best = fi;
    }
    return best;
}

void sci_psf_colour_set(sc_psf *p, const sci_colour_radii *r, double shared_focal_px, const sc_calibrate_options *opts)
{
    double alpha = 0;
    int from = SC_COLOUR_UNKNOWN;
    if (opts->focal_px > 0 && r->rpk > 0) {
        alpha = sin(atan(r->rpk / opts->focal_px));
        from = SC_COLOUR_OPTICS;
    } else if (shared_focal_px > 0 && r->r2 > 0) {
        alpha = 0.5 * sin(atan(r->r2 / shared_focal_px)); /* the second order: 2 alpha */
        from = SC_COLOUR_SECOND_ORDERS;
    } else if (shared_focal_px > 0 && r->r1 > 0) {
        alpha = sin(atan(r->r1 / shared_focal_px));
        from = SC_COLOUR_FIRST_ORDERS;
    } else if (p->cross_order_ratio > 0) {
        alpha = alpha_from_ratio(p->cross_order_ratio, M_SQRT2);
        from = SC_COLOUR_CROSS_ORDERS;
    }
    if (!(alpha > 0 && alpha < 0.7))
        return;
    p->sin_diffraction = alpha;
    p->colour_from = from;
    if (opts->lines_per_mm > 0)
        p->wavelength_nm = alpha * 1e6 / opts->lines_per_mm;
}
