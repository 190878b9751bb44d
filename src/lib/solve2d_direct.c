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

/* Kernel k alone, as a one-kernel dictionary view. */
static sc_psfdict one_kernel(const sc_psfdict *d, size_t k)
{
    sc_psfdict v = *d;
    v.count = 1;
    v.kernels = d->kernels + k * d->size * d->size;
    v.angles_deg = d->angles_deg ? d->angles_deg + k : NULL;
    return v;
}

void sc_video_direct_forward_gated(const sc_psfdict *d, size_t w, const sc_video_gate *g, const double *x,
                                   double *frame, double *scratch)
{
    size_t h = g->height, mh = g->rows_out;
    memset(frame, 0, mh * w * sizeof(double));
    for (size_t k = 0; k < d->count; k++) {
        sc_psfdict v = one_kernel(d, k);
        sc_video_direct_forward(&v, w, h, x + k * w * h, scratch);
        for (size_t m = 0; m < mh; m++) {
            double wk = g->weights[k * mh + m];
            for (size_t i = 0; wk != 0 && i < w; i++) frame[m * w + i] += wk * scratch[g->src_row[m] * w + i];
        }
    }
}

void sc_video_direct_adjoint_gated(const sc_psfdict *d, size_t w, const sc_video_gate *g, const double *frame,
                                   double *x, double *scratch)
{
    size_t h = g->height, mh = g->rows_out;
    for (size_t k = 0; k < d->count; k++) {
        memset(scratch, 0, w * h * sizeof(double));
        for (size_t m = 0; m < mh; m++) {
            double wk = g->weights[k * mh + m];
            for (size_t i = 0; wk != 0 && i < w; i++) scratch[g->src_row[m] * w + i] += wk * frame[m * w + i];
        }
        sc_psfdict v = one_kernel(d, k);
        sc_video_direct_adjoint(&v, w, h, scratch, x + k * w * h);
    }
}
