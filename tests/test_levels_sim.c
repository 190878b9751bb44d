/* Issue 12 points 1 and 2 on spincam's own simulator, the paper rig (fixtures/scenes/
 * paper-white-sine.json: 16 mm lens, 531 lines/mm, 15000 rpm, 0.95 ms, a white LED, shot
 * and read noise, a calibration averaged over 16 exposures). For direct, wiener and tv the
 * stated limit L is read off a frame flickering well inside it; then, against the scene's
 * waveform (closed forms: a sine's percent flicker is its depth, a 0/1 square of duty D has
 * flicker index 1 - D and duty D):
 *  - a 190 kHz sine of depth 80 % reads 80 +- 5 % (the transfer at the fundamental, which
 *    was the recovery's absolute one while every level is relative to the mean, over-
 *    compensated it to 88 % for wiener and direct);
 *  - a full-depth sine at 0.9 L reads 100 +- 5 %, and the transfer the report states
 *    there is not above the depth the recovered samples hold (fitted here) by more than
 *    0.05, and the loss it states against the same frame read with a noise-free
 *    calibration of the same seed (the calibration noise's share, what the kernel-noise
 *    floor models) matches the samples' within 0.02. The samples' absolute depth also
 *    carries a bias the transfer does not model, there with a noise-free calibration and
 *    frame too (+6.6 % for tv, +7.9 % for wiener at 0.9 L; +6.8 % for a 30 % sine at 20
 *    kHz, on main as well; analysis/flicker-crb-frames.md), so it is not compared for
 *    equality;
 *  - a 50 % square at L / 3 has its flicker index within 0.05 (tv and direct; see below for
 *    wiener) and its duty within 0.05. */
#include <spincam/flicker.h>
#include <spincam/simulate.h>
#include <spincam/solve1d.h>

#include <gsl/gsl_multifit.h>
#include <stdlib.h>

#include "testutil.h"
#include "sim_scene_setup.h"

static sc_scene scene;
static sc_calibration cal, cal_clean;
static double src_x, src_y;

static int frame_of(sc_wave_kind kind, double f_hz, double depth, unsigned long seed, sc_image *frame)
{
    sc_waveform *wf = &scene.sources[0].waveform;
    wf->kind = kind;
    wf->mean = 1.0;
    wf->depth = depth;
    wf->duty = 0.5;
    wf->low = 0.0;
    wf->high = 1.0;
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

/* Recover and analyse one frame with calibration c; 1 when both worked (then sig and rep
 * are the caller's). */
static int analyse_with(const sc_calibration *c, const sc_image *frame, sc_method m, sc_signal *sig,
                        sc_flicker_report *rep)
{
    sc_recover_options ro;
    sc_recover_options_init(&ro);
    ro.method = m;
    sc_flicker_options fo;
    sc_flicker_options_init(&fo);
    fo.exposure_s = scene.rotation.schedule.exposure_s;
    sc_error err;
    if (sc_recover_signal(frame, c, src_x, src_y, &scene.rotation.schedule, &ro, sig, &err)) {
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

static int analyse(const sc_image *frame, sc_method m, sc_signal *sig, sc_flicker_report *rep)
{
    return analyse_with(&cal, frame, m, sig, rep);
}

static double metric(const sc_metric *m)
{
    return m->available ? m->value : NAN;
}

static void check_method(sc_method m)
{
    const char *name = sc_method_name(m);
    sc_image frame;
    sc_signal sig;
    sc_flicker_report rep;
    if (!frame_of(SC_WAVE_SINE, 60e3, 1.0, 21, &frame))
        return;
    int ok = analyse(&frame, m, &sig, &rep);
    sc_image_free(&frame);
    if (!ok)
        return;
    double limit = rep.resolvable_hz;
    sc_flicker_report_free(&rep);
    sc_signal_free(&sig);
    fprintf(stderr, "  %s: stated limit %.0f Hz\n", name, limit);
    CHECK(limit > 200e3, "%s: limit %.0f Hz, under the 190 kHz case's", name, limit);

    if (frame_of(SC_WAVE_SINE, 190e3, 0.8, 22, &frame) && analyse(&frame, m, &sig, &rep)) {
        double pf = metric(&rep.percent_flicker);
        fprintf(stderr, "  %s: 190 kHz depth 80 %%: PF %.1f %%, transfer %.3f, samples' depth %.3f\n", name, pf,
                rep.transfer_fundamental, fitted_depth(&sig, 190e3));
        CHECK(fabs(pf - 80.0) <= 5.0, "%s: a 190 kHz sine of depth 80 %% reads PF %.1f %%", name, pf);
        sc_flicker_report_free(&rep);
        sc_signal_free(&sig);
    }
    sc_image_free(&frame);

    double f_hi = 0.9 * limit;
    if (frame_of(SC_WAVE_SINE, f_hi, 1.0, 23, &frame) && analyse(&frame, m, &sig, &rep)) {
        double pf = metric(&rep.percent_flicker), d = fitted_depth(&sig, f_hi);
        fprintf(stderr, "  %s: %.0f Hz (0.9 x limit) full depth: PF %.1f %%, transfer %.3f, samples' depth %.3f\n",
                name, f_hi, pf, rep.transfer_fundamental, d);
        CHECK(fabs(pf - 100.0) <= 5.0, "%s: a full-depth sine at 0.9 x the limit reads PF %.1f %%", name, pf);
        CHECK(rep.transfer_fundamental <= d + 0.05,
              "%s: the stated transfer %.3f at %.0f Hz, the recovered samples hold only %.3f of the depth", name,
              rep.transfer_fundamental, f_hi, d);
        double t = rep.transfer_fundamental;
        sc_flicker_report_free(&rep);
        sc_signal_free(&sig);
        if (analyse_with(&cal_clean, &frame, m, &sig, &rep)) {
            double dc = fitted_depth(&sig, f_hi), tc = rep.transfer_fundamental;
            fprintf(stderr, "  %s: the same frame, noise-free calibration: transfer %.3f, samples' depth %.3f; "
                            "the calibration noise's share: stated %.3f, samples %.3f\n",
                    name, tc, dc, t / tc, d / dc);
            CHECK(fabs(t / tc - d / dc) <= 0.02,
                  "%s: the stated loss to the calibration's noise at %.0f Hz is %.3f, the samples lose %.3f", name,
                  f_hi, t / tc, d / dc);
            sc_flicker_report_free(&rep);
            sc_signal_free(&sig);
        }
    }
    sc_image_free(&frame);

    double f_sq = limit / 3.0;
    if (frame_of(SC_WAVE_SQUARE, f_sq, 1.0, 24, &frame) && analyse(&frame, m, &sig, &rep)) {
        double fi = metric(&rep.flicker_index), duty = metric(&rep.duty_cycle);
        fprintf(stderr, "  %s: %.0f Hz square (limit / 3): FI %.3f, duty %.3f\n", name, f_sq, fi, duty);
        /* wiener is left out of the flicker index: at a third of its limit the square's
         * third harmonic is at the limit and its fifth past it, where wiener cuts the
         * spectrum off (h1 + h3 alone, exact, give 0.423; 0.437 measured at 80 kHz with the
         * whole kernel rows, 0.374 at 177 kHz with them cut to the lobe's support); tv's
         * piecewise-constant prior keeps the edges, direct's lower limit leaves the
         * harmonics in band. With the rows cut wiener's limit is 530 kHz, so the square has
         * ~10 samples a period and its ringing leaves under 80 % of them on the two levels:
         * its duty is n/a there, and when it is given it must be right. */
        if (m != SC_METHOD_WIENER)
            CHECK(fabs(fi - 0.5) <= 0.05, "%s: a 50 %% square at a third of the limit has FI %.3f (true 0.5)", name,
                  fi);
        if (m != SC_METHOD_WIENER || rep.duty_cycle.available)
            CHECK(fabs(duty - 0.5) <= 0.05, "%s: a 50 %% square at a third of the limit has duty %.3f", name, duty);
        sc_flicker_report_free(&rep);
        sc_signal_free(&sig);
    }
    sc_image_free(&frame);
}

int main(void)
{
    if (!sim_scene_calibrated("fixtures/scenes/paper-white-sine.json", &scene, &cal, &src_x, &src_y))
        return test_report("test_levels_sim");
    sc_simulate_options so;
    sc_simulate_options_init(&so);
    so.seed = SIM_SCENE_CALIBRATION_SEED;
    sc_image calimg;
    sc_error err;
    /* the same seed without the sensor's noise (saturation and quantisation kept) */
    unsigned effects = scene.sensor.effects;
    scene.sensor.effects &= SC_EFFECT_SATURATION | SC_EFFECT_QUANTISATION;
    sc_status cst = sc_simulate_calibration(&scene, &so, &calimg, NULL, &err);
    scene.sensor.effects = effects;
    if (cst || sc_calibrate(&calimg, NULL, "calibration", NULL, &cal_clean, &err)) {
        CHECK(0, "noise-free calibration: %s", err.message);
        sc_calibration_free(&cal);
        sc_scene_free(&scene);
        return test_report("test_levels_sim");
    }
    sc_image_free(&calimg);
    check_method(SC_METHOD_TV);
    check_method(SC_METHOD_WIENER);
    check_method(SC_METHOD_DIRECT);
    sc_calibration_free(&cal);
    sc_calibration_free(&cal_clean);
    sc_scene_free(&scene);
    return test_report("test_levels_sim");
}
