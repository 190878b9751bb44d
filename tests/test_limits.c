/* Honest limits (issue 12) on frames of an independent star-PSF model (analytic lobes,
 * finer time steps than the recovery's samples): the stated resolvable limit of each
 * method separates frequencies whose amplitude comes back within 10 % from those whose
 * amplitude does not; flicker above the limit is never reported as a wrong fundamental;
 * the time base's error budget and its calibration on a reference source. */
#include <spincam/flicker.h>
#include <spincam/solve1d.h>

#include <gsl/gsl_multifit.h>

#include "synth_star.h"
#include "testutil.h"

typedef struct sine_arg {
    double f, depth, phase;
} sine_arg;

static double sine_wave(double t, const void *a)
{
    const sine_arg *s = a;
    return 1.0 + s->depth * sin(2 * M_PI * s->f * t + s->phase);
}

static double steady_wave(double t, const void *a)
{
    (void)t;
    (void)a;
    return 1.0;
}

static const synth_star STAR = {401, 401, 200.3, 199.6, 150, 2.5, 1.2, 40, 1.0, 4};
static const double W = 85000.0, E = 1e-3; /* 85 deg over 1 ms */

static sc_calibration make_calibration(void)
{
    sc_image img;
    sc_image_alloc(&img, STAR.w, STAR.h, NULL);
    synth_expose(&img, &STAR, 0.0, 0.0, 1, 1.0, 1, steady_wave, NULL);
    sc_calibration cal;
    sc_error err;
    CHECK(sc_calibrate(&img, NULL, "synthetic", NULL, &cal, &err) == SC_OK, "calibration: %s", err.message);
    sc_image_free(&img);
    return cal;
}

static sc_image make_frame(const sine_arg *sine)
{
    sc_image img;
    sc_image_alloc(&img, STAR.w, STAR.h, NULL);
    size_t nsub = (size_t)(16.0 * W * E / (180.0 / M_PI / STAR.radius)) + 16;
    synth_expose(&img, &STAR, -40.0, W, 1, E, nsub, sine_wave, sine);
    return img;
}

/* Depth of the recovered samples at frequency f: least squares a + b sin + c cos. */
static double fitted_depth(const sc_signal *s, double f)
{
    gsl_matrix *X = gsl_matrix_alloc(s->n, 3), *cov = gsl_matrix_alloc(3, 3);
    gsl_vector *y = gsl_vector_alloc(s->n), *c = gsl_vector_alloc(3);
    for (size_t i = 0; i < s->n; i++) {
        gsl_matrix_set(X, i, 0, 1);
        gsl_matrix_set(X, i, 1, sin(2 * M_PI * f * s->t_s[i]));
        gsl_matrix_set(X, i, 2, cos(2 * M_PI * f * s->t_s[i]));
        gsl_vector_set(y, i, s->value[i]);
    }
    double chi2;
    gsl_multifit_linear_workspace *ws = gsl_multifit_linear_alloc(s->n, 3);
    gsl_multifit_linear(X, y, c, cov, &chi2, ws);
    double d = hypot(gsl_vector_get(c, 1), gsl_vector_get(c, 2)) / gsl_vector_get(c, 0);
    gsl_multifit_linear_free(ws);
    gsl_matrix_free(X);
    gsl_matrix_free(cov);
    gsl_vector_free(y);
    gsl_vector_free(c);
    return d;
}

static int recover(const sc_image *frame, const sc_calibration *cal, sc_method m, sc_signal *s)
{
    sc_rotation rot = {W / 6.0, E, SC_CCW, -40.0, 0};
    sc_recover_options o;
    sc_recover_options_init(&o);
    o.method = m;
    o.start_angle_given = 1;
    sc_error err;
    sc_status st = sc_recover_signal(frame, cal, STAR.cx, STAR.cy, &rot, &o, s, &err);
    CHECK(st == SC_OK, "recover: %s", err.message);
    return st == SC_OK;
}

/* A full-depth sine at 0.7 x the stated limit comes back within 10 % (what the limit
 * promises); at 1.4 x (below fs/2) the amplitude is off by more than that, or the limit
 * was not the highest such frequency. The limit itself must be a real cut: above 5 % and
 * below fs/2 of this rig, whose lobe blur (1.2 px at 150 px) is several samples wide. */
/* tv's limit as five halvings of [0, fs/2] find it, the last bracket split by linear
 * interpolation of the margin 0.1 - |T - 1| (the stated definition, written out here with
 * the public transfer probe): the library's search must find the same. */
static double halving_limit(const sc_signal *s)
{
    sc_error err;
    double nyq = 0.5 * s->sample_rate_hz, t;
    if (sc_signal_transfer(s, nyq, 1.0, &t, &err) || fabs(t - 1) <= 0.1)
        return nyq;
    double lo = 0, hi = nyq, mlo = 0.1, mhi = 0.1 - fabs(t - 1);
    for (int i = 0; i < 5; i++) {
        double mid = 0.5 * (lo + hi);
        if (sc_signal_transfer(s, mid, 1.0, &t, &err))
            return NAN;
        double mm = 0.1 - fabs(t - 1);
        if (mm >= 0)
            lo = mid, mlo = mm;
        else
            hi = mid, mhi = mm;
    }
    return lo + (hi - lo) * mlo / (mlo - mhi);
}

static void test_limit_separates(const sc_calibration *cal)
{
    const sc_method methods[] = {SC_METHOD_DIRECT, SC_METHOD_WIENER, SC_METHOD_TV};
    for (int mi = 0; mi < 3; mi++) {
        sine_arg probe = {5000, 1.0, 0.4};
        sc_image frame = make_frame(&probe);
        sc_signal s;
        sc_error err;
        if (!recover(&frame, cal, methods[mi], &s)) {
            sc_image_free(&frame);
            continue;
        }
        double lim = 0, fs = s.sample_rate_hz;
        CHECK(sc_signal_resolvable(&s, 0.1, &lim, &err) == SC_OK, "limit: %s", err.message);
        if (methods[mi] == SC_METHOD_TV) {
            double want = halving_limit(&s);
            CHECK(lim == want, "tv: limit %.17g Hz, halving finds %.17g Hz", lim, want);
        }
        sc_signal_free(&s);
        sc_image_free(&frame);
        const char *name = sc_method_name(methods[mi]);
        CHECK(lim > 0.05 * fs && lim < 0.5 * fs, "%s: limit %.4g Hz of fs %.4g Hz is no cut", name, lim, fs);
        fprintf(stderr, "  %s: fs %.5g Hz, limit %.5g Hz\n", name, fs, lim);
        sine_arg in = {0.7 * lim, 1.0, 0.4};
        frame = make_frame(&in);
        if (recover(&frame, cal, methods[mi], &s)) {
            double d = fitted_depth(&s, in.f);
            CHECK(fabs(d - 1) <= 0.1, "%s: depth %.3f at 0.7 x the limit (%.4g Hz), stated within 10 %%",
                  name, d, in.f);
            sc_signal_free(&s);
        }
        sc_image_free(&frame);
        sine_arg out = {fmin(1.4 * lim, 0.45 * fs), 1.0, 0.4};
        if (out.f > 1.15 * lim) {
            frame = make_frame(&out);
            if (recover(&frame, cal, methods[mi], &s)) {
                double d = fitted_depth(&s, out.f);
                CHECK(fabs(d - 1) > 0.1, "%s: depth %.3f at %.4g Hz, above the limit %.4g Hz, is within "
                      "10 %%: the limit is not the highest such frequency", name, d, out.f, lim);
                sc_signal_free(&s);
            }
            sc_image_free(&frame);
        }
    }
}

/* A sine far above the limit (0.9 x fs/2, its amplitude nearly gone): the report either
 * says "flicker above the resolvable limit" or gets the frequency right; never another
 * fundamental as if it were the flicker. */
static void test_above_limit_verdict(const sc_calibration *cal)
{
    const sc_method methods[] = {SC_METHOD_WIENER, SC_METHOD_TV};
    for (int mi = 0; mi < 2; mi++) {
        sc_signal s;
        sine_arg dummy = {1000, 0.0, 0};
        sc_image frame = make_frame(&dummy);
        if (!recover(&frame, cal, methods[mi], &s)) {
            sc_image_free(&frame);
            continue;
        }
        double fs = s.sample_rate_hz;
        sc_signal_free(&s);
        sc_image_free(&frame);
        sine_arg fast = {0.45 * fs, 1.0, 0.2};
        frame = make_frame(&fast);
        if (recover(&frame, cal, methods[mi], &s)) {
            sc_flicker_report r;
            sc_error err;
            if (sc_flicker_analyze(NULL, &s, sc_method_name(methods[mi]), NULL, &r, &err) == SC_OK) {
                int right = r.flicker_detected && fabs(r.fundamental.frequency_hz - fast.f) < 0.01 * fast.f;
                CHECK(r.above_limit || right || !r.flicker_detected,
                      "%s: %.4g Hz flicker reported as %.4g Hz (%s)", sc_method_name(methods[mi]), fast.f,
                      r.fundamental.frequency_hz, r.verdict);
                CHECK(!r.flicker_detected || r.above_limit || r.fundamental.frequency_hz <= r.resolvable_hz * 1.01,
                      "%s: fundamental above the limit without the verdict", sc_method_name(methods[mi]));
                if (r.above_limit)
                    CHECK(!r.percent_flicker.available, "levels above the limit must be n/a");
                sc_flicker_report_free(&r);
            } else {
                CHECK(0, "analyse: %s", err.message);
            }
            sc_signal_free(&s);
        }
        sc_image_free(&frame);
    }
}

/* A sampled sine whose time axis runs fast by `scale` (a wrong rpm). */
static void make_signal(sc_signal *s, double f, double scale)
{
    memset(s, 0, sizeof *s);
    s->n = 2000;
    s->sample_rate_hz = 100000.0 * scale;
    s->sweep_deg = 85;
    s->t_s = malloc(s->n * sizeof *s->t_s);
    s->value = malloc(s->n * sizeof *s->value);
    for (size_t i = 0; i < s->n; i++) {
        s->t_s[i] = (double)i / s->sample_rate_hz;
        s->value[i] = 1.0 + 0.5 * sin(2 * M_PI * f * (double)i / 100000.0 + 0.3) +
                      1e-3 * sin(12.9898 * (double)i); /* a small deterministic "noise" */
    }
    s->noise_sigma = 1e-3 / sqrt(2.0);
    s->stop_reason = "closed form";
}

static void test_timebase(void)
{
    sc_flicker_options fo;
    sc_flicker_options_init(&fo);
    fo.rpm_uncertainty = 0.002;
    sc_flicker_report r[2];
    sc_signal s[2];
    sc_error err;
    /* the time base reads 0.5 % fast: 1000 Hz reads 1005 Hz, 2500 Hz reads 2512.5 Hz */
    make_signal(&s[0], 1000, 1.005);
    make_signal(&s[1], 2500, 1.005);
    for (int i = 0; i < 2; i++) {
        CHECK(sc_flicker_analyze(NULL, &s[i], "direct", &fo, &r[i], &err) == SC_OK, "analyse: %s", err.message);
        free(s[i].t_s);
        free(s[i].value);
    }
    CHECK_NEAR(r[1].fundamental.frequency_hz, 2512.5, 0.05, "uncalibrated time base");
    CHECK_NEAR(r[1].sigma_timebase_hz, 2512.5 * 0.002, 0.01, "time-base term = f x rpm uncertainty");
    CHECK(r[1].sigma_total_hz >= r[1].sigma_timebase_hz && r[1].sigma_total_hz >= r[1].sigma_noise_hz,
          "the total is at least each term");
    CHECK(sc_flicker_reference(r, 2, 0, 1000.0, &err) == SC_OK, "reference: %s", err.message);
    CHECK_NEAR(r[1].fundamental.frequency_hz, 2500.0, 0.05, "calibrated on the 1000 Hz reference");
    CHECK(r[1].sigma_timebase_hz < 0.01 * 2500 * 0.002, "the reference's term replaces the rpm's");
    CHECK(r[1].timebase_reference && fabs(r[1].timebase_scale - 1 / 1.005) < 1e-6, "scale recorded");
    /* a reference 20 % off is refused, naming both frequencies */
    CHECK(sc_flicker_reference(r, 2, 0, 1200.0, &err) != SC_OK && strstr(err.message, "1200"),
          "a reference 20 %% off must be refused");
    for (int i = 0; i < 2; i++)
        sc_flicker_report_free(&r[i]);
}

static int has_note(const sc_flicker_report *r, const char *text)
{
    for (size_t i = 0; i < r->notes.count; i++)
        if (strstr(r->notes.items[i], text))
            return 1;
    return 0;
}

/* A square wave at f on a pedestal (levels 0.5 and 1.5), 40 ms at 100 kS/s. */
static void test_svm_cut_at(double f, int want_note)
{
    sc_signal s;
    memset(&s, 0, sizeof s);
    s.n = 4000;
    s.sample_rate_hz = 100000.0;
    s.sweep_deg = 85;
    s.t_s = malloc(s.n * sizeof *s.t_s);
    s.value = malloc(s.n * sizeof *s.value);
    for (size_t i = 0; i < s.n; i++) {
        s.t_s[i] = (double)i / s.sample_rate_hz;
        double ph = f * s.t_s[i] + 0.13;
        s.value[i] = ph - floor(ph) < 0.5 ? 1.5 : 0.5;
        s.value[i] += 1e-3 * sin(12.9898 * (double)i);
    }
    s.noise_sigma = 1e-3 / sqrt(2.0);
    s.stop_reason = "closed form";
    sc_flicker_options fo;
    sc_flicker_options_init(&fo);
    sc_flicker_report r;
    sc_error err;
    CHECK(sc_flicker_analyze(NULL, &s, "direct", &fo, &r, &err) == SC_OK, "analyse: %s", err.message);
    CHECK(r.flicker_detected && fabs(r.fundamental.frequency_hz - f) < 1, "square at %g Hz found", f);
    CHECK(has_note(&r, "of the 2 kHz cut") == want_note, "%g Hz square: SVM cut note %s", f,
          want_note ? "missing" : "where no component is near 2 kHz");
    if (want_note)
        CHECK(has_note(&r, "with those components"), "both SVM values stated");
    sc_flicker_report_free(&r);
    free(s.t_s);
    free(s.value);
}

int main(void)
{
    sc_calibration cal = make_calibration();
    if (cal.count == 1) {
        test_limit_separates(&cal);
        test_above_limit_verdict(&cal);
    }
    test_timebase();
    /* 2 kHz +- 2 Hz (0.1 % time base): the fundamental may lie on either side of SVM's
     * cut; 1.9 kHz is 100 Hz (17 sigma) inside it */
    test_svm_cut_at(2000.0, 1);
    test_svm_cut_at(1900.0, 0);
    sc_calibration_free(&cal);
    return test_report("test_limits");
}
