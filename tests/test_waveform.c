/* Waveforms: exact box integrals against fine quadrature, and the truth's flicker
 * metrics against their closed forms. */
#include "sim_testutil.h"
#include "testutil.h"

#include <math.h>

/* A scene holding one source with the given waveform (the waveform is what is tested). */
static void load_wave(const char *wave, sc_scene *s)
{
    char text[4096];
    snprintf(text, sizeof text,
             "{\"sensor\": {\"width\": 10, \"height\": 10}, \"optics\": {\"psf\": \"point\"},"
             "\"rotation\": {\"rpm\": 100, \"exposure\": \"10ms\"},"
             "\"sources\": [{\"position\": [5, 5], \"photons\": 1, \"waveform\": %s}]}", wave);
    load_scene_text(text, s);
}

static double midpoint(const sc_waveform *w, double a, double b, int n)
{
    double s = 0, h = (b - a) / n;
    for (int i = 0; i < n; i++)
        s += sc_waveform_value(w, a + (i + 0.5) * h);
    return s * h;
}

static void test_integrals(void)
{
    static const char *const waves[] = {
        "{\"type\": \"sine\", \"frequency\": \"1.3kHz\", \"depth\": 0.4, \"mean\": 2, \"phase_cycles\": 0.2}",
        "{\"type\": \"square\", \"frequency\": \"2.7kHz\", \"duty\": 0.35, \"low\": 0.1, \"high\": 1.5, \"phase_cycles\": 0.3}",
        "{\"type\": \"mains\", \"line_frequency\": \"50Hz\", \"floor\": 0.2, \"phase_cycles\": 0.1}",
        "{\"type\": \"table\", \"t_s\": [0, 0.001, 0.003, 0.004], \"values\": [0, 2, 1, 0], \"periodic\": true}",
        "{\"type\": \"table\", \"t_s\": [0.001, 0.002, 0.004, 0.005, 0.007], \"values\": [1, 3, 0, 2, 1], \"interpolation\": \"steffen\"}",
        "{\"type\": \"strobe\", \"flashes\": [[0.001, 0.0002], [0.005, 0.001]], \"high\": 3}",
        "{\"type\": \"sum\", \"terms\": [{\"type\": \"dc\", \"level\": 1}, {\"type\": \"sine\", \"frequency\": 500, \"depth\": 1, \"mean\": 0.5}]}",
    };
    /* Windows that start and end mid-period, across edges and table ends. */
    static const double win[][2] = {{0, 0.01}, {0.00037, 0.00291}, {0.0041, 0.0049}, {0.0093, 0.0123}};
    for (size_t k = 0; k < sizeof waves / sizeof waves[0]; k++) {
        sc_scene s;
        load_wave(waves[k], &s);
        for (size_t j = 0; j < 4; j++) {
            double a = win[j][0], b = win[j][1];
            double exact = sc_waveform_integral(&s.sources[0].waveform, a, b);
            double num = midpoint(&s.sources[0].waveform, a, b, 2000000);
            /* The midpoint rule's error at a jump is below h times the jump: 1e-8 here. */
            CHECK_NEAR(exact, num, 1e-8 + 1e-7 * fabs(num), waves[k]);
        }
        sc_scene_free(&s);
    }
}

static void test_metrics(void)
{
    sc_scene s;
    sc_wave_metrics m;
    load_wave("{\"type\": \"square\", \"frequency\": \"1kHz\", \"duty\": 0.3}", &s);
    sc_waveform_metrics(&s.sources[0].waveform, 0.01, &m);
    CHECK_NEAR(m.percent_flicker, 100, 1e-9, "square 0/1: percent flicker");
    CHECK_NEAR(m.flicker_index, 0.7, 1e-9, "square 0/1: flicker index = 1 - duty");
    CHECK_NEAR(m.fundamental_hz, 1000, 1e-9, "square: fundamental");
    CHECK_NEAR(m.duty, 0.3, 1e-12, "square: duty");
    sc_scene_free(&s);

    /* Sine of depth d: percent flicker 100 d, flicker index d / pi. */
    load_wave("{\"type\": \"sine\", \"frequency\": \"1kHz\", \"depth\": 0.3, \"mean\": 5}", &s);
    sc_waveform_metrics(&s.sources[0].waveform, 0.01, &m);
    CHECK_NEAR(m.percent_flicker, 30, 1e-9, "sine: percent flicker");
    CHECK_NEAR(m.flicker_index, 0.3 / M_PI, 1e-4, "sine: flicker index = depth / pi");
    CHECK_NEAR(m.mean, 5, 1e-9, "sine: mean");
    sc_scene_free(&s);

    /* Rectified mains |sin|: 100 % flicker at twice the line; with a = asin(2/pi) the
     * flicker index is cos(a) - (pi - 2a) / pi. */
    load_wave("{\"type\": \"mains\", \"line_frequency\": \"60Hz\"}", &s);
    sc_waveform_metrics(&s.sources[0].waveform, 0.05, &m);
    double a = asin(2 / M_PI);
    CHECK_NEAR(m.fundamental_hz, 120, 1e-9, "mains: fundamental at twice the line");
    CHECK_NEAR(m.percent_flicker, 100, 1e-6, "mains: percent flicker");
    CHECK_NEAR(m.flicker_index, cos(a) - (M_PI - 2 * a) / M_PI, 1e-4, "mains: flicker index");
    CHECK_NEAR(m.mean, 2 / M_PI, 1e-6, "mains: mean");
    sc_scene_free(&s);

    /* A sum of a 100 Hz and a 150 Hz term repeats at 50 Hz. */
    load_wave("{\"type\": \"sum\", \"terms\": [{\"type\": \"sine\", \"frequency\": 100, \"depth\": 0.5},"
              "{\"type\": \"square\", \"frequency\": 150, \"duty\": 0.5}]}", &s);
    CHECK_NEAR(sc_waveform_fundamental_hz(&s.sources[0].waveform), 50, 1e-6, "sum: common fundamental");
    sc_scene_free(&s);
}

int main(void)
{
    test_integrals();
    test_metrics();
    return test_report("test_waveform");
}
