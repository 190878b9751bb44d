/* Pieces of the calibration shared between its files and with source finding. */
#ifndef SPINCAM_CALIB_INTERNAL_H
#define SPINCAM_CALIB_INTERNAL_H

#include <spincam/psf.h>

/* Median and robust (MAD) sigma of a subsample of the image. */
sc_status sc_image_background(const sc_image *img, double *median, double *sigma, sc_error *err);
/* Saturation level (requested if > 0, else a plateau at the maximum, else 0 = none) and
 * the number of pixels at or above it. */
double sc_image_saturation_level(const sc_image *img, double requested, double background,
                                 double sigma, size_t *count);
/* A local maximum: value and pixel index. */
typedef struct sc_peak {
    float v;
    size_t i;
} sc_peak;
/* The pixels >= their 8 neighbours and >= thr (so a clipped plateau yields candidates),
 * brightest first, in a malloc'd array. */
sc_status sc_image_local_maxima(const sc_image *img, float thr, sc_peak **peaks, size_t *count,
                                sc_error *err);
/* Sub-pixel centre and half-maximum radius of the spot whose brightest pixel is (px, py). */
void sc_spot_centroid(const sc_image *img, size_t px, size_t py, double background,
                      double *cx, double *cy, double *half_radius);
/* Measures the lobes of the source at (cx, cy) of `work` (dark-subtracted, background
 * p->background_dn still in it) and cuts its kernel; `raw` tells saturated pixels
 * (>= sat when sat > 0). SC_ERR_NODATA when no lobe rises min_lobe_snr over the noise. */
sc_status sc_psf_measure_lobes(const sc_image *work, const sc_image *raw, double cx, double cy,
                               double dc_half_radius, double sigma, double sat,
                               const sc_calibrate_options *opts, sc_psf *p, const char *name,
                               sc_error *err);

#endif
