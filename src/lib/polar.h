/* Polar resampling about a point (internal to libspincam).
 *
 * Sample (i, j) is at radius r0 + i dr and display angle phi0 + j dphi (degrees), i.e. at
 * pixel (cx + r cos phi, cy - r sin phi). Values are bilinear interpolations of the
 * float image: exact for images linear across a pixel, error <= h^2/8 |f''| otherwise
 * (h = 1 px), and the same interpolation is applied to frame and kernel so the model
 * and the data see the same smoothing. (Bilinear sampling is done here on the float
 * image directly; GSL's interp2d would need a double copy of every frame.) */
#ifndef SPINCAM_POLAR_H
#define SPINCAM_POLAR_H

#include <stddef.h>
#include <spincam/image.h>

/* Bilinear value at (x, y); returns 0 (and *v = 0) when (x, y) is outside the image. */
int sc_polar_sample_point(const sc_image *img, double x, double y, double *v);

/* Fills out[i * nphi + j] and valid[i * nphi + j] (1 inside the image, else 0, value 0);
 * valid may be NULL. Returns the number of valid samples. */
size_t sc_polar_resample(const sc_image *img, double cx, double cy, double r0, double dr,
                         size_t nr, double phi0_deg, double dphi_deg, size_t nphi,
                         double *out, unsigned char *valid);

#endif
