/* A flicker report never contradicts itself (issue 13, item 5): no "no flicker" beside a
 * percent flicker, no "unresolved" alarm for steady light, and each note of the analysis
 * produced by a case made for it and absent from one that must not give it. Signals are
 * synthetic (flicker_synth.h), so every expected value is a closed form. */
#include <spincam/consistency.h>
#include <spincam/flicker.h>
#include <spincam/report.h>

#include "flicker_synth.h"
#include "testutil.h"

typedef struct rendered {
    sc_flicker_report r;
    char *text;
    int ok;
} rendered;

static void render(sc_signal *s, size_t saturated, rendered *out)
{
    sc_flicker_options o;
    sc_flicker_options_init(&o);
    o.saturated_pixels = saturated;
    sc_error err;
    out->text = NULL;
    out->ok = sc_flicker_analyze(NULL, s, "direct", &o, &out->r, &err) == SC_OK;
    CHECK(out->ok, "analysis: %s", err.message);
    if (!out->ok)
        return;
    size_t len;
    FILE *fp = open_memstream(&out->text, &len);
    sc_report_entry e = {"synthetic", 0, &out->r, NULL, NULL, 0, 0};
    sc_report_text(fp, &e, &err);
    fclose(fp);
}

static void release(rendered *x)
{
    if (x->ok)
        sc_flicker_report_free(&x->r);
    free(x->text);
}

static int has(const rendered *x, const char *t)
{
    return x->text && strstr(x->text, t) != NULL;
}

/* The statements every report must keep apart. */
static void check_consistent(const rendered *x, const char *what)
{
    if (!x->ok)
        return;
    const char *pf = strstr(x->text, "  percent flicker ");
    int pf_number = pf && strncmp(pf + 33, "n/a", 3) != 0;
    CHECK(!(has(x, "no flicker") && pf_number), "%s: 'no flicker' beside a percent flicker", what);
    CHECK(!(has(x, "no flicker") && has(x, "unresolved flicker")), "%s: 'no flicker' and 'unresolved'", what);
    CHECK(!(x->r.flicker_detected && has(x, "no flicker")), "%s: a fundamental and 'no flicker'", what);
    CHECK(!(x->r.unresolved_flicker && sc_report_light_steady(&x->r)), "%s: unresolved alarm on steady light",
          what);
}

int main(void)
{
    gsl_rng *rng = gsl_rng_alloc(gsl_rng_mt19937);
    gsl_rng_set(rng, 1789);
    const size_t n = 2000;
    const double fs = 20000;
    rendered x;
    sc_signal s;

    /* Steady light, noise as stated: every metric says no flicker. */
    double dc[3] = {0, 1000, 0};
    synth_make(&s, n, fs, wave_sine, dc, 0.002, rng);
    synth_gaussian_impulse(&s, 1.0);
    render(&s, 0, &x);
    check_consistent(&x, "steady");
    CHECK(has(&x, "no flicker: nothing rises above the noise"), "steady: no 'no flicker'");
    CHECK(!x.r.percent_flicker.available && strstr(x.r.percent_flicker.reason, "no flicker"),
          "steady: percent flicker given");
    CHECK(!has(&x, "unresolved"), "steady: unresolved alarm");
    CHECK(!has(&x, "SVM is an estimate"), "steady: SVM note without flicker");
    CHECK(!has(&x, "dips below zero"), "steady: below-zero note on a positive signal");
    CHECK(!has(&x, "no temporal impulse response"), "steady: impulse note with an impulse given");
    CHECK(!has(&x, "saturated frame"), "steady: saturation note without saturated pixels");
    CHECK(!has(&x, "aliasing"), "steady: aliasing note");
    release(&x);
    synth_free(&s);

    /* Steady light whose noise estimate is 4x low (a calibration mismatch): the excess
     * spread, 0.39 %, reads as a 0.55 % sine, under the 3 % steady limit: no alarm. */
    synth_make(&s, n, fs, wave_sine, dc, 0.004, rng);
    s.noise_sigma = 0.001;
    synth_gaussian_impulse(&s, 1.0);
    render(&s, 0, &x);
    check_consistent(&x, "steady, noise underestimated");
    CHECK(x.ok && sc_report_light_steady(&x.r), "0.4 %% excess spread not steady");
    CHECK(!has(&x, "unresolved"), "steady light with an underestimated noise: unresolved alarm");
    release(&x);
    synth_free(&s);

    /* 5 % white variation over a stated noise of 0.5 %: light varying faster than any
     * frequency the record resolves. The alarm is raised, and nothing says "no flicker". */
    synth_make(&s, n, fs, wave_sine, dc, 0.05, rng);
    s.noise_sigma = 0.005;
    synth_gaussian_impulse(&s, 1.0);
    render(&s, 0, &x);
    check_consistent(&x, "unresolved");
    CHECK(x.ok && !x.r.flicker_detected && x.r.unresolved_flicker, "5 %% white variation: no unresolved flag");
    CHECK(has(&x, "note: unresolved flicker"), "unresolved: no note");
    CHECK(has(&x, "not resolved: faster than the resolvable limit"), "unresolved: fundamental line");
    CHECK(!has(&x, "no flicker"), "unresolved: 'no flicker' printed");
    CHECK(has(&x, "dips below zero") == (x.r.min < 0), "unresolved: below-zero note and min %g", x.r.min);
    release(&x);
    synth_free(&s);

    /* A 1 kHz sine of 20 % depth: detected, percent flicker 20 (closed form), the SVM
     * note (10 whole periods), no "no flicker", no alarm; no impulse given: its note. */
    double sine[3] = {0.2, 1000, 0.3};
    synth_make(&s, n, fs, wave_sine, sine, 0.001, rng);
    render(&s, 0, &x);
    check_consistent(&x, "sine");
    CHECK(x.ok && x.r.flicker_detected, "sine not detected");
    CHECK(x.ok && x.r.percent_flicker.available && fabs(x.r.percent_flicker.value - 20.0) < 0.5,
          "sine percent flicker %g, want 20 +- 0.5", x.r.percent_flicker.value);
    CHECK(has(&x, "SVM is an estimate"), "sine: no SVM note");
    CHECK(has(&x, "no temporal impulse response given"), "sine without impulse: no note");
    CHECK(!has(&x, "unresolved") && !has(&x, "no flicker"), "sine: contradicting statement");
    CHECK(!has(&x, "aliasing"), "1 kHz at 20 kS/s: aliasing note");
    release(&x);
    synth_free(&s);

    /* Energy near fs/2 (9.2 kHz at 20 kS/s, no blur): the aliasing note. */
    double fast[3] = {0.3, 9200, 0};
    synth_make(&s, n, fs, wave_sine, fast, 0.001, rng);
    render(&s, 0, &x);
    check_consistent(&x, "near fs/2");
    CHECK(has(&x, "note: aliasing"), "9.2 kHz at 20 kS/s: no aliasing note");
    release(&x);
    synth_free(&s);

    /* A 0/1 square with noise dips below zero: its note; saturated pixels: theirs. */
    double sq[5] = {0.5, 1000, 0, 0, 1};
    synth_make_avg(&s, n, fs, wave_pulse, sq, 0.01, rng);
    synth_gaussian_impulse(&s, 1.0);
    render(&s, 7, &x);
    check_consistent(&x, "saturated square");
    CHECK(has(&x, "dips below zero"), "0/1 square with noise: no below-zero note");
    CHECK(has(&x, "saturated frame: 7 pixels"), "saturated pixels: no note");
    CHECK(!x.r.percent_flicker.available && strstr(x.r.percent_flicker.reason, "saturated"),
          "saturated: percent flicker given");
    release(&x);
    synth_free(&s);

    /* Each remaining note of the analysis, produced by a case made for it (closed forms:
     * a Gaussian impulse of std 4 samples at 10 kS/s with stated noise 0.01 puts the
     * resolvable limit near 974 Hz) and absent from the plain 1 kHz sine above (`quiet`,
     * analysed again here), which must give none of them. */
    static const char *const notes[] = {"exceeds the resolvable limit",
                                        "above the resolvable limit is harmonic",
                                        "is stronger than the in-band candidate",
                                        "flicker above the resolvable limit: energy at",
                                        "SVM: the component at",
                                        "with those components and",
                                        "periods of the record"};
    enum { N_NOTES = sizeof notes / sizeof notes[0] };
    rendered quiet;
    synth_make(&s, n, fs, wave_sine, sine, 0.001, rng);
    synth_gaussian_impulse(&s, 1.0);
    render(&s, 0, &quiet);
    for (size_t k = 0; k < N_NOTES; k++)
        CHECK(!has(&quiet, notes[k]), "1 kHz sine at 20 kS/s: note '%s'", notes[k]);
    release(&quiet);
    synth_free(&s);

    /* [0] A 1300 Hz sine blurred by the impulse, above the ~974 Hz limit: its frequency
     * stands, the note says it exceeds the limit; a 600 Hz one under it gets no note. */
    const double fs10 = 10000;
    const double f_exceed[2] = {1300, 600};
    for (int j = 0; j < 2; j++) {
        double q[3] = {0.9, f_exceed[j], 0};
        synth_make(&s, n, fs10, wave_sine, q, 0.001, rng);
        synth_gaussian_impulse(&s, 4.0);
        synth_blur(&s);
        s.noise_sigma = 0.01;
        render(&s, 0, &x);
        check_consistent(&x, "blurred sine");
        CHECK(x.ok && x.r.resolvable_hz > 900 && x.r.resolvable_hz < 1050, "blurred sine: limit %g, want ~974 Hz",
              x.ok ? x.r.resolvable_hz : 0);
        CHECK(has(&x, notes[0]) == (j == 0), "%g Hz blurred, limit ~974 Hz: 'exceeds' note %s", f_exceed[j],
              j == 0 ? "missing" : "given");
        release(&x);
        synth_free(&s);
    }
    /* [1] A 400 Hz 0/1 square, impulse of std 2 (limit ~1950 Hz): its 5th harmonic at
     * 2 kHz lies above the limit and is only noted as a harmonic. */
    double sq400[5] = {0.5, 400, 0, 0, 1};
    synth_make_avg(&s, n, fs10, wave_pulse, sq400, 0.0, NULL);
    synth_gaussian_impulse(&s, 2.0);
    synth_blur(&s);
    for (size_t i = 0; i < s.n; i++)
        s.value[i] += gsl_ran_gaussian(rng, 0.0005);
    s.noise_sigma = 0.002;
    render(&s, 0, &x);
    check_consistent(&x, "blurred square");
    CHECK(has(&x, "the energy at 2000 Hz above the resolvable limit is harmonic 5 of the in-band fundamental (400 Hz)"),
          "400 Hz square: no harmonic note");
    CHECK(x.ok && x.r.flicker_detected && !x.r.above_limit, "400 Hz square: its harmonic raised the above-limit flag");
    release(&x);
    synth_free(&s);
    /* [2], [3] The recovery's linear (unregularised) samples hold a 2.5 kHz line of 0.5
     * above the ~974 Hz limit: with a 0.05 line at 300 Hz in band, the in-band candidate
     * is not the flicker; with a steady in-band signal, the energy itself is noted. */
    for (int j = 0; j < 2; j++) {
        double in_band[3] = {j == 0 ? 0.05 : 0, 300, 0}, tones[4] = {j == 0 ? 0.05 : 0, 300, 0.5, 2500};
        sc_signal lin;
        synth_make(&s, n, fs10, wave_sine, in_band, 0.001, rng);
        synth_make(&lin, n, fs10, wave_two_tones, tones, 0.001, rng);
        s.linear_value = lin.value;
        lin.value = NULL;
        synth_gaussian_impulse(&s, 4.0);
        s.noise_sigma = 0.002;
        render(&s, 0, &x);
        check_consistent(&x, "linear samples above the limit");
        CHECK(has(&x, notes[2]) == (j == 0), "2.5 kHz in the linear samples, %s in band: 'stronger' note %s",
              j == 0 ? "300 Hz" : "nothing", j == 0 ? "missing" : "given");
        CHECK(has(&x, notes[3]) == (j == 1), "2.5 kHz in the linear samples, %s in band: 'energy at' note %s",
              j == 0 ? "300 Hz" : "nothing", j == 1 ? "missing" : "given");
        CHECK(x.ok && !x.r.flicker_detected && x.r.above_limit, "2.5 kHz above the limit: reported as in-band flicker");
        release(&x);
        free(s.linear_value);
        s.linear_value = NULL;
        synth_free(&s);
        synth_free(&lin);
    }
    /* [4], [5] A 2 kHz sine sits on SVM's cut within its frequency's uncertainty. */
    double on_cut[3] = {0.2, 2000, 0.3};
    synth_make(&s, n, fs, wave_sine, on_cut, 0.001, rng);
    synth_gaussian_impulse(&s, 1.0);
    render(&s, 0, &x);
    CHECK(has(&x, notes[4]) && has(&x, notes[5]), "2 kHz sine: no SVM cut notes");
    release(&x);
    synth_free(&s);
    /* [6] 15 Hz over a 0.1 s record: 1.5 periods. */
    double slow[3] = {0.2, 15, 0.3};
    synth_make(&s, n, fs, wave_sine, slow, 0.001, rng);
    synth_gaussian_impulse(&s, 1.0);
    render(&s, 0, &x);
    CHECK(has(&x, "the fundamental (15 Hz) spans 1.50 periods of the record"), "15 Hz in 0.1 s: no periods note");
    release(&x);
    synth_free(&s);

    gsl_rng_free(rng);
    return test_report("test_report_consistency");
}
