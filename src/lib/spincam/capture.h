/* The time gating of a row-gated capture architecture (rolling shutter, ROI), shared by
 * the simulator, the 1D recovery and the video operator, so all three read the same
 * timing from the same scene.
 *
 * Time is cut into `steps` equal steps of step_s from t = 0. Measurement row m (a row of
 * the written frame) reads sensor row src_row[m] and integrates the light of steps
 * [first_step[m], first_step[m] + window_steps):
 *   rolling shutter: rows_out = sensor height, src_row[m] = m, first_step[m] = m, steps of
 *     one row time, window = exposure_rows, steps = height + exposure_rows - 1;
 *   ROI: readout f of rows [first_row, first_row + rows) is frame rows f rows .. (f+1) rows
 *     - 1, steps of one readout (rows x row_time), window 1, steps = floor(E / readout).
 *
 * Ownership: sc_capture_gate_build allocates the arrays; sc_capture_gate_free releases. */
#ifndef SPINCAM_CAPTURE_H
#define SPINCAM_CAPTURE_H
#include <spincam/export.h>

#include <stddef.h>
#include <spincam/error.h>
#include <spincam/scene.h>

#ifdef __cplusplus
extern "C" {
#endif

typedef struct sc_capture_gate {
    sc_architecture arch;
    size_t rows_out, width;  /* the written frame: rows_out x width */
    size_t sensor_height;    /* rows of the sensor (the video's height) */
    size_t steps;            /* time steps from t = 0 */
    double step_s;           /* seconds per step */
    size_t window_steps;     /* steps each measurement row integrates */
    size_t *src_row;         /* rows_out */
    size_t *first_step;      /* rows_out */
} sc_capture_gate;

/* SC_ERR_INVALID for the spinning grating (it is not row-gated). */
SC_API sc_status sc_capture_gate_build(const sc_scene *scene, sc_capture_gate *out, sc_error *err);
SC_API void sc_capture_gate_free(sc_capture_gate *g);

/* Gate weights for a video of `frames` equal frames over [0, frames * frame_s):
 * w[k * rows_out + m] = |window of row m  intersected with frame k| / frame_s, so that a
 * video whose frame k holds the light of [k, k + 1) frame_s gives row m's light as
 * sum_k w[k, m] x_k. w is malloc'd (frames * rows_out). */
SC_API sc_status sc_capture_gate_weights(const sc_capture_gate *g, size_t frames, double frame_s, double **w,
                                  sc_error *err);

#ifdef __cplusplus
}
#endif
#endif
