/* Helpers of the video solver tests: an analytic star PSF and a direct (double, no FFT)
 * implementation of the forward model that the FFT operator is checked against. */
#ifndef SPINCAM_VIDEO_TESTLIB_H
#define SPINCAM_VIDEO_TESTLIB_H

#include <math.h>
#include <spincam/image.h>
#include <spincam/psfdict.h>
#include <stdlib.h>
#include <string.h>

/* A 4-lobe star: DC spot (weight dc) at the centre plus 4 first-order lobes, Gaussian
 * spots elongated radially, at radius `radius` px, angles 0/90/180/270 + tilt (display
 * degrees). size x size image, centre ((size-1)/2, (size-1)/2). Sums to 1. */
static inline void vt_star_kernel(sc_image *k, size_t size, double radius, double dc, double tilt_deg)
{
    k->width = k->height = size;
    k->data = calloc(size * size, sizeof(float));
    k->bits_per_sample = 32;
    k->is_float = 1;
    double c = (double)(size - 1) / 2, sum = 0;
    for (size_t y = 0; y < size; y++)
        for (size_t x = 0; x < size; x++) {
            double dx = (double)x - c, dy = (double)y - c, v = dc * exp(-(dx * dx + dy * dy) / (2 * 0.6 * 0.6));
            for (int l = 0; l < 4; l++) {
                double a = (tilt_deg + 90.0 * l) * 3.14159265358979323846 / 180.0;
                double ux = cos(a), uy = -sin(a); /* display angle: y down */
                double along = dx * ux + dy * uy - radius, across = -dx * uy + dy * ux;
                v += (1 - dc) / 4 * exp(-along * along / (2 * 1.5 * 1.5) - across * across / (2 * 0.7 * 0.7));
            }
            k->data[y * size + x] = (float)v;
            sum += v;
        }
    for (size_t i = 0; i < size * size; i++) k->data[i] = (float)(k->data[i] / sum);
}

/* Direct linear convolution model in double: frame = sum_k conv(x_k, kernel_k), cropped. */
static inline void vt_forward_direct(const sc_psfdict *d, size_t w, size_t h, const double *x, double *frame)
{
    long r = (long)d->radius, s = (long)d->size;
    memset(frame, 0, w * h * sizeof(double));
    for (size_t k = 0; k < d->count; k++) {
        const float *kern = d->kernels + k * d->size * d->size;
        for (long y = 0; y < (long)h; y++)
            for (long xx = 0; xx < (long)w; xx++) {
                double v = x[(k * h + (size_t)y) * w + (size_t)xx];
                if (v == 0) continue;
                for (long j = 0; j < s; j++) {
                    long oy = y + j - r;
                    if (oy < 0 || oy >= (long)h) continue;
                    for (long i = 0; i < s; i++) {
                        long ox = xx + i - r;
                        if (ox < 0 || ox >= (long)w) continue;
                        frame[oy * (long)w + ox] += v * kern[j * s + i];
                    }
                }
            }
    }
}

static inline void vt_adjoint_direct(const sc_psfdict *d, size_t w, size_t h, const double *frame, double *x)
{
    long r = (long)d->radius, s = (long)d->size;
    memset(x, 0, w * h * d->count * sizeof(double));
    for (size_t k = 0; k < d->count; k++) {
        const float *kern = d->kernels + k * d->size * d->size;
        for (long y = 0; y < (long)h; y++)
            for (long xx = 0; xx < (long)w; xx++) {
                double acc = 0;
                for (long j = 0; j < s; j++) {
                    long oy = y + j - r;
                    if (oy < 0 || oy >= (long)h) continue;
                    for (long i = 0; i < s; i++) {
                        long ox = xx + i - r;
                        if (ox < 0 || ox >= (long)w) continue;
                        acc += frame[oy * (long)w + ox] * kern[j * s + i];
                    }
                }
                x[(k * h + (size_t)y) * w + (size_t)xx] = acc;
            }
    }
}

static inline double vt_psnr(const float *a, const float *truth, size_t n)
{
    double peak = 0, mse = 0;
    for (size_t i = 0; i < n; i++) {
        if (truth[i] > peak) peak = truth[i];
        double d = (double)a[i] - truth[i];
        mse += d * d;
    }
    mse /= (double)n;
    return 10 * log10(peak * peak / (mse > 1e-300 ? mse : 1e-300));
}

/* Correlation over all voxels of the motion (each video minus its own temporal mean) of
 * n frames of s pixels: 1 for the truth's motion, 0 for a static video. */
static inline double vt_motion_corr(const float *got, const float *truth, size_t n, size_t s)
{
    double ab = 0, aa = 0, bb = 0;
    for (size_t i = 0; i < s; i++) {
        double ma = 0, mb = 0;
        for (size_t k = 0; k < n; k++) ma += got[k * s + i], mb += truth[k * s + i];
        ma /= (double)n, mb /= (double)n;
        for (size_t k = 0; k < n; k++) {
            double a = got[k * s + i] - ma, b = truth[k * s + i] - mb;
            ab += a * b, aa += a * a, bb += b * b;
        }
    }
    return aa > 0 && bb > 0 ? ab / sqrt(aa * bb) : 0;
}

#endif
