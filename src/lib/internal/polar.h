/* Polar resampling about a point (internal to libspincam).
 *
 * Sample (i, j) is at radius r0 + i dr and display angle phi0 + j dphi (degrees), i.e. at
 * pixel (cx + r cos phi, cy - r sin phi). Values are bilinear interpolations of the
 * float image: exact for images linear across a pixel, error <= h^2/8 |f''| otherwise
 * (h = 1 px). The same interpolation applied to frame and kernel does not give them the
 * same smoothing (see sci_polar_resample_fine): the recovery's band and kernel are read
 * with Lanczos-4, the coarse searches bilinearly. (Both sample the float image directly;
 * GSL's interp2d would need a double copy of every frame.) */
#ifndef SPINCAM_POLAR_H
#define SPINCAM_POLAR_H

#include <stddef.h>
#include <spincam/image.h>

/* Bilinear value at (x, y); returns 0 (and *v = 0) when (x, y) is outside the image. */
int sci_polar_sample_point(const sc_image *img, double x, double y, double *v);

/* Fills out[i * nphi + j] and valid[i * nphi + j] (1 inside the image, else 0, value 0);
 * valid may be NULL. Returns the number of valid samples. */
size_t sci_polar_resample(const sc_image *img, double cx, double cy, double r0, double dr,
                         size_t nr, double phi0_deg, double dphi_deg, size_t nphi,
                         double *out, unsigned char *valid);

/* The same with Lanczos-4 interpolation (8 x 8 pixels; bilinear within 4 px of the
 * border). Bilinear interpolation is a low-pass whose strength depends on where the point
 * falls between pixels: none at a pixel centre, cos(pi nu) halfway. A stationary lobe
 * (the calibration kernel) is read at one such phase, a spinning frame's arc at all of
 * them, so the frame lost up to 10 % more of a 0.17 cycle/px component than the kernel
 * showed (issue 12: 0.894 against 0.955 at 300 kHz on the paper rig). Lanczos-4 keeps
 * components up to 0.25 cycle/px within 1 % at any phase (2 % at 0.3). */
int sci_polar_sample_point_fine(const sc_image *img, double x, double y, double *v);
size_t sci_polar_resample_fine(const sc_image *img, double cx, double cy, double r0, double dr, size_t nr,
                              double phi0_deg, double dphi_deg, size_t nphi, double *out, unsigned char *valid);

/* The same samples in parts, for a caller that needs only some of them (the recovery
 * reads the band only on the rows it uses): cs[2 j], cs[2 j + 1] are cos and sin of the
 * display angle phi0 + j dphi; valid[i * nphi + j] as sci_polar_resample_fine sets it
 * (returns their count); out[j], j < count, the Lanczos-4 values at radius r and the
 * angles of cs (0 off the image). The values are those of sci_polar_resample_fine, bit
 * for bit. */
void sci_polar_angles(double phi0_deg, double dphi_deg, size_t nphi, double *cs);
size_t sci_polar_on_image(const sc_image *img, double cx, double cy, double r0, double dr, size_t nr,
                          const double *cs, size_t nphi, unsigned char *valid);
void sci_polar_arc_fine(const sc_image *img, double cx, double cy, double r, const double *cs, size_t count,
                        double *out);
#endif
