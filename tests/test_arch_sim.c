/* The capture architectures' forward models in the simulator (spincam-scene(5), CAPTURE):
 * energy against closed forms computed here, row gating against the waveform's exact
 * integral, and the diffuser file read as written. */
#include <config.h>

#include <spincam/capture.h>

#include "sim_testutil.h"
#include "testutil.h"

#define H 96
#define W 128

static char scene_text[4096];

/* A scene of one static source at (x, y) with the given optics, capture and waveform. */
static const char *scene(const char *optics, const char *capture, const char *waveform, double x, double y)
{
    snprintf(scene_text, sizeof scene_text,
             "{\"sensor\": {\"width\": %d, \"height\": %d},"
             " \"optics\": %s, \"rotation\": {\"rpm\": 14000, \"exposure\": \"1ms\"},"
             " \"capture\": %s,"
             " \"sources\": [{\"position\": [%g, %g], \"photons\": 1e6, \"waveform\": %s}]}",
             W, H, optics, capture, x, y, waveform);
    return scene_text;
}

static const char *dc = "{\"type\": \"dc\", \"level\": 1}";
static const char *sine = "{\"type\": \"sine\", \"frequency\": \"7kHz\", \"depth\": 0.6, \"phase_cycles\": 0.1}";

/* Integral of the sine waveform above over [a, b] (closed form). */
static double sine_integral(double a, double b)
{
    double f = 7000, p = 0.1, d = 0.6;
    return (b - a) - d / (2 * M_PI * f) * (cos(2 * M_PI * (f * b + p)) - cos(2 * M_PI * (f * a + p)));
}

static void test_rolling_shutter_energy(const char *capture, int e)
{
    sc_scene s;
    load_scene_text(scene("{\"psf\": \"point\"}", capture, dc, 64, 48), &s);
    sc_render_info info;
    sc_image im = render_scene(&s, 1, &info);
    CHECK(im.width == W && im.height == H, "frame %zux%zu", im.width, im.height);
    /* all the PSF on the sensor: each row is exposed e row times of H + e - 1 in E */
    double want = 1e6 * e / (H + e - 1.0);
    CHECK_NEAR(image_sum(&im), want, 1e-6 * want, capture);
    sc_image_free(&im);
    sc_scene_free(&s);
}

/* A TIFF diffuser whose light is known: the image sums to 1 after normalisation. */
static void test_diffuser_file(void)
{
    char dir[] = "/tmp/spincam-arch-XXXXXX";
    CHECK(mkdtemp(dir) != NULL, "mkdtemp");
    char path[256];
    snprintf(path, sizeof path, "%s/diffuser.tif", dir);
    sc_image d;
    sc_error err = {0};
    sc_image_alloc(&d, 31, 31, &err);
    double rows[31] = {0};
    for (size_t i = 0; i < 31 * 31; i++) {
        size_t x = i % 31, y = i / 31;
        d.data[i] = (float)(((x * 7 + y * 13) % 5 == 0) ? 1.0 + (double)(x % 3) : 0.0);
    }
    /* the file's pixels above 0.001 of its maximum (3), less that threshold */
    double tot = 0, thr = 0.003;
    for (size_t i = 0; i < 31 * 31; i++)
        if (d.data[i] > thr) {
            rows[i / 31] += d.data[i] - thr;
            tot += d.data[i] - thr;
        }
    CHECK(sc_image_write(path, &d, 1, SC_SAMPLE_FLOAT32, &err) == SC_OK, "write: %s", err.message);
    char cap[512];
    snprintf(cap, sizeof cap, "{\"architecture\": \"rolling-shutter-diffuser\", \"exposure_rows\": 3,"
             " \"diffuser\": {\"file\": \"%s\"}}", path);
    sc_scene s;
    load_scene_text(scene("{\"psf\": \"point\"}", cap, sine, 60, 40), &s);
    sc_image im = render_scene(&s, 1, NULL);
    /* row r: PSF row (r - 40 + 15) of the file (origin at its centre, 15, 15) times the
     * light of the window [r, r + 3) row times, row time E / (H + 2) */
    double T = 1e-3 / (H + 2), worst = 0;
    for (size_t r = 0; r < H; r++) {
        long pr = (long)r - 40 + 15;
        double want = pr >= 0 && pr < 31 ? 1e6 / 1e-3 * sine_integral((double)r * T, (double)(r + 3) * T) * rows[pr] / tot : 0;
        double got = 0;
        for (size_t x = 0; x < W; x++)
            got += im.data[r * W + x];
        worst = fmax(worst, fabs(got - want));
    }
    /* float32 frame: 1e-6 of a row's light */
    CHECK(worst < 1e-6 * 3e6 / (H + 2), "diffuser rows off by %g electrons", worst);
    sc_image_free(&im);
    sc_scene_free(&s);
    sc_image_free(&d);
    unlink(path);
    rmdir(dir);
}

/* ROI: rows [r0, r0 + R) read each readout; the source's row holds the light of its readout. */
static void test_roi_gating(void)
{
    sc_scene s;
    load_scene_text(scene("{\"psf\": \"point\"}", "{\"architecture\": \"roi-grating\", \"rows\": 4, \"first_row\": 30}",
                          sine, 64, 32), &s);
    sc_image im = render_scene(&s, 1, NULL);
    double T = 1e-3 / H, Tf = 4 * T;
    size_t F = (size_t)floor(1e-3 / Tf + 1e-9);
    CHECK(im.height == F * 4 && im.width == W, "ROI frame %zux%zu, want %zux%d", im.width, im.height, F * 4, W);
    double worst = 0, other = 0;
    for (size_t f = 0; f < F && im.height == F * 4; f++)
        for (size_t j = 0; j < 4; j++) {
            double got = 0;
            for (size_t x = 0; x < W; x++)
                got += im.data[(f * 4 + j) * W + x];
            if (j == 2)
                worst = fmax(worst, fabs(got - 1e6 / 1e-3 * sine_integral((double)f * Tf, (double)(f + 1) * Tf)));
            else
                other += fabs(got);
        }
    CHECK(worst < 1e-6 * 1e6 * 4 / H, "ROI readouts off by %g electrons", worst); /* float32 */
    CHECK(other < 1e-9, "light outside the source's row: %g", other);
    sc_image_free(&im);
    sc_scene_free(&s);
}

/* The banding disk carries the whole light, spread over 2R + 1 rows. */
static void test_banding(void)
{
    sc_scene s;
    load_scene_text(scene("{\"psf\": \"point\"}", "{\"architecture\": \"rolling-shutter-banding\", \"defocus_radius_px\": 20}",
                          dc, 64, 48), &s);
    sc_image im = render_scene(&s, 1, NULL);
    CHECK_NEAR(image_sum(&im), 1e6 / H, 1e-6 * 1e6 / H, "banding energy");
    size_t lit = 0;
    for (size_t r = 0; r < H; r++) {
        double row = 0;
        for (size_t x = 0; x < W; x++)
            row += im.data[r * W + x];
        lit += row > 0;
    }
    CHECK(lit >= 41 && lit <= 43, "rows lit by a 20 px disk: %zu", lit);
    sc_image_free(&im);
    sc_scene_free(&s);
}

/* The generated caustic: all its light lands (sum 1), and it is not a blob: its brightest
 * pixel is far above its mean over its support (folds). */
static void test_caustic(void)
{
    sc_scene s;
    load_scene_text(scene("{\"psf\": \"point\"}", "{\"architecture\": \"rolling-shutter-diffuser\","
                          " \"diffuser\": {\"caustic\": {\"size_px\": 64, \"correlation_px\": 5, \"seed\": 3}}}", dc, 64, 48), &s);
    sc_image cal;
    sc_error err = {0};
    CHECK(sc_simulate_calibration(&s, NULL, &cal, NULL, &err) == SC_OK, "%s", err.message);
    double sum = image_sum(&cal), mx = 0;
    size_t support = 0;
    for (size_t i = 0; i < cal.width * cal.height; i++) {
        mx = fmax(mx, cal.data[i]);
        support += cal.data[i] > 0;
    }
    CHECK_NEAR(sum, 1e6, 1e-3, "caustic calibration energy");
    CHECK(mx > 5 * sum / (double)support, "caustic peak %g, mean %g: no folds", mx, sum / (double)support);
    sc_image im = render_scene(&s, 1, NULL);
    CHECK_NEAR(image_sum(&im), 1e6 / H, 1e-3, "caustic frame energy");
    sc_image_free(&im);
    sc_image_free(&cal);
    sc_scene_free(&s);
}

/* Bad capture objects are refused naming the field. */
static void test_bad(void)
{
    const char *bad[] = {"{\"architecture\": \"rolling-shutter\"}",
                         "{\"architecture\": \"rolling-shutter-banding\"}",
                         "{\"architecture\": \"roi-grating\", \"rows\": 0}",
                         "{\"architecture\": \"roi-grating\", \"row_time\": \"1ms\"}",
                         "{\"architecture\": \"rolling-shutter-diffuser\", \"rows\": 3}"};
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        char path[] = "/tmp/spincam-arch-bad-XXXXXX";
        int fd = mkstemp(path);
        const char *t = scene("{\"psf\": \"point\"}", bad[i], dc, 64, 48);
        CHECK(fd >= 0 && write(fd, t, strlen(t)) == (ssize_t)strlen(t), "write");
        close(fd);
        sc_scene s;
        sc_error err = {0};
        CHECK(sc_scene_load(path, &s, NULL, &err) == SC_ERR_INVALID, "accepted %s", bad[i]);
        CHECK_CONTAINS(err.message, "capture");
        unlink(path);
    }
}

int main(void)
{
    test_rolling_shutter_energy("{\"architecture\": \"rolling-shutter-diffuser\", \"diffuser\": {\"caustic\": {\"size_px\": 40}}}", 1);
    test_rolling_shutter_energy("{\"architecture\": \"rolling-shutter-banding\", \"exposure_rows\": 8, \"defocus_radius_px\": 10}", 8);
    test_diffuser_file();
    test_roi_gating();
    test_banding();
    test_caustic();
    test_bad();
    return test_report("test_arch_sim");
}
