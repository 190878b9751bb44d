/* The simulator's physics: energy conservation, the rotation convention, determinism,
 * noise statistics, the opt-in rule and the time-step convergence. */
#include "sim_testutil.h"
#include "testutil.h"

#include <math.h>
#include <tiffio.h>

/* A star PSF well inside a small sensor: every lobe lands whatever the angle. */
#define STAR_SCENE(extra_sensor, extra_optics, extra_rot, wave, extra_top)                       \
    "{\"sensor\": {\"width\": 200, \"height\": 150" extra_sensor "},"                             \
    "\"optics\": {\"psf\": \"star\", \"lobes\": 4, \"radius_px\": 40, \"width_px\": 1.5,"         \
    "\"dc_fraction\": 0.4" extra_optics "},"                                                     \
    "\"rotation\": {\"rpm\": 15000, \"exposure\": \"0.95ms\", \"start_angle\": \"10deg\"" extra_rot "}," \
    "\"sources\": [{\"position\": [100.3, 74.6], \"photons\": 1e6, \"waveform\": " wave "}]" extra_top "}"

#define SQUARE_WAVE "{\"type\": \"square\", \"frequency\": \"20kHz\", \"duty\": 0.3, \"phase_cycles\": 0.1}"

static void test_energy(void)
{
    sc_render_info info;
    /* 0.95 ms of a 20 kHz square wave is 19 whole periods: mean level = duty = 0.3. */
    sc_image a = render_text(STAR_SCENE("", "", "", SQUARE_WAVE, ""), 1, &info);
    CHECK_NEAR(image_sum(&a) / (1e6 * 0.3), 1.0, 1e-6, "star: frame sum / (photons x mean level)");
    sc_image_free(&a);
    sc_image b = render_text(STAR_SCENE("", ", \"blur_sigma_px\": 2", "", SQUARE_WAVE, ""), 1, &info);
    CHECK_NEAR(image_sum(&b) / (1e6 * 0.3), 1.0, 1e-6, "blurred star: frame sum / (photons x mean level)");
    sc_image_free(&b);

    /* Physical grating, orders up to 1 only, all on the sensor (f = 2 mm, blue LED at the
     * centre of a 600x600 sensor): sum = photons x mean x (e0 + 2 e1)^2. */
    const char *grating =
        "{\"sensor\": {\"width\": 600, \"height\": 600, \"pixel_pitch\": \"3.45um\"},"
        "\"optics\": {\"psf\": \"grating\", \"lines_per_mm\": 531, \"focal_length\": \"2mm\","
        "\"order_efficiency\": [0.25, 0.12], \"max_order\": 1},"
        "\"rotation\": {\"rpm\": 15000, \"exposure\": \"0.95ms\"},"
        "\"sources\": [{\"position\": [300, 300], \"photons\": 1e7, \"spectrum\": \"blue\","
        "\"waveform\": {\"type\": \"sine\", \"frequency\": \"1kHz\", \"depth\": 0.3}}]}";
    sc_scene s;
    load_scene_text(grating, &s);
    sc_image g = render_scene(&s, 1, &info);
    double E = 0.95e-3, mean = sc_waveform_integral(&s.sources[0].waveform, 0, E) / E;
    double want = 1e7 * mean * pow(0.25 + 2 * 0.12, 2);
    CHECK_NEAR(image_sum(&g) / want, 1.0, 1e-6, "grating: frame sum / (photons x mean x sum of efficiencies)");
    /* The mean of a 1 kHz sine over 0.95 ms, in closed form. */
    double closed = 1 - 0.3 * (cos(2 * M_PI * 1e3 * E) - 1) / (2 * M_PI * 1e3 * E);
    CHECK_NEAR(mean, closed, 1e-12, "sine mean over the exposure");
    sc_image_free(&g);
    sc_scene_free(&s);

    /* peak_lobe_electrons instead of photons: the brightest pixel > 12 px from the source. */
    sc_render_info pi;
    sc_image p = render_text(
        "{\"sensor\": {\"width\": 200, \"height\": 150},"
        "\"optics\": {\"psf\": \"star\", \"lobes\": 4, \"radius_px\": 40, \"width_px\": 1.5, \"dc_fraction\": 0.4},"
        "\"rotation\": {\"rpm\": 15000, \"exposure\": \"0.95ms\"},"
        "\"sources\": [{\"position\": [100.3, 74.6], \"peak_lobe_electrons\": 500, \"waveform\": " SQUARE_WAVE "}]}",
        1, &pi);
    CHECK_NEAR(pi.peak_lobe_e, 500.0, 1e-6 * 500, "peak_lobe_electrons: brightest lobe pixel");

    /* Loading only parses: photons stay 0 until the simulator resolves them. A render of
     * the scene as loaded (resolved on a copy) equals the render after
     * sc_simulate_resolve_brightness, bit for bit, and leaves the scene as it was. */
    sc_scene ps;
    load_scene_text("{\"sensor\": {\"width\": 200, \"height\": 150},"
                    "\"optics\": {\"psf\": \"star\", \"lobes\": 4, \"radius_px\": 40, \"width_px\": 1.5, \"dc_fraction\": 0.4},"
                    "\"rotation\": {\"rpm\": 15000, \"exposure\": \"0.95ms\"},"
                    "\"sources\": [{\"position\": [100.3, 74.6], \"peak_lobe_electrons\": 500, \"waveform\": " SQUARE_WAVE "}]}",
                    &ps);
    CHECK(ps.sources[0].photons == 0 && ps.sources[0].peak_lobe_e == 500, "loaded: photons %g (want 0 until "
          "resolved), peak_lobe_electrons %g", ps.sources[0].photons, ps.sources[0].peak_lobe_e);
    sc_image lazy = render_scene(&ps, 1, NULL);
    CHECK(ps.sources[0].photons == 0, "a render changed the loaded scene's photons to %g", ps.sources[0].photons);
    sc_error err;
    CHECK(sc_simulate_resolve_brightness(&ps, &err) == SC_OK, "resolve: %s", err.message);
    CHECK(ps.sources[0].photons > 0, "resolved photons %g", ps.sources[0].photons);
    sc_image once = render_scene(&ps, 1, NULL);
    CHECK(lazy.width == p.width && once.width == p.width &&
              !memcmp(lazy.data, p.data, p.width * p.height * sizeof *p.data) &&
              !memcmp(once.data, p.data, p.width * p.height * sizeof *p.data),
          "renders before and after sc_simulate_resolve_brightness differ");
    sc_image_free(&lazy);
    sc_image_free(&once);
    sc_scene_free(&ps);
    sc_image_free(&p);
}

/* Centroid of the light within radius w of (x, y). */
static void centroid(const sc_image *im, double x, double y, double w, double *cx, double *cy)
{
    double s = 0, sx = 0, sy = 0;
    for (long j = (long)(y - w); j <= (long)(y + w) + 1; j++)
        for (long i = (long)(x - w); i <= (long)(x + w) + 1; i++) {
            if (i < 0 || j < 0 || i >= (long)im->width || j >= (long)im->height || hypot(i - x, j - y) > w)
                continue;
            double v = im->data[(size_t)j * im->width + (size_t)i];
            s += v;
            sx += v * i;
            sy += v * j;
        }
    *cx = s > 0 ? sx / s : NAN;
    *cy = s > 0 ? sy / s : NAN;
}

static void test_rotation_convention(void)
{
    /* Grating with a short exposure (0.006 deg sweep) at theta0 = 30 deg: order (1,0) at
     * display angle 30, i.e. (x + r cos 30, y - r sin 30); order (0,1) at -60 (below). */
#define ROT_FMT \
        "{\"sensor\": {\"width\": 800, \"height\": 800}," \
        "\"optics\": {\"psf\": \"grating\", \"lines_per_mm\": 531, \"focal_length\": \"3mm\"," \
        "\"order_efficiency\": [0.5, 0.25], \"max_order\": 1}," \
        "\"rotation\": {\"rpm\": 100, \"exposure\": \"10us\", \"direction\": \"%s\", \"start_angle\": \"30deg\"}," \
        "\"sources\": [{\"position\": [400, 400], \"photons\": 1e6," \
        "\"spectrum\": {\"type\": \"narrowband\", \"centre_nm\": 600, \"fwhm_nm\": 0.5}}]}"
    double F = 3e-3 / 3.45e-6, a = 600e-9 * 531e3, r = F * a / sqrt(1 - a * a);
    for (int d = 0; d < 2; d++) {
        char text[2048];
        snprintf(text, sizeof text, ROT_FMT, d ? "cw" : "ccw");
        sc_image im = render_text(text, 1, NULL);
        double cx, cy, ex = 400 + r * cos(M_PI / 6), ey = 400 - r * sin(M_PI / 6);
        centroid(&im, ex, ey, 4, &cx, &cy);
        CHECK_NEAR(cx, ex, 0.05, "order (1,0) x at theta0 30");
        CHECK_NEAR(cy, ey, 0.05, "order (1,0) y at theta0 30");
        ex = 400 + r * cos(-M_PI / 3);
        ey = 400 - r * sin(-M_PI / 3);
        centroid(&im, ex, ey, 4, &cx, &cy);
        CHECK_NEAR(cx, ex, 0.05, "order (0,1) x at theta0 30");
        CHECK_NEAR(cy, ey, 0.05, "order (0,1) y at theta0 30 (below the source)");
        sc_image_free(&im);
    }
    /* A one-lobe star swept 20 deg from theta0 = 30: the light's mean display angle is
     * 40 deg for ccw and 20 deg for cw. */
#define STAR_FMT \
        "{\"sensor\": {\"width\": 200, \"height\": 200}," \
        "\"optics\": {\"psf\": \"star\", \"lobes\": 1, \"radius_px\": 60, \"width_px\": 1, \"dc_fraction\": 0}," \
        "\"rotation\": {\"rpm\": 1000, \"exposure\": \"%gs\", \"direction\": \"%s\", \"start_angle\": \"30deg\"}," \
        "\"sources\": [{\"position\": [100, 100], \"photons\": 1e6}]}"
    for (int d = 0; d < 2; d++) {
        char text[2048];
        snprintf(text, sizeof text, STAR_FMT, 20.0 / 6000.0, d ? "cw" : "ccw");
        sc_image im = render_text(text, 1, NULL);
        double sc = 0, ss = 0;
        for (size_t j = 0; j < im.height; j++)
            for (size_t i = 0; i < im.width; i++) {
                double v = im.data[j * im.width + i], ang = atan2(-((double)j - 100), (double)i - 100);
                sc += v * cos(ang);
                ss += v * sin(ang);
            }
        CHECK_NEAR(atan2(ss, sc) * 180 / M_PI, d ? 20.0 : 40.0, 0.05, d ? "cw mean lobe angle" : "ccw mean lobe angle");
        sc_image_free(&im);
    }
}

static void test_discrete_model(void)
{
    /* N_E = 2 over a 20 deg ccw sweep from 30 deg: the one-lobe star is placed at the two
     * step-centre angles 35 and 45 deg, each with half the light (brightness at the step
     * centres: the square wave is on at t = E/4 and off at 3E/4, so only 35 deg is lit). */
    char text[2048];
    snprintf(text, sizeof text,
             "{\"sensor\": {\"width\": 200, \"height\": 200},"
             "\"optics\": {\"psf\": \"star\", \"lobes\": 1, \"radius_px\": 60, \"width_px\": 1, \"dc_fraction\": 0},"
             "\"rotation\": {\"rpm\": 1000, \"exposure\": \"%gs\", \"start_angle\": \"30deg\"},"
             "\"time_model\": \"discrete\", \"time_steps\": 2,"
             "\"sources\": [{\"position\": [100, 100], \"photons\": 1e6,"
             "\"waveform\": {\"type\": \"square\", \"frequency\": %g, \"duty\": 0.5}}]}",
             20.0 / 6000.0, 6000.0 / 20.0);
    sc_image im = render_text(text, 1, NULL);
    double cx, cy, ex = 100 + 60 * cos(35 * M_PI / 180), ey = 100 - 60 * sin(35 * M_PI / 180);
    centroid(&im, ex, ey, 5, &cx, &cy);
    CHECK_NEAR(cx, ex, 0.02, "discrete step 1: lobe x at 35 deg");
    CHECK_NEAR(cy, ey, 0.02, "discrete step 1: lobe y at 35 deg");
    CHECK_NEAR(image_sum(&im), 0.5e6, 1e-6 * 0.5e6, "discrete: L(E/4) x E/2 of the light, nothing from the dark step");
    sc_image_free(&im);
}

#define NOISY_SENSOR ", \"preset\": \"mv-2056x1542\", \"effects\": [\"all\"]"

static void test_determinism(void)
{
    sc_image a = render_text(STAR_SCENE("", "", "", SQUARE_WAVE, ""), 1, NULL);
    sc_image b = render_text(STAR_SCENE("", "", "", SQUARE_WAVE, ""), 2, NULL);
    CHECK(images_identical(&a, &b), "a scene without noise must not depend on the seed");
    sc_image c = render_text(STAR_SCENE(NOISY_SENSOR, "", "", SQUARE_WAVE, ""), 7, NULL);
    sc_image d = render_text(STAR_SCENE(NOISY_SENSOR, "", "", SQUARE_WAVE, ""), 7, NULL);
    sc_image e = render_text(STAR_SCENE(NOISY_SENSOR, "", "", SQUARE_WAVE, ""), 8, NULL);
    CHECK(images_identical(&c, &d), "the same seed must give the same noisy frame");
    CHECK(!images_identical(&c, &e), "another seed must give other noise");
    sc_image_free(&a);
    sc_image_free(&b);
    sc_image_free(&c);
    sc_image_free(&d);
    sc_image_free(&e);
}

static void test_noise_statistics(void)
{
    /* A flat 1000 e- background with shot and read noise (5 e-), gain 2 e-/DN, offset
     * 100 DN: per pixel mean 600 DN, variance (1000 + 25) / 4 DN^2. Over 300x300 pixels
     * the sample mean has sigma 0.05 DN and the variance sigma 1.2 DN^2: tolerances 5 sigma. */
    const char *flat =
        "{\"sensor\": {\"width\": 300, \"height\": 300, \"gain_e_per_dn\": 2, \"read_noise_e\": 5,"
        "\"dark_offset_dn\": 100, \"effects\": [\"shot_noise\", \"read_noise\", \"dark_offset\"]},"
        "\"optics\": {\"psf\": \"point\"}, \"rotation\": {\"rpm\": 100, \"exposure\": \"1ms\"},"
        "\"background_e\": 1000, \"sources\": [{\"position\": [10, 10], \"photons\": 0}]}";
    sc_image im = render_text(flat, 3, NULL);
    size_t n = im.width * im.height;
    double s = 0, s2 = 0;
    for (size_t i = 0; i < n; i++)
        s += im.data[i];
    double mean = s / (double)n;
    for (size_t i = 0; i < n; i++)
        s2 += (im.data[i] - mean) * (im.data[i] - mean);
    double var = s2 / (double)(n - 1);
    CHECK_NEAR(mean, 600.0, 0.25, "mean DN of a flat 1000 e- field");
    CHECK_NEAR(var, 1025.0 / 4, 6.0, "variance DN^2 of shot + read noise");
    sc_image_free(&im);
}

static void test_opt_in(void)
{
    /* The sensor carries every value an effect would need; only named effects act. */
    const char *base_s = ", \"gain_e_per_dn\": 1, \"full_well_e\": 50, \"read_noise_e\": 3, \"dark_offset_dn\": 10, \"bit_depth\": 12";
    char base[4096];
    snprintf(base, sizeof base, STAR_SCENE("%s", "", "", SQUARE_WAVE, ""), base_s);
    sc_image ref = render_text(base, 1, NULL);
    sc_image plain = render_text(STAR_SCENE("", "", "", SQUARE_WAVE, ""), 1, NULL);
    CHECK(images_identical(&ref, &plain), "sensor values without named effects must change nothing");
    static const char *const effects[] = {"shot_noise", "read_noise", "dark_offset", "quantisation", "saturation"};
    for (int k = 0; k < 5; k++) {
        char sensor[512], text[4096];
        snprintf(sensor, sizeof sensor, "%s, \"effects\": [\"%s\"]", base_s, effects[k]);
        snprintf(text, sizeof text, STAR_SCENE("%s", "", "", SQUARE_WAVE, ""), sensor);
        sc_image im = render_text(text, 1, NULL);
        CHECK(!images_identical(&im, &ref), "effect %s must change the frame", effects[k]);
        sc_image_free(&im);
    }
    struct {
        const char *what, *text;
    } others[] = {
        {"blur", STAR_SCENE("", ", \"blur_sigma_px\": 1", "", SQUARE_WAVE, "")},
        {"background", STAR_SCENE("", "", "", SQUARE_WAVE, ", \"background_e\": 2")},
        {"drift", STAR_SCENE("", "", ", \"drift\": 0.01", SQUARE_WAVE, "")},
        {"wobble", STAR_SCENE("", "", ", \"wobble\": {\"amplitude\": \"0.5deg\", \"frequency\": \"3kHz\"}", SQUARE_WAVE, "")},
    };
    for (size_t k = 0; k < sizeof others / sizeof others[0]; k++) {
        sc_image im = render_text(others[k].text, 1, NULL);
        CHECK(!images_identical(&im, &ref), "%s must change the frame", others[k].what);
        sc_image_free(&im);
    }
    sc_image_free(&ref);
    sc_image_free(&plain);
}

static double rel_l2(const sc_image *a, const sc_image *b)
{
    double d = 0, n = 0;
    for (size_t i = 0; i < a->width * a->height; i++) {
        d += (a->data[i] - b->data[i]) * (a->data[i] - b->data[i]);
        n += b->data[i] * b->data[i];
    }
    return sqrt(d / n);
}

static void test_convergence(void)
{
    /* Against a reference with 0.125 px sub-steps, the default rule (0.5 px, 8 sub-steps
     * per period) is within 0.1 % (relative L2) on a 20 kHz square wave, and the error
     * falls at least in proportion to the step (first order, 20 % slack). */
    sc_render_info i1, i2, i3;
    sc_image a = render_text(STAR_SCENE("", "", "", SQUARE_WAVE, ""), 1, &i1);
    sc_image b = render_text(STAR_SCENE("", "", "", SQUARE_WAVE, ", \"substep_px\": 0.25"), 1, &i2);
    sc_image c = render_text(STAR_SCENE("", "", "", SQUARE_WAVE, ", \"substep_px\": 0.125"), 1, &i3);
    CHECK(i2.substeps > i1.substeps && i3.substeps > i2.substeps, "smaller substep_px, more sub-steps (%zu, %zu, %zu)",
          i1.substeps, i2.substeps, i3.substeps);
    double d1 = rel_l2(&a, &c), d2 = rel_l2(&b, &c);
    fprintf(stderr, "convergence: %zu sub-steps: %.3g, %zu: %.3g (vs %zu)\n", i1.substeps, d1, i2.substeps, d2, i3.substeps);
    CHECK(d1 < 1e-3, "default sub-steps within 0.1 %% of 0.125 px ones: %g", d1);
    CHECK(d2 < 1.2 * d1 * (double)i1.substeps / (double)i2.substeps, "first-order convergence: %g vs %g", d2, d1);
    sc_image_free(&a);
    sc_image_free(&b);
    sc_image_free(&c);
    /* The discrete model with many steps tends to the continuous one. */
    sc_image cont = render_text(STAR_SCENE("", "", "", SQUARE_WAVE, ""), 1, NULL);
    sc_image disc = render_text(STAR_SCENE("", "", "", SQUARE_WAVE, ", \"time_model\": \"discrete\", \"time_steps\": 20000"), 1, NULL);
    CHECK(rel_l2(&disc, &cont) < 0.01, "discrete N_E = 20000 vs continuous: %g", rel_l2(&disc, &cont));
    sc_image_free(&cont);
    sc_image_free(&disc);
}

static double image_max(const sc_image *im)
{
    double m = -INFINITY;
    for (size_t i = 0; i < im->width * im->height; i++)
        m = fmax(m, im->data[i]);
    return m;
}

static void test_calibration(void)
{
    sc_error err = {0};
    sc_scene s;
    sc_image cal;
    /* Brightest pixel at 85 % of a 1000 e- full well, gain 2 e-/DN: 425 DN. */
    load_scene_text(STAR_SCENE(", \"full_well_e\": 1000, \"gain_e_per_dn\": 2", "", "", SQUARE_WAVE,
                               ", \"calibration\": {\"peak_fraction\": 0.85}"), &s);
    CHECK(sc_simulate_calibration(&s, NULL, &cal, NULL, &err) == SC_OK, "%s", err.message);
    CHECK_NEAR(image_max(&cal), 425.0, 1e-3, "calibration peak_fraction 0.85: brightest pixel (DN)");
    sc_image_free(&cal);
    sc_scene_free(&s);
    /* Lobes at 85 %: the brightest pixel farther than 12 px from the source reads 850 e-,
     * and with saturation named the DC spot clips at the full well. */
    load_scene_text(STAR_SCENE(", \"full_well_e\": 1000, \"effects\": [\"saturation\"]", "", "", SQUARE_WAVE,
                               ", \"calibration\": {\"lobe_peak_fraction\": 0.85}"), &s);
    CHECK(sc_simulate_calibration(&s, NULL, &cal, NULL, &err) == SC_OK, "%s", err.message);
    double lobe = 0;
    for (size_t j = 0; j < cal.height; j++)
        for (size_t i = 0; i < cal.width; i++)
            if (hypot((double)i - 100.3, (double)j - 74.6) > 12)
                lobe = fmax(lobe, cal.data[j * cal.width + i]);
    CHECK_NEAR(lobe, 850.0, 1e-3, "calibration lobe_peak_fraction 0.85: brightest lobe pixel (e-)");
    CHECK_NEAR(image_max(&cal), 1000.0, 1e-9, "calibration: the DC spot saturates at the full well");
    sc_image_free(&cal);
    sc_scene_free(&s);
    /* Averaging 16 exposures of a flat 1000 e- field with 5 e- read noise: per-pixel
     * variance (1000 + 25) / 16; over 300x300 pixels its sigma is 0.3: tolerance 5 sigma. */
    load_scene_text("{\"sensor\": {\"width\": 300, \"height\": 300, \"read_noise_e\": 5,"
                    "\"effects\": [\"shot_noise\", \"read_noise\"]},"
                    "\"optics\": {\"psf\": \"point\"}, \"rotation\": {\"rpm\": 100, \"exposure\": \"1ms\"},"
                    "\"background_e\": 1000, \"calibration\": {\"frames_averaged\": 16},"
                    "\"sources\": [{\"position\": [10, 10], \"photons\": 0}]}", &s);
    CHECK(sc_simulate_calibration(&s, NULL, &cal, NULL, &err) == SC_OK, "%s", err.message);
    size_t n = cal.width * cal.height;
    double mean = image_sum(&cal) / (double)n, s2 = 0;
    for (size_t i = 0; i < n; i++)
        s2 += (cal.data[i] - mean) * (cal.data[i] - mean);
    CHECK_NEAR(mean, 1000.0, 0.1, "averaged calibration: mean");
    CHECK_NEAR(s2 / (double)(n - 1), 1025.0 / 16, 1.5, "averaged calibration: variance of 16 averaged exposures");
    sc_image_free(&cal);
    sc_scene_free(&s);
}

static void test_text(void)
{
    /* "TEST" in the 5x7 font with 1 px dots at an integer position: 11 + 18 + 15 + 11 = 55
     * lit pixels in the truth video, and all the light in the frame. */
    sc_scene s;
    sc_error err = {0};
    load_scene_text("{\"sensor\": {\"width\": 200, \"height\": 150},"
                    "\"optics\": {\"psf\": \"star\", \"radius_px\": 30}, \"video_frames\": 2,"
                    "\"rotation\": {\"rpm\": 15000, \"exposure\": \"0.95ms\"},"
                    "\"sources\": [{\"type\": \"text\", \"text\": \"Test\", \"dot_px\": 1,"
                    "\"position\": [100, 75], \"photons\": 1e5}]}", &s);
    sc_image f = render_scene(&s, 1, NULL);
    CHECK_NEAR(image_sum(&f) / 1e5, 1.0, 1e-6, "text: frame sum / photons");
    sc_image_free(&f);
    CHECK(sc_simulate_write_truth(&s, NULL, "/tmp/spincam-test-text.json", &err) == SC_OK, "%s", err.message);
    sc_image page;
    CHECK(sc_image_read("/tmp/spincam-test-text.video.tif", NULL, 0, &page, &err) == SC_OK, "%s", err.message);
    size_t lit = 0;
    for (size_t i = 0; i < page.width * page.height; i++)
        lit += page.data[i] > 0;
    CHECK(lit == 55, "TEST has 55 lit dots, got %zu", lit);
    /* The T's top-left dot: column 100 - 11, row 75 - 3. */
    CHECK(page.data[72 * page.width + 89] > 0, "the first dot of the T at (89, 72)");
    sc_image_free(&page);
    remove("/tmp/spincam-test-text.json");
    remove("/tmp/spincam-test-text.video.tif");
    sc_scene_free(&s);
}

static void test_extended(void)
{
    /* A sprite: its pixels are point sources; on the sensor, all its light lands. */
    sc_image sprite;
    sc_error err = {0};
    CHECK(sc_image_alloc(&sprite, 5, 4, &err) == SC_OK, "sprite alloc");
    for (size_t i = 0; i < 20; i++)
        sprite.data[i] = (float)(i % 3);
    CHECK(sc_image_write("/tmp/spincam-test-sprite.tif", &sprite, 1, SC_SAMPLE_FLOAT32, &err) == SC_OK, "%s", err.message);
    sc_image_free(&sprite);
    sc_image a = render_text(
        "{\"sensor\": {\"width\": 200, \"height\": 150},"
        "\"optics\": {\"psf\": \"star\", \"radius_px\": 30},"
        "\"rotation\": {\"rpm\": 15000, \"exposure\": \"0.95ms\"},"
        "\"sources\": [{\"type\": \"sprite\", \"image\": \"/tmp/spincam-test-sprite.tif\", \"photons\": 1e5,"
        "\"path\": {\"type\": \"linear\", \"start\": [90, 70], \"velocity_px_s\": [20000, 0]}}]}", 1, NULL);
    CHECK_NEAR(image_sum(&a) / 1e5, 1.0, 1e-6, "moving sprite: frame sum / photons");
    sc_image_free(&a);
    remove("/tmp/spincam-test-sprite.tif");

    /* A measured PSF from the stationary image of the star scene: efficiency 0.5 of it lands. */
    sc_scene s;
    load_scene_text(STAR_SCENE("", "", "", SQUARE_WAVE, ""), &s);
    sc_image cal;
    CHECK(sc_simulate_calibration(&s, NULL, &cal, NULL, &err) == SC_OK, "%s", err.message);
    CHECK_NEAR(image_sum(&cal) / (1e6 * 0.3), 1.0, 1e-6, "calibration image: sum / (photons x mean level)");
    CHECK(sc_image_write("/tmp/spincam-test-mpsf.tif", &cal, 1, SC_SAMPLE_FLOAT32, &err) == SC_OK, "%s", err.message);
    sc_image_free(&cal);
    sc_scene_free(&s);
    sc_image m = render_text(
        "{\"sensor\": {\"width\": 200, \"height\": 150},"
        "\"optics\": {\"psf\": \"measured\", \"file\": \"/tmp/spincam-test-mpsf.tif\", \"threshold\": 0,"
        "\"centre\": [100.3, 74.6], \"efficiency\": 0.5},"
        "\"rotation\": {\"rpm\": 15000, \"exposure\": \"0.95ms\"},"
        "\"sources\": [{\"position\": [99, 77], \"photons\": 1e6}]}", 1, NULL);
    CHECK_NEAR(image_sum(&m) / 0.5e6, 1.0, 1e-6, "measured PSF: frame sum / (photons x efficiency)");
    sc_image_free(&m);
    remove("/tmp/spincam-test-mpsf.tif");

    /* The truth video of a bouncing disk: 16 pages holding all its light, page k centred
     * on the path position at the page's middle time. */
    load_scene_text("{\"sensor\": {\"width\": 256, \"height\": 192},"
                    "\"optics\": {\"psf\": \"star\", \"radius_px\": 30},"
                    "\"rotation\": {\"rpm\": 15000, \"exposure\": \"0.95ms\"}, \"video_frames\": 16,"
                    "\"sources\": [{\"type\": \"disk\", \"radius_px\": 5, \"photons\": 1e6,"
                    "\"waveform\": {\"type\": \"sine\", \"frequency\": \"3kHz\", \"depth\": 0.5},"
                    "\"path\": {\"type\": \"bounce\", \"start\": [90, 70], \"velocity_px_s\": [90000, 60000],"
                    "\"box\": [70, 60, 186, 132]}}]}", &s);
    CHECK(sc_simulate_write_truth(&s, NULL, "/tmp/spincam-test-truth.json", &err) == SC_OK, "%s", err.message);
    sc_image *pages = NULL;
    size_t count = 0;
    CHECK(sc_image_read_all("/tmp/spincam-test-truth.video.tif", NULL, &pages, &count, &err) == SC_OK, "%s", err.message);
    CHECK(count == 16, "truth video pages: %zu", count);
    double total = 0, E = 0.95e-3;
    for (size_t k = 0; k < count; k++) {
        total += image_sum(&pages[k]);
        double cx, cy, px, py, t = (k + 0.5) * E / 16;
        sc_path_position(&s.sources[0].path, t, &px, &py);
        centroid(&pages[k], px, py, 8, &cx, &cy);
        CHECK(hypot(cx - px, cy - py) < 0.05, "page %zu centroid (%g, %g) vs path (%g, %g)", k, cx, cy, px, py);
        sc_image_free(&pages[k]);
    }
    free(pages);
    double want = 1e6 * sc_waveform_integral(&s.sources[0].waveform, 0, E) / E;
    CHECK_NEAR(total / want, 1.0, 1e-6, "truth video: total / (photons x mean level)");
    /* written as the reconstructed videos are: no floating-point predictor (readers
     * without extra codecs, e.g. Debian's python3-tifffile, cannot undo it) */
    TIFF *tif = TIFFOpen("/tmp/spincam-test-truth.video.tif", "r");
    CHECK(tif != NULL, "libtiff cannot open the truth video");
    if (tif) {
        uint16_t pred = 0, comp = 0;
        TIFFGetFieldDefaulted(tif, TIFFTAG_PREDICTOR, &pred);
        TIFFGetFieldDefaulted(tif, TIFFTAG_COMPRESSION, &comp);
        CHECK(pred == PREDICTOR_NONE, "truth video predictor %u, want none", pred);
        CHECK(comp == COMPRESSION_ADOBE_DEFLATE, "truth video compression %u, want deflate", comp);
        TIFFClose(tif);
    }
    remove("/tmp/spincam-test-truth.json");
    remove("/tmp/spincam-test-truth.video.tif");
    sc_scene_free(&s);
}

int main(void)
{
    test_extended();
    test_text();
    test_calibration();
    test_energy();
    test_rotation_convention();
    test_discrete_model();
    test_determinism();
    test_noise_statistics();
    test_opt_in();
    test_convergence();
    return test_report("test_simulate");
}
