/* M_PI is X/Open. */
#define _XOPEN_SOURCE 700
#include "internal/polar.h"

#include <math.h>

int sci_polar_sample_point(const sc_image *img, double x, double y, double *v)
{
    double w1 = (double)img->width - 1, h1 = (double)img->height - 1;
    if (!(x >= 0 && y >= 0 && x <= w1 && y <= h1)) {
        *v = 0;
        return 0;
    }
    size_t ix = (size_t)x, iy = (size_t)y;
    if (ix >= img->width - 1 && img->width > 1)
        ix = img->width - 2;
    if (iy >= img->height - 1 && img->height > 1)
        iy = img->height - 2;
    double fx = x - (double)ix, fy = y - (double)iy;
    const float *p = img->data + iy * img->width + ix;
    size_t sx = img->width > 1 ? 1 : 0, sy = img->height > 1 ? img->width : 0;
    double top = p[0] + fx * (p[sx] - p[0]);
    double bot = p[sy] + fx * (p[sy + sx] - p[sy]);
    *v = top + fy * (bot - top);
    return 1;
}

size_t sci_polar_resample(const sc_image *img, double cx, double cy, double r0, double dr,
                         size_t nr, double phi0_deg, double dphi_deg, size_t nphi,
                         double *out, unsigned char *valid)
{
    const double d2r = M_PI / 180.0;
    size_t count = 0;
    for (size_t j = 0; j < nphi; j++) {
        double phi = (phi0_deg + (double)j * dphi_deg) * d2r;
        double c = cos(phi), s = sin(phi);
        for (size_t i = 0; i < nr; i++) {
            double r = r0 + (double)i * dr;
            double v;
            int ok = sci_polar_sample_point(img, cx + r * c, cy - r * s, &v);
            out[i * nphi + j] = v;
            if (valid)
                valid[i * nphi + j] = (unsigned char)ok;
            count += (size_t)ok;
        }
    }
    return count;
}

/* The eight taps k = -3 .. 4 of the Lanczos-4 window: k itself, and cos and sin of pi k / 4
 * times the sign (-1)^k of sin(pi (t - k)) (computed once per resample, not per point). */
typedef struct lanczos4_taps {
    double k[8], cos_ak[8], sin_ak[8];
} lanczos4_taps;

static void lanczos4_taps_init(lanczos4_taps *t)
{
    for (int k = -3; k <= 4; k++) {
        double ak = M_PI * (double)k / 4.0, sign = (k & 1) ? -1.0 : 1.0;
        t->k[k + 3] = (double)k;
        t->cos_ak[k + 3] = sign * cos(ak);
        t->sin_ak[k + 3] = sign * sin(ak);
    }
}

/* A point this close to a pixel (in pixels) takes that pixel's value: the window's other
 * taps are below it there (they scale with sin(pi t) ~ pi t). */
#define LANCZOS4_ON_PIXEL 1e-9

/* sin and cos of a in [0, pi/4] by their Taylor series to a^15 and a^16: the first term
 * left out is below 5e-17 of the value (a^17 / 17! at pi/4), i.e. within an ulp, and no
 * libm call (sincos and its rounding-mode guard were a fifth of a batch's time). The
 * polynomials in a^2 are evaluated in Estrin's order (pairs, then pairs of pairs), whose
 * chain is 4 multiply-adds deep instead of Horner's 8. */
static void sincos_quarter(double a, double *s, double *c)
{
    static const double ps[8] = {1, -1.0 / 6, 1.0 / 120, -1.0 / 5040, 1.0 / 362880, -1.0 / 39916800,
                                 1.0 / 6227020800.0, -1.0 / 1307674368000.0};
    static const double pc[9] = {1, -1.0 / 2, 1.0 / 24, -1.0 / 720, 1.0 / 40320, -1.0 / 3628800,
                                 1.0 / 479001600, -1.0 / 87178291200.0, 1.0 / 20922789888000.0};
    double a2 = a * a, a4 = a2 * a2, a8 = a4 * a4;
    double s01 = ps[0] + ps[1] * a2, s23 = ps[2] + ps[3] * a2, s45 = ps[4] + ps[5] * a2, s67 = ps[6] + ps[7] * a2;
    double c01 = pc[0] + pc[1] * a2, c23 = pc[2] + pc[3] * a2, c45 = pc[4] + pc[5] * a2, c67 = pc[6] + pc[7] * a2;
    *s = a * ((s01 + s23 * a4) + (s45 + s67 * a4) * a8);
    *c = (c01 + c23 * a4) + (c45 + c67 * a4) * a8 + pc[8] * (a8 * a8);
}

/* Lanczos-4 weights (sinc windowed by a 4-lobe sinc) of the eight pixels floor(x) - 3 ..
 * floor(x) + 4 for a point at fraction t in [0, 1) past floor(x), up to a common factor:
 * returns their sum, by which the read divides once (unit sum). w_k ~ sin(pi x) sin(pi x /
 * 4) / x^2 with x = t - k; sin(pi x) = (-1)^k sin(pi t) is common to all eight taps, so
 * only sin(pi x / 4) is computed, by the angle difference from sin and cos of pi t / 4:
 * no libm call, and the normalising division once per point in the read. (1 / x^2 as the
 * product of the other taps' x^2 was slower: two chains of seven products.) On a pixel (t
 * within LANCZOS4_ON_PIXEL of 0 or 1) the weights are that pixel's alone. */
static double lanczos4_weights(const lanczos4_taps *taps, double t, double *w)
{
    if (t < LANCZOS4_ON_PIXEL || t > 1 - LANCZOS4_ON_PIXEL) {
        for (int k = 0; k < 8; k++)
            w[k] = 0;
        w[t < LANCZOS4_ON_PIXEL ? 3 : 4] = 1;
        return 1;
    }
    double s4, c4;
    sincos_quarter(M_PI_4 * t, &s4, &c4);
    for (int k = 0; k < 8; k++) {
        double x = t - taps->k[k];
        w[k] = (s4 * taps->cos_ak[k] - c4 * taps->sin_ak[k]) / (x * x);
    }
    /* pairwise: four independent adds, not a chain of eight */
    return ((w[0] + w[1]) + (w[2] + w[3])) + ((w[4] + w[5]) + (w[6] + w[7]));
}

static int sample_point_lanczos(const lanczos4_taps *taps, const sc_image *img, double x, double y, double *v)
{
    if (!(x >= 3 && y >= 3 && x < (double)img->width - 5 && y < (double)img->height - 5))
        return sci_polar_sample_point(img, x, y, v);
    long ix = (long)floor(x), iy = (long)floor(y);
    double wx[8], wy[8];
    double sum = lanczos4_weights(taps, x - (double)ix, wx) * lanczos4_weights(taps, y - (double)iy, wy);
    const float *row = img->data + (size_t)(iy - 3) * img->width + (size_t)(ix - 3);
    /* down the eight columns side by side, then across: the eight column sums are
     * independent chains held in registers (a row-by-row sum was one chain of 64 adds,
     * an array of column sums went through memory) */
    double c0 = 0, c1 = 0, c2 = 0, c3 = 0, c4 = 0, c5 = 0, c6 = 0, c7 = 0;
    for (int j = 0; j < 8; j++, row += img->width) {
        double wj = wy[j];
        c0 += wj * row[0], c1 += wj * row[1], c2 += wj * row[2], c3 += wj * row[3];
        c4 += wj * row[4], c5 += wj * row[5], c6 += wj * row[6], c7 += wj * row[7];
    }
    double s = ((wx[0] * c0 + wx[1] * c1) + (wx[2] * c2 + wx[3] * c3)) +
               ((wx[4] * c4 + wx[5] * c5) + (wx[6] * c6 + wx[7] * c7));
    *v = s / sum;
    return 1;
}

int sci_polar_sample_point_fine(const sc_image *img, double x, double y, double *v)
{
    lanczos4_taps taps;
    lanczos4_taps_init(&taps);
    return sample_point_lanczos(&taps, img, x, y, v);
}

size_t sci_polar_resample_fine(const sc_image *img, double cx, double cy, double r0, double dr, size_t nr,
                              double phi0_deg, double dphi_deg, size_t nphi, double *out, unsigned char *valid)
{
    const double d2r = M_PI / 180.0;
    lanczos4_taps taps;
    lanczos4_taps_init(&taps);
    size_t count = 0;
    for (size_t j = 0; j < nphi; j++) {
        double phi = (phi0_deg + (double)j * dphi_deg) * d2r;
        double c = cos(phi), s = sin(phi);
        for (size_t i = 0; i < nr; i++) {
            double r = r0 + (double)i * dr, v;
            int ok = sample_point_lanczos(&taps, img, cx + r * c, cy - r * s, &v);
            out[i * nphi + j] = v;
            if (valid)
                valid[i * nphi + j] = (unsigned char)ok;
            count += (size_t)ok;
        }
    }
    return count;
}

void sci_polar_angles(double phi0_deg, double dphi_deg, size_t nphi, double *cs)
{
    const double d2r = M_PI / 180.0;
    for (size_t j = 0; j < nphi; j++) {
        double phi = (phi0_deg + (double)j * dphi_deg) * d2r;
        cs[2 * j] = cos(phi);
        cs[2 * j + 1] = sin(phi);
    }
}

/* The test sample_point_lanczos makes through sci_polar_sample_point: on the image. */
static int on_image(const sc_image *img, double x, double y)
{
    return x >= 0 && y >= 0 && x <= (double)img->width - 1 && y <= (double)img->height - 1;
}

size_t sci_polar_on_image(const sc_image *img, double cx, double cy, double r0, double dr, size_t nr,
                          const double *cs, size_t nphi, unsigned char *valid)
{
    size_t count = 0;
    for (size_t j = 0; j < nphi; j++) {
        double c = cs[2 * j], s = cs[2 * j + 1];
        for (size_t i = 0; i < nr; i++) {
            double r = r0 + (double)i * dr;
            int ok = on_image(img, cx + r * c, cy - r * s);
            valid[i * nphi + j] = (unsigned char)ok;
            count += (size_t)ok;
        }
    }
    return count;
}

void sci_polar_arc_fine(const sc_image *img, double cx, double cy, double r, const double *cs, size_t count,
                        double *out)
{
    lanczos4_taps taps;
    lanczos4_taps_init(&taps);
    for (size_t j = 0; j < count; j++)
        sample_point_lanczos(&taps, img, cx + r * cs[2 * j], cy - r * cs[2 * j + 1], &out[j]);
}
