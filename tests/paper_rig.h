/* The paper rig's simulated white-LED frames (tests/scenes or fixtures loaded by the test
 * into `scene`, calibrated into `cal`, source at src_x, src_y), shared by test_limits_sim and
 * test_levels_sim: one frame per waveform, the recovered samples' depth by least squares, and
 * one recovery + analysis. Include once per test program, after testutil.h. */
#ifndef SPINCAM_TESTS_PAPER_RIG_H
#define SPINCAM_TESTS_PAPER_RIG_H

#include <spincam/flicker.h>
#include <spincam/simulate.h>
#include <spincam/solve1d.h>

#include <gsl/gsl_multifit.h>
#include <math.h>

static sc_scene scene;
static sc_calibration cal;
static double src_x, src_y;

/* A frame of the scene's source 0 flickering as `kind` at f_hz with the given depth (the
 * rest of the waveform as the caller or the scene left it). */
static inline int paper_frame(sc_wave_kind kind, double f_hz, double depth, unsigned long seed, sc_image *frame)
{
    sc_waveform *wf = &scene.sources[0].waveform;
    wf->kind = kind;
    wf->mean = 1.0;
    wf->depth = depth;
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
static inline double fitted_depth(const sc_signal *s, double f)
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
static inline int analyse(const sc_image *frame, sc_method m, sc_signal *sig, sc_flicker_report *rep)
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

#endif
