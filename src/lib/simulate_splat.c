/* M_PI is X/Open. */
#define _XOPEN_SOURCE 700
/* Placing rotated PSF samples: bilinear splats into a double accumulator, and the blur. */
#include "internal/simulate_render.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

static inline void splat(double *acc, long W, long H, double X, double Y, double v)
{
    double fx = floor(X), fy = floor(Y);
    double ax = X - fx, ay = Y - fy;
    if (fx >= 0 && fy >= 0 && fx < (double)(W - 1) && fy < (double)(H - 1)) {
        double *p = acc + (long)fy * W + (long)fx;
        double b = v * ay, a = v - b;
        p[0] += a * (1 - ax);
        p[1] += a * ax;
        p[W] += b * (1 - ax);
        p[W + 1] += b * ax;
        return;
    }
    if (fx < -1 || fy < -1 || fx > (double)(W - 1) || fy > (double)(H - 1))
        return;
    long ix = (long)fx, iy = (long)fy;
    for (int j = 0; j < 2; j++)
        for (int i = 0; i < 2; i++) {
            long x = ix + i, y = iy + j;
            if (x >= 0 && y >= 0 && x < W && y < H)
                acc[y * W + x] += v * (i ? ax : 1 - ax) * (j ? ay : 1 - ay);
        }
}

/* sin(pi (t - k)) alternates in sign with k; sin(pi (t - k) / 3) by the angle difference. */
void sci_splat_weights(double t, double *w)
{
    double s1 = sin(M_PI * t), s3 = sin(M_PI * t / 3.0), c3 = cos(M_PI * t / 3.0), sum = 0;
    static const double sk[6] = {-0.86602540378443865, -0.86602540378443865, 0, 0.86602540378443865,
                                 0.86602540378443865, 0}; /* sin(pi k / 3), k = -2..3 */
    static const double ck[6] = {-0.5, 0.5, 1, 0.5, -0.5, -1}; /* cos(pi k / 3) */
    for (int k = -2; k <= 3; k++) {
        double x = t - (double)k, v;
        if (fabs(x) < 1e-9)
            v = 1.0;
        else
            v = 3.0 * ((k & 1) ? -s1 : s1) * (s3 * ck[k + 2] - c3 * sk[k + 2]) / (M_PI * M_PI * x * x);
        w[k + 2] = v;
        sum += v;
    }
    for (int k = 0; k < 6; k++)
        w[k] /= sum;
}

/* A point placed before the lens blur: with the blur applied afterwards, the pixel values
 * are the blur kernel, sampled at the pixels, interpolated to the point's sub-pixel
 * position with these weights. Bilinear weights make that a linear interpolation, a
 * low-pass whose strength depends on the position (none at a pixel centre, cos(pi nu)
 * halfway between): the stationary calibration image, every point of a lobe at one
 * phase, then differed from a spinning frame, which averages over all phases, by up to
 * 10 % of a 0.17 cycle/px component (issue 12). Lanczos-3 keeps components up to
 * 0.3 cycle/px within 2.2 % at any phase. */
static inline void splat_lanczos(double *acc, long W, long H, const double *table, double X, double Y, double v)
{
    double fx = floor(X), fy = floor(Y);
    const double *wx = table + 6 * lround((X - fx) * SC_SPLAT_PHASES);
    const double *wy = table + 6 * lround((Y - fy) * SC_SPLAT_PHASES);
    long ix = (long)fx - 2, iy = (long)fy - 2;
    if (ix >= 0 && iy >= 0 && ix + 5 < W && iy + 5 < H) {
        double *p = acc + iy * W + ix;
        for (int j = 0; j < 6; j++, p += W) {
            double b = v * wy[j];
            for (int i = 0; i < 6; i++)
                p[i] += b * wx[i];
        }
        return;
    }
    if (ix < -6 || iy < -6 || ix > W || iy > H)
        return;
    for (int j = 0; j < 6; j++)
        for (int i = 0; i < 6; i++) {
            long x = ix + i, y = iy + j;
            if (x >= 0 && y >= 0 && x < W && y < H)
                acc[y * W + x] += v * wx[i] * wy[j];
        }
}

size_t sci_render_place(double *acc, size_t width, size_t height, const sci_render_source *rs, double x,
                       double y, double theta_deg, double electrons)
{
    double th = theta_deg * M_PI / 180, c = cos(th), s = sin(th);
    long W = (long)width, H = (long)height;
    const sc_psf_sample *smp = rs->psf.samples;
    size_t n = rs->psf.count;
    for (size_t p = 0; p < rs->point_count; p++) {
        double px = x + rs->points[3 * p], py = y + rs->points[3 * p + 1];
        double e = electrons * rs->points[3 * p + 2];
        /* Rotating counter-clockwise as displayed (y down): (dx, dy) -> (dx c + dy s, -dx s + dy c). */
        if (rs->blurred)
            for (size_t k = 0; k < n; k++) {
                double dx = smp[k].dx, dy = smp[k].dy;
                splat_lanczos(acc, W, H, rs->splat_weights, px + dx * c + dy * s, py - dx * s + dy * c, e * smp[k].weight);
            }
        else
            for (size_t k = 0; k < n; k++) {
                double dx = smp[k].dx, dy = smp[k].dy;
                splat(acc, W, H, px + dx * c + dy * s, py - dx * s + dy * c, e * smp[k].weight);
            }
    }
    return n * rs->point_count;
}

void sci_render_object(double *acc, size_t width, size_t height, const sci_render_source *rs, double x,
                      double y, double electrons)
{
    for (size_t p = 0; p < rs->point_count; p++)
        splat(acc, (long)width, (long)height, x + rs->points[3 * p], y + rs->points[3 * p + 1],
              electrons * rs->points[3 * p + 2]);
}

static void blur_line(const double *in, double *out, size_t n, size_t stride, const double *k, int r)
{
    for (size_t i = 0; i < n; i++) {
        double s = 0;
        long lo = (long)i - r < 0 ? -(long)i : -r, hi = (long)i + r >= (long)n ? (long)(n - 1 - i) : r;
        for (long j = lo; j <= hi; j++)
            s += k[j + r] * in[((long)i + j) * (long)stride];
        out[i] = s;
    }
}

sc_status sci_render_blur(double *acc, size_t W, size_t H, double sigma, sc_error *err)
{
    int r = (int)ceil(4 * sigma);
    double *k = malloc((size_t)(2 * r + 1) * sizeof *k);
    size_t nmax = W > H ? W : H;
    double *line = calloc(nmax, sizeof *line), *tmp = calloc(nmax, sizeof *tmp);
    if (!k || !line || !tmp) {
        free(k);
        free(line);
        free(tmp);
        return sc_error_set(err, SC_ERR_NOMEM, "out of memory for the blur");
    }
    /* The discrete kernel is normalised so the blur conserves energy away from the border. */
    double sum = 0;
    for (int i = -r; i <= r; i++)
        sum += k[i + r] = exp(-0.5 * i * i / (sigma * sigma));
    for (int i = 0; i <= 2 * r; i++)
        k[i] /= sum;
    for (size_t y = 0; y < H; y++) {
        blur_line(acc + y * W, tmp, W, 1, k, r);
        memcpy(acc + y * W, tmp, W * sizeof *tmp);
    }
    for (size_t x = 0; x < W; x++) {
        for (size_t y = 0; y < H; y++)
            line[y] = acc[y * W + x];
        blur_line(line, tmp, H, 1, k, r);
        /* light is not negative: the Lanczos placement's small undershoot is cut off */
        for (size_t y = 0; y < H; y++)
            acc[y * W + x] = tmp[y] > 0 ? tmp[y] : 0;
    }
    free(k);
    free(line);
    free(tmp);
    return SC_OK;
}
