/* The 1D solver on frames of an independent star-PSF model (finer time steps, analytic
 * lobes): accuracy of each method, both directions, the start-angle estimate, and the
 * hard cases that must stay finite or fail with a clear message. */
#include <string.h>
#include <spincam/solve1d.h>

#include <gsl/gsl_multifit.h>
#include <gsl/gsl_randist.h>
#include <gsl/gsl_rng.h>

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

static sc_calibration make_calibration(const synth_star *s)
{
    sc_image img;
    sc_image_alloc(&img, s->w, s->h, NULL);
    synth_expose(&img, s, 0.0, 0.0, 1, 1.0, 1, steady_wave, NULL);
    sc_calibration cal;
    sc_error err;
    sc_status st = sc_calibrate(&img, NULL, "synthetic", NULL, &cal, &err);
    CHECK(st == SC_OK, "calibration: %s", err.message);
    sc_image_free(&img);
    return cal;
}

static sc_image make_frame(const synth_star *s, double theta0, int dir, double w, double e, synth_wave wave,
                           const void *arg)
{
    sc_image img;
    sc_image_alloc(&img, s->w, s->h, NULL);
    size_t nsub = (size_t)(16.0 * w * e / (180.0 / M_PI / s->radius)) + 16;
    synth_expose(&img, s, theta0, w, dir, e, nsub, wave, arg);
    return img;
}

/* Least-squares fit v = a + b sin + c cos at frequency f: returns the depth sqrt(b^2+c^2)/a
 * and the normalised RMS misfit of the recovered samples to the true waveform. */
static double sine_depth(const sc_signal *s, double f, double *misfit, const sine_arg *truth)
{
    gsl_matrix *X = gsl_matrix_alloc(s->n, 3);
    gsl_vector *y = gsl_vector_alloc(s->n), *c = gsl_vector_alloc(3);
    gsl_matrix *cov = gsl_matrix_alloc(3, 3);
    for (size_t i = 0; i < s->n; i++) {
        gsl_matrix_set(X, i, 0, 1);
        gsl_matrix_set(X, i, 1, sin(2 * M_PI * f * s->t_s[i]));
        gsl_matrix_set(X, i, 2, cos(2 * M_PI * f * s->t_s[i]));
        gsl_vector_set(y, i, s->value[i]);
    }
    double chi2;
    gsl_multifit_linear_workspace *ws = gsl_multifit_linear_alloc(s->n, 3);
    gsl_multifit_linear(X, y, c, cov, &chi2, ws);
    double a = gsl_vector_get(c, 0), b = gsl_vector_get(c, 1), cc = gsl_vector_get(c, 2);
    if (misfit && truth) {
        /* gain from the mean; compare shapes sample by sample */
        double e2 = 0;
        for (size_t i = 0; i < s->n; i++) {
            double u = a * sine_wave(s->t_s[i], truth);
            e2 += (s->value[i] - u) * (s->value[i] - u);
        }
        *misfit = sqrt(e2 / (double)s->n) / a;

    }
    gsl_multifit_linear_free(ws);
    gsl_matrix_free(X);
    gsl_matrix_free(cov);
    gsl_vector_free(y);
    gsl_vector_free(c);
    return sqrt(b * b + cc * cc) / a;
}

static int all_finite(const sc_signal *s)
{
    for (size_t i = 0; i < s->n; i++)
        if (!isfinite(s->value[i]) || !isfinite(s->t_s[i]))
            return 0;
    for (size_t i = 0; i < s->impulse_n; i++)
        if (!isfinite(s->impulse[i]))
            return 0;
    return isfinite(s->sample_rate_hz) && isfinite(s->noise_sigma) && s->n >= 2;
}

static sc_rotation rotation(double theta0, int dir, double w, double e)
{
    sc_rotation r = {w / 6.0, e, dir > 0 ? SC_CCW : SC_CW, theta0, 0};
    return r;
}

int main(void)
{
    sc_error err;
    sc_calibration cal = make_calibration(&STAR);
    CHECK(cal.count == 1, "one source calibrated, got %zu", cal.count);
    if (cal.count != 1)
        return test_report("test_solve1d");
    CHECK_NEAR(cal.psfs[0].x, STAR.cx, 0.05, "DC centre x");
    CHECK_NEAR(cal.psfs[0].y, STAR.cy, 0.05, "DC centre y");
    CHECK_NEAR(cal.psfs[0].lobe_radius_px[0], STAR.radius, 2.5, "lobe radius");
    CHECK_NEAR(cal.psfs[0].lobe_angle_deg[0], 0.0, 0.05, "lobe 0 angle");

    /* A 5 kHz sine of 30 % depth, both directions, every method. */
    sine_arg sine = {5000, 0.3, 0.7};
    const sc_method methods[] = {SC_METHOD_DIRECT, SC_METHOD_WIENER, SC_METHOD_TV};
    for (int dir = 1; dir >= -1; dir -= 2) {
        double theta0 = dir > 0 ? -40.0 : 40.0;
        sc_image frame = make_frame(&STAR, theta0, dir, W, E, sine_wave, &sine);
        sc_rotation rot = rotation(theta0, dir, W, E);
        for (int mi = 0; mi < 3; mi++) {
            sc_recover_options o;
            sc_recover_options_init(&o);
            o.method = methods[mi];
            sc_signal s;
            sc_status st = sc_recover_signal(&frame, &cal, STAR.cx, STAR.cy, &rot, &o, &s, &err);
            CHECK(st == SC_OK, "recover: %s", err.message);
            if (st)
                continue;
            CHECK(all_finite(&s), "finite output");
            CHECK_NEAR(s.start_angle_deg, theta0, 0.3, "estimated start angle");
            sc_signal_free(&s);
            /* The waveform itself, with the start angle known (the estimate's own error
             * is checked above). */
            o.start_angle_given = 1;
            st = sc_recover_signal(&frame, &cal, STAR.cx, STAR.cy, &rot, &o, &s, &err);
            CHECK(st == SC_OK, "recover: %s", err.message);
            if (st)
                continue;
            double misfit, depth = sine_depth(&s, sine.f, &misfit, &sine);
            /* the direct reading is blurred by the lobe's autocorrelation: looser */
            CHECK_NEAR(depth, 0.3, mi == 0 ? 0.03 : 0.02, sc_method_name(methods[mi]));
            /* TV (the default) must give the waveform within 2 %; Wiener's closed form
             * rings at the window edges (no support constraint): 5 %. */
            if (mi > 0)
                CHECK(misfit <= (methods[mi] == SC_METHOD_TV ? 0.02 : 0.05), "%s dir %d: waveform NRMSE %.4f > 2 %%", sc_method_name(methods[mi]), dir, misfit);
            CHECK_NEAR(s.sample_rate_hz, W / (180.0 / M_PI / STAR.radius), 0.02 * s.sample_rate_hz, "sample rate");
            sc_signal_free(&s);
        }
        sc_image_free(&frame);
    }

    /* The frame's shared start angle (issue 13's note pair): a source whose own lit arc
     * agrees with it gets no note; one given a frame angle 6 deg off its arc is told, and
     * the frame's angle is the one used. */
    {
        sc_image frame = make_frame(&STAR, -40, 1, W, E, sine_wave, &sine);
        sc_rotation rot = rotation(-40, 1, W, E);
        const double given[2] = {-40.0, -34.0};
        for (int k = 0; k < 2; k++) {
            sc_recover_options o;
            sc_recover_options_init(&o);
            o.frame_start_given = 1;
            o.frame_start_deg = given[k];
            sc_signal s;
            sc_status st = sc_recover_signal(&frame, &cal, STAR.cx, STAR.cy, &rot, &o, &s, &err);
            CHECK(st == SC_OK, "recover with a frame start angle: %s", err.message);
            if (st)
                continue;
            int noted = 0;
            for (size_t i = 0; i < s.notes.count; i++)
                noted |= strstr(s.notes.items[i], "this source's own lit arc puts it at") != NULL;
            CHECK(noted == (k == 1), "frame start %.0f deg (own arc -40): start-angle note %s", given[k],
                  noted ? "given" : "missing");
            CHECK_NEAR(s.start_angle_deg, given[k], 0.01, "the frame's start angle is used");
            sc_signal_free(&s);
        }
        sc_image_free(&frame);
    }

    /* Noisy frame: depth within 2 points. */
    {
        gsl_rng *rng = gsl_rng_alloc(gsl_rng_mt19937);
        gsl_rng_set(rng, 7);
        sc_image frame = make_frame(&STAR, -40, 1, W, E, sine_wave, &sine);
        for (size_t i = 0; i < frame.width * frame.height; i++)
            frame.data[i] += (float)(0.002 + gsl_ran_gaussian(rng, 0.002));
        sc_rotation rot = rotation(-40, 1, W, E);
        sc_signal s;
        CHECK(sc_recover_signal(&frame, &cal, STAR.cx, STAR.cy, &rot, NULL, &s, &err) == SC_OK, "%s", err.message);
        CHECK_NEAR(sine_depth(&s, sine.f, NULL, NULL), 0.3, 0.02, "noisy depth");
        CHECK(s.noise_sigma > 0, "noise estimate positive");
        sc_signal_free(&s);
        sc_image_free(&frame);
        gsl_rng_free(rng);
    }

    /* A steady source reads flat; with a saturated DC spot too. */
    {
        sc_image frame = make_frame(&STAR, -40, 1, W, E, steady_wave, NULL);
        sc_rotation rot = rotation(-40, 1, W, E);
        for (int sat = 0; sat < 2; sat++) {
            if (sat) {
                float clip = 2.0f;
                for (size_t i = 0; i < frame.width * frame.height; i++)
                    if (frame.data[i] > clip)
                        frame.data[i] = clip;
            }
            sc_signal s;
            CHECK(sc_recover_signal(&frame, &cal, STAR.cx, STAR.cy, &rot, NULL, &s, &err) == SC_OK, "%s", err.message);
            double lo = INFINITY, hi = -INFINITY;
            for (size_t i = s.n / 20; i < s.n - s.n / 20; i++) {
                lo = fmin(lo, s.value[i]);
                hi = fmax(hi, s.value[i]);
            }
            CHECK(100 * (hi - lo) / (hi + lo) < 1.0, "steady source (saturated DC %d): modulation %.3f %%", sat,
                  100 * (hi - lo) / (hi + lo));
            sc_signal_free(&s);
        }
        sc_image_free(&frame);
    }

    /* Zero frame: no DC spot at the point, so no signal is made up for it (a clear
     * error: consistency_source.c). */
    {
        sc_image zero;
        sc_image_alloc(&zero, STAR.w, STAR.h, NULL);
        sc_rotation rot = rotation(-40, 1, W, E);
        sc_signal s;
        sc_status st = sc_recover_signal(&zero, &cal, STAR.cx, STAR.cy, &rot, NULL, &s, &err);
        CHECK(st == SC_ERR_NODATA && strstr(err.message, "no source at"), "zero frame: %d %s", st, err.message);
        if (!st)
            sc_signal_free(&s);
        sc_image_free(&zero);
    }

    /* lambda 0 and 1e6, a 1-degree sweep, 8 and 65536 samples: finite. */
    {
        sc_image frame = make_frame(&STAR, -40, 1, W, E, sine_wave, &sine);
        sc_rotation rot = rotation(-40, 1, W, E);
        const double lambdas[] = {0.0, 1e6};
        for (int i = 0; i < 2; i++) {
            sc_recover_options o;
            sc_recover_options_init(&o);
            o.lambda_tv = lambdas[i];
            sc_signal s;
            CHECK(sc_recover_signal(&frame, &cal, STAR.cx, STAR.cy, &rot, &o, &s, &err) == SC_OK, "%s", err.message);
            CHECK(all_finite(&s), "lambda %g finite", lambdas[i]);
            if (i == 1) {
                double lo = INFINITY, hi = -INFINITY;
                for (size_t k = 0; k < s.n; k++) {
                    lo = fmin(lo, s.value[k]);
                    hi = fmax(hi, s.value[k]);
                }
                CHECK(hi - lo <= 1e-6 * fabs(hi), "huge TV weight flattens the signal (%g..%g)", lo, hi);
            }
            sc_signal_free(&s);
        }
        const size_t counts[] = {8, 65536};
        for (int i = 0; i < 2; i++) {
            sc_recover_options o;
            sc_recover_options_init(&o);
            o.samples = counts[i];
            sc_signal s;
            CHECK(sc_recover_signal(&frame, &cal, STAR.cx, STAR.cy, &rot, &o, &s, &err) == SC_OK, "%s", err.message);
            CHECK(all_finite(&s), "%zu samples finite", counts[i]);
            /* all asked, less the few at each end within the lobe blur (at most 1/8 each) */
            CHECK(s.n + 2 >= counts[i] * 3 / 4 && s.n <= counts[i] + 2, "asked %zu samples, got %zu", counts[i], s.n);
            sc_signal_free(&s);
        }
        sc_image_free(&frame);
        sc_image tiny = make_frame(&STAR, -40, 1, W, 1.0 / W, sine_wave, &sine);
        sc_rotation r1 = rotation(-40, 1, W, 1.0 / W);
        sc_signal s;
        CHECK(sc_recover_signal(&tiny, &cal, STAR.cx, STAR.cy, &r1, NULL, &s, &err) == SC_OK, "%s", err.message);
        CHECK(all_finite(&s), "1-degree sweep finite");
        CHECK_NEAR(s.sweep_deg, 1.0, 1e-9, "1-degree sweep");
        sc_signal_free(&s);
        sc_image_free(&tiny);
    }

    /* The lit arc is measured on the frame; a wrong --rpm (arc longer than the sweep it
     * implies) is refused, naming both. */
    {
        sc_image frame = make_frame(&STAR, -40, 1, W, E, steady_wave, NULL);
        sc_rotation rot = rotation(-40, 1, W, E);
        sc_signal s;
        CHECK(sc_recover_signal(&frame, &cal, STAR.cx, STAR.cy, &rot, NULL, &s, &err) == SC_OK, "%s", err.message);
        CHECK_NEAR(s.lit_arc_deg, 85.0, 1.5, "lit arc of a steady source");
        sc_signal_free(&s);
        sc_rotation slow = rotation(-40, 1, 0.8 * W, E);
        CHECK(sc_recover_signal(&frame, &cal, STAR.cx, STAR.cy, &slow, NULL, &s, &err) == SC_ERR_INVALID &&
                  strstr(err.message, "sweep 68 deg") && strstr(err.message, "arcs in the frame span"),
              "rpm mismatch refused: %s", err.message);
        sc_image_free(&frame);
    }

    /* A sweep over the period is refused, with the largest exposure that fits. */
    {
        double e = 100.0 / W;
        sc_image frame = make_frame(&STAR, -40, 1, W, e, sine_wave, &sine);
        sc_rotation rot = rotation(-40, 1, W, e);
        sc_signal s;
        CHECK(sc_recover_signal(&frame, &cal, STAR.cx, STAR.cy, &rot, NULL, &s, &err) == SC_ERR_INVALID &&
                  strstr(err.message, "past the PSF's 90 deg period") &&
                  strstr(err.message, "largest exposure that fits is 1.059 ms"),
              "over-period sweep refused: %s", err.message);
        sc_image_free(&frame);
    }

    /* A source near the corner: its arcs leave the sensor part-way; the part on the
     * sensor is recovered and its fraction reported. At the very corner too little is
     * left: either a short recovery flagged the same way or a clear refusal. */
    {
        const double pos[2][2] = {{60.4, 59.8}, {5.2, 4.7}};
        for (int c = 0; c < 2; c++) {
            synth_star corner = STAR;
            corner.cx = pos[c][0];
            corner.cy = pos[c][1];
            sc_image frame = make_frame(&corner, -40, 1, W, E, sine_wave, &sine);
            sc_rotation rot = rotation(-40, 1, W, E);
            sc_recover_options o;
            sc_recover_options_init(&o);
            o.start_angle_given = 1;
            sc_signal s;
            sc_status st = sc_recover_signal(&frame, &cal, corner.cx, corner.cy, &rot, &o, &s, &err);
            if (c == 0) {
                CHECK(st == SC_OK, "partial arc: %s", err.message);
                if (st == SC_OK) {
                    CHECK(all_finite(&s), "partial arc finite");
                    CHECK(s.usable_fraction > 0.5 && s.usable_fraction < 0.95, "usable fraction %g",
                          s.usable_fraction);
                    CHECK(s.notes.count >= 1 && strstr(s.notes.items[s.notes.count - 1], "leave the sensor"),
                          "partial arc note");
                    CHECK_NEAR(sine_depth(&s, sine.f, NULL, NULL), 0.3, 0.03, "partial arc depth");
                }
            } else if (st == SC_OK) {
                CHECK(all_finite(&s) && s.usable_fraction < 0.95, "corner: finite, fraction %g", s.usable_fraction);
            } else {
                CHECK(st == SC_ERR_NODATA, "corner refused with NODATA, got %d", (int)st);
                CHECK_CONTAINS(err.message, "no lobe arc lies wholly on the sensor");
            }
            if (st == SC_OK)
                sc_signal_free(&s);
            sc_image_free(&frame);
        }
    }

    /* Two sources whose arcs cross: the recovery of the first says so. */
    {
        synth_star other = STAR;
        other.cx = STAR.cx + STAR.radius;
        other.cy = STAR.cy;
        sc_image frame = make_frame(&STAR, -40, 1, W, E, sine_wave, &sine);
        synth_expose(&frame, &other, -40, W, 1, E, 64, steady_wave, NULL);
        sc_point pts[2] = {{STAR.cx, STAR.cy}, {other.cx, other.cy}};
        sc_rotation rot = rotation(-40, 1, W, E);
        sc_recover_options o;
        sc_recover_options_init(&o);
        o.others = pts;
        o.n_others = 2;
        sc_signal s;
        CHECK(sc_recover_signal(&frame, &cal, STAR.cx, STAR.cy, &rot, &o, &s, &err) == SC_OK, "%s", err.message);
        int flagged = 0;
        for (size_t i = 0; i < s.notes.count; i++)
            flagged |= strstr(s.notes.items[i], "crossing arcs") != NULL;
        CHECK(flagged, "overlap note");
        sc_signal_free(&s);
        o.n_others = 1; /* only itself: no note */
        CHECK(sc_recover_signal(&frame, &cal, STAR.cx, STAR.cy, &rot, &o, &s, &err) == SC_OK, "%s", err.message);
        for (size_t i = 0; i < s.notes.count; i++)
            CHECK(strstr(s.notes.items[i], "crossing arcs") == NULL, "no overlap note for itself");
        sc_signal_free(&s);
        sc_image_free(&frame);
    }

    /* A point PSF with no lobes cannot be calibrated for time recovery. */
    {
        synth_star point = STAR;
        point.nlobes = 0;
        sc_image img;
        sc_image_alloc(&img, point.w, point.h, NULL);
        synth_expose(&img, &point, 0, 0, 1, 1, 1, steady_wave, NULL);
        sc_calibration pc;
        sc_status st = sc_calibrate(&img, NULL, "point.tif", NULL, &pc, &err);
        CHECK(st == SC_ERR_NODATA, "point PSF refused");
        if (st == SC_ERR_NODATA)
            CHECK_CONTAINS(err.message, "no spot with diffraction lobes");
        else if (st == SC_OK)
            sc_calibration_free(&pc);
        sc_image_free(&img);
    }
    sc_calibration_free(&cal);
    return test_report("test_solve1d");
}
