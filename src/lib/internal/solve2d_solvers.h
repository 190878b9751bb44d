/* The two solvers behind sc_solve2d and the helpers they share (not installed). */
#ifndef SPINCAM_SOLVE2D_SOLVERS_H
#define SPINCAM_SOLVE2D_SOLVERS_H

#include "solve2d_internal.h"

/* Each fills out->video (already allocated, sensor grid), iterations, trace, rho. */
sc_status sci_solve2d_fista(sc_video_op *op, const float *frame, const sc_solve2d_params *p,
                           sc_solve2d_result *out, double t0, sc_error *err);
sc_status sci_solve2d_admm(sc_video_op *op, const float *frame, const sc_solve2d_params *p,
                          sc_solve2d_result *out, double t0, sc_error *err);
/* ADMM with the spectra's layout given (1: transposed, 0: the standard r2c layout);
 * sci_solve2d_admm picks it by sci_admm_transposed. Both solve the same systems. */
sc_status sci_solve2d_admm_layout(sc_video_op *op, const float *frame, const sc_solve2d_params *p,
                                  sc_solve2d_result *out, double t0, int transposed, sc_error *err);

/* ADMM keeps its spectra in a transposed layout (per frame, frequency fx * hp + fy: the
 * columns contiguous, so FFTW's column pass needs no strided copies; the kernels' spectra
 * copied the same way, one more padded volume) while a padded frame takes at most this
 * many bytes: 1.9 against 2.8 ms per r2c + c2r of 144 x 192 x 32, 3.9 against 4.6 at
 * 216 x 320 x 16, equal at 288 x 384, 40 % slower at the paper's 405 x 512, whose frame
 * no longer stays in cache while its rows are scattered (analysis/video.md "Speed"). */
#define SCI_ADMM_TRANSPOSED_MAX_FRAME_BYTES ((size_t)384 * 1024)
static inline int sci_admm_transposed(size_t frame_floats)
{
    return frame_floats * sizeof(float) <= SCI_ADMM_TRANSPOSED_MAX_FRAME_BYTES;
}

/* l1 + TV part of the objective at x (sensor grid). */
double sci_solve2d_regulariser(const sc_solve2d_params *p, const float *x, size_t w, size_t h, size_t n);
/* Objective at x; mx (w * h) receives M x. Uses op->work. */
double sci_solve2d_eval(sc_video_op *op, const float *frame, const float *x,
                       const sc_solve2d_params *p, float *mx, double *data_term);
/* Appends a trace entry and sets the result's objective, data term and residual. */
sc_status sci_solve2d_trace_push(sc_solve2d_result *r, size_t it, double obj, double data,
                                double t0, sc_error *err);
/* Progress callback and tolerance test; sets stop_reason and returns 1 to stop. */
int sci_solve2d_should_stop(const sc_solve2d_params *p, sc_solve2d_result *r, double prev_obj,
                           double obj, size_t it, double t0);

#endif
