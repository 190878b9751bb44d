/* Issue 12 point 1 on spincam's own simulator: the paper rig (fixtures/scenes/
 * paper-white-sine.json: 16 mm lens, 531 lines/mm, 15000 rpm, 0.95 ms, a white LED, shot
 * and read noise, a calibration averaged over 16 exposures). The stated resolvable limit of
 * tv (the default) and wiener is read off a frame flickering well inside it; a full-depth
 * sine at 0.9 x that limit must then come back at its frequency with its amplitude within
 * 10 % (what the limit promises) and its percent flicker within 5 points (point 2), and one
 * at 1.2 x the limit must be flagged: the verdict "flicker above the resolvable limit". The
 * truth is the scene's waveform; the amplitude is fitted to the recovered samples here. */
#include <spincam/flicker.h>
#include <spincam/simulate.h>
#include <spincam/solve1d.h>

#include <gsl/gsl_multifit.h>
#include <stdlib.h>

#include "testutil.h"
#include "sim_scene_setup.h"

/* test_limits_faintcal.c runs the same checks on another scene */
#ifndef LIMITS_SCENE
#define LIMITS_SCENE "fixtures/scenes/paper-white-sine.json"
#define LIMITS_READ_HZ 60e3 /* the frame the limit is read off */
#define LIMITS_TEST "test_limits_sim"
#endif

static sc_scene scene;
static sc_calibration cal;
static double src_x, src_y;

static int frame_at(double f_hz, unsigned long seed, sc_image *frame)
{
    sc_waveform *wf = &scene.sources[0].waveform;
    wf->kind = SC_WAVE_SINE;
    wf->mean = 1.0;
    wf->depth = 1.0;
    wf->freq_hz = f_hz;
    wf->phase_cycles = 0.1;
    sc_simulate_options so;
    sc_simulate_options_init(&so);
    so.seed = seed;
    sc_error err;
    sc_status st = sc_simulate_frame(&scene, &so, frame, NULL, NULL, &err);
    CHECK(st == SC_OK, "simulate %.0f Hz: %s", f_hz, err.message);
    return st == SC_OK;
}

/* Depth (amplitude over mean) of the recovered samples at f: least squares a + b cos + c sin. */
static double fitted_depth(const sc_signal *s, double f)
{
    gsl_matrix *X = gsl_matrix_alloc(s->n, 3), *cov = gsl_matrix_alloc(3, 3);
    gsl_vector *y = gsl_vector_alloc(s->n), *c = gsl_vector_alloc(3);
    gsl_multifit_linear_workspace *w = gsl_multifit_linear_alloc(s->n, 3);
    for (size_t i = 0; i < s->n; i++) {
        gsl_matrix_set(X, i, 0, 1.0);
        gsl_matrix_set(X, i, 1, cos(2 * M_PI * f * s->t_s[i]));
        gsl_matrix_set(X, i, 2, sin(2 * M_PI * f * s->t_s[i]));
        gsl_vector_set(y, i, s->value[i]);
    }
    double chi2;
    gsl_multifit_linear(X, y, c, cov, &chi2, w);
    double d = hypot(gsl_vector_get(c, 1), gsl_vector_get(c, 2)) / gsl_vector_get(c, 0);
    gsl_multifit_linear_free(w);
    gsl_matrix_free(X);
    gsl_matrix_free(cov);
    gsl_vector_free(y);
    gsl_vector_free(c);
    return d;
}

/* Recover and analyse one frame; 1 when both worked (then sig and rep are the caller's). */
static int analyse(const sc_image *frame, sc_method m, sc_signal *sig, sc_flicker_report *rep)
{
    sc_recover_options ro;
    sc_recover_options_init(&ro);
    ro.method = m;
    sc_flicker_options fo;
    sc_flicker_options_init(&fo);
    fo.exposure_s = scene.rotation.schedule.exposure_s;
    sc_error err;
    if (sc_recover_signal(frame, &cal, src_x, src_y, &scene.rotation.schedule, &ro, sig, &err)) {
        CHECK(0, "%s: recover: %s", sc_method_name(m), err.message);
        return 0;
    }
    if (sc_flicker_analyze(NULL, sig, sc_method_name(m), &fo, rep, &err)) {
        CHECK(0, "%s: analyse: %s", sc_method_name(m), err.message);
        sc_signal_free(sig);
        return 0;
    }
    return 1;
}

static void check_method(sc_method m)
{
    const char *name = sc_method_name(m);
    sc_image frame;
    sc_signal sig;
    sc_flicker_report rep;
    if (!frame_at(LIMITS_READ_HZ, 11, &frame))
        return;
    int ok = analyse(&frame, m, &sig, &rep);
    sc_image_free(&frame);
    if (!ok)
        return;
    double limit = rep.resolvable_hz, fs = sig.sample_rate_hz;
    sc_flicker_report_free(&rep);
    sc_signal_free(&sig);
    fprintf(stderr, "  %s: stated limit %.0f Hz (fs %.0f Hz)\n", name, limit, fs);
    /* a real cut: above a tenth of fs, and leaving room for 1.2 x below fs/2 */
    CHECK(limit > 0.1 * fs && 1.2 * limit < 0.5 * fs, "%s: limit %.0f Hz of fs %.0f Hz", name, limit, fs);

    double f_in = 0.9 * limit;
    if (frame_at(f_in, 12, &frame) && analyse(&frame, m, &sig, &rep)) {
        double d = fitted_depth(&sig, f_in);
        fprintf(stderr, "  %s: %.0f Hz (0.9 x limit): depth %.3f, reported %.1f Hz, PF %.1f %%, verdict %s\n",
                name, f_in, d, rep.fundamental.frequency_hz,
                rep.percent_flicker.available ? rep.percent_flicker.value : NAN, rep.verdict ? rep.verdict : "-");
        CHECK(fabs(d - 1.0) <= 0.10, "%s: depth %.3f at 0.9 x the limit (%.0f Hz), promised within 10 %%", name,
              d, f_in);
        CHECK(rep.flicker_detected && !rep.above_limit && fabs(rep.fundamental.frequency_hz - f_in) < 0.01 * f_in,
              "%s: %.0f Hz reported as %.0f Hz (%s)", name, f_in, rep.fundamental.frequency_hz,
              rep.verdict ? rep.verdict : "-");
        CHECK(rep.percent_flicker.available && fabs(rep.percent_flicker.value - 100.0) <= 5.0,
              "%s: percent flicker %.1f %% of a full-depth sine at 0.9 x the limit", name,
              rep.percent_flicker.available ? rep.percent_flicker.value : NAN);
        sc_flicker_report_free(&rep);
        sc_signal_free(&sig);
    }
    sc_image_free(&frame);

    double f_out = 1.2 * limit;
    if (frame_at(f_out, 13, &frame) && analyse(&frame, m, &sig, &rep)) {
        fprintf(stderr, "  %s: %.0f Hz (1.2 x limit): verdict %s, reported %.1f Hz\n", name, f_out,
                rep.verdict ? rep.verdict : "-", rep.fundamental.frequency_hz);
        CHECK(rep.above_limit && !rep.percent_flicker.available,
              "%s: %.0f Hz, 1.2 x the limit, not flagged (verdict %s, fundamental %.0f Hz)", name, f_out,
              rep.verdict ? rep.verdict : "-", rep.fundamental.frequency_hz);
        sc_flicker_report_free(&rep);
        sc_signal_free(&sig);
    }
    sc_image_free(&frame);
}

int main(void)
{
    if (!sim_scene_calibrated(LIMITS_SCENE, &scene, &cal, &src_x, &src_y))
        return test_report(LIMITS_TEST);
    check_method(SC_METHOD_TV);
    check_method(SC_METHOD_WIENER);
    sc_calibration_free(&cal);
    sc_scene_free(&scene);
    return test_report(LIMITS_TEST);
}
