/* Telling a point source's DC spot from the diffraction orders of another source, by the
 * grating's geometry (DESIGN.md, "where the orders land").
 *
 * Every spot of the order lattice has neighbours near one radius r, 90 deg apart, so
 * being surrounded is not enough. What sets a DC spot apart: along its own four lattice
 * rays (90 deg apart) its first orders sit at one radius r(lambda), all four lit, of
 * nearly equal brightness and all much dimmer than the spot itself. An order (m, n) of a
 * source sees along its rays the source's DC spot (brighter than itself) at one radius and
 * its other neighbours at other radii and off the rays (the tangent of the projection
 * moves the cross orders to ~1.035 r at ~88 deg and (2, 0) to ~1.24 r for visible light),
 * so no single radius lights all its rays. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "internal/calib_internal.h"
#include "internal/polar.h"
#include "internal/alloc_large.h"

#define STAR_SMOOTH 2 /* radial half-width of the smoothing box, px */

/* Mean of the image minus bg over perpendicular offsets -half..half (px) across the ray
 * at radius r and display angle a; 0 when any sample is off the image. */
static int ray_mean(const sc_image *img, double bg, double cx, double cy, double ca, double sa, double r,
                    int half, double *v)
{
    double s = 0, t;
    for (int o = -half; o <= half; o++) {
        /* the perpendicular of (cos a, -sin a) in pixel coordinates is (sin a, cos a) */
        if (!sci_polar_sample_point(img, cx + r * ca + o * sa, cy - r * sa + o * ca, &t)) {
            *v = 0;
            return 0;
        }
        s += t - bg;
    }
    *v = s / (2 * half + 1);
    return 1;
}

/* The brightness-weighted mean folded angle of the kept pixels (folded angle, weight)
 * within 0.6 deg of a (a lobe is a fraction of a degree wide; the star test's rays 1-2
 * px), in (-45, 45]. */
static double lattice_refine(const double *kept, size_t nk, double a)
{
    double sw = 0, swa = 0;
    for (size_t i = 0; i < nk; i++) {
        double d = remainder(kept[2 * i] - a, 90.0);
        if (fabs(d) <= 0.6) {
            sw += kept[2 * i + 1];
            swa += kept[2 * i + 1] * d;
        }
    }
    if (sw > 0)
        a += swa / sw;
    a = fmod(fmod(a, 90.0) + 90.0, 90.0);
    return a > 45.0 ? a - 90.0 : a;
}

size_t sci_star_lattice_candidates(const sc_image *img, double bg, double sigma, const double (*xy)[2], size_t n,
                                   double r_in, double *cand, size_t max)
{
    /* Pixels clearly above the noise, counted by angle folded modulo 90 deg about the
     * bright spot they are nearest to: each source's orders add up at the lattice angle
     * (shared: one grating), another source's light seen from here spreads over many
     * angles. Counts, not values, so that a bright DC spot weighs no more than its few
     * pixels; each spot's histogram normalised, so that one large star does not decide.
     * One pass over the image; the pixels about the brightest spot are kept for the
     * refinement. */
    enum { NB = 360 }; /* 0.25 deg bins over 90 deg */
    double hist[NB] = {0};
    double *one = calloc(n * NB, sizeof *one), *tot = calloc(n, sizeof *tot);
    size_t cap = 4096, nk = 0;
    double *kept = malloc(2 * cap * sizeof *kept); /* folded angle, weight */
    double thr = bg + 5.0 * sigma;
    if (!one || !tot || !kept) {
        free(one);
        free(tot);
        free(kept);
        return 0;
    }
    for (long y = 0; y < (long)img->height; y++)
        for (long x = 0; x < (long)img->width; x++) {
            double v = img->data[(size_t)y * img->width + (size_t)x];
            if (!(v > thr))
                continue;
            size_t k = 0;
            double dk = hypot((double)x - xy[0][0], (double)y - xy[0][1]);
            for (size_t o = 1; o < n; o++) {
                double d = hypot((double)x - xy[o][0], (double)y - xy[o][1]);
                if (d < dk) {
                    dk = d;
                    k = o;
                }
            }
            if (dk < r_in)
                continue;
            double f = fmod(fmod(atan2(xy[k][1] - (double)y, (double)x - xy[k][0]) * 180.0 / M_PI, 90.0) + 90.0, 90.0);
            one[k * NB + (size_t)(f / 90.0 * NB) % NB] += 1.0;
            tot[k] += 1.0;
            if (k == 0) {
                if (nk == cap) {
                    double *g = realloc(kept, 4 * cap * sizeof *kept);
                    if (!g)
                        continue;
                    kept = g;
                    cap *= 2;
                }
                kept[2 * nk] = f;
                kept[2 * nk + 1] = v - thr;
                nk++;
            }
        }
    for (size_t k = 0; k < n; k++)
        for (size_t b = 0; b < NB && tot[k] > 0; b++)
            hist[b] += one[k * NB + b] / tot[k];
    /* 1 deg box smoothing, circular */
    double sm[NB];
    for (size_t b = 0; b < NB; b++) {
        double s = 0;
        for (int d = -2; d <= 2; d++)
            s += hist[(b + NB + (size_t)(NB + d)) % NB];
        sm[b] = s;
    }
    /* The strongest peaks (a bin no lower than any within 2 deg), strongest first: two
     * lamps on a diagonal or at 30 deg can lift another order's ray (the cross orders',
     * the (2, 1) orders') over the first orders'. */
    size_t nc = 0;
    unsigned char used[NB] = {0};
    while (nc + 2 <= max) {
        size_t arg = NB;
        for (size_t b = 0; b < NB; b++) {
            if (used[b] || !(sm[b] > 0))
                continue;
            int top = 1;
            for (int d = -8; d <= 8 && top; d++)
                top = sm[(b + NB + (size_t)(NB + d)) % NB] <= sm[b];
            if (top && (arg == NB || sm[b] > sm[arg]))
                arg = b;
        }
        if (arg == NB)
            break;
        for (int d = -8; d <= 8; d++)
            used[(arg + NB + (size_t)(NB + d)) % NB] = 1;
        double a = ((double)arg + 0.5) * 90.0 / NB;
        cand[nc++] = lattice_refine(kept, nk, a);
        cand[nc++] = lattice_refine(kept, nk, a + 45.0);
    }
    if (nc == 0 && max >= 1)
        cand[nc++] = 0.0;
    free(one);
    free(tot);
    free(kept);
    return nc;
}

/* A star's profile is lit when its dimmest ray rises this many of the profile's noise. */
#define STAR_PEAK_SIGMAS 5.0
/* Its band: radii where the dimmest ray stays this many noise sigmas up, across gaps of at
 * most STAR_BAND_GAP px (a phosphor LED dips between its blue line and its broad band). */
#define STAR_BAND_SIGMAS 3.0
#define STAR_BAND_GAP 8
/* The rays' brightest on-ray value is looked for within this many px of the star radius. */
#define STAR_NEIGHBOUR_HALF 3
/* A DC spot's first orders are alike: the brightest (bar one) within this factor of the
 * dimmest. */
#define STAR_ALIKE_FACTOR 3.0

/* The four lattice rays about the spot from r_in, a sample per px: across-ray means (+-2
 * px) R, on-ray values (+-1 px) C, on-image flags V, and the star profile S. */
typedef struct star_rays {
    size_t nr;
    double r_in;
    double *R, *C, *S;
    unsigned char *V;
} star_rays;

static void star_rays_free(star_rays *sr)
{
    free(sr->R);
    free(sr->C);
    free(sr->V);
    free(sr->S);
}

static sc_status star_rays_read(const sc_image *img, double bg, double cx, double cy, double lattice_deg,
                                star_rays *sr, sc_error *err)
{
    size_t nr = sr->nr;
    sr->R = sci_alloc_large(4 * nr, sizeof *sr->R);
    sr->C = sci_alloc_large(4 * nr, sizeof *sr->C);
    sr->V = sci_alloc_large(4 * nr, 1);
    sr->S = sci_alloc_large(nr, sizeof *sr->S);
    if (!sr->R || !sr->C || !sr->V || !sr->S) {
        star_rays_free(sr);
        return sc_error_set(err, SC_ERR_NOMEM, "out of memory");
    }
    for (int k = 0; k < 4; k++) {
        double a = (lattice_deg + 90.0 * k) * M_PI / 180.0, ca = cos(a), sa = sin(a);
        for (size_t i = 0; i < nr; i++) {
            double r = sr->r_in + (double)i;
            sr->V[k * nr + i] = (unsigned char)ray_mean(img, bg, cx, cy, ca, sa, r, 2, &sr->R[k * nr + i]);
            if (sr->V[k * nr + i])
                ray_mean(img, bg, cx, cy, ca, sa, r, 1, &sr->C[k * nr + i]);
            else
                sr->C[k * nr + i] = 0;
        }
    }
    return SC_OK;
}

/* Star profile: the dimmest lit ray at each radius (radially smoothed), so light that
 * crosses one ray (another source's) cannot make a star, only all four together. Returns
 * the profile's best radius index in *ib and its level. */
static double star_profile(star_rays *sr, size_t *ib, sci_star *out)
{
    size_t nr = sr->nr;
    double best = -INFINITY;
    *ib = 0;
    for (size_t i = 0; i < nr; i++) {
        double m = INFINITY;
        int lit = 0;
        for (int k = 0; k < 4; k++) {
            double s = 0;
            int c = 0, ok = 1;
            for (long d = -STAR_SMOOTH; d <= STAR_SMOOTH; d++) {
                long j = (long)i + d;
                if (j < 0 || j >= (long)nr)
                    continue;
                ok &= sr->V[k * nr + (size_t)j];
                s += sr->R[k * nr + (size_t)j];
                c++;
            }
            if (!ok || !c)
                continue;
            lit++;
            m = fmin(m, s / c);
        }
        sr->S[i] = lit ? m : -INFINITY;
        out->rays_on_image = lit > out->rays_on_image ? lit : out->rays_on_image;
        if (lit && sr->S[i] > best) {
            best = sr->S[i];
            *ib = i;
        }
    }
    return best;
}

/* The brightest on-ray value near the star radius in each lit direction, sorted
 * descending into v; returns how many. */
static int star_neighbours(const star_rays *sr, size_t ib, double v[4])
{
    size_t nr = sr->nr;
    int nl = 0;
    for (int k = 0; k < 4; k++) {
        double m = -INFINITY;
        int ok = 0;
        for (long d = -STAR_NEIGHBOUR_HALF; d <= STAR_NEIGHBOUR_HALF; d++) {
            long j = (long)ib + d;
            if (j < 0 || j >= (long)nr || !sr->V[k * nr + (size_t)j])
                continue;
            ok = 1;
            m = fmax(m, sr->C[k * nr + (size_t)j]);
        }
        if (ok)
            v[nl++] = m;
    }
    for (int a2 = 0; a2 < nl; a2++)
        for (int b2 = a2 + 1; b2 < nl; b2++)
            if (v[b2] > v[a2]) {
                double t = v[a2];
                v[a2] = v[b2];
                v[b2] = t;
            }
    return nl;
}

/* The band of the star about ib: [*a, *b], radii indices. */
static void star_band(const star_rays *sr, size_t ib, double noise, size_t *a, size_t *b)
{
    size_t gap = 0;
    *a = *b = ib;
    for (size_t j = ib; j-- > 0;) {
        if (sr->S[j] > STAR_BAND_SIGMAS * noise) {
            *a = j;
            gap = 0;
        } else if (++gap > STAR_BAND_GAP) {
            break;
        }
    }
    gap = 0;
    for (size_t j = ib + 1; j < sr->nr; j++) {
        if (sr->S[j] > STAR_BAND_SIGMAS * noise) {
            *b = j;
            gap = 0;
        } else if (++gap > STAR_BAND_GAP) {
            break;
        }
    }
}

/* Each ray's brightest value in the band; the second brightest ray, so that another
 * source's DC spot on one ray does not count as this one's order. */
static double star_order_peak(const star_rays *sr, size_t a, size_t b)
{
    size_t nr = sr->nr;
    double rp[4];
    int nrp = 0;
    for (int k = 0; k < 4; k++) {
        double op = -INFINITY;
        for (size_t j = a; j <= b; j++)
            if (sr->V[k * nr + j])
                op = fmax(op, sr->C[k * nr + j]);
        if (isfinite(op))
            rp[nrp++] = op;
    }
    double first = 0, second = 0;
    for (int k = 0; k < nrp; k++) {
        if (rp[k] > first) {
            second = first;
            first = rp[k];
        } else if (rp[k] > second) {
            second = rp[k];
        }
    }
    return nrp >= 3 ? second : first;
}

sc_status sci_star_test(const sc_image *img, double bg, double sigma, double cx, double cy, double hr,
                       double peak, int clipped, double lattice_deg, sci_star *out, sc_error *err)
{
    memset(out, 0, sizeof *out);
    double W = (double)img->width - 1, H = (double)img->height - 1;
    double r_in = fmax(12.0, 3.0 * hr + 6.0);
    double r_out = fmax(fmax(hypot(cx, cy), hypot(W - cx, cy)), fmax(hypot(cx, H - cy), hypot(W - cx, H - cy)));
    r_out = fmin(r_out, 6000.0);
    if (r_out <= r_in + 8)
        return SC_OK;
    star_rays sr = {(size_t)(r_out - r_in), r_in, NULL, NULL, NULL, NULL};
    sc_status st = star_rays_read(img, bg, cx, cy, lattice_deg, &sr, err);
    if (st)
        return st;
    double noise = sigma / sqrt(10.0); /* a 5 x 5 mean of bilinear samples */
    size_t ib;
    double best = star_profile(&sr, &ib, out);
    if (best > STAR_PEAK_SIGMAS * noise) {
        out->radius_px = r_in + (double)ib;
        out->level = best;
        /* one far brighter than the spot itself is the DC spot this spot is an order of */
        double v[4];
        int nl = star_neighbours(&sr, ib, v);
        double hi = nl ? v[0] : 0, lo = nl ? v[nl - 1] : 0;
        /* one ray may hold another source's DC spot (a lamp on this one's lobe ray): the
         * brightness tests read the next brightest */
        double hi2 = nl >= 3 ? v[1] : hi;
        out->brightest_neighbour = hi;
        size_t a, b;
        star_band(&sr, ib, noise, &a, &b);
        out->r_lo_px = r_in + (double)a;
        out->r_hi_px = r_in + (double)b;
        out->order_peak = star_order_peak(&sr, a, b);
        /* A DC spot is the centre of its star: its first orders alike on every lit ray
         * (an order's neighbours are its DC spot, far brighter, and dimmer orders), or,
         * where another source's light lies on one ray, all much dimmer than itself. A
         * clipped spot's true peak is unknown (a saturated calibration with well-exposed
         * lobes): then only no neighbour may be clipped too. */
        int alike = nl >= 2 && hi2 <= STAR_ALIKE_FACTOR * lo;
        out->is_dc = nl > 0 && (clipped ? hi2 < 0.98 * peak : alike || (hi2 < 0.5 * peak && best < 0.25 * peak));
    }
    star_rays_free(&sr);
    return SC_OK;
}

/* Sets mask pixels within `half` px of the segment from radius r0 to r1 along display
 * angle a (deg) about (cx, cy). */
static void mask_ray(unsigned char *mask, size_t w, size_t h, double cx, double cy, double a_deg, double r0,
                     double r1, double half)
{
    double a = a_deg * M_PI / 180.0, ca = cos(a), sa = sin(a);
    int entered = 0;
    /* 1 px steps with a disc of radius >= 3 px leave no gap */
    for (double r = r0; r <= r1; r += 1.0) {
        double px = cx + r * ca, py = cy - r * sa;
        if (px < -half || py < -half || px > (double)w - 1 + half || py > (double)h - 1 + half) {
            if (entered)
                break; /* a ray from a point on the image leaves it once */
            continue;
        }
        entered = 1;
        for (long y = (long)floor(py - half); y <= (long)ceil(py + half); y++) {
            if (y < 0 || y >= (long)h)
                continue;
            for (long x = (long)floor(px - half); x <= (long)ceil(px + half); x++)
                if (x >= 0 && x < (long)w && (x - px) * (x - px) + (y - py) * (y - py) <= half * half)
                    mask[(size_t)y * w + (size_t)x] = 1;
        }
    }
}

void sci_star_mask(unsigned char *mask, size_t w, size_t h, double cx, double cy, double dc_radius,
                  double lattice_deg, double r_lo, double blur_px)
{
    for (long y = (long)floor(cy - dc_radius); y <= (long)ceil(cy + dc_radius); y++)
        for (long x = (long)floor(cx - dc_radius); x <= (long)ceil(cx + dc_radius); x++)
            if (x >= 0 && y >= 0 && x < (long)w && y < (long)h &&
                (x - cx) * (x - cx) + (y - cy) * (y - cy) <= dc_radius * dc_radius)
                mask[(size_t)y * w + (size_t)x] = 1;
    double r_far = hypot((double)w, (double)h) + fabs(cx) + fabs(cy);
    /* Orders (m, n), |m|, |n| <= 2: every one lies on a ray at atan2(n, m) from the
     * lattice angle, from sqrt(m^2 + n^2) r_lo outward (the tangent only pushes it out). */
    for (int m = -2; m <= 2; m++)
        for (int n = -2; n <= 2; n++) {
            if (!m && !n)
                continue;
            /* rays through (2, 0) and (2, 2) are those of (1, 0) and (1, 1) */
            if ((abs(m) == 2 && (n == 0 || abs(n) == 2)) || (abs(n) == 2 && m == 0))
                continue;
            double a = lattice_deg + atan2((double)n, (double)m) * 180.0 / M_PI;
            double r0 = hypot((double)m, (double)n) * r_lo - 10.0 - 3.0 * blur_px;
            mask_ray(mask, w, h, cx, cy, a, fmax(r0, dc_radius), r_far, 3.0 + 1.5 * blur_px);
        }
}
