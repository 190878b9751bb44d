/* Issue 12 point 3 on spincam's simulator, the paper rig (fixtures/scenes/paper-white-sine.json,
 * tests/paper_rig.h): a full-depth sine above the resolvable limit must get the verdict
 * "flicker above the resolvable limit", never a fundamental of its own. At 850 kHz and
 * 1 MHz (alias at fs - 1 MHz = 794 kHz) the recovered signal keeps only a ~1.4 kHz residue
 * that a steady lamp leaves too (PF ~2-3 %), so the recovered samples cannot tell them
 * apart; the frame's light the recovery leaves unexplained, coherent across the lobes'
 * radii, can (sc_signal_residual_peak). A steady lamp and in-band sines at 96 and 190 kHz
 * (whose harmonics above the limit the recovery distorts) must not be flagged, and the
 * in-band ones keep their fundamental. Two noise seeds each, tv (the default) and direct. */
#include <spincam/flicker.h>
#include <spincam/simulate.h>
#include <spincam/solve1d.h>

#include <stdlib.h>

#include "testutil.h"
#include "paper_rig.h"
#include "sim_scene_setup.h"

static void check_case(double f_hz, sc_method m, unsigned long seed)
{
    sc_image frame;
    /* depth 0 is a steady lamp (its frequency does not matter) */
    if (!paper_frame(SC_WAVE_SINE, f_hz > 0 ? f_hz : 1e3, f_hz > 0 ? 1.0 : 0.0, seed, &frame))
        return;
    sc_signal sig;
    sc_flicker_report rep;
    int ok = analyse(&frame, m, &sig, &rep);
    sc_image_free(&frame);
    if (!ok)
        return;
    const char *name = sc_method_name(m);
    double limit = rep.resolvable_hz;
    fprintf(stderr, "  %s seed %lu %.0f Hz: limit %.0f Hz, verdict %s, fundamental %.1f Hz, residual %.1f at %.0f Hz\n",
            name, seed, f_hz, limit, rep.verdict ? rep.verdict : "-", rep.fundamental.frequency_hz,
            rep.residual_score, rep.residual_hz);
    if (f_hz > limit) {
        /* flagged, no level; a fundamental only when it is the flicker's own (600 kHz is
         * still seen below fs/2) or its alias about fs */
        double fs = sig.sample_rate_hz, f0 = rep.fundamental.frequency_hz;
        int own = fabs(f0 - f_hz) < 0.01 * f_hz || fabs(fs - f0 - f_hz) < 0.01 * f_hz;
        CHECK(rep.above_limit && rep.verdict && !strcmp(rep.verdict, SC_VERDICT_ABOVE_LIMIT) &&
                  (!rep.flicker_detected || own) && !rep.percent_flicker.available,
              "%s seed %lu: %.0f Hz above the limit %.0f Hz not flagged (verdict %s, fundamental %s %.1f Hz)",
              name, seed, f_hz, limit, rep.verdict ? rep.verdict : "-", rep.flicker_detected ? "reported" : "n/a",
              f0);
    } else if (f_hz > 0) {
        CHECK(!rep.above_limit && rep.flicker_detected &&
                  fabs(rep.fundamental.frequency_hz - f_hz) < 0.01 * f_hz,
              "%s seed %lu: in-band %.0f Hz reported as %s at %.1f Hz", name, seed, f_hz,
              rep.verdict ? rep.verdict : "-", rep.fundamental.frequency_hz);
    } else {
        /* a steady lamp: not flagged, and whatever it reads stays a small level */
        CHECK(!rep.above_limit, "%s seed %lu: a steady lamp flagged as %s", name, seed,
              rep.verdict ? rep.verdict : "-");
        CHECK(!rep.flicker_detected || (rep.percent_flicker.available && rep.percent_flicker.value < 5.0),
              "%s seed %lu: a steady lamp reads PF %.1f %%", name, seed,
              rep.percent_flicker.available ? rep.percent_flicker.value : NAN);
    }
    sc_flicker_report_free(&rep);
    sc_signal_free(&sig);
}

int main(void)
{
    if (!sim_scene_calibrated("fixtures/scenes/paper-white-sine.json", &scene, &cal, &src_x, &src_y))
        return test_report("test_above_limit_sim");
    static const double freqs[] = {0, 96e3, 190e3, 600e3, 850e3, 1e6};
    static const sc_method methods[] = {SC_METHOD_TV, SC_METHOD_DIRECT};
    for (size_t s = 0; s < 2; s++)
        for (size_t i = 0; i < sizeof freqs / sizeof *freqs; i++)
            for (size_t k = 0; k < 2; k++)
                check_case(freqs[i], methods[k], 31 + s);
    sc_calibration_free(&cal);
    sc_scene_free(&scene);
    return test_report("test_above_limit_sim");
}
