/* The flicker path (find sources, recover each signal, analyse it) on a small frame the
 * input perturbs: a 96x96 star-PSF frame of a 5 kHz square LED and its calibration are
 * simulated once; the first bytes choose the rotation and the method, the rest patch
 * pixels. The answer must be a finite signal or an error, never NaN or a crash. */
#include <spincam/flicker.h>
#include <spincam/psf.h>
#include <spincam/scene.h>
#include <spincam/simulate.h>
#include <spincam/solve1d.h>
#include <spincam/spectrum.h>

#include <math.h>

#include "fuzz.h"

static const char SCENE[] =
    "{\"sensor\": {\"width\": 96, \"height\": 96, \"preset\": \"mv-2056x1542\", \"effects\": [\"all\"]},\n"
    " \"optics\": {\"psf\": \"star\", \"lobes\": 4, \"radius_px\": 30, \"width_px\": 1.5},\n"
    " \"rotation\": {\"rpm\": 15000, \"exposure\": \"0.95ms\", \"direction\": \"ccw\", \"start_angle\": \"-4deg\"},\n"
    " \"sources\": [{\"position\": [48, 48], \"photons\": 3e6,\n"
    "              \"waveform\": {\"type\": \"square\", \"frequency\": \"5kHz\", \"duty\": 0.5}}]}\n";

static sc_image frame0;
static sc_calibration cal;
static sc_spectrum_context *ctx;

static void fail_setup(const char *what, const sc_error *err)
{
    fprintf(stderr, "fuzz_flicker: %s: %s\n", what, err->message);
    abort();
}

static void setup(void)
{
    if (ctx)
        return;
    sc_error err;
    const char *path = fuzz_file("scene.json", (const uint8_t *)SCENE, sizeof SCENE - 1);
    sc_scene scene;
    if (sc_scene_load(path, &scene, NULL, &err) != SC_OK || sc_simulate_resolve_brightness(&scene, &err) != SC_OK)
        fail_setup("scene", &err);
    sc_image psf;
    if (sc_simulate_frame(&scene, NULL, &frame0, NULL, NULL, &err) != SC_OK ||
        sc_simulate_calibration(&scene, NULL, &psf, NULL, &err) != SC_OK)
        fail_setup("simulate", &err);
    sc_scene_free(&scene);
    sc_calibrate_options co;
    sc_calibrate_options_init(&co);
    if (sc_calibrate(&psf, NULL, "psf", &co, &cal, &err) != SC_OK)
        fail_setup("calibrate", &err);
    sc_image_free(&psf);
    if (sc_spectrum_context_new(&ctx, &err) != SC_OK)
        fail_setup("spectrum", &err);
}

static void check_finite(const double *v, size_t n)
{
    for (size_t i = 0; i < n; i++)
        if (!isfinite(v[i]))
            abort();
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    setup();
    if (size < 4)
        return 0;
    sc_rotation rot = {5000.0 + 100.0 * data[0], 0.2e-3 + 0.01e-3 * data[1], data[2] & 1 ? SC_CW : SC_CCW, 0, 0};
    sc_recover_options ro;
    sc_recover_options_init(&ro);
    ro.method = (sc_method)(data[2] / 2 % 3);
    ro.samples = data[3] < 128 ? 0 : 64 + 2 * (size_t)data[3];
    ro.max_iterations = 20;
    ro.max_memory_bytes = (size_t)256 << 20;
    sc_image frame;
    sc_error err;
    if (sc_image_alloc(&frame, frame0.width, frame0.height, &err) != SC_OK)
        abort();
    size_t n = frame.width * frame.height;
    memcpy(frame.data, frame0.data, n * sizeof *frame.data);
    /* Patches of 4 bytes: a pixel index and a 16-bit value (huge, zero, anything). */
    for (size_t i = 4; i + 4 <= size; i += 4) {
        size_t at = ((size_t)data[i] | (size_t)data[i + 1] << 8) % n;
        frame.data[at] = (float)((unsigned)data[i + 2] | (unsigned)data[i + 3] << 8);
    }
    sc_point *pts = NULL;
    size_t count = 0;
    if (sc_sources_find(&frame, &cal, &pts, &count, &err) == SC_OK) {
        for (size_t k = 0; k < count && k < 3; k++) {
            sc_signal sig;
            memset(&sig, 0, sizeof sig);
            if (sc_recover_signal(&frame, &cal, pts[k].x, pts[k].y, &rot, &ro, &sig, &err) != SC_OK)
                continue;
            check_finite(sig.value, sig.n);
            sc_flicker_options fo;
            sc_flicker_options_init(&fo);
            fo.exposure_s = rot.exposure_s;
            sc_flicker_report rep;
            if (sc_flicker_analyze(ctx, &sig, sc_method_name(ro.method), &fo, &rep, &err) == SC_OK)
                sc_flicker_report_free(&rep);
            sc_signal_free(&sig);
        }
        free(pts);
    }
    sc_image_free(&frame);
    return 0;
}
