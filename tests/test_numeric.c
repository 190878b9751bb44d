/* A numeric failure is an error, never a hidden sample (issue 16, item 6): a signal
 * holding a non-finite sample is refused by the analysis with SC_ERR_NUMERIC naming the
 * sample, and the recovery given a frame with non-finite pixels (a library caller's own
 * image: the TIFF reader refuses them) returns an error or a finite signal, never NaN. */
#include <spincam/flicker.h>
#include <spincam/image.h>
#include <spincam/psf.h>
#include <spincam/solve1d.h>

#include "flicker_synth.h"
#include "testutil.h"

static void analyse_with(double bad, size_t at, const char *what)
{
    double sine[3] = {0.2, 1000, 0};
    sc_signal s;
    synth_make(&s, 2000, 20000, wave_sine, sine, 0.001, NULL);
    synth_gaussian_impulse(&s, 1.0);
    s.value[at] = bad;
    sc_flicker_options o;
    sc_flicker_options_init(&o);
    sc_flicker_report r;
    sc_error err;
    sc_status st = sc_flicker_analyze(NULL, &s, "direct", &o, &r, &err);
    char want[96];
    snprintf(want, sizeof want, "the recovered signal holds a non-finite sample (%zu)", at);
    CHECK(st == SC_ERR_NUMERIC, "%s at sample %zu: status %d (%s), want SC_ERR_NUMERIC", what, at, (int)st,
          st ? err.message : "ok");
    if (st)
        CHECK_CONTAINS(err.message, want);
    else
        sc_flicker_report_free(&r);
    synth_free(&s);
}

int main(void)
{
    analyse_with(NAN, 37, "NaN");
    analyse_with(INFINITY, 1999, "+inf");
    analyse_with(-INFINITY, 0, "-inf");
    /* the same signal with every sample finite is analysed (the check is not the refusal
     * of anything) */
    double sine[3] = {0.2, 1000, 0};
    sc_signal s;
    synth_make(&s, 2000, 20000, wave_sine, sine, 0.001, NULL);
    synth_gaussian_impulse(&s, 1.0);
    sc_flicker_options o;
    sc_flicker_options_init(&o);
    sc_flicker_report r;
    sc_error err;
    CHECK(sc_flicker_analyze(NULL, &s, "direct", &o, &r, &err) == SC_OK, "finite sine: %s", err.message);
    sc_flicker_report_free(&r);
    synth_free(&s);

    /* The default fixture with non-finite pixels along the first lobe's arc. */
    const char *top = getenv("top_srcdir");
    char fpath[4096], ppath[4096];
    snprintf(fpath, sizeof fpath, "%s/fixtures/default/frame.tif", top ? top : ".");
    snprintf(ppath, sizeof ppath, "%s/fixtures/default/psf.tif", top ? top : ".");
    sc_image psf;
    sc_calibration cal;
    sc_calibrate_options co;
    sc_calibrate_options_init(&co);
    if (sc_image_read(ppath, NULL, 0, &psf, &err) || sc_calibrate(&psf, NULL, ppath, &co, &cal, &err)) {
        CHECK(0, "set-up: %s", err.message);
        return test_report("test_numeric");
    }
    sc_image_free(&psf);
    const float bad[3] = {NAN, INFINITY, -INFINITY};
    for (int b = 0; b < 3; b++) {
        sc_image frame;
        if (sc_image_read(fpath, NULL, 0, &frame, &err)) {
            CHECK(0, "set-up: %s", err.message);
            break;
        }
        for (int a = 0; a < 86; a++)
            for (int dr = -3; dr <= 3; dr++) {
                double rr = 1181.8 + dr, t = a * M_PI / 180;
                long x = lround(180 + rr * cos(t)), y = lround(160 - rr * sin(t));
                if (x >= 0 && y >= 0 && x < (long)frame.width && y < (long)frame.height)
                    frame.data[(size_t)y * frame.width + (size_t)x] = bad[b];
            }
        sc_rotation rot = {15000, 0.95e-3, SC_CCW, 0, 0};
        sc_signal sig;
        sc_status st = sc_recover_signal(&frame, &cal, 180, 160, &rot, NULL, &sig, &err);
        if (st == SC_OK) {
            size_t nonfinite = 0;
            for (size_t i = 0; i < sig.n; i++)
                nonfinite += !isfinite(sig.value[i]);
            CHECK(nonfinite == 0, "frame with %g pixels: %zu non-finite samples returned as a signal",
                  (double)bad[b], nonfinite);
            sc_signal_free(&sig);
        } else {
            CHECK(err.message[0] != '\0', "frame with %g pixels: an error without a message", (double)bad[b]);
        }
        sc_image_free(&frame);
    }
    sc_calibration_free(&cal);
    return test_report("test_numeric");
}
