/* The library's input consistency checks (issue 13) on frames of the independent star-PSF
 * model: each refusal on the mistake it names, and silence on the consistent input next
 * to it. Tolerances come from the model's own geometry (lobe widths, sweep), never from
 * the code under test. */
#include <spincam/consistency.h>
#include <spincam/solve1d.h>

#include <gsl/gsl_randist.h>
#include <gsl/gsl_rng.h>

#include "synth_star.h"
#include "testutil.h"

static double steady_wave(double t, const void *a)
{
    (void)t;
    (void)a;
    return 1.0;
}

typedef struct square_arg {
    double period, duty;
} square_arg;

/* On for the first duty of each period, starting on at t = 0. */
static double square_wave(double t, const void *a)
{
    const square_arg *s = a;
    double ph = t / s->period;
    return ph - floor(ph) < s->duty ? 1.0 : 0.0;
}

/* radius 150 px, radial sigma 2.5 px, tangential 1.2 px, DC 40x the lobe peak */
static const synth_star STAR = {401, 401, 200.3, 199.6, 150, 2.5, 1.2, 40, 1.0, 4};
static const double E = 1e-3;
static gsl_rng *rng;

/* Read noise well under the arcs' level (an arc pixel of an 85 deg sweep is ~0.01). */
static void add_noise(sc_image *img)
{
    for (size_t i = 0; i < img->width * img->height; i++)
        img->data[i] += (float)gsl_ran_gaussian(rng, 2e-4);
}

static sc_image stationary_image(const synth_star *s)
{
    sc_image img;
    sc_image_alloc(&img, s->w, s->h, NULL);
    synth_expose(&img, s, 0.0, 0.0, 1, 1.0, 1, steady_wave, NULL);
    add_noise(&img);
    return img;
}

/* Grating at theta0, turning w deg/s ccw over the exposure e. */
static sc_image swept_frame(const synth_star *s, double theta0, double w, double e, synth_wave wave,
                            const void *arg)
{
    sc_image img;
    sc_image_alloc(&img, s->w, s->h, NULL);
    size_t nsub = (size_t)(16.0 * w * e / (180.0 / M_PI / s->radius)) + 16;
    synth_expose(&img, s, theta0, w, 1, e, nsub, wave, arg);
    add_noise(&img);
    return img;
}

static sc_rotation rotation(double w, double e)
{
    sc_rotation r = {w / 6.0, e, SC_CCW, 0, 0};
    return r;
}

static sc_status recover(const sc_image *f, const sc_calibration *cal, double x, double y,
                         const sc_rotation *rot, int start_given, sc_signal *s, sc_error *err)
{
    sc_recover_options o;
    sc_recover_options_init(&o);
    o.method = SC_METHOD_DIRECT;
    o.start_angle_given = start_given;
    sc_status st = sc_recover_signal(f, cal, x, y, rot, &o, s, err);
    return st;
}

static int has_note(const sc_signal *s, const char *text)
{
    for (size_t i = 0; i < s->notes.count; i++)
        if (strstr(s->notes.items[i], text))
            return 1;
    return 0;
}

/* The arc a message names ("span A deg") is the model's within 1 deg (the lobe's angular
 * blur, 2.355 x 1.2 px at 150 px = 1.1 deg, shifts each end by under half of it). */
static int arc_near(const char *msg, double want)
{
    const char *p = strstr(msg, "span ");
    double a;
    return p && sscanf(p + 5, "%lf", &a) == 1 && fabs(a - want) <= 1.0;
}

/* Item 1: a calibration must be stationary; a frame of stationary lobes is a calibration. */
static void test_stationary(const sc_calibration *cal)
{
    sc_error err;
    sc_lobe_shape sh;
    sc_lobe_shape_measure(&cal->psfs[0], &sh);
    /* the model's lobe: radial FWHM 2.355 x 2.5 px, tangential 2.355 x 1.2 px (+- a
     * sample and the bilinear blur) */
    CHECK(sh.judged, "stationary lobe judged");
    CHECK_NEAR(sh.radial_fwhm_px, 2.3548 * 2.5, 1.0, "radial FWHM of the calibrated lobe");
    CHECK_NEAR(sh.lit_arc_px, 2.3548 * 1.2, 1.0, "lit arc of the calibrated lobe");
    CHECK(sc_calibration_check_stationary(cal, "cal.tif", &err) == SC_OK, "stationary calibration refused: %s",
          err.message);

    /* a frame taken while the grating spun, steady or flickering, is refused as calibration */
    square_arg sq = {0.1e-3, 0.5};
    for (int k = 0; k < 2; k++) {
        sc_image f = swept_frame(&STAR, -40, 85000, E, k ? square_wave : steady_wave, &sq);
        sc_calibration bad;
        sc_status st = sc_calibrate(&f, NULL, "frame.tif", NULL, &bad, &err);
        CHECK(st == SC_ERR_INVALID && strstr(err.message, "frame.tif looks like a frame taken while the grating spun"),
              "swept frame (%s) as calibration: %d %s", k ? "flickering" : "steady", st, st ? err.message : "accepted");
        if (!st)
            sc_calibration_free(&bad);
        sc_image_free(&f);
    }

    /* the calibration image given as the frame: its lobes are stationary */
    sc_image still = stationary_image(&STAR);
    sc_rotation rot = rotation(85000, E);
    sc_signal s;
    sc_status st = recover(&still, cal, STAR.cx, STAR.cy, &rot, 0, &s, &err);
    CHECK(st == SC_ERR_INVALID && strstr(err.message, "looks like a calibration image"),
          "stationary frame: %d %s", st, st ? err.message : "accepted");
    if (!st)
        sc_signal_free(&s);
    sc_image_free(&still);
}

/* Item 2: the lit arc against rpm x exposure. */
static void test_sweep(const sc_calibration *cal)
{
    sc_error err;
    sc_signal s;
    const double w = 60000; /* 60 deg over the 1 ms exposure */
    sc_image f = swept_frame(&STAR, -30, w, E, steady_wave, NULL);
    sc_rotation ok = rotation(w, E);
    sc_status st = recover(&f, cal, STAR.cx, STAR.cy, &ok, 0, &s, &err);
    CHECK(st == SC_OK, "consistent sweep refused: %s", err.message);
    if (!st)
        sc_signal_free(&s);
    /* a motor 2 % off its nominal speed is within the 3 % allowance */
    sc_rotation drift = rotation(1.02 * w, E);
    st = recover(&f, cal, STAR.cx, STAR.cy, &drift, 0, &s, &err);
    CHECK(st == SC_OK, "2 %% speed drift refused: %s", err.message);
    if (!st)
        sc_signal_free(&s);
    /* options sweeping 75 deg (arc shorter than the sweep, light steady) */
    sc_rotation fast = rotation(1.25 * w, E);
    st = recover(&f, cal, STAR.cx, STAR.cy, &fast, 0, &s, &err);
    CHECK(st == SC_ERR_INVALID && strstr(err.message, "sweep 75 deg") && arc_near(err.message, 60.0),
          "sweep 75 deg on a 60 deg arc: %d %s", st, st ? err.message : "accepted");
    if (!st)
        sc_signal_free(&s);
    /* ... unless the start angle is given (the light may be off for part of it) */
    st = recover(&f, cal, STAR.cx, STAR.cy, &fast, 1, &s, &err);
    CHECK(st == SC_OK, "given start angle, short arc refused: %s", err.message);
    if (!st)
        sc_signal_free(&s);
    /* options sweeping 48 deg (the arc is longer than they allow) */
    sc_rotation slow = rotation(0.8 * w, E);
    st = recover(&f, cal, STAR.cx, STAR.cy, &slow, 0, &s, &err);
    CHECK(st == SC_ERR_INVALID && strstr(err.message, "sweep 48 deg") && arc_near(err.message, 60.0),
          "sweep 48 deg on a 60 deg arc: %d %s", st, st ? err.message : "accepted");
    if (!st)
        sc_signal_free(&s);
    sc_image_free(&f);

    /* A flickering light off at the end of the exposure: the arc is one off phase short
     * (45 of 60 deg), which its off phases inside the arc explain: no refusal. */
    square_arg sq = {0.5e-3, 0.5};
    f = swept_frame(&STAR, -30, w, E, square_wave, &sq);
    st = recover(&f, cal, STAR.cx, STAR.cy, &ok, 0, &s, &err);
    CHECK(st == SC_OK, "flicker off at the end refused: %s", err.message);
    if (!st)
        sc_signal_free(&s);
    sc_image_free(&f);

    /* A sweep past the 90 deg period: refused with the largest exposure that fits. */
    const double w100 = 100000;
    f = swept_frame(&STAR, -40, w100, E, steady_wave, NULL);
    sc_rotation over = rotation(w100, E);
    char want[64];
    snprintf(want, sizeof want, "largest exposure that fits is %.4g ms", 90.0 / w100 * 1e3);
    st = recover(&f, cal, STAR.cx, STAR.cy, &over, 0, &s, &err);
    CHECK(st == SC_ERR_INVALID && strstr(err.message, "past the PSF's 90 deg period") && strstr(err.message, want),
          "100 deg sweep: %d %s (want '%s')", st, st ? err.message : "accepted", want);
    if (!st)
        sc_signal_free(&s);
    sc_image_free(&f);
}

/* Item 3: --source snaps to the DC spot within a few px; nothing there is an error. */
static void test_snap(const sc_calibration *cal)
{
    sc_error err;
    sc_signal s;
    const double w = 85000;
    sc_image f = swept_frame(&STAR, -40, w, E, steady_wave, NULL);
    sc_rotation rot = rotation(w, E);
    sc_status st = recover(&f, cal, STAR.cx, STAR.cy, &rot, 0, &s, &err);
    CHECK(st == SC_OK && !has_note(&s, "was moved"), "exact position: %s", st ? err.message : "moved");
    if (!st)
        sc_signal_free(&s);
    st = recover(&f, cal, STAR.cx + 5, STAR.cy, &rot, 0, &s, &err);
    CHECK(st == SC_OK, "5 px off: %s", err.message);
    if (!st) {
        CHECK(has_note(&s, "was moved 5.0 px to the DC spot"), "5 px off: no note of the move");
        /* the DC spot's centroid: within a tenth of a pixel of the model's centre */
        CHECK_NEAR(s.x, STAR.cx, 0.1, "snapped x");
        CHECK_NEAR(s.y, STAR.cy, 0.1, "snapped y");
        sc_signal_free(&s);
    }
    st = recover(&f, cal, 50, 50, &rot, 0, &s, &err);
    CHECK(st == SC_ERR_NODATA && strstr(err.message, "no source at (50.0, 50.0)"), "empty sky: %d %s", st,
          st ? err.message : "accepted");
    if (!st)
        sc_signal_free(&s);
    st = recover(&f, cal, STAR.cx + 30, STAR.cy, &rot, 0, &s, &err);
    CHECK(st == SC_ERR_NODATA && strstr(err.message, "no source at (230.3, 199.6)") &&
              strstr(err.message, "nearest source in the frame is at (200.3, 199.6), 30 px away"),
          "30 px off: %d %s", st, st ? err.message : "accepted");
    if (!st)
        sc_signal_free(&s);
    sc_image_free(&f);
}

/* Item 4: frame size and lobe radius. */
static void test_size_and_radius(const sc_calibration *cal)
{
    sc_error err;
    sc_image small;
    sc_image_alloc(&small, 400, 401, NULL);
    CHECK(sc_calibration_check_frame_size(cal, &small, &err) == SC_ERR_INVALID &&
              strstr(err.message, "the frame is 400x401 but the calibration image is 401x401"),
          "smaller frame: %s", err.message);
    sc_image same;
    sc_image_alloc(&same, 401, 401, NULL);
    CHECK(sc_calibration_check_frame_size(cal, &same, &err) == SC_OK, "same size refused: %s", err.message);
    /* a one-source calibration crop (DESIGN.md) serves a larger frame; two sources do not */
    sc_calibration crop = *cal;
    crop.image_width = crop.image_height = 320;
    CHECK(sc_calibration_check_frame_size(&crop, &same, &err) == SC_OK, "one-source crop refused: %s", err.message);
    sc_psf two[2] = {cal->psfs[0], cal->psfs[0]};
    crop.psfs = two;
    crop.count = 2;
    CHECK(sc_calibration_check_frame_size(&crop, &same, &err) == SC_ERR_INVALID, "two-source crop accepted");
    sc_rotation rot = rotation(85000, E);
    sc_signal s;
    sc_status st = sc_recover_signal(&small, cal, STAR.cx, STAR.cy, &rot, NULL, &s, &err);
    CHECK(st == SC_ERR_INVALID && strstr(err.message, "400x401"), "recover on a smaller frame: %d", st);
    if (!st)
        sc_signal_free(&s);
    sc_image_free(&small);
    sc_image_free(&same);

    /* Tolerance: half the radial FWHM (2.355 x 2.5 px) + 1.5 px. */
    double tol = sc_lobe_radius_tolerance_px(&cal->psfs[0]);
    CHECK_NEAR(tol, 0.5 * 2.3548 * 2.5 + 1.5, 0.5, "radius tolerance");
    CHECK(sc_lobe_radius_check(150, 151, tol, &err) == SC_OK, "1 px off refused");
    CHECK(sc_lobe_radius_check(150, 165, tol, &err) == SC_ERR_INVALID &&
              strstr(err.message, "other lens or other colour") && strstr(err.message, "165.0 px") &&
              strstr(err.message, "150.0 px"),
          "10 %% off: %s", err.message);
    CHECK(sc_lobe_radius_check(150, 0, tol, &err) == SC_ERR_INVALID && strstr(err.message, "no lobe ring"),
          "no ring: %s", err.message);

    /* End to end: frames of lenses 1 px and 10 % longer than the calibration's. */
    const double radii[] = {151, 150 + tol + 2.0, 165};
    for (size_t k = 0; k < 3; k++) {
        synth_star other = STAR;
        other.radius = radii[k];
        sc_image f = swept_frame(&other, -40, 85000, E, steady_wave, NULL);
        st = recover(&f, cal, STAR.cx, STAR.cy, &rot, 0, &s, &err);
        if (k == 0) {
            CHECK(st == SC_OK, "radius 151 refused: %s", err.message);
        } else {
            CHECK(st == SC_ERR_INVALID && strstr(err.message, "the lobe radius does not match"),
                  "radius %.1f: %d %s", radii[k], st, st ? err.message : "accepted");
        }
        if (!st)
            sc_signal_free(&s);
        sc_image_free(&f);
    }
}

/* The recovery's notes next to the checks: each produced where it applies, absent where
 * it does not (item 5). */
static void test_recovery_notes(const sc_calibration *cal)
{
    sc_error err;
    sc_signal s;
    const double w = 60000;
    sc_image f = swept_frame(&STAR, -30, w, E, steady_wave, NULL);
    sc_rotation ok = rotation(w, E), slow = rotation(0.98 * w, E);
    sc_status st = recover(&f, cal, STAR.cx, STAR.cy, &ok, 0, &s, &err);
    CHECK(st == SC_OK, "%s", err.message);
    if (!st) {
        CHECK(!has_note(&s, "faster on average") && !has_note(&s, "ambiguous") && !has_note(&s, "leave the sensor") &&
                  !has_note(&s, "no lit arc"),
              "consistent steady frame: a note: %s", s.notes.count ? s.notes.items[0] : "");
        sc_signal_free(&s);
    }
    /* a motor 2 % faster than --rpm says: the measured arc is used, and said so */
    st = recover(&f, cal, STAR.cx, STAR.cy, &slow, 0, &s, &err);
    CHECK(st == SC_OK, "%s", err.message);
    if (!st) {
        CHECK(has_note(&s, "faster on average"), "2 %% faster motor: no note");
        sc_signal_free(&s);
    }
    sc_image_free(&f);
    /* off phases as long as the gap between the sweep's ends (85 deg sweep, 5 deg gap;
     * 7.6 deg off phases): the start is ambiguous by darkness, but the PSF period's time
     * (1.059 ms) holds 5.88 periods of the square, so a wrong cut would splice the record
     * with a jump of 0.33 periods: the record's periodicity finds the start (issue 12),
     * within the room the gap has in its dark run, and says so */
    square_arg sq = {0.18e-3, 0.5};
    f = swept_frame(&STAR, -40, 85000, E, square_wave, &sq);
    sc_rotation r85 = rotation(85000, E);
    st = recover(&f, cal, STAR.cx, STAR.cy, &r85, 0, &s, &err);
    CHECK(st == SC_OK, "long off phases: %s", err.message);
    if (!st) {
        CHECK(s.start_search.cuts >= 2 && s.start_search.found, "long off phases: %zu cuts, found %d",
              s.start_search.cuts, s.start_search.found);
        CHECK(has_note(&s, "start angle was found by the record's continuity") &&
                  !has_note(&s, "start angle is ambiguous"),
              "long off phases: no note on the start found");
        CHECK(fabs(s.start_angle_deg - -40.0) <= s.start_search.halfwidth_deg + 1.0,
              "long off phases: start %.2f deg, true -40 (room +-%.2f)", s.start_angle_deg,
              s.start_search.halfwidth_deg);
        sc_signal_free(&s);
    }
    sc_image_free(&f);
    /* a square of 4.722 kHz: the PSF period's time holds exactly 5 periods, so every cut leaves the same record: not found, and said so */
    square_arg sq5 = {90.0 / 85000 / 5.0, 0.5};
    f = swept_frame(&STAR, -40, 85000, E, square_wave, &sq5);
    st = recover(&f, cal, STAR.cx, STAR.cy, &r85, 0, &s, &err);
    CHECK(st == SC_OK, "whole periods per PSF period: %s", err.message);
    if (!st) {
        CHECK(s.start_search.cuts >= 2 && !s.start_search.found && s.start_search.alternatives >= 1,
              "whole periods per PSF period: %zu cuts, found %d, %zu alternatives", s.start_search.cuts,
              s.start_search.found, s.start_search.alternatives);
        CHECK(has_note(&s, "start angle is ambiguous") && has_note(&s, "fits about as well"),
              "whole periods per PSF period: no note that the start is ambiguous");
        sc_signal_free(&s);
    }
    sc_image_free(&f);
    /* a DC spot without lobes: no report for it (it was "no lit arc stands out") */
    synth_star bare = STAR;
    bare.lobe_gain = 0;
    f = swept_frame(&bare, -40, 85000, E, steady_wave, NULL);
    st = recover(&f, cal, STAR.cx, STAR.cy, &r85, 0, &s, &err);
    CHECK(st != SC_OK && strstr(err.message, "no lobe ring"), "DC spot without lobes: %d %s", st,
          st ? err.message : "accepted");
    if (!st)
        sc_signal_free(&s);
    sc_image_free(&f);
}

int main(void)
{
    rng = gsl_rng_alloc(gsl_rng_mt19937);
    gsl_rng_set(rng, 13);
    sc_image img = stationary_image(&STAR);
    sc_calibration cal;
    sc_error err;
    sc_status st = sc_calibrate(&img, NULL, "cal.tif", NULL, &cal, &err);
    sc_image_free(&img);
    CHECK(st == SC_OK, "calibration: %s", err.message);
    if (st)
        return test_report("test_consistency");
    test_stationary(&cal);
    test_sweep(&cal);
    test_snap(&cal);
    test_size_and_radius(&cal);
    test_recovery_notes(&cal);
    sc_calibration_free(&cal);
    gsl_rng_free(rng);
    return test_report("test_consistency");
}
