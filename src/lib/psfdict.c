/* PSF dictionary: area-weighted (supersampled bilinear) rotation of the calibrated kernel. */
#include <spincam/psfdict.h>

#include <math.h>
#include <stdlib.h>
#include <string.h>

#define SC_PI 3.14159265358979323846

static double bilinear(const sc_image *k, double x, double y)
{
    if (!(x > -1.0 && y > -1.0 && x < (double)k->width && y < (double)k->height)) return 0.0;
    double fx = floor(x), fy = floor(y);
    long x0 = (long)fx, y0 = (long)fy;
    double ax = x - fx, ay = y - fy, v = 0;
    for (int j = 0; j < 2; j++)
        for (int i = 0; i < 2; i++) {
            long xi = x0 + i, yj = y0 + j;
            if (xi < 0 || yj < 0 || xi >= (long)k->width || yj >= (long)k->height) continue;
            v += (i ? ax : 1 - ax) * (j ? ay : 1 - ay) * k->data[(size_t)yj * k->width + (size_t)xi];
        }
    return v;
}

sc_status sc_psfdict_build(const sc_image *kernel, double cx, double cy, const double *angles_deg,
                           size_t count, size_t scale, size_t supersample, size_t max_radius,
                           sc_psfdict *out, sc_error *err)
{
    memset(out, 0, sizeof *out);
    if (!kernel || !kernel->data || kernel->width < 1 || kernel->height < 1)
        return sc_error_set(err, SC_ERR_INVALID, "PSF dictionary: empty kernel");
    if (count < 1 || count > 100000 || scale < 1 || scale > 64 || supersample < 1 || supersample > 16)
        return sc_error_set(err, SC_ERR_INVALID,
                            "PSF dictionary: need 1..100000 angles, scale 1..64, supersample 1..16");
    if (!isfinite(cx) || !isfinite(cy))
        return sc_error_set(err, SC_ERR_INVALID, "PSF dictionary: kernel centre is not finite");
    /* Reach of the light: farthest positive pixel from the centre, in output pixels. */
    double total = 0, reach = 0;
    for (size_t y = 0; y < kernel->height; y++)
        for (size_t x = 0; x < kernel->width; x++) {
            float v = kernel->data[y * kernel->width + x];
            if (!isfinite(v))
                return sc_error_set(err, SC_ERR_INVALID, "PSF kernel pixel (%zu, %zu) is not finite", x, y);
            if (v > 0) {
                total += v;
                double d = hypot((double)x - cx, (double)y - cy) + 1.0;
                if (d > reach) reach = d;
            }
        }
    if (!(total > 0))
        return sc_error_set(err, SC_ERR_NODATA, "PSF kernel holds no positive light");
    size_t radius = (size_t)ceil(reach / (double)scale);
    if (max_radius > 0 && radius > max_radius) radius = max_radius;
    size_t size = 2 * radius + 1, px = size * size;
    out->kernels = calloc(count * px, sizeof(float));
    out->angles_deg = malloc(count * sizeof(double));
    if (!out->kernels || !out->angles_deg) {
        sc_psfdict_free(out);
        return sc_error_set(err, SC_ERR_NOMEM, "PSF dictionary: out of memory for %zu kernels of %zu px",
                            count, size);
    }
    out->count = count;
    out->radius = radius;
    out->size = size;
    size_t ss = supersample * scale;
    double *acc = malloc(px * sizeof(double));
    if (!acc) {
        sc_psfdict_free(out);
        return sc_error_set(err, SC_ERR_NOMEM, "PSF dictionary: out of memory");
    }
    for (size_t k = 0; k < count; k++) {
        if (!isfinite(angles_deg[k])) {
            free(acc);
            sc_psfdict_free(out);
            return sc_error_set(err, SC_ERR_INVALID, "PSF dictionary: angle %zu is not finite", k);
        }
        out->angles_deg[k] = angles_deg[k];
        double th = angles_deg[k] * SC_PI / 180.0, c = cos(th), s = sin(th), sum = 0;
        /* Display-ccw rotation by th (y down): a source offset (dx, dy) lands at
         * (dx c + dy s, -dx s + dy c); sampling inverts it. */
        for (size_t oy = 0; oy < size; oy++)
            for (size_t ox = 0; ox < size; ox++) {
                double v = 0;
                for (size_t j = 0; j < ss; j++)
                    for (size_t i = 0; i < ss; i++) {
                        double ex = ((double)ox - (double)radius - 0.5 + ((double)i + 0.5) / (double)ss) * (double)scale;
                        double ey = ((double)oy - (double)radius - 0.5 + ((double)j + 0.5) / (double)ss) * (double)scale;
                        double sx = ex * c - ey * s, sy = ex * s + ey * c;
                        v += bilinear(kernel, cx + sx, cy + sy);
                    }
                acc[oy * size + ox] = v;
                sum += v;
            }
        float *dst = out->kernels + k * px;
        double norm = sum > 0 ? 1.0 / sum : 0;
        for (size_t i = 0; i < px; i++) dst[i] = (float)(acc[i] * norm);
    }
    free(acc);
    return SC_OK;
}

void sc_psfdict_free(sc_psfdict *dict)
{
    if (!dict) return;
    free(dict->kernels);
    free(dict->angles_deg);
    memset(dict, 0, sizeof *dict);
}
