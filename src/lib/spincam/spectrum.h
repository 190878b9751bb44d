/* Spectra of recovered time signals on FFTW: amplitude spectrum, fundamental frequency
 * near the maximum-likelihood estimate with its Cramer-Rao uncertainty, harmonics, the
 * resolvable frequency limit, and FFT low-pass filtering (JA10 bands).
 *
 * A sc_spectrum_context caches FFTW plans (r2c and c2r) per transform size so repeated
 * analyses of same-length signals plan once. A context is not thread-safe (FFTW's
 * planner is not): use one per thread. Create with sc_spectrum_context_new, free with
 * sc_spectrum_context_free. Every other function here borrows it.
 *
 * Frequencies in Hz, amplitudes in the signal's units unless a name says "relative". */
#ifndef SPINCAM_SPECTRUM_H
#define SPINCAM_SPECTRUM_H
#include <spincam/export.h>

#include <stddef.h>
#include <spincam/error.h>

#ifdef __cplusplus
extern "C" {
#endif

typedef struct sc_spectrum_context sc_spectrum_context;

SC_API sc_status sc_spectrum_context_new(sc_spectrum_context **ctx, sc_error *err);
SC_API void sc_spectrum_context_free(sc_spectrum_context *ctx);

/* Zero-padding factor of the displayed / coarse-search spectrum. */
#define SC_SPECTRUM_PAD 4
/* Harmonics fitted and reported at most (the fundamental is order 1). */
#define SC_SPECTRUM_MAX_HARMONICS 16

/* Single-sided amplitude spectrum of a DC-removed, Hann-windowed signal, zero-padded to
 * SC_SPECTRUM_PAD times its length. Hann because its sidelobes fall as 1/f^3: leakage from
 * a strong fundamental or residual DC does not bury weak harmonics; its coherent gain
 * (sum w / n = 0.5) is corrected, so a sine of amplitude A reads A at its peak bin.
 * All arrays malloc'd, freed by sc_spectrum_free. */
typedef struct sc_spectrum {
    size_t bins;            /* bin k at k * bin_hz, k = 0 .. bins-1 (up to fs/2) */
    double bin_hz;          /* fs / (pad * n) */
    double sample_rate_hz;
    size_t n;               /* samples of the signal */
    double mean;            /* mean of the signal (the removed DC) */
    double *amplitude;      /* bins: sine amplitude, signal units */
    double *noise_power;    /* bins: expected |amplitude|^2 of noise alone in that bin:
                               max(white noise from noise_sigma, robust local floor) */
    double noise_sigma;           /* the per-sample white noise std given (0 = unknown) */
    double white_noise_amplitude; /* rms amplitude of white noise of noise_sigma in a bin */
    double detect_threshold;      /* amplitude^2 / noise_power above which a peak is real */
} sc_spectrum;

/* noise_sigma: std of one sample's white noise (0 = unknown: the floor is measured).
 * pfa: false-alarm probability of the detection threshold over the whole band
 * (threshold = ln(independent bins / pfa), since noise-only |X|^2 / E|X|^2 ~ Exp(1)). */
SC_API sc_status sc_spectrum_compute(sc_spectrum_context *ctx, const double *x, size_t n, double fs,
                              double noise_sigma, double pfa, sc_spectrum *out, sc_error *err);
SC_API void sc_spectrum_free(sc_spectrum *s);
/* Hann amplitude of the DC-removed signal at any frequency (a DTFT evaluation, O(n)). */
SC_API double sc_spectrum_amplitude_at(const double *x, size_t n, double mean, double fs, double f_hz);

/* One harmonic of the fitted periodic model. */
typedef struct sc_harmonic {
    unsigned order;            /* 1 = fundamental */
    double frequency_hz;
    double amplitude;          /* signal units */
    double relative_amplitude; /* amplitude / mean of the signal */
    double phase_deg;          /* of cos(2 pi f t + phase), t from the first sample */
    int significant;           /* rises above the spectrum's detection threshold */
} sc_harmonic;

/* The fundamental frequency estimate.
 * Coarse: largest detected peak of the padded Hann spectrum in [0.75/T, fs/2] (with a
 * check that f/2 or f/3 is not a real, weaker fundamental). Fine: least-squares fit of
 * DC + one sine with f minimised by Brent's method (for white Gaussian noise the exact
 * ML estimate, i.e. the periodogram maximum); then the harmonics whose fitted amplitude
 * rises above the noise set the model order K (<= SC_SPECTRUM_MAX_HARMONICS) and f is
 * re-minimised for DC + K harmonics, Tukey-weighted so unmodelled higher harmonics do
 * not leak into it.
 * Uncertainty (Cramer-Rao bound of that model, sigma from the fit residual):
 *   sigma_f = fs * sqrt(12 sigma^2 / ((2 pi)^2 N (N^2 - 1) sum_h h^2 A_h^2 / 2)),
 * which for one sine is var(f) = 12 fs^2 / ((2 pi)^2 SNR N (N^2 - 1)), SNR = A^2/(2 sigma^2). */
typedef struct sc_fundamental {
    int detected;              /* 0: nothing rises above the noise ("no flicker") */
    double frequency_hz;       /* NaN when not detected */
    double sigma_hz;           /* CRB-based 1-sigma uncertainty */
    double peak_snr;           /* peak amplitude^2 / noise power in its bin */
    double residual_sigma;     /* rms residual of the harmonic fit, signal units */
    double model_mean;         /* DC term of the fit */
    size_t harmonic_count;
    sc_harmonic harmonics[SC_SPECTRUM_MAX_HARMONICS];
    size_t evaluations;        /* least-squares fits evaluated */
} sc_fundamental;

/* x: n samples at fs; spec: its spectrum from sc_spectrum_compute; f_max_hz caps the
 * harmonics fitted (e.g. the resolvable limit; <= 0 = fs/2). */
SC_API sc_status sc_spectrum_fundamental(const double *x, size_t n, double fs, const sc_spectrum *spec,
                                  double f_max_hz, sc_fundamental *out, sc_error *err);

/* |H(f)| of a unit-sum impulse response sampled at fs (its DTFT modulus). */
SC_API double sc_spectrum_transfer(const double *impulse, size_t impulse_n, double fs, double f_hz);

/* Resolvable frequency limit: the highest f <= fs/2 below which a full-depth component
 * (amplitude = mean) blurred by the impulse response still rises `factor` (amplitude
 * ratio) above the white noise amplitude of a spectrum bin, and keeps at least
 * SC_SPECTRUM_MIN_TRANSFER of its amplitude. impulse may be NULL (no blur known). */
#define SC_SPECTRUM_MIN_TRANSFER 0.05
SC_API sc_status sc_spectrum_resolvable(const double *impulse, size_t impulse_n, double fs, double mean,
                                 double noise_amplitude, double factor, double *limit_hz,
                                 sc_error *err);

/* JA10-style low-pass: zero the FFT of x above cutoff_hz and invert (out: n samples). */
SC_API sc_status sc_spectrum_lowpass(sc_spectrum_context *ctx, const double *x, size_t n, double fs,
                              double cutoff_hz, double *out, sc_error *err);

#ifdef __cplusplus
}
#endif
#endif
