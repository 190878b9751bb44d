/* Point-source signal recovery for the row-gated architectures (rolling shutter behind a
 * diffuser or a defocused lens, ROI behind a stationary grating): each frame row reads
 * the source's light over its own time window (spincam/capture.h).
 *
 * Each row is reduced by the matched filter of the calibration's row (the steady source
 * at the same place, the same optics): y_m = sum_c k_c (F_mc - b) / sum_c k_c^2, whose
 * variance follows from the frame's dark pixels (read noise) and its light (shot noise,
 * 1 e-/DN assumed). Then the per-step signal a solves, over the steps any lit row sees,
 *   min_a 1/2 sum_m (y_m - sum_{k in window m} a_k)^2 / var_m + lambda TV(a) + [a >= 0]
 * by FISTA with Condat's exact 1D TV prox (spincam/prox.h), the objective of the 1D
 * grating recovery with this architecture's operator; lambda is the grating recovery's
 * rule (half the per-sample noise of the least-squares signal), lambda_tv times it.
 * With tv = 0 it is the weighted least-squares signal. Values are relative to the
 * recovered mean (the calibration's brightness scale is not the frame's). */
#ifndef SPINCAM_ROWSIGNAL_H
#define SPINCAM_ROWSIGNAL_H
#include <spincam/export.h>

#include <spincam/capture.h>
#include <spincam/error.h>
#include <spincam/image.h>
#include <spincam/solve1d.h>

#ifdef __cplusplus
extern "C" {
#endif

typedef struct sc_rows_options {
    int tv;                /* 1 (default): non-negative TV; 0: least squares */
    double lambda_tv;      /* multiple of the noise-derived weight (default 1) */
    size_t max_iterations; /* default 500 */
    double tolerance;      /* relative change to stop at (default 1e-6) */
} sc_rows_options;

SC_API void sc_rows_options_init(sc_rows_options *o);

/* frame: gate->rows_out x gate->width; calibration: the sensor (sensor_height x width).
 * Fills out (free with sc_signal_free): n samples at step centres, sample_rate_hz =
 * 1 / step_s, noise_sigma per sample (relative units), iterations, stop_reason.
 * SC_ERR_NODATA when no row of the calibration holds light. */
SC_API sc_status sc_recover_rows_signal(const sc_image *frame, const sc_image *calibration, const sc_capture_gate *gate,
                                 const sc_rows_options *o, sc_signal *out, sc_error *err);

#ifdef __cplusplus
}
#endif
#endif
