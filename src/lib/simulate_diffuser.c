/* A generated diffuser PSF: the caustic a random refracting surface throws on the sensor.
 *
 * Ray optics (as DiffuserCam's diffusers): a smooth random height h (white Gaussian noise
 * from GSL, Gaussian-filtered to the correlation length) deflects a ray entering at p to
 * p + a grad h on the sensor; a scale a sets the rms deflection. Rays traced on a fine
 * lattice of the aperture and splatted bilinearly give the caustic's bright folds; its
 * light sums to 1 (rays landing outside the square are dropped, and the rest renormalised). */
#include "internal/simulate_render.h"

#include <gsl/gsl_randist.h>
#include <gsl/gsl_rng.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

/* Rays per pixel and axis. */
#define SC_CAUSTIC_RAYS 4

sc_status sci_caustic_image(size_t size, double corr_px, double spread_px, unsigned long seed, double **out,
                           sc_error *err)
{
    *out = NULL;
    size_t n = size * size;
    double *h = malloc(n * sizeof *h), *img = calloc(n, sizeof *img);
    gsl_rng *rng = gsl_rng_alloc(gsl_rng_mt19937);
    if (!h || !img || !rng) {
        free(h), free(img), gsl_rng_free(rng);
        return sc_error_set(err, SC_ERR_NOMEM, "out of memory for a %zux%zu caustic", size, size);
    }
    gsl_rng_set(rng, seed);
    for (size_t i = 0; i < n; i++)
        h[i] = gsl_ran_ugaussian(rng);
    sc_status st = sci_render_blur(h, size, size, corr_px, err);
    if (st != SC_OK) {
        free(h), free(img), gsl_rng_free(rng);
        return st;
    }
    /* rms of the central differences sets the deflection scale */
    double g2 = 0;
    size_t cnt = 0;
    for (size_t y = 1; y + 1 < size; y++)
        for (size_t x = 1; x + 1 < size; x++) {
            double gx = 0.5 * (h[y * size + x + 1] - h[y * size + x - 1]);
            double gy = 0.5 * (h[(y + 1) * size + x] - h[(y - 1) * size + x]);
            g2 += gx * gx + gy * gy;
            cnt++;
        }
    double a = cnt && g2 > 0 ? spread_px / sqrt(g2 / (double)cnt) : 0;
    double step = 1.0 / SC_CAUSTIC_RAYS, total = 0;
    for (double py = 1; py < (double)size - 2; py += step)
        for (double px = 1; px < (double)size - 2; px += step) {
            /* bilinear gradient of h at (px, py) */
            size_t x0 = (size_t)px, y0 = (size_t)py;
            double fx = px - (double)x0, fy = py - (double)y0;
            const double *r0 = h + y0 * size, *r1 = r0 + size;
            double gx = (1 - fy) * (r0[x0 + 1] - r0[x0]) + fy * (r1[x0 + 1] - r1[x0]);
            double gy = (1 - fx) * (r1[x0] - r0[x0]) + fx * (r1[x0 + 1] - r0[x0 + 1]);
            double qx = px + a * gx, qy = py + a * gy;
            if (qx < 0 || qy < 0 || qx >= (double)size - 1 || qy >= (double)size - 1)
                continue;
            size_t ix = (size_t)qx, iy = (size_t)qy;
            double ux = qx - (double)ix, uy = qy - (double)iy;
            img[iy * size + ix] += (1 - ux) * (1 - uy);
            img[iy * size + ix + 1] += ux * (1 - uy);
            img[(iy + 1) * size + ix] += (1 - ux) * uy;
            img[(iy + 1) * size + ix + 1] += ux * uy;
            total += 1;
        }
    free(h);
    gsl_rng_free(rng);
    if (!(total > 0)) {
        free(img);
        return sc_error_set(err, SC_ERR_INVALID, "the caustic's rays all leave its %zu px square (spread too large)", size);
    }
    for (size_t i = 0; i < n; i++)
        img[i] /= total;
    *out = img;
    return SC_OK;
}
