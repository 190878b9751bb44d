/* spincam reconstruct: what its two files share (options parsing + outputs). */
#ifndef SPINCAM_CMD_RECONSTRUCT_H
#define SPINCAM_CMD_RECONSTRUCT_H

#include <spincam/fileio.h>
#include <spincam/psfdict.h>
#include <spincam/solve2d.h>

/* What went into the solve, for the JSON log. */
typedef struct recon_info {
    const char *frame_path, *psf_path, *calib_path;
    size_t width, height, downsample;
    double exposure_s, rpm, start_angle_deg, sweep_deg;
    int direction;
    int start_angle_searched;
    double start_confidence;
    double start_uncertainty_deg; /* the search's: half-width of the cuts about as good */
    long peak_rss_kib;
} recon_info;

/* Each writes into an output opened by sc_atomic_begin and commits nothing: the command
 * renames the video, the time image and the log (last) together. */
/* The N-page float32 TIFF (no predictor), page k's ImageDescription holding its time bin
 * (seconds from the exposure start) and the grating angle at its centre. */
sc_status recon_write_video(sc_atomic_file *out, const sc_solve2d_result *r, const recon_info *info,
                            const double *angles_deg, sc_tiff_compression compression, sc_error *err);
/* Colour-coded time image (hue = time, brightness = light); SC_ERR_UNSUPPORTED without cairo. */
sc_status recon_write_time_image(sc_atomic_file *out, const sc_solve2d_result *r, sc_error *err);
/* The JSON log. */
sc_status recon_write_log(sc_atomic_file *out, const recon_info *info, const sc_solve2d_params *p,
                          const sc_psfdict *dict, const sc_solve2d_result *r, sc_error *err);

#endif
