/* Flicker metrics (defined in doc/metrics.md) and the flicker report of one source.
 *
 * Every metric is a sc_metric: a finite value, or "not available" with the reason a
 * person should read ("n/a: capture holds 0.6 periods, needs >= 1"). Metrics that are
 * ratios (percent flicker, flicker index, SVM, relative harmonics) do not depend on the
 * signal's absolute scale, so the recovery's arbitrary DN-per-sample units are fine.
 *
 * Robust extremes (percent flicker, JA10): Lmax / Lmin are the means of the highest /
 * lowest 1 % of the samples (at least one each). Averaging that many samples damps the
 * noise of single samples; it keeps plateaus (square waves) exact and reads a sine's
 * crest within 0.05 % of its depth, but a sharp cusp (unblurred rectified mains) a few
 * points shallow. Lmin is clamped at 0 (light is not negative; a note says when). */
#ifndef SPINCAM_FLICKER_H
#define SPINCAM_FLICKER_H
#include <spincam/export.h>

#include <stddef.h>
#include <spincam/error.h>
#include <spincam/solve1d.h>
#include <spincam/spectrum.h>

#ifdef __cplusplus
extern "C" {
#endif

#define SC_METRIC_REASON_MAX 160

typedef struct sc_metric {
    int available;                       /* 1: value holds the metric */
    double value;                        /* NaN when not available */
    char reason[SC_METRIC_REASON_MAX];   /* why not available ("" when available) */
} sc_metric;

/* Sets m to "n/a: reason". */
SC_API void sc_metric_na(sc_metric *m, const char *fmt, ...) SC_PRINTF(2, 3);
SC_API void sc_metric_set(sc_metric *m, double value);

/* Percent flicker 100 (Lmax - Lmin) / (Lmax + Lmin) with the robust extremes above.
 * low / high (may be NULL) receive the extremes used. SC_ERR_NOMEM, SC_ERR_NODATA
 * (n == 0) or SC_ERR_INVALID (Lmax + Lmin <= 0). */
SC_API sc_status sc_flicker_percent(const double *x, size_t n, double *percent, double *low, double *high,
                             sc_error *err);

/* Flicker index A1 / (A1 + A2) over the first whole number of periods of f0: A1 the area
 * above the mean of those samples, A2 the area under the curve below the mean (so
 * A1 + A2 is the total area). n/a with fewer than one whole period. */
/* The two levels of a square-like record (80 % of samples within 15 % of the range from
 * either level): returns 1 and their means, else 0. */
SC_API int sc_flicker_levels(const double *x, size_t n, double *high, double *low);
SC_API void sc_flicker_index(const double *x, size_t n, double fs, double f0_hz, sc_metric *out);

/* IEEE Std 1789-2015 recommended practice. */
typedef enum sc_ieee1789_verdict {
    SC_IEEE1789_NA = 0,
    SC_IEEE1789_NO_EFFECT,   /* "no observable effect" */
    SC_IEEE1789_LOW_RISK,    /* "low risk" */
    SC_IEEE1789_HIGH_RISK    /* "high risk" */
} sc_ieee1789_verdict;

typedef struct sc_ieee1789 {
    sc_ieee1789_verdict verdict;
    double frequency_hz, percent_flicker; /* what was judged */
    double no_effect_limit_percent;  /* 0.01 f below 90 Hz, 0.0333 f to 3000 Hz; NaN above */
    double low_risk_limit_percent;   /* 0.025 f below 90 Hz, 0.08 f to 1250 Hz; NaN above */
    double margin_percent;           /* limit of the verdict's region minus Mod%: >= 0 inside
                                        it; for high risk the low-risk limit minus Mod% (< 0);
                                        NaN when no limit applies (no effect above 3000 Hz) */
    char reason[SC_METRIC_REASON_MAX]; /* why n/a, or a remark ("no limit above 3000 Hz") */
} sc_ieee1789;

SC_API void sc_ieee1789_assess(double f_hz, double percent_flicker, sc_ieee1789 *out);
/* "no observable effect", "low risk", "high risk", "n/a". */
SC_API const char *sc_ieee1789_name(sc_ieee1789_verdict v);

/* CIE TN 006 visibility threshold T(f) and SVM of components f[i] with relative amplitudes
 * c[i] (amplitude / mean, single-sided); components outside (0, 2000] Hz are ignored. */
SC_API double sc_svm_threshold(double f_hz);
SC_API double sc_svm(const double *f_hz, const double *c, size_t n);

/* JA10 low-pass cutoffs in Hz. */
#define SC_JA10_BANDS 5
SC_API extern const double sc_ja10_cutoff_hz[SC_JA10_BANDS];
/* Mod% of x low-passed at each cutoff (FFT zeroing). n/a for a band whose cutoff holds
 * fewer than 2 periods in the record. */
SC_API sc_status sc_flicker_ja10(sc_spectrum_context *ctx, const double *x, size_t n, double fs,
                          sc_metric out[SC_JA10_BANDS], sc_error *err);

/* Duty cycle (fraction of time above the midpoint of the robust extremes) over whole
 * periods, for square-like waves only: at least 80 % of samples within 15 % of the range
 * of either plateau (a sine has ~51 %). */
SC_API void sc_flicker_duty(const double *x, size_t n, double fs, double f0_hz, double low, double high,
                     sc_metric *out);

/* Analysis settings. */
typedef struct sc_flicker_options {
    double false_alarm;       /* detection false-alarm probability over the band (1e-3) */
    double resolvable_factor; /* amplitude factor over the noise for the limit (0: the
                                 detection threshold's sqrt, ~3.7 for 1000 bins) */
    double exposure_s;        /* for the report; <= 0: n / fs */
    size_t saturated_pixels;  /* pixels of this source's lobe arcs at the frame's saturation
                                 level (counted by the caller; 0 = none): > 0 makes the
                                 level metrics n/a, clipped lobes flatten the waveform */
    double rpm_uncertainty;      /* relative 1-sigma of --rpm (SC_RPM_UNCERTAINTY_DEFAULT) */
    double exposure_uncertainty; /* relative 1-sigma of --exposure (..._DEFAULT) */
} sc_flicker_options;

SC_API void sc_flicker_options_init(sc_flicker_options *opts);

/* Relative amplitude error a recovery may make below its resolvable limit. */
#define SC_RESOLVABLE_TOLERANCE 0.1

/* The report's verdict on the flicker. */
#define SC_VERDICT_FLICKER "flicker"
#define SC_VERDICT_NONE "no flicker"
#define SC_VERDICT_ABOVE_LIMIT "flicker above the resolvable limit"

/* Everything one report states about one source. All arrays owned; free with
 * sc_flicker_report_free. */
typedef struct sc_flicker_report {
    double x, y;                  /* source position, frame pixels */
    double sample_rate_hz;
    double exposure_s;
    double record_s;              /* n / fs: what was analysed */
    double sweep_deg;
    double start_angle_deg;       /* theta0 modulo the PSF's period */
    int start_angle_estimated;    /* 1: from the lit arc; 0: given */
    double lit_arc_deg;           /* lit arc measured on the frame (0: not seen) */
    double usable_fraction;       /* of the sweep read on the sensor */
    size_t impulse_n;             /* temporal impulse response of the recovery, */
    double *impulse;              /* sampled at sample_rate_hz, peak at impulse_n / 2 */
    size_t samples;
    double min, mean, max;        /* of the raw samples */
    double robust_low, robust_high; /* extremes used for percent flicker */

    int flicker_detected;         /* 0: nothing rises above the noise: "no flicker" */
    sc_fundamental fundamental;   /* frequency_hz NaN when not detected */
    double periods;               /* fundamental periods in the record (may be fractional) */
    size_t whole_periods;
    double resolvable_hz;         /* highest frequency whose amplitude the recovery returns
                                     within resolvable_tolerance of the truth */
    double resolvable_factor;     /* the amplitude factor over the noise it used */
    double resolvable_tolerance;  /* relative amplitude error allowed (0.1) */
    const char *resolvable_basis; /* static: "probed recovery" (the recovery's own transfer
                                     measured by probe sinusoids at the frame's noise) or
                                     "impulse response" (a signal with no recovery model) */
    double transfer_fundamental;  /* amplitude transfer of the recovery at the fundamental
                                     (recovered / true amplitude; NaN: no fundamental or
                                     no recovery model) */
    double transfer_harmonic[SC_SPECTRUM_MAX_HARMONICS]; /* the same per reported harmonic */
    const char *verdict;          /* static: SC_VERDICT_* */
    double model_flicker_index;   /* FI of the compensated harmonic model of a sine-like
                                     flicker (NaN: not sine-like; the samples' FI is used) */
    double speed_scale;           /* the recovery's measured speed over the nominal (1: the
                                     time base is --rpm alone; else the lit arc over the
                                     exposure, so --exposure carries it) */
    /* The frequency's error budget (1 sigma, Hz; see sc_flicker_timebase): noise is the
     * Cramer-Rao term of the fit, timebase the rpm/exposure (or reference) term. */
    double sigma_noise_hz, sigma_timebase_hz, sigma_total_hz;
    int timebase_reference;       /* 1: calibrated on a reference source (sc_flicker_reference) */
    double timebase_scale;        /* the factor that calibration applied to every frequency */
    int above_limit;              /* the flicker lies above the resolvable limit: levels and
                                     frequency cannot be measured */
    double residual_score;        /* the frame's light the recovery leaves unexplained above
                                     the resolvable limit: its strongest line over the noise
                                     (sc_signal_residual_peak; NaN: not measured) */
    double residual_hz;           /* that line's frequency (or its alias below fs/2) */
    double noise_sigma;           /* per sample, signal units */
    int aliasing_warning;         /* energy near or above the resolvable limit */
    int unresolved_flicker;       /* no fundamental, but the samples vary well beyond their
                                     noise: flicker faster than the resolvable limit, or a
                                     recovery error larger than its noise estimate */
    size_t saturated_pixels;      /* as given in the options */

    sc_metric percent_flicker;    /* percent */
    sc_metric flicker_index;
    sc_ieee1789 ieee1789;
    sc_metric svm;
    sc_metric pstlm;              /* always n/a: needs a record of >= 20 s */
    sc_metric ja10[SC_JA10_BANDS];/* percent, at sc_ja10_cutoff_hz */
    sc_metric duty_cycle;         /* fraction 0..1 */

    /* Spectrum (Hann, zero-padded) for the CSV and the plot, relative to the mean. */
    size_t spectrum_bins;
    double spectrum_bin_hz;
    double *spectrum_relative;
    /* The analysed signal (copies). */
    double *t_s, *value;

    /* The recovery's stop information (strings owned). */
    char *method;
    char *stop_reason;
    size_t iterations;
    double relative_change, objective;

    sc_notes notes;               /* the recovery's notes followed by the analysis' own */
    sc_start_cuts start_search; /* the recovery's, with the spread across unfound cuts */
} sc_flicker_report;

/* Analyses one recovered signal. ctx may be NULL (a private context is used).
 * method names the recovery method in the report (may be NULL). On error out is freed. */
SC_API sc_status sc_flicker_analyze(sc_spectrum_context *ctx, const sc_signal *sig, const char *method,
                             const sc_flicker_options *opts, sc_flicker_report *out, sc_error *err);
SC_API void sc_flicker_report_free(sc_flicker_report *r);

/* Default relative uncertainties of the time base (1 sigma): the motor speed and the
 * camera's exposure time (the exposure matters only when the speed is measured from the
 * lit arc). */
#define SC_RPM_UNCERTAINTY_DEFAULT 1e-3
#define SC_EXPOSURE_UNCERTAINTY_DEFAULT 1e-3

/* Fills the error budget of r's fundamental from relative uncertainties of rpm and
 * exposure (>= 0): sigma_timebase = f0 sqrt(rpm_rel^2 [+ exposure_rel^2 when the speed
 * came from the lit arc]), total = the root sum of squares with the noise term. */
SC_API void sc_flicker_timebase(sc_flicker_report *r, double rpm_rel, double exposure_rel);

/* Calibrates the time base of n reports on reports[ref], a source of known frequency
 * f_true_hz in the same frame: every frequency is multiplied by f_true / f_ref(measured)
 * and the time-base term becomes the reference's own relative noise term. Refuses a
 * reference without a fundamental, above the resolvable limit, or more than 10 % off
 * (naming both frequencies). */
SC_API sc_status sc_flicker_reference(sc_flicker_report *reports, size_t n, size_t ref, double f_true_hz,
                               sc_error *err);

#ifdef __cplusplus
}
#endif
#endif
