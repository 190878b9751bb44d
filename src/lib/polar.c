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

/* cos and sin of pi k / 4 for the eight taps k = -3 .. 4 of the Lanczos-4 window (the
 * same expressions the weights used inline; computed once per resample, not per point),
 * k itself and the sign (-1)^k of sin(pi (t - k)). */
typedef struct lanczos4_taps {
    double cos_ak[8], sin_ak[8], k[8], sign[8];
} lanczos4_taps;

static void lanczos4_taps_init(lanczos4_taps *t)
{
    for (int k = -3; k <= 4; k++) {
        double ak = M_PI * (double)k / 4.0;
        t->cos_ak[k + 3] = cos(ak);
        t->sin_ak[k + 3] = sin(ak);
        t->k[k + 3] = (double)k;
        t->sign[k + 3] = (k & 1) ? -1.0 : 1.0;
    }
}

/* Lanczos-4 weights (sinc windowed by a 4-lobe sinc, normalised to unit sum) of the eight
 * pixels floor(x) - 3 .. floor(x) + 4 for a point at fraction t past floor(x). sin(pi (t -
 * k)) alternates in sign with k, so two sines serve all eight taps. The taps are computed
 * without a branch (the compiler can then do two at once) and the tap at x = 0 set to 1
 * afterwards; the sum adds them in tap order: the weights are those of a tap-by-tap loop,
 * bit for bit (a sign flip by -1.0 is exact). */
static void lanczos4_weights(const lanczos4_taps *taps, double t, double *w)
{
    double s1 = sin(M_PI * t), s4 = sin(M_PI * t / 4.0), c4 = cos(M_PI * t / 4.0), v[8], sum = 0;
    for (int k = 0; k < 8; k++) {
        double x = t - taps->k[k];
        /* sin(pi x) = (-1)^k sin(pi t); sin(pi x / 4) by the angle difference */
        double sp = taps->sign[k] * s1;
        double sq = s4 * taps->cos_ak[k] - c4 * taps->sin_ak[k];
        v[k] = 4.0 * sp * sq / (M_PI * M_PI * x * x);
    }
    for (int k = 0; k < 8; k++) {
        if (fabs(t - taps->k[k]) < 1e-9)
            v[k] = 1.0;
        sum += v[k];
    }
    for (int k = 0; k < 8; k++)
        w[k] = v[k] / sum;
}

static int sample_point_lanczos(const lanczos4_taps *taps, const sc_image *img, double x, double y, double *v)
{
    if (!(x >= 3 && y >= 3 && x < (double)img->width - 5 && y < (double)img->height - 5))
        return sci_polar_sample_point(img, x, y, v);
    long ix = (long)floor(x), iy = (long)floor(y);
    double wx[8], wy[8], s = 0;
    lanczos4_weights(taps, x - (double)ix, wx);
    lanczos4_weights(taps, y - (double)iy, wy);
    const float *row = img->data + (size_t)(iy - 3) * img->width + (size_t)(ix - 3);
    for (int j = 0; j < 8; j++, row += img->width) {
        /* the products apart (the compiler takes them two at a time), summed in tap order
         * as before: the same value */
        double prod[8], rs = 0;
        for (int i = 0; i < 8; i++)
            prod[i] = wx[i] * row[i];
        for (int i = 0; i < 8; i++)
            rs += prod[i];
        s += wy[j] * rs;
    }
    *v = s;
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
