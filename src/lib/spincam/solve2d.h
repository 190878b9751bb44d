/* The full video solver: one frame -> N frames (paper Eq. 4).
 *
 *   min_x ||I - M x||^2 + [x >= 0] + l1 ||x||_1 + lx ||Dx x||_1 + ly ||Dy x||_1 + lt ||Dt x||_1
 *
 * M x = sum_k C_k x_k, C_k the linear (zero-padded, cropped) convolution with kernel k of
 * a sc_psfdict. x lives on the sensor grid (width x height x N, frame-major:
 * x[k * height * width + y * width + x]); light from outside the sensor is not modelled.
 * Dx, Dy, Dt are forward differences without wrap (Neumann), so the objective is the
 * paper's exactly; both solvers minimise the same function.
 *
 * Solvers:
 *  - SC_SOLVER_FISTA, "as the paper": FISTA with step 1/L, L = 2 max_w sum_k |H_k(w)|^2
 *    computed from the kernel spectra, and the approximate anisotropic TV prox of
 *    Kamilov (sc_prox3d_tv_haar_f) followed by the l1 soft threshold and clamp to 0.
 *    Momentum restarts when it points uphill (O'Donoghue-Candes gradient test); with
 *    `monotone` a step that raises the objective is rejected instead (costs one more
 *    forward operator per iteration).
 *  - SC_SOLVER_ADMM (default): splits u = Mx (data), w = x (>= 0, l1, support), and
 *    z = Dx x, Dy x, Dt x. The x-update is exact: an FFT in space makes the normal
 *    matrix, per spatial frequency, tridiagonal along t plus rank one, solved by Thomas'
 *    algorithm and Sherman-Morrison in O(N). Over-relaxed (alpha 1.8 by default). The
 *    answer returned is w (feasible: >= 0 exactly).
 *
 * Memory (float32, P = padded frame pixels (width + 2r)(height + 2r) rounded up to an
 * FFT-friendly size, S = width * height, N frames; see sc_solve2d_memory_bytes):
 *   FISTA: 8 P N + 16 S N bytes;  ADMM: 16 P N + 32 S N bytes (plus O(P) per-frame buffers),
 *   P counting the padded frame as hp * 2 (wp / 2 + 1) floats (FFTW in-place layout); ADMM
 *   4 P N more while a padded frame takes at most 384 KiB (its spectra kept transposed). */
#ifndef SPINCAM_SOLVE2D_H
#define SPINCAM_SOLVE2D_H
#include <spincam/export.h>

#include <stddef.h>
#include <spincam/error.h>
#include <spincam/image.h>
#include <spincam/psfdict.h>

#ifdef __cplusplus
extern "C" {
#endif

typedef enum sc_solver { SC_SOLVER_ADMM = 0, SC_SOLVER_FISTA = 1 } sc_solver;

/* Called after each iteration where the objective was evaluated; returning non-zero stops
 * the solver (the result so far is kept, stop_reason "cancelled"). */
typedef int (*sc_solve2d_progress_fn)(void *data, size_t iteration, size_t max_iterations,
                                      double objective, double seconds);

/* Default relative weights (scale-free, below), chosen on the simulator's video
 * fixtures (analysis/video.md, "Weights"). */
#define SC_SOLVE2D_LAMBDA_TV 1e-3
#define SC_SOLVE2D_LAMBDA_T 1e-5
/* Default ADMM over-relaxation (analysis/video.md: 1.8 reaches plain ADMM's objective at
 * 200 iterations in about 80) */
#define SC_SOLVE2D_RELAXATION 1.8

/* Scale-free weights (scale_free = 1, the default). The objective's terms scale
 * differently with the frame's brightness g (data term g^2, regularisers g) and with the
 * frame count N (a frame holds 1/N of the light, Dt sums N - 1 differences), so raw
 * weights that suit one exposure, gain or N do not suit another. With scale_free the
 * lambdas are relative and applied as
 *     l1, x, y:  lambda * s          t:  lambda_t * s * N
 * with s = sc_solve2d_frame_scale(frame) (its 99.9th percentile, DN). This is the
 * objective for the frame divided by s and the video in units of s / N (a static scene
 * then has voxels of the frame's size), i.e. the same weights for any exposure, gain and
 * N. The PSF side is normalised already: every kernel of a sc_psfdict sums to 1. The
 * objective reported stays in the frame's units (with the applied weights). */
typedef struct sc_solve2d_params {
    sc_solver solver;
    int scale_free;          /* 1: lambdas relative (above); 0: raw, in the frame's units */
    double lambda_l1;        /* l1 weight */
    double lambda_x, lambda_y, lambda_t; /* TV weights */
    size_t max_iterations;   /* default 200 (ADMM) / 2000 (FISTA) when 0 */
    double tolerance;        /* stop when the objective changes by less than this, relative,
                                between two evaluations; 0 = run max_iterations */
    size_t check_every;      /* objective evaluated every this many iterations (default 10) */
    double rho;              /* ADMM penalty scale s: rho_u = 4 s, rho_w = s L / N, rho_d = s L / (2N);
                                0 = automatic (0.02, tuned on the test scenes) */
    double relaxation;       /* ADMM over-relaxation alpha in (0, 2): A x replaced by
                                alpha A x + (1 - alpha) z in the split updates (Boyd et al.
                                2011, 3.4.3); 0 = SC_SOLVE2D_RELAXATION, 1 = plain ADMM */
    int monotone;            /* FISTA: reject uphill steps (objective every iteration) */
    size_t threads;          /* worker threads (FFTW + frequency loops), >= 1 */
    size_t max_memory_bytes; /* refuse before allocating above this; 0 = no limit */
    sc_solve2d_progress_fn progress;
    void *progress_data;
} sc_solve2d_params;

/* One objective evaluation: objective = data + regularisers, residual = ||I - Mx|| / sqrt(S). */
typedef struct sc_solve2d_trace {
    size_t iteration;
    double objective, data_term, residual_rms, seconds;
} sc_solve2d_trace;

typedef struct sc_solve2d_result {
    size_t width, height, frames;
    float *video;            /* frames * height * width, malloc'd, owned */
    size_t iterations;
    double objective, data_term, residual_rms; /* at the returned video */
    double seconds;          /* wall time of the solve (plans included) */
    double lipschitz;        /* L of the data gradient (FISTA step 1/L) */
    double rho;              /* ADMM penalty used */
    double frame_scale;      /* s of the scale-free weights (1 when scale_free = 0) */
    double lambda_l1, lambda_x, lambda_y, lambda_t; /* the weights applied (frame units) */
    double temporal_spread;  /* share of the kernels' spectral energy that changes with angle:
                                0 = no temporal information; below 1e-2 is refused */
    size_t memory_bytes;     /* what sc_solve2d_memory_bytes predicted */
    const char *stop_reason; /* "iterations", "tolerance", "cancelled" (static string) */
    size_t trace_count;
    sc_solve2d_trace *trace; /* malloc'd, owned */
    sc_notes notes;          /* warnings (no temporal information...) */
} sc_solve2d_result;

/* Defaults: ADMM, scale_free = 1, lambda_x = lambda_y = SC_SOLVE2D_LAMBDA_TV,
 * lambda_t = SC_SOLVE2D_LAMBDA_T, lambda_l1 = 0, check_every 10, one thread. */
SC_API void sc_solve2d_params_init(sc_solve2d_params *p);
/* The frame's brightness scale: its 99.9th percentile, else its largest |value|, else 1
 * (a black frame): > 0 and finite for any finite frame. */
SC_API double sc_solve2d_frame_scale(const sc_image *frame);
/* The raw weights (frame units) that p's lambdas mean for this frame and N frames. */
SC_API void sc_solve2d_applied_params(const sc_image *frame, size_t frames, const sc_solve2d_params *p,
                               sc_solve2d_params *applied);
/* Name for logs: "admm" / "fista"; parse the same names. */
SC_API const char *sc_solver_name(sc_solver s);
SC_API sc_status sc_solver_parse(const char *text, sc_solver *out, sc_error *err);

/* Bytes the solver will allocate for this problem (all large arrays). */
SC_API size_t sc_solve2d_memory_bytes(size_t width, size_t height, const sc_psfdict *dict, sc_solver solver);

/* A row gate on M (the rolling-shutter and ROI architectures, spincam/capture.h): the
 * measured frame has rows_out rows; row m reads sensor row src_row[m] of the convolved
 * frames, frame k weighted by weights[k * rows_out + m] (its share of row m's exposure
 * window, sc_capture_gate_weights):
 *     (M x)[m, c] = sum_k weights[k, m] (C_k x_k)[src_row[m], c].
 * Without a gate every row reads itself with weight 1 for every frame (the spinning
 * grating). Its Lipschitz constant is a bound computed, not estimated: Gershgorin on
 * M M^T with the kernels' row-sum autocorrelations (solve2d_op.c). Arrays are borrowed. */
typedef struct sc_video_gate {
    size_t height;           /* the video's (sensor's) rows */
    size_t rows_out;         /* rows of the measured frame */
    const size_t *src_row;   /* rows_out, each < height */
    const double *weights;   /* frames x rows_out, >= 0 */
} sc_video_gate;

/* Solves Eq. 4 for `frame` with the dictionary's N kernels (frame k <-> kernel k).
 * SC_ERR_LIMIT (before allocating) when the memory estimate exceeds max_memory_bytes;
 * SC_ERR_NODATA when the kernels carry no temporal information (all N identical, e.g.
 * a single DC spot): the video would be any split of the frame over time. On success
 * out owns video and trace (free with sc_solve2d_result_free). */
SC_API sc_status sc_solve2d(const sc_image *frame, const sc_psfdict *dict, const sc_solve2d_params *p,
                     sc_solve2d_result *out, sc_error *err);
/* The same with a row gate (gate NULL: sc_solve2d). The frame is rows_out x width and the
 * video width x gate->height x N. FISTA only: ADMM's closed-form x-update needs the
 * ungated sum of convolutions (SC_ERR_INVALID names the way out). */
SC_API sc_status sc_solve2d_gated(const sc_image *frame, const sc_psfdict *dict, const sc_video_gate *gate,
                           const sc_solve2d_params *p, sc_solve2d_result *out, sc_error *err);
SC_API void sc_solve2d_result_free(sc_solve2d_result *r);

/* The objective of Eq. 4 at x (sensor grid, frame-major), computed with the FFT operator.
 * data_term (may be NULL) receives ||I - Mx||^2. */
SC_API sc_status sc_solve2d_objective(const sc_image *frame, const sc_psfdict *dict,
                               const sc_solve2d_params *p, const float *x, double *objective,
                               double *data_term, sc_error *err);

/* The forward operator alone, for tests and tools. Opaque; made once, reused. */
typedef struct sc_video_op sc_video_op;
SC_API sc_status sc_video_op_create(size_t width, size_t height, const sc_psfdict *dict, size_t threads,
                             sc_video_op **out, sc_error *err);
/* The gated operator (gate copied; see sc_video_gate); width x gate->height video. */
SC_API sc_status sc_video_op_create_gated(size_t width, const sc_psfdict *dict, const sc_video_gate *gate,
                                   size_t threads, sc_video_op **out, sc_error *err);
/* frame (height * width, or rows_out * width when gated) = M x */
SC_API void sc_video_op_forward(sc_video_op *op, const float *x, float *frame);
/* x (N * height * width) = M^T frame */
SC_API void sc_video_op_adjoint(sc_video_op *op, const float *frame, float *x);
/* L = 2 max_w sum_k |H_k(w)|^2 */
SC_API double sc_video_op_lipschitz(const sc_video_op *op);
SC_API void sc_video_op_free(sc_video_op *op);
/* The same M and M^T by direct summation in double (slow: O(N S K^2)), the reference the
 * FFT operator is tested against: frame (h * w) = M x; x (N * h * w) = M^T frame. */
SC_API void sc_video_direct_forward(const sc_psfdict *dict, size_t width, size_t height, const double *x,
                             double *frame);
SC_API void sc_video_direct_adjoint(const sc_psfdict *dict, size_t width, size_t height, const double *frame,
                             double *x);
/* The gated M and M^T the same way (scratch: width * gate->height doubles); frame is
 * gate->rows_out * width, x N * gate->height * width. */
SC_API void sc_video_direct_forward_gated(const sc_psfdict *dict, size_t width, const sc_video_gate *gate,
                                   const double *x, double *frame, double *scratch);
SC_API void sc_video_direct_adjoint_gated(const sc_psfdict *dict, size_t width, const sc_video_gate *gate,
                                   const double *frame, double *x, double *scratch);

/* Start angle search. With a PSF of rotational period P (90 deg for a double-axis
 * grating) the start angle theta0 is only defined modulo P. Two "period videos" of
 * `candidates` frames spanning one period each (ADMM, `iterations`, p's weights, the
 * frame binned by `bin`; offset by P/2 so no boundary is judged at a video's own ends)
 * give the light and the temporal jump |y_{j+1} - y_j|_1 at each angle. Cutting at
 * boundary b costs the light outside the sweep window [b, b + S/P) plus the temporal
 * variation inside it: a sweep short of P leaves a gap no light came from, and a sweep
 * near P has its cut where the scene jumps in time (last state next to first), so the
 * true cut leaves both outside. The start is the cheapest boundary, refined by a
 * parabola through its neighbours.
 *
 * confidence = (c2 - c_best) / (2 L), c2 the cheapest cut more than P/4 from the best and
 * L the light of one sweep frame, clamped to [0, 1]: 1 when the runner-up costs a whole
 * disjoint jump more, near 0 for a static scene whose sweep covers the period (any start
 * fits), a time-symmetric one (it ends where it began: no jump) or two rival starts.
 * Below SC_START_MIN_CONFIDENCE the start is not to be trusted: ask the user for it. The
 * period videos use plain ADMM (relaxation 1), the estimator this threshold was set on. */
#define SC_START_MIN_CONFIDENCE 0.15

typedef struct sc_start_search_params {
    double period_deg;   /* PSF period (default 90) */
    double sweep_deg;    /* sweep of the exposure, > 0 (required) */
    int direction;       /* +1 ccw (default), -1 cw */
    size_t candidates;   /* frames per period = starts tried (default 24, even, 8..720) */
    size_t iterations;   /* ADMM iterations per period video (default 40) */
    size_t bin;          /* extra binning of frame and kernel; 0 (default): the longer side
                            to about 128 px */
} sc_start_search_params;

typedef struct sc_start_search {
    double start_angle_deg;  /* theta0 in [0, period) */
    double confidence;       /* 0..1, see above */
    double uncertainty_deg;  /* half-width of the cuts that explain the frame about as well
                                (cost within SC_START_BASIN_SHARE of the way to the best
                                cut > P/4 away), plus half a candidate step: a moving scene's
                                cut is sharp, a static scene's only its sweep's ends bound */
    size_t candidates, bin;  /* the frames per period used (sp->candidates, times
                                SC_START_NEAR_PERIOD_FRAMES near the period) and binning */
    double *angles_deg;      /* candidates start angles, malloc'd */
    double *objective;       /* candidates cut costs (light units), malloc'd */
} sc_start_search;

/* Near the period (a gap under one candidate step: no dark frame, no light cue) the cut
 * is read from the jump alone, which the default period video smears into the scene's own
 * motion (analysis/video.md, "Start angle"): there the search uses
 * SC_START_NEAR_PERIOD_FRAMES times the candidates (at most 720) and
 * SC_START_NEAR_PERIOD_ITERATIONS times the iterations (4.6-6.5 times the cost), and
 * states an uncertainty of at least SC_START_JUMP_SMEAR of the period (7.5 deg of 90):
 * the jump's smear, the errors measured there reaching 5 deg. */
#define SC_START_NEAR_PERIOD_FRAMES 2
#define SC_START_NEAR_PERIOD_ITERATIONS 3
#define SC_START_JUMP_SMEAR (1.0 / 12)

/* The share of (second best - best) cost under which a cut counts as explaining the frame
 * about as well as the best (the uncertainty's basin). */
#define SC_START_BASIN_SHARE 0.25

SC_API void sc_start_search_params_init(sc_start_search_params *sp);
/* kernel: the calibrated PSF (DC at cx, cy) at the frame's scale times `scale` (the
 * frame having been binned by `scale` already). p->progress, when set, is called after
 * each period video (iteration 1 and 2 of 2, objective 0, seconds since the search began). */
SC_API sc_status sc_solve2d_find_start(const sc_image *frame, const sc_image *kernel, double cx, double cy,
                                size_t scale, const sc_start_search_params *sp, const sc_solve2d_params *p,
                                sc_start_search *out, sc_error *err);
SC_API void sc_start_search_free(sc_start_search *s);

/* Mean over k x k blocks (partial blocks at the right and bottom dropped); out is allocated. */
SC_API sc_status sc_solve2d_bin_frame(const sc_image *in, size_t k, sc_image *out, sc_error *err);

#ifdef __cplusplus
}
#endif
#endif
