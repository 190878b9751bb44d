/* Every flicker metric against its closed form, on synthetic recovered signals. */
/* M_PI is X/Open. */
#define _XOPEN_SOURCE 700
#include <spincam/flicker.h>

#include "flicker_synth.h"
#include "testutil.h"

static sc_spectrum_context *ctx;

static int analyze(const sc_signal *s, sc_flicker_report *r)
{
    sc_error err;
    sc_status st = sc_flicker_analyze(ctx, s, "direct", NULL, r, &err);
    CHECK(st == SC_OK, "analyze: %s", err.message);
    return st == SC_OK;
}

static int has_note(const sc_flicker_report *r, const char *text)
{
    for (size_t i = 0; i < r->notes.count; i++)
        if (strstr(r->notes.items[i], text))
            return 1;
    return 0;
}

static void test_sine(void)
{
    /* 100 Hz 22 % sine, 5 periods at 20 kS/s: Mod% = 100 d, FI = d / pi. */
    double d = 0.22, p[3] = {d, 100, 0.3};
    sc_signal s;
    synth_make(&s, 1000, 20000, wave_sine, p, 0, NULL);
    sc_flicker_report r;
    if (analyze(&s, &r)) {
        CHECK(r.flicker_detected, "sine not detected");
        CHECK_NEAR(r.fundamental.frequency_hz, 100, 1e-6, "sine fundamental");
        CHECK_NEAR(r.percent_flicker.value, 100 * d, 0.05, "sine percent flicker");
        CHECK_NEAR(r.flicker_index.value, d / M_PI, 0.001, "sine flicker index");
        CHECK(r.whole_periods == 5, "whole periods %zu", r.whole_periods);
        CHECK(!r.duty_cycle.available, "duty cycle given for a sine");
        CHECK_CONTAINS(r.duty_cycle.reason, "not square-like");
        CHECK(r.ieee1789.verdict == SC_IEEE1789_HIGH_RISK, "22 %% at 100 Hz: %s",
              sc_ieee1789_name(r.ieee1789.verdict));
        CHECK_NEAR(r.ieee1789.margin_percent, 8.0 - 22.0, 0.05, "IEEE 1789 margin");
        CHECK_NEAR(r.mean, 1.0, 1e-3, "mean");
        CHECK_NEAR(r.max, 1.22, 1e-3, "max");
        CHECK_NEAR(r.min, 0.78, 1e-3, "min");
        CHECK(!r.pstlm.available, "PstLM given");
        CHECK_CONTAINS(r.pstlm.reason, "needs a record of >= 20 s");
        CHECK_NEAR(r.resolvable_hz, 10000, 1e-6, "resolvable limit without blur or noise: fs/2");
        CHECK(!r.aliasing_warning, "aliasing warning on a 100 Hz sine");
    }
    sc_flicker_report_free(&r);
    synth_free(&s);
}

static void test_square_and_pwm(void)
{
    /* 0/1 square of duty D: Mod% = 100, FI = 1 - D, duty D. */
    const double duties[] = {0.1, 0.3, 0.5, 0.8};
    for (size_t i = 0; i < 4; i++) {
        double D = duties[i], p[5] = {D, 100.3, 0.05, 0.0, 1.0};
        sc_signal s;
        synth_make_avg(&s, 2000, 40000, wave_pulse, p, 0, NULL);
        sc_flicker_report r;
        if (analyze(&s, &r)) {
            /* 0.02 Hz = 0.1 % of a 20 Hz bin (point-sampled edges, quantised to the
             * 25 us grid, would jitter the period by ~0.1 Hz). */
            CHECK_NEAR(r.fundamental.frequency_hz, 100.3, 0.02, "square fundamental");
            CHECK_NEAR(r.percent_flicker.value, 100, 0.01, "square percent flicker");
            CHECK_NEAR(r.flicker_index.value, 1 - D, 0.01, "square flicker index");
            CHECK(r.duty_cycle.available, "duty n/a: %s", r.duty_cycle.reason);
            CHECK_NEAR(r.duty_cycle.value, D, 0.01, "square duty");
        }
        sc_flicker_report_free(&r);
        synth_free(&s);
    }
    /* PWM on DC: 1 + 0.5 pulse. Lmax 1.5, Lmin 1: Mod% = 20;
     * FI = 0.5 D (1 - D) / (1 + 0.5 D). */
    for (size_t i = 0; i < 4; i++) {
        double D = duties[i], p[5] = {D, 250, 0.2, 1.0, 0.5};
        sc_signal s;
        synth_make_avg(&s, 2000, 50000, wave_pulse, p, 0, NULL);
        sc_flicker_report r;
        if (analyze(&s, &r)) {
            CHECK_NEAR(r.fundamental.frequency_hz, 250, 0.02, "PWM fundamental");
            CHECK_NEAR(r.percent_flicker.value, 20, 0.01, "PWM percent flicker");
            CHECK_NEAR(r.flicker_index.value, 0.5 * D * (1 - D) / (1 + 0.5 * D), 0.005, "PWM FI");
            CHECK_NEAR(r.duty_cycle.value, D, 0.01, "PWM duty");
        }
        sc_flicker_report_free(&r);
        synth_free(&s);
    }
}

static void test_ieee1789(void)
{
    sc_ieee1789 v;
    sc_ieee1789_assess(100, 3.0, &v);
    CHECK_NEAR(v.no_effect_limit_percent, 3.33, 1e-9, "NOE limit at 100 Hz");
    CHECK_NEAR(v.low_risk_limit_percent, 8.0, 1e-9, "low-risk limit at 100 Hz");
    CHECK(v.verdict == SC_IEEE1789_NO_EFFECT, "3 %% at 100 Hz");
    CHECK_NEAR(v.margin_percent, 0.33, 1e-9, "margin");
    sc_ieee1789_assess(100, 5.0, &v);
    CHECK(v.verdict == SC_IEEE1789_LOW_RISK, "5 %% at 100 Hz");
    CHECK_NEAR(v.margin_percent, 3.0, 1e-9, "margin");
    sc_ieee1789_assess(100, 8.5, &v);
    CHECK(v.verdict == SC_IEEE1789_HIGH_RISK, "8.5 %% at 100 Hz");
    CHECK_NEAR(v.margin_percent, -0.5, 1e-9, "margin");
    sc_ieee1789_assess(120, 9.0, &v);
    CHECK_NEAR(v.low_risk_limit_percent, 9.6, 1e-9, "low-risk limit at 120 Hz");
    CHECK_NEAR(v.no_effect_limit_percent, 4.0, 0.005, "NOE limit at 120 Hz");
    CHECK(v.verdict == SC_IEEE1789_LOW_RISK, "9 %% at 120 Hz");
    /* 60 Hz uses the f < 90 Hz rows: 0.6 % and 1.5 %. 1 % is low risk, not "no effect"
     * (0.0333 f = 2 % would wrongly say so). */
    sc_ieee1789_assess(60, 1.0, &v);
    CHECK_NEAR(v.no_effect_limit_percent, 0.6, 1e-9, "NOE limit at 60 Hz");
    CHECK_NEAR(v.low_risk_limit_percent, 1.5, 1e-9, "low-risk limit at 60 Hz");
    CHECK(v.verdict == SC_IEEE1789_LOW_RISK, "1 %% at 60 Hz: %s", sc_ieee1789_name(v.verdict));
    sc_ieee1789_assess(60, 2.0, &v);
    CHECK(v.verdict == SC_IEEE1789_HIGH_RISK, "2 %% at 60 Hz");
    /* 2 kHz: no low-risk limit above 1250 Hz, NOE 66.6 %. */
    sc_ieee1789_assess(2000, 50, &v);
    CHECK(v.verdict == SC_IEEE1789_NO_EFFECT, "50 %% at 2 kHz");
    CHECK(isnan(v.low_risk_limit_percent), "low-risk limit at 2 kHz");
    sc_ieee1789_assess(2000, 80, &v);
    CHECK(v.verdict == SC_IEEE1789_LOW_RISK, "80 %% at 2 kHz: %s", sc_ieee1789_name(v.verdict));
    CHECK_CONTAINS(v.reason, "1250 Hz");
    /* 5 kHz: no limit at all. */
    sc_ieee1789_assess(5000, 100, &v);
    CHECK(v.verdict == SC_IEEE1789_NO_EFFECT, "100 %% at 5 kHz");
    CHECK(isnan(v.margin_percent), "margin at 5 kHz");
    CHECK_CONTAINS(v.reason, "3000 Hz");
    sc_ieee1789_assess(NAN, 10, &v);
    CHECK(v.verdict == SC_IEEE1789_NA, "no frequency");
    CHECK(strcmp(sc_ieee1789_name(SC_IEEE1789_NO_EFFECT), "no observable effect") == 0, "name");
}

static void test_svm(void)
{
    /* T(f) of FLICKER.md (CIE TN 006), evaluated outside the library (python3, double):
     * the logistic's slope matters away from 306.6 Hz, the 20 exp(-f/10) term below 50 Hz. */
    static const struct {
        double f, t;
    } table[] = {{10, 7.534649790335628}, {50, 0.3440526512357279}, {100, 0.2562753320102814},
                 {306.6, 0.5000000000009673}, {1000, 0.9731901987301738}, {1900, 0.9997398031845127}};
    for (size_t i = 0; i < sizeof table / sizeof table[0]; i++)
        CHECK_NEAR(sc_svm_threshold(table[i].f), table[i].t, 1e-12 * table[i].t, "T(f)");
    /* Pure sine of depth d: one component C = d, SVM = d / T(f), T from the table. */
    for (size_t i = 1; i < sizeof table / sizeof table[0]; i++) {
        double f = table[i].f, d = 0.1, p[3] = {d, f, 0.7};
        sc_signal s;
        synth_make(&s, 2000, 40000, wave_sine, p, 0, NULL);
        sc_flicker_report r;
        if (analyze(&s, &r)) {
            CHECK(r.svm.available, "SVM n/a at %g Hz: %s", f, r.svm.reason);
            CHECK_NEAR(r.svm.value, d / table[i].t, 0.005 * d / table[i].t, "SVM");
        }
        sc_flicker_report_free(&r);
        synth_free(&s);
    }
    /* Two components, 0.1 at 100 Hz and 0.2 at 300 Hz: the Minkowski sum of order 3.7,
     * 0.4809879380183941 (python3, as above). */
    double fc[2] = {100, 300}, c[2] = {0.1, 0.2};
    CHECK_NEAR(sc_svm(fc, c, 2), 0.4809879380183941, 1e-12, "SVM of two components");
}

/* Mod% of 1 + a sin(2 pi 50 t) + b sin(2 pi 500 t) from a dense evaluation of the
 * closed form over one 20 ms period. */
static double two_tone_mod(double a, double b)
{
    double lo = HUGE_VAL, hi = -HUGE_VAL;
    for (int i = 0; i < 2000000; i++) {
        double t = 0.02 * i / 2000000.0;
        double v = 1 + a * sin(2 * M_PI * 50 * t) + b * sin(2 * M_PI * 500 * t);
        lo = fmin(lo, v);
        hi = fmax(hi, v);
    }
    return 100 * (hi - lo) / (hi + lo);
}

static void test_ja10(void)
{
    double p[4] = {0.3, 50, 0.2, 500};
    sc_signal s;
    synth_make(&s, 1000, 10000, wave_two_tones, p, 0, NULL);
    sc_metric m[SC_JA10_BANDS];
    sc_error err;
    CHECK(sc_flicker_ja10(ctx, s.value, s.n, s.sample_rate_hz, m, &err) == SC_OK, "%s", err.message);
    CHECK_NEAR(m[0].value, 0, 1e-6, "JA10 40 Hz (nothing below)");
    CHECK_NEAR(m[1].value, 30, 0.05, "JA10 90 Hz");
    CHECK_NEAR(m[2].value, 30, 0.05, "JA10 200 Hz");
    CHECK_NEAR(m[3].value, 30, 0.05, "JA10 400 Hz");
    /* The top/bottom 1 % (10 samples over 5 sharp crests) sit inside the true extremes:
     * each crest of the 500 Hz term loses 1 - cos(2 pi 500 / 10 kHz) = 5 % of 0.2. */
    CHECK_NEAR(m[4].value, two_tone_mod(0.3, 0.2), 1.0, "JA10 1000 Hz");
    synth_free(&s);
    synth_make(&s, 300, 10000, wave_two_tones, p, 0, NULL); /* 30 ms */
    CHECK(sc_flicker_ja10(ctx, s.value, s.n, s.sample_rate_hz, m, &err) == SC_OK, "%s", err.message);
    CHECK(!m[0].available, "JA10 40 Hz on 30 ms");
    CHECK_CONTAINS(m[0].reason, "needs 2");
    CHECK(m[1].available, "JA10 90 Hz on 30 ms: %s", m[1].reason);
    synth_free(&s);
}

static void test_dc(gsl_rng *rng)
{
    double p[3] = {0, 100, 0};
    sc_signal s;
    synth_make(&s, 2000, 20000, wave_sine, p, 0.002, rng);
    sc_flicker_report r;
    if (analyze(&s, &r)) {
        CHECK(!r.flicker_detected, "DC lamp detected at %g Hz", r.fundamental.frequency_hz);
        /* doc/metrics.md: every metric of a steady source says "no flicker" (the samples'
         * spread, the noise's, is named in the reason, not reported as a modulation). */
        CHECK(!r.percent_flicker.available, "DC percent flicker %g", r.percent_flicker.value);
        CHECK_CONTAINS(r.percent_flicker.reason, "no flicker");
        CHECK_CONTAINS(r.percent_flicker.reason, "spread");
        CHECK_CONTAINS(r.flicker_index.reason, "no flicker");
        CHECK_CONTAINS(r.svm.reason, "no flicker");
        CHECK_CONTAINS(r.duty_cycle.reason, "no flicker");
        CHECK(r.ieee1789.verdict == SC_IEEE1789_NA, "DC IEEE 1789 verdict");
        CHECK_CONTAINS(r.ieee1789.reason, "no flicker");
    }
    sc_flicker_report_free(&r);
    synth_free(&s);
}

static void test_rectified_mains(void)
{
    /* 60 Hz line, full-wave rectified, 95 ms: flicker at 120 Hz, Mod% 100 -> high risk.
     * FI of |sin| over whole periods: mean 2/pi; closed form by dense integration. */
    double p[1] = {60};
    sc_signal s;
    synth_make(&s, 1900, 20000, wave_rectified, p, 0, NULL);
    sc_flicker_report r;
    double above = 0, total = 0, mean = 2 / M_PI;
    for (int i = 0; i < 1000000; i++) {
        double v = fabs(sin(M_PI * (i + 0.5) / 1000000.0));
        above += v > mean ? v - mean : 0;
        total += v;
    }
    if (analyze(&s, &r)) {
        CHECK_NEAR(r.fundamental.frequency_hz, 120, 0.01, "rectified mains fundamental");
        /* The cusps at zero are sampled 50 us apart (slope 377/s): the bottom 1 % reads
         * ~0.012, a few points under 100. */
        CHECK_NEAR(r.percent_flicker.value, 100, 3.0, "rectified mains percent flicker");
        CHECK_NEAR(r.flicker_index.value, above / total, 0.003, "rectified mains FI");
        CHECK(r.ieee1789.verdict == SC_IEEE1789_HIGH_RISK, "rectified mains verdict %s",
              sc_ieee1789_name(r.ieee1789.verdict));
        CHECK_NEAR(r.ieee1789.low_risk_limit_percent, 9.6, 1e-3, "limit at 120 Hz");
        CHECK(r.whole_periods == 11, "whole periods %zu", r.whole_periods);
        CHECK(r.fundamental.harmonic_count >= 2, "rectified mains harmonics %zu",
              r.fundamental.harmonic_count);
        /* |sin| harmonics at 2k f_line: relative amplitude 2 / (4 k^2 - 1). */
        CHECK_NEAR(r.fundamental.harmonics[0].relative_amplitude, 2.0 / 3.0, 0.005, "H1");
        CHECK_NEAR(r.fundamental.harmonics[1].relative_amplitude, 2.0 / 15.0, 0.005, "H2");
    }
    sc_flicker_report_free(&r);
    synth_free(&s);
}

static void test_short_capture(void)
{
    /* 15 Hz sine over 50 ms: 0.75 periods -> FI and SVM n/a, percent flicker still given. */
    double p[3] = {0.5, 15, 0};
    sc_signal s;
    synth_make(&s, 1000, 20000, wave_sine, p, 0, NULL);
    sc_flicker_report r;
    if (analyze(&s, &r)) {
        CHECK(r.percent_flicker.available, "percent flicker n/a on a short capture");
        CHECK(!r.flicker_index.available, "FI given for 0.75 periods");
        CHECK_CONTAINS(r.flicker_index.reason, "whole period");
        CHECK(!r.svm.available, "SVM given for 0.75 periods");
    }
    sc_flicker_report_free(&r);
    synth_free(&s);
}

static void test_blur_and_aliasing(gsl_rng *rng)
{
    /* Blur of std 4 samples and noise 0.5 at fs 10 kHz: the limit sits where a
     * full-depth line keeps factor * noise amplitude (here above the 5 % transfer floor);
     * a 500 Hz tone is fine, a tone near the limit warns, and a tone above it says the
     * flicker may be faster than resolved. */
    double fs = 10000, p[3] = {0.5, 500, 0}, sigma = 0.5;
    sc_signal s;
    synth_make(&s, 2000, fs, wave_sine, p, 0, NULL);
    synth_gaussian_impulse(&s, 4.0);
    synth_blur(&s);
    for (size_t i = 0; i < s.n; i++)
        s.value[i] += gsl_ran_gaussian(rng, sigma);
    s.noise_sigma = sigma;
    sc_flicker_report r;
    double lim = 0;
    if (analyze(&s, &r)) {
        lim = r.resolvable_hz;
        /* Hann bin noise amplitude 2 sigma sqrt(sum w^2) / sum w = 2 sigma sqrt(1.5 / N). */
        double need = fmax(r.resolvable_factor * 2 * sigma * sqrt(1.5 / 2000.0) / r.mean,
                           SC_SPECTRUM_MIN_TRANSFER);
        double want = fs * sqrt(log(1 / need) / (2 * M_PI * M_PI * 16));
        CHECK_NEAR(lim, want, 0.03 * want, "resolvable limit with blur and noise");
        CHECK(lim < 0.5 * fs, "limit not below fs/2");
        CHECK(need > SC_SPECTRUM_MIN_TRANSFER, "test meant to be noise-limited");
        CHECK_NEAR(r.fundamental.frequency_hz, 500, 3 * r.fundamental.sigma_hz, "blurred 500 Hz");
        CHECK(!r.aliasing_warning, "warning on a tone far below the limit (%g Hz)", lim);
    }
    sc_flicker_report_free(&r);
    synth_free(&s);
    const double near_f[2] = {0.95, 1.3};
    for (int j = 0; j < 2 && lim > 0; j++) {
        double q[3] = {0.9, near_f[j] * lim, 0};
        synth_make(&s, 2000, fs, wave_sine, q, 0, NULL);
        synth_gaussian_impulse(&s, 4.0);
        synth_blur(&s);
        for (size_t i = 0; i < s.n; i++)
            s.value[i] += gsl_ran_gaussian(rng, 0.001);
        s.noise_sigma = 0.01;
        if (analyze(&s, &r)) {
            CHECK(r.aliasing_warning, "no aliasing warning at %.2f x the limit", near_f[j]);
            CHECK(has_note(&r, "aliasing") || has_note(&r, "exceeds the resolvable limit"),
                  "no aliasing note");
            if (j == 1)
                CHECK(has_note(&r, "exceeds the resolvable limit"), "no 'exceeds' note above the limit");
        }
        sc_flicker_report_free(&r);
        synth_free(&s);
    }
}

static void test_bad_signal(void)
{
    double p[3] = {0, 100, 0};
    sc_signal s;
    sc_flicker_report r;
    sc_error err;
    synth_make(&s, 100, 1000, wave_sine, p, 0, NULL);
    s.value[10] = NAN;
    CHECK(sc_flicker_analyze(ctx, &s, NULL, NULL, &r, &err) == SC_ERR_NUMERIC, "NaN sample accepted");
    s.value[10] = 1;
    for (size_t i = 0; i < s.n; i++)
        s.value[i] = 0;
    CHECK(sc_flicker_analyze(ctx, &s, NULL, NULL, &r, &err) == SC_ERR_NODATA, "dark signal accepted");
    CHECK_CONTAINS(err.message, "not positive");
    s.n = 3;
    CHECK(sc_flicker_analyze(ctx, &s, NULL, NULL, &r, &err) == SC_ERR_NODATA, "3 samples accepted");
    s.n = 100;
    synth_free(&s);
}

int main(void)
{
    sc_error err;
    CHECK(sc_spectrum_context_new(&ctx, &err) == SC_OK, "%s", err.message);
    gsl_rng *rng = gsl_rng_alloc(gsl_rng_mt19937);
    gsl_rng_set(rng, 5);
    test_sine();
    test_square_and_pwm();
    test_ieee1789();
    test_svm();
    test_ja10();
    test_dc(rng);
    test_rectified_mains();
    test_short_capture();
    test_blur_and_aliasing(rng);
    test_bad_signal();
    gsl_rng_free(rng);
    sc_spectrum_context_free(ctx);
    return test_report("test_flicker_metrics");
}
