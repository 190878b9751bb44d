/* The PSF dictionary of the video solver: the calibrated kernel rotated to N angles.
 *
 * Rotation is done by area-weighted resampling: each output pixel is the mean of
 * s x s sub-pixel samples (s = supersample * scale), each sample taken from the source
 * kernel by bilinear interpolation at the inversely rotated position. Averaging over
 * the output pixel's footprint is what keeps the fine lobes from aliasing when they
 * cross the pixel grid at an angle (plain bilinear rotation drops or doubles lobe
 * pixels depending on the angle). Every rotated kernel is rescaled to sum 1, so no
 * angle gains or loses light and a video's sum over its frames is the frame's light
 * (the calibration's own scale, lobes summing to 1, says nothing about the scene). */
#ifndef SPINCAM_PSFDICT_H
#define SPINCAM_PSFDICT_H
#include <spincam/export.h>

#include <stddef.h>
#include <spincam/error.h>
#include <spincam/image.h>

/* N square kernels of size x size pixels, centre (DC spot) at (radius, radius),
 * size = 2 * radius + 1. Kernel k is kernels[k * size * size + y * size + x], rotated
 * to angles_deg[k] (display angle, ccw positive, calibration image = 0). */
#ifdef __cplusplus
extern "C" {
#endif

typedef struct sc_psfdict {
    size_t count;
    size_t radius, size;
    float *kernels;      /* malloc'd, owned */
    double *angles_deg;  /* malloc'd, owned */
} sc_psfdict;

/* Rotates `kernel` (DC centre at cx, cy, pixels) to each of count angles. scale >= 1 is
 * the downsampling factor (output pixel = scale x scale source pixels, the frame being
 * binned by the same factor); supersample >= 1 sub-samples per output pixel and axis
 * and source pixel (4 is plenty). max_radius > 0 caps the output radius (output pixels;
 * light beyond it is dropped and the kernels renormalised). SC_ERR_NODATA when the kernel
 * holds no positive light, SC_ERR_INVALID for bad arguments. */
SC_API sc_status sc_psfdict_build(const sc_image *kernel, double cx, double cy, const double *angles_deg,
                           size_t count, size_t scale, size_t supersample, size_t max_radius,
                           sc_psfdict *out, sc_error *err);
SC_API void sc_psfdict_free(sc_psfdict *dict);

#ifdef __cplusplus
}
#endif
#endif
