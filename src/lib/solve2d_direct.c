/* The video forward model M and its adjoint by direct summation in double: the reference
 * the FFT operator (float) is checked against, exact to rounding. O(N S K^2). */
#include <spincam/solve2d.h>

#include <string.h>

void sc_video_direct_forward(const sc_psfdict *d, size_t w, size_t h, const double *x, double *frame)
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
                        if (ox >= 0 && ox < (long)w) frame[oy * (long)w + ox] += v * kern[j * s + i];
                    }
                }
            }
    }
}

void sc_video_direct_adjoint(const sc_psfdict *d, size_t w, size_t h, const double *frame, double *x)
{
    long r = (long)d->radius, s = (long)d->size;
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
                        if (ox >= 0 && ox < (long)w) acc += frame[oy * (long)w + ox] * kern[j * s + i];
                    }
                }
                x[(k * h + (size_t)y) * w + (size_t)xx] = acc;
            }
    }
}
