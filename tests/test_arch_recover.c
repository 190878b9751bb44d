/* One point-source recovery per row-gated architecture, on a case each can resolve: a
 * 6 kHz sine of 60 % depth, 1e7 photons per 1 ms, shot and read noise (2 e-). The
 * frequency must come back within 1 % (60 Hz: about 5 Cramer-Rao sigmas of the noisiest,
 * banding's ~11 Hz, and far below the 1/T bin of 1.6-2 kHz) and the waveform's rms error, relative
 * to the modulation's rms, under 0.3: a flat answer scores 1, the truth 0. */
#include <config.h>

#include <spincam/capture.h>
#include <spincam/rowsignal.h>
#include <spincam/spectrum.h>

#include "sim_testutil.h"
#include "testutil.h"

static char text[2048];

static void recover(const char *name, const char *capture)
{
    snprintf(text, sizeof text,
             "{\"sensor\": {\"width\": 256, \"height\": 192, \"read_noise_e\": 2, \"effects\": [\"shot_noise\", \"read_noise\"]},"
             " \"optics\": {\"psf\": \"star\", \"radius_px\": 40, \"width_px\": 1.5, \"dc_fraction\": 0.4},"
             " \"rotation\": {\"rpm\": 14000, \"exposure\": \"1ms\"}, \"capture\": %s,"
             " \"calibration\": {\"frames_averaged\": 16},"
             " \"sources\": [{\"position\": [128, 96], \"photons\": 1e7,"
             " \"waveform\": {\"type\": \"sine\", \"frequency\": \"6kHz\", \"depth\": 0.6, \"phase_cycles\": 0.2}}]}",
             capture);
    sc_scene s;
    load_scene_text(text, &s);
    sc_error err = {0};
    sc_capture_gate g;
    CHECK(sc_capture_gate_build(&s, &g, &err) == SC_OK, "%s: %s", name, err.message);
    sc_image frame = render_scene(&s, 7, NULL), cal;
    CHECK(sc_simulate_calibration(&s, NULL, &cal, NULL, &err) == SC_OK, "%s", err.message);
    sc_signal sig;
    CHECK(sc_recover_rows_signal(&frame, &cal, &g, NULL, &sig, &err) == SC_OK, "%s: %s", name, err.message);
    CHECK(sig.n >= 32, "%s: only %zu samples", name, sig.n);
    /* waveform error against the truth's box averages over each sample's step */
    double e2 = 0, m2 = 0, mean = 0;
    for (size_t k = 0; k < sig.n; k++)
        mean += sc_waveform_integral(&s.sources[0].waveform, sig.t_s[k] - 0.5 * g.step_s, sig.t_s[k] + 0.5 * g.step_s);
    mean /= (double)sig.n;
    for (size_t k = 0; k < sig.n; k++) {
        double t = sc_waveform_integral(&s.sources[0].waveform, sig.t_s[k] - 0.5 * g.step_s,
                                        sig.t_s[k] + 0.5 * g.step_s) / mean;
        e2 += (sig.value[k] - t) * (sig.value[k] - t);
        m2 += (t - 1) * (t - 1);
    }
    double werr = sqrt(e2 / m2);
    CHECK(werr < 0.3, "%s: waveform error %.3f (flat answer 1)", name, werr);
    sc_spectrum_context *ctx;
    sc_spectrum spec;
    sc_fundamental fu;
    CHECK(sc_spectrum_context_new(&ctx, &err) == SC_OK, "ctx");
    CHECK(sc_spectrum_compute(ctx, sig.value, sig.n, sig.sample_rate_hz, sig.noise_sigma, 1e-3, &spec, &err) == SC_OK,
          "%s: %s", name, err.message);
    CHECK(sc_spectrum_fundamental(sig.value, sig.n, sig.sample_rate_hz, &spec, 0, &fu, &err) == SC_OK, "%s", err.message);
    CHECK(fu.detected && fabs(fu.frequency_hz - 6000) < 60, "%s: %.2f Hz, want 6000 +- 60", name, fu.frequency_hz);
    fprintf(stderr, "%s: %zu samples at %.0f S/s, %.2f Hz, waveform error %.3f, %zu iterations\n", name, sig.n,
            sig.sample_rate_hz, fu.frequency_hz, werr, sig.iterations);
    sc_spectrum_free(&spec);
    sc_spectrum_context_free(ctx);
    sc_signal_free(&sig);
    sc_image_free(&frame);
    sc_image_free(&cal);
    sc_capture_gate_free(&g);
    sc_scene_free(&s);
}

/* The recovery refuses a frame of another capture's size. */
static void refuse(void)
{
    sc_capture_gate g = {SC_ARCH_ROI_GRATING, 8, 16, 16, 4, 1e-5, 1, NULL, NULL};
    sc_image f, c;
    sc_error err = {0};
    sc_image_alloc(&f, 16, 9, &err);
    sc_image_alloc(&c, 16, 16, &err);
    sc_signal sig;
    CHECK(sc_recover_rows_signal(&f, &c, &g, NULL, &sig, &err) == SC_ERR_INVALID, "a 9-row frame for an 8-row gate");
    CHECK_CONTAINS(err.message, "roi-grating");
    sc_image_free(&f);
    sc_image_free(&c);
}

int main(void)
{
    recover("rolling-shutter-diffuser",
            "{\"architecture\": \"rolling-shutter-diffuser\", \"diffuser\": {\"caustic\": {\"size_px\": 120}}}");
    recover("roi-grating", "{\"architecture\": \"roi-grating\", \"rows\": 4}");
    recover("rolling-shutter-banding", "{\"architecture\": \"rolling-shutter-banding\", \"defocus_radius_px\": 60}");
    refuse();
    return test_report("test_arch_recover");
}
