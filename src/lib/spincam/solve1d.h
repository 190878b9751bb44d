/* Point-source time-signal recovery: the 1D (polar) specialisation of the full solver.
 *
 * Around a source's DC spot a grating rotation is a shift in angle, so each radius of the
 * frame is a circular convolution of the calibrated polar PSF with the time signal placed
 * on the sweep window; the normal operator is diagonal in angular frequency. Methods:
 * direct (read along the lobe arcs, weighted over radii and lobes), wiener (closed form,
 * regulariser from the noise), tv (non-negative, optional l1, exact 1D TV prox; default). */
#ifndef SPINCAM_SOLVE1D_H
#define SPINCAM_SOLVE1D_H
#include <spincam/export.h>

#include <stddef.h>
#include <spincam/error.h>
#include <spincam/image.h>
#include <spincam/psf.h>
#include <spincam/rotation.h>

#ifdef __cplusplus
extern "C" {
#endif

typedef enum sc_method { SC_METHOD_DIRECT, SC_METHOD_WIENER, SC_METHOD_TV } sc_method;

typedef struct sc_point {
    double x, y;
} sc_point;

typedef struct sc_recover_options {
    sc_method method;
    size_t samples;           /* signal samples over the exposure; 0 = auto */
    double lambda_tv;         /* TV weight as a multiple of the noise-derived one (half the
                                 per-sample noise of the least-squares signal); < 0 = 1 */
    double lambda_l1;         /* l1 weight, absolute (default 0) */
    size_t max_iterations;    /* tv: iteration cap (default 200) */
    double tolerance;         /* tv: stop when relative change < tolerance (default 1e-5) */
    int start_angle_given;    /* 1: use rotation->start_angle_deg, else estimate it */
    const struct sc_point *others; /* the frame's other sources (may include this one), */
    size_t n_others;               /* to warn when their arcs cross this source's */
    size_t max_memory_bytes;  /* refuse (SC_ERR_LIMIT, before allocating) a recovery whose
                                 working arrays need more; 0 = no limit */
    int frame_start_given;    /* 1 (and start_angle_given 0): the start angle the frame's
                                 sources agree on (sc_start_angle_combine), used instead of
                                 this source's own estimate, which a note compares */
    double frame_start_deg;
    int skip_checks;          /* 1: no DC-spot snap and no lobe/rotation checks (benchmarks
                                 at the noise floor: recover whatever the frame holds at
                                 exactly x, y); default 0 */
} sc_recover_options;

/* A recovered time signal. Values are frame DN per sample carried by the calibrated
 * lobes (the kernel's lobes sum to 1): an absolute scale that depends on the sample
 * count, so metrics use ratios (modulation, relative harmonics) only. */
struct sc_recovery_model; /* opaque: what a transfer probe needs (see sc_signal_transfer) */

/* The most cuts an unfound start lists besides the one used. */
#define SC_START_ALTERNATIVES_MAX 4

/* An ambiguous start (the light off inside the arc for as long as the gap between the
 * sweep's ends, as with a low-duty PWM): every dark run that can hold the gap is tried as
 * the cut where the record's time wraps, and the record each leaves is fitted by one
 * periodic signal; only the right cut leaves it continuous in time (issue 12). */
typedef struct sc_start_cuts {
    size_t cuts;              /* dark runs tried (0: the start was not ambiguous) */
    int found;                /* 1: the best cut's record fits clearly better than any other */
    double margin;            /* the runner-up's residual over the best's (inf: one cut;
                                 1: no record could be fitted) */
    double halfwidth_deg;     /* the gap may sit this far either side in its dark run: the
                                 start angle's own uncertainty (the time axis shifts by it) */
    size_t alternatives;      /* not found: the cuts not clearly worse, besides the one used */
    double alternative_deg[SC_START_ALTERNATIVES_MAX]; /* their start angles, best first */
    /* Not found: how far the analysis differs across the used and alternative cuts,
     * max - min (filled by sc_analyser; NaN when not measured). */
    double spread_fundamental_hz, spread_percent_flicker, spread_flicker_index, spread_svm;
} sc_start_cuts;

typedef struct sc_signal {
    double x, y;              /* source DC spot in the frame, pixels */
    size_t n;                 /* samples: the sweep less a few at each end, within the
                                 lobe blur of its edges */
    double *t_s;              /* n sample times, seconds from exposure start */
    double *value;            /* n samples, >= 0 for tv */
    double *linear_value;     /* tv only (else NULL): the n samples of the linear (Wiener)
                                 recovery it started from, which keeps an attenuated trace of
                                 flicker that tv removes (above the resolvable limit) */
    double sample_rate_hz;
    double sweep_deg;         /* nominal: rpm x 6 x exposure (the time axis uses it) */
    double speed_scale;       /* measured mean speed over the nominal (1: none measured) */
    double lit_arc_deg;       /* the lit arc's extent measured on the frame (0: none seen);
                                 shorter than the sweep when the light is off at an end */
    double start_angle_deg;   /* theta0, modulo the PSF's period */
    int start_angle_estimated;
    double usable_fraction;   /* fraction of the sweep read on-sensor */
    double noise_sigma;       /* estimated noise std of one sample, same units as value */
    size_t impulse_n;         /* temporal impulse response, sampled at sample_rate_hz, */
    double *impulse;          /* peak at index impulse_n / 2, unit sum */
    double impulse_fwhm_s;
    size_t iterations;
    double relative_change;
    double objective;
    const char *stop_reason;  /* static string: "converged", "iteration limit", "closed form" */
    sc_notes notes;           /* warnings: ambiguous sweep, arc off the sensor, overlap... */
    struct sc_recovery_model *model; /* owned; NULL for a signal not made by sc_recover_signal */
    sc_start_cuts start_search; /* an ambiguous start's cuts (start_search.cuts 0: none) */
} sc_signal;

SC_API void sc_recover_options_init(sc_recover_options *opts);
/* How the sources of a frame are chosen. */
typedef struct sc_source_options {
    int frame_only;           /* 1: find them in the frame alone (default 0: the calibration's) */
    double max_shift_px;      /* a calibrated source may have moved this far (default 6) */
} sc_source_options;

SC_API void sc_source_options_init(sc_source_options *opts);
/* Frame-only detection: every compact DC spot in the frame with a star of arcs around it
 * (positions in frame pixels, malloc'd). */
SC_API sc_status sc_sources_find(const sc_image *frame, const sc_calibration *cal, sc_point **points,
                          size_t *count, sc_error *err);
/* The sources to analyse (opts NULL = defaults): the calibration's sources seen in the
 * frame within max_shift_px, re-centroided there; frame-only detection when asked for or
 * when none is seen. Notes (may be NULL) say which calibrated sources are missing and what
 * frame-only detection rejected. */
SC_API sc_status sc_sources_select(const sc_image *frame, const sc_calibration *cal, const sc_source_options *opts,
                            sc_point **points, size_t *count, sc_notes *notes, sc_error *err);
/* Recovers the signal of the source at (x, y); free it with sc_signal_free. On error
 * *out holds nothing to free. */
/* This source's own estimate of the start angle (modulo the period, as sc_signal's) from
 * its lit arc, without recovering the signal, and the confidence in it: the arc's contrast
 * over the frame noise (0 when no arc stands out). opts as for sc_recover_signal. */
SC_API sc_status sc_estimate_start_angle(const sc_image *frame, const sc_calibration *cal, double x, double y,
                                  const sc_rotation *rotation, const sc_recover_options *opts,
                                  double *start_deg, double *confidence, sc_error *err);

/* Start angles of one frame's sources within this of each other agree. */
#define SC_START_ANGLE_AGREE_DEG 2.0

/* One start angle for a frame from its sources' estimates (the grating is shared): the
 * estimates within tol_deg of each other (modulo period_deg) form groups; the group with
 * the most sources, then the most confidence, gives the confidence-weighted mean. Returns
 * 0 and sets *out, or -1 when no estimate has a positive confidence. */
SC_API int sc_start_angle_combine(const double *start_deg, const double *confidence, size_t n, double period_deg,
                           double tol_deg, double *out);

SC_API sc_status sc_recover_signal(const sc_image *frame, const sc_calibration *cal, double x, double y,
                            const sc_rotation *rotation, const sc_recover_options *opts,
                            sc_signal *out, sc_error *err);
SC_API void sc_signal_free(sc_signal *sig);

/* Amplitude transfer of the recovery that made sig: a sinusoid of frequency f_hz and
 * relative depth (amplitude over the mean, <= 1) at the signal's mean level is pushed
 * through the same recovery (method, weights, kernel; for tv the same solver, refit and
 * a draw of the frame's noise) and its recovered depth (amplitude over the recovered
 * mean, the relative level every metric uses) over the true depth returned.
 * Linear methods give their compensated closed form. Needs sig->model. */
SC_API sc_status sc_signal_transfer(const sc_signal *sig, double f_hz, double depth, double *transfer,
                             sc_error *err);
/* The same for a waveform of k (<= 32) components at once (frequencies, depths relative to
 * the mean, phases in radians): transfer[i] for each, probed together, so that a
 * nonlinear recovery (tv) sees the waveform it recovered. */
SC_API sc_status sc_signal_transfer_waveform(const sc_signal *sig, size_t k, const double *f_hz,
                                      const double *depth, const double *phase_rad,
                                      double *transfer, sc_error *err);
/* The resolvable limit of that recovery: the highest frequency (<= fs/2) below which a
 * full-depth sinusoid's amplitude comes back within tolerance (e.g. 0.1) of the truth. */
SC_API sc_status sc_signal_resolvable(const sc_signal *sig, double tolerance, double *limit_hz,
                               sc_error *err);
/* Light the recovery leaves unexplained in the frame: for each frequency bin of the
 * period circle, the residual of each lobe's rows after the recovered model, D - K X summed
 * across the lobe's radii (a component every radius sees with the lobe's phase adds up,
 * noise and the calibration kernel's noise do not), its power summed over the lobes. A
 * flicker the recovery cannot resolve (the regularised X leaves it out) gives a line at
 * its frequency, or at its alias below fs/2. *score is the strongest bin at or above
 * f_lo_hz over its local background (the median of its neighbours: ~1 for noise alone,
 * whatever the weights), *f_hz its frequency, *depth a rough amplitude over the mean (a
 * least-squares fit against the kernel's own weak, noisy response there: order of
 * magnitude only). SC_ERR_NODATA when every row was crossed by other light. Needs
 * sig->model. */
SC_API sc_status sc_signal_residual_peak(const sc_signal *sig, double f_lo_hz, double *score, double *f_hz,
                                  double *depth, sc_error *err);
/* "direct" / "wiener" / "tv". */
SC_API const char *sc_method_name(sc_method m);
SC_API sc_status sc_method_parse(const char *text, sc_method *out, sc_error *err);

#ifdef __cplusplus
}
#endif
#endif
