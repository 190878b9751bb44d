/* A calibration source's kernel as the raw background-subtracted crop (psf_lobes.c's
 * kernel_extract before any model): the same crop and band, normalised to a band sum of 1.
 * Shared by the faint-calibration test and analysis/faintcal_study.c, which compare it
 * with the modelled kernel. */
#ifndef SPINCAM_TESTS_RAW_KERNEL_H
#define SPINCAM_TESTS_RAW_KERNEL_H

#include <math.h>
#include <string.h>
#include <spincam/image.h>
#include <spincam/psf.h>

/* *out is p with the raw crop of img as its kernel (out->kernel owned by the caller).
 * Returns 0, with no kernel, when it cannot be allocated or the band holds no light. */
static inline int raw_kernel(const sc_image *img, const sc_psf *p, sc_psf *out)
{
    sc_error err = {0};
    *out = *p;
    memset(&out->kernel, 0, sizeof out->kernel);
    if (sc_image_alloc(&out->kernel, p->kernel.width, p->kernel.height, &err))
        return 0;
    long x0 = lround(p->x - p->kernel_cx), y0 = lround(p->y - p->kernel_cy);
    double band = 0;
    for (size_t y = 0; y < p->kernel.height; y++)
        for (size_t x = 0; x < p->kernel.width; x++) {
            double v = img->data[(size_t)(y0 + (long)y) * img->width + (size_t)(x0 + (long)x)] - p->background_dn;
            out->kernel.data[y * p->kernel.width + x] = (float)v;
            double r = hypot((double)x - p->kernel_cx, (double)y - p->kernel_cy);
            if (v > 0 && r >= p->r_min_px && r <= p->r_max_px)
                band += v;
        }
    if (!(band > 0)) {
        sc_image_free(&out->kernel);
        return 0;
    }
    for (size_t i = 0; i < p->kernel.width * p->kernel.height; i++)
        out->kernel.data[i] = (float)(out->kernel.data[i] / band);
    out->kernel_model_noise = 0;
    return 1;
}

#endif
