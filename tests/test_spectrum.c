/* Spectrum, fundamental estimator (vs the Cramer-Rao bound), resolvable limit, low-pass. */
/* M_PI and M_LN2 are X/Open. */
#define _XOPEN_SOURCE 700
#include <spincam/spectrum.h>

#include "flicker_synth.h"
#include "testutil.h"

static sc_spectrum_context *ctx;

static void estimate(const sc_signal *s, sc_spectrum *spec, sc_fundamental *f)
{
    sc_error err;
    sc_status st = sc_spectrum_compute(ctx, s->value, s->n, s->sample_rate_hz, s->noise_sigma, 1e-3,
                                       spec, &err);
    CHECK(st == SC_OK, "spectrum: %s", err.message);
    st = sc_spectrum_fundamental(s->value, s->n, s->sample_rate_hz, spec, 0, f, &err);
    CHECK(st == SC_OK, "fundamental: %s", err.message);
}

static void test_sine_amplitude(void)
{
    /* 0.3 amplitude at 1234.5 Hz, fs 20 kHz, 1000 samples: Hann peak reads A within the
     * 4x-padded scalloping loss (< 0.6 %), the fit reads it exactly. */
    double p[3] = {0.3, 1234.5, 0.4};
    sc_signal s;
    synth_make(&s, 1000, 20000, wave_sine, p, 0, NULL);
    sc_spectrum spec;
    sc_fundamental f;
    estimate(&s, &spec, &f);
    size_t k = (size_t)lround(1234.5 / spec.bin_hz);
    double peak = 0;
    for (size_t j = k - 2; j <= k + 2; j++)
        peak = spec.amplitude[j] > peak ? spec.amplitude[j] : peak;
    CHECK_NEAR(peak, 0.3, 0.3 * 0.006, "Hann peak amplitude");
    CHECK_NEAR(sc_spectrum_amplitude_at(s.value, s.n, spec.mean, s.sample_rate_hz, 1234.5), 0.3,
               0.3 * 0.002, "Hann DTFT amplitude at the tone");
    CHECK(f.detected, "noiseless sine not detected");
    CHECK_NEAR(f.frequency_hz, 1234.5, 1e-6, "noiseless sine frequency");
    CHECK_NEAR(f.harmonics[0].relative_amplitude, 0.3, 1e-6, "relative amplitude");
    CHECK(f.harmonic_count == 1, "pure sine fitted with %zu harmonics", f.harmonic_count);
    sc_spectrum_free(&spec);
    synth_free(&s);
}

static void test_square_harmonics(void)
{
    /* 0/1 square of duty 0.5 at 99.7 Hz: harmonic h of a pulse of duty D has relative
     * amplitude 2 |sin(pi h D)| / (pi h D) (times sinc(h f / fs) from integrating each
     * sample, < 0.2 % here). */
    double p[5] = {0.5, 99.7, 0.1, 0.0, 1.0};
    sc_signal s;
    synth_make_avg(&s, 5000, 100000, wave_pulse, p, 0, NULL);
    sc_spectrum spec;
    sc_fundamental f;
    estimate(&s, &spec, &f);
    CHECK(f.detected, "square not detected");
    CHECK_NEAR(f.frequency_hz, 99.7, 0.01, "square fundamental");
    CHECK(f.harmonic_count >= 5, "square wave: only %zu harmonics", f.harmonic_count);
    for (unsigned h = 1; h <= 5 && h <= f.harmonic_count; h++) {
        double want = 2.0 * fabs(sin(M_PI * h * 0.5)) / (M_PI * h * 0.5);
        CHECK_NEAR(f.harmonics[h - 1].relative_amplitude, want, 0.01, "square harmonic");
    }
    sc_spectrum_free(&spec);
    synth_free(&s);
}

static void test_no_flicker(gsl_rng *rng)
{
    double p[3] = {0, 100, 0};
    sc_signal s;
    synth_make(&s, 2000, 20000, wave_sine, p, 0, NULL);
    sc_spectrum spec;
    sc_fundamental f;
    estimate(&s, &spec, &f);
    CHECK(!f.detected, "noiseless DC detected as flicker at %g Hz", f.frequency_hz);
    CHECK(isnan(f.frequency_hz), "no-flicker frequency is not NaN");
    sc_spectrum_free(&spec);
    synth_free(&s);
    /* Noise-only false alarms: pfa 1e-3 per record, so 300 records should give ~0.3;
     * more than 3 means the threshold is not tied to the noise. */
    int alarms = 0;
    for (int trial = 0; trial < 300; trial++) {
        synth_make(&s, 512, 10000, wave_sine, p, 0.01, rng);
        estimate(&s, &spec, &f);
        alarms += f.detected;
        sc_spectrum_free(&spec);
        synth_free(&s);
    }
    CHECK(alarms <= 3, "%d false alarms in 300 noise-only records", alarms);
}

/* Monte Carlo RMSE of the estimator against the CRB for a real sine in white noise:
 * var(f) >= 12 / ((2 pi)^2 SNR N (N^2 - 1)) (cycles/sample), SNR = A^2 / (2 sigma^2).
 * Frequencies and phases random; fixed seed. Prints the table; asserts at 5-30 dB. */
static void test_crb(gsl_rng *rng)
{
    const size_t n = 256, trials = 400;
    const double snr_db[] = {0, 5, 10, 20, 30};
    fprintf(stderr, "CRB table: N=%zu, %zu trials per SNR, f uniform in [0.05, 0.45] cycles/sample\n",
            n, trials);
    fprintf(stderr, "  SNR_dB  bias/crb  rmse/crb  sigma_hz/crb  detected\n");
    for (size_t i = 0; i < sizeof snr_db / sizeof *snr_db; i++) {
        double snr = pow(10.0, snr_db[i] / 10.0);
        double sigma = sqrt(1.0 / (2.0 * snr));
        double crb = sqrt(12.0 / (4.0 * M_PI * M_PI * snr * (double)n * ((double)n * n - 1.0)));
        double sum = 0, sum2 = 0, sig_sum = 0;
        size_t det = 0;
        for (size_t t = 0; t < trials; t++) {
            double p[3] = {1.0, gsl_ran_flat(rng, 0.05, 0.45), gsl_ran_flat(rng, 0, 2 * M_PI)};
            sc_signal s;
            synth_make(&s, n, 1.0, wave_sine, p, sigma, rng);
            sc_spectrum spec;
            sc_fundamental f;
            estimate(&s, &spec, &f);
            if (f.detected) {
                double e = f.frequency_hz - p[1];
                det++;
                sum += e;
                sum2 += e * e;
                sig_sum += f.sigma_hz;
            }
            sc_spectrum_free(&spec);
            synth_free(&s);
        }
        double bias = sum / (double)det, rmse = sqrt(sum2 / (double)det);
        fprintf(stderr, "  %6.1f  %8.3f  %8.3f  %12.3f  %zu/%zu\n", snr_db[i], bias / crb, rmse / crb,
                sig_sum / (double)det / crb, det, trials);
        if (snr_db[i] >= 5) {
            CHECK(det == trials, "%g dB: %zu of %zu sines detected", snr_db[i], det, trials);
            CHECK(rmse <= 1.5 * crb, "%g dB: RMSE %.3g is %.2f x the CRB", snr_db[i], rmse, rmse / crb);
            CHECK(fabs(bias) <= 0.25 * crb, "%g dB: bias %.3g = %.2f CRB", snr_db[i], bias, bias / crb);
            CHECK(fabs(sig_sum / (double)det / crb - 1.0) < 0.15, "%g dB: reported sigma %.3g CRB",
                  snr_db[i], sig_sum / (double)det / crb);
        }
    }
}

static void test_resolvable(void)
{
    /* Gaussian impulse of std w samples: |H(f)| = exp(-2 pi^2 w^2 (f/fs)^2). */
    sc_signal s;
    double p[3] = {0, 1, 0};
    synth_make(&s, 16, 1000, wave_sine, p, 0, NULL);
    synth_gaussian_impulse(&s, 3.0);
    double fs = 1000, lim = 0;
    sc_error err;
    CHECK_NEAR(sc_spectrum_transfer(s.impulse, s.impulse_n, fs, 50),
               exp(-2 * M_PI * M_PI * 9 * 0.05 * 0.05), 1e-6, "Gaussian transfer (5-sigma truncation)");
    CHECK(sc_spectrum_resolvable(s.impulse, s.impulse_n, fs, 1.0, 0, 4, &lim, &err) == SC_OK, "%s",
          err.message);
    double want = fs * sqrt(log(1.0 / SC_SPECTRUM_MIN_TRANSFER) / (2 * M_PI * M_PI * 9));
    CHECK_NEAR(lim, want, 0.002 * want, "noiseless limit from the minimum transfer");
    /* factor 4 x noise 0.05 over mean 1: the blurred full-depth line must keep 0.2. */
    CHECK(sc_spectrum_resolvable(s.impulse, s.impulse_n, fs, 1.0, 0.05, 4, &lim, &err) == SC_OK, "%s",
          err.message);
    want = fs * sqrt(log(5.0) / (2 * M_PI * M_PI * 9));
    CHECK_NEAR(lim, want, 0.002 * want, "noise-limited limit");
    CHECK(sc_spectrum_resolvable(NULL, 0, fs, 1.0, 0.05, 4, &lim, &err) == SC_OK, "%s", err.message);
    CHECK_NEAR(lim, 500, 1e-9, "no blur: fs/2");
    CHECK(sc_spectrum_resolvable(s.impulse, s.impulse_n, fs, 1.0, 0.5, 4, &lim, &err) == SC_OK, "%s",
          err.message);
    CHECK_NEAR(lim, 0, 0, "noise above any full-depth line: limit 0");
    synth_free(&s);
}

static void test_lowpass(void)
{
    /* 50 Hz + 500 Hz, whole periods of both: a 200 Hz low-pass leaves the 50 Hz sine. */
    double p[4] = {0.3, 50, 0.2, 500};
    sc_signal s;
    synth_make(&s, 1000, 10000, wave_two_tones, p, 0, NULL);
    double *out = malloc(s.n * sizeof *out);
    sc_error err;
    CHECK(sc_spectrum_lowpass(ctx, s.value, s.n, s.sample_rate_hz, 200, out, &err) == SC_OK, "%s",
          err.message);
    double worst = 0;
    for (size_t i = 0; i < s.n; i++) {
        double want = 1 + 0.3 * sin(2 * M_PI * 50 * s.t_s[i]);
        worst = fmax(worst, fabs(out[i] - want));
    }
    CHECK(worst < 1e-9, "low-pass error %g", worst);
    /* Second call of the same size reuses the cached plan and gives the same answer. */
    double *again = malloc(s.n * sizeof *again);
    CHECK(sc_spectrum_lowpass(ctx, s.value, s.n, s.sample_rate_hz, 200, again, &err) == SC_OK, "%s",
          err.message);
    CHECK(memcmp(out, again, s.n * sizeof *out) == 0, "cached plan gave a different answer");
    free(again);
    free(out);
    synth_free(&s);
}

int main(void)
{
    sc_error err;
    CHECK(sc_spectrum_context_new(&ctx, &err) == SC_OK, "%s", err.message);
    gsl_rng *rng = gsl_rng_alloc(gsl_rng_mt19937);
    gsl_rng_set(rng, 20240611);
    test_sine_amplitude();
    test_square_harmonics();
    test_no_flicker(rng);
    test_crb(rng);
    test_resolvable();
    test_lowpass();
    gsl_rng_free(rng);
    sc_spectrum_context_free(ctx);
    return test_report("test_spectrum");
}
