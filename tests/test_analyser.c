/* The analyser object: presets, the checks it makes at creation, one analyser reused over
 * frames (the same answer as a fresh one, bit for bit), the lobes' saturation guard, the
 * reference source, and concurrent runs on one analyser. Frames come from synth_star.h's
 * analytic star PSF, not from the library's own simulator. */
#include <spincam/analyser.h>

#include <pthread.h>

#include "synth_star.h"
#include "testutil.h"

typedef struct sine_arg {
    double f, depth, phase;
} sine_arg;

static double sine_wave(double t, const void *a)
{
    const sine_arg *s = a;
    return 1.0 + s->depth * sin(2 * M_PI * s->f * t + s->phase);
}

static double steady_wave(double t, const void *a)
{
    (void)t;
    (void)a;
    return 1.0;
}

static const synth_star STAR = {401, 401, 200.3, 199.6, 150, 2.5, 1.2, 40, 1.0, 4};
static const double W = 85000.0, E = 1e-3; /* 85 deg over 1 ms, ccw */

static sc_image make_frame(const sine_arg *sine)
{
    sc_image img;
    sc_image_alloc(&img, STAR.w, STAR.h, NULL);
    size_t nsub = (size_t)(16.0 * W * E / (180.0 / M_PI / STAR.radius)) + 16;
    synth_expose(&img, &STAR, -40.0, W, 1, E, nsub, sine_wave, sine);
    return img;
}

/* The frame as a 16-bit camera would give it (gain counts per unit), clipped at `clip`
 * counts when clip > 0. */
static void to_integer(sc_image *img, double gain, double clip)
{
    for (size_t i = 0; i < img->width * img->height; i++) {
        double v = floor(img->data[i] * gain + 0.5);
        img->data[i] = (float)(clip > 0 && v > clip ? clip : v);
    }
    img->is_float = 0;
    img->bits_per_sample = 16;
}

static void options(sc_analyser_options *o)
{
    sc_analyser_options_init(o);
    o->rotation.rpm = W / 6.0;
    o->rotation.exposure_s = E;
    o->rotation.direction = SC_CCW;
}

static int same_report(const sc_flicker_report *a, const sc_flicker_report *b)
{
    if (a->samples != b->samples)
        return 0;
    for (size_t i = 0; i < a->samples; i++)
        if (memcmp(&a->value[i], &b->value[i], sizeof(double)))
            return 0;
    return !memcmp(&a->fundamental.frequency_hz, &b->fundamental.frequency_hz, sizeof(double)) &&
           !memcmp(&a->percent_flicker.value, &b->percent_flicker.value, sizeof(double));
}

static void test_presets(const sc_calibration *cal)
{
    sc_analyser_options o;
    sc_analyser *an;
    sc_error err;
    options(&o);
    o.accuracy = SC_ACCURACY_FAST;
    CHECK(sc_analyser_new(cal, &o, &an, &err) == SC_OK, "fast: %s", err.message);
    if (an) {
        const sc_recover_options *ro = sc_analyser_recover_options(an);
        CHECK(ro->method == SC_METHOD_TV && ro->samples == 512 && ro->max_iterations == 30,
              "fast preset: method %d, %zu samples, %zu iterations; want tv, 512, 30", (int)ro->method,
              ro->samples, ro->max_iterations);
        sc_analyser_free(an);
    }
    /* An explicit method and sample count win over the preset. */
    o.accuracy = SC_ACCURACY_BEST;
    o.method_given = 1;
    o.method = SC_METHOD_WIENER;
    o.samples = 300;
    CHECK(sc_analyser_new(cal, &o, &an, &err) == SC_OK, "best: %s", err.message);
    if (an) {
        const sc_recover_options *ro = sc_analyser_recover_options(an);
        CHECK(ro->method == SC_METHOD_WIENER && ro->samples == 300 && ro->max_iterations == 1000,
              "best + wiener + 300: method %d, %zu samples, %zu iterations", (int)ro->method, ro->samples,
              ro->max_iterations);
        sc_analyser_free(an);
    }
    sc_accuracy acc;
    CHECK(sc_accuracy_parse("balanced", &acc, NULL) == SC_OK && acc == SC_ACCURACY_BALANCED, "parse balanced");
    CHECK(sc_accuracy_parse("quick", &acc, &err) == SC_ERR_INVALID, "'quick' accepted");
    /* A sweep of 0.0085 deg moves the lobes (radius 150 px) by 0.02 px: refused, naming it. */
    options(&o);
    o.rotation.exposure_s = 1e-7;
    CHECK(sc_analyser_new(cal, &o, &an, &err) == SC_ERR_INVALID && !an, "a 0.02 px sweep accepted");
    CHECK_CONTAINS(err.message, "too little to recover a signal");
    options(&o);
    o.rpm_uncertainty = 0.7;
    CHECK(sc_analyser_new(cal, &o, &an, &err) == SC_ERR_INVALID && !an, "rpm uncertainty 70 %% accepted");
}

/* A calibration whose only source sits on the image border is refused, naming it. */
static void test_cut_off(const sc_calibration *cal)
{
    sc_calibration cut = *cal;
    sc_psf psf = cal->psfs[0];
    psf.x = 1.0;
    cut.psfs = &psf;
    sc_analyser_options o;
    sc_analyser *an;
    sc_error err;
    options(&o);
    o.calibration_name = "edge.json";
    CHECK(sc_analyser_new(&cut, &o, &an, &err) == SC_ERR_INVALID && !an, "a cut-off calibration accepted");
    CHECK_CONTAINS(err.message, "edge.json: every source is cut off by the image border");
}

/* A PSF of period 180 deg (a single-axis grating) is refused by the analyser and by the
 * recovery itself, not solved as if its lobes lay 90 deg apart. */
static void test_geometry(const sc_calibration *cal, const sc_image *frame)
{
    sc_calibration other = *cal;
    sc_psf psf = cal->psfs[0];
    psf.period_deg = 180;
    other.psfs = &psf;
    sc_analyser_options o;
    sc_analyser *an;
    sc_error err;
    options(&o);
    CHECK(sc_analyser_new(&other, &o, &an, &err) == SC_ERR_UNSUPPORTED && !an, "period 180 accepted");
    CHECK_CONTAINS(err.message, "period_deg is 180");
    sc_rotation rot = {W / 6.0, E, SC_CCW, 0, 0};
    sc_signal sig;
    CHECK(sc_recover_signal(frame, &other, STAR.cx, STAR.cy, &rot, NULL, &sig, &err) == SC_ERR_UNSUPPORTED,
          "the recovery accepted period 180");
    CHECK_CONTAINS(err.message, "calibration: period_deg is 180");
    double start, confidence;
    CHECK(sc_estimate_start_angle(frame, &other, STAR.cx, STAR.cy, &rot, NULL, &start, &confidence, &err) ==
              SC_ERR_UNSUPPORTED, "the start-angle estimate accepted period 180");
    CHECK_CONTAINS(err.message, "calibration: period_deg is 180");
    /* More lobes than the grating's four, filled by hand (the loader refuses them too). */
    psf.period_deg = 90;
    psf.lobe_count = 5;
    psf.lobe_angle_deg[4] = psf.lobe_angle_deg[0];
    CHECK(sc_analyser_new(&other, &o, &an, &err) == SC_ERR_UNSUPPORTED && !an, "5 lobes accepted");
    CHECK_CONTAINS(err.message, "5 lobes: a double-axis grating has 1 to 4");
    CHECK(sc_recover_signal(frame, &other, STAR.cx, STAR.cy, &rot, NULL, &sig, &err) == SC_ERR_UNSUPPORTED,
          "the recovery accepted 5 lobes");
    psf.lobe_count = cal->psfs[0].lobe_count;
    psf.period_deg = 90;
    psf.lobe_angle_deg[1] += 20;
    CHECK(sc_analyser_new(&other, &o, &an, &err) == SC_ERR_INVALID && !an, "a lobe 20 deg off accepted");
    CHECK_CONTAINS(err.message, "lobe k must lie k periods from lobe 0");
}

typedef struct job {
    sc_analyser *an;
    const sc_image *frame;
    sc_frame_reports out;
    sc_status st;
    sc_error err;
} job;

static void *run_job(void *arg)
{
    job *j = arg;
    j->st = sc_analyser_run(j->an, j->frame, "thread", &j->out, &j->err);
    return NULL;
}

int main(void)
{
    sc_error err;
    sc_image calimg;
    sc_image_alloc(&calimg, STAR.w, STAR.h, NULL);
    synth_expose(&calimg, &STAR, 0.0, 0.0, 1, 1.0, 1, steady_wave, NULL);
    sc_calibration cal;
    sc_status st = sc_calibrate(&calimg, NULL, "synthetic", NULL, &cal, &err);
    sc_image_free(&calimg);
    CHECK(st == SC_OK, "calibration: %s", err.message);
    if (st)
        return test_report("test_analyser");
    test_presets(&cal);
    test_cut_off(&cal);

    const sine_arg sa = {5000, 0.3, 0.7}, sb = {3100, 0.5, 2.0};
    sc_image fa = make_frame(&sa), fb = make_frame(&sb);
    test_geometry(&cal, &fa);
    sc_analyser_options o;
    options(&o);
    sc_analyser *an;
    CHECK(sc_analyser_new(&cal, &o, &an, &err) == SC_OK, "analyser: %s", err.message);
    if (!an)
        return test_report("test_analyser");

    /* One analyser, two frames, then the first again. Each is right (fundamental within
     * 2 %: ~85 samples over 1 ms; percent flicker = depth, within 3 points), and the
     * second run of frame A equals the first bit for bit. */
    sc_frame_reports ra, rb, ra2;
    CHECK(sc_analyser_run(an, &fa, "a", &ra, &err) == SC_OK, "frame a: %s", err.message);
    CHECK(sc_analyser_run(an, &fb, "b", &rb, &err) == SC_OK, "frame b: %s", err.message);
    CHECK(sc_analyser_run(an, &fa, "a", &ra2, &err) == SC_OK, "frame a again: %s", err.message);
    CHECK(ra.count == 1 && rb.count == 1 && ra2.count == 1 && !ra.failure_count,
          "sources analysed: %zu, %zu, %zu (want one each)", ra.count, rb.count, ra2.count);
    if (ra.count == 1 && rb.count == 1 && ra2.count == 1) {
        CHECK_NEAR(ra.reports[0].fundamental.frequency_hz, sa.f, 0.02 * sa.f, "frame a fundamental");
        CHECK_NEAR(rb.reports[0].fundamental.frequency_hz, sb.f, 0.02 * sb.f, "frame b fundamental");
        CHECK_NEAR(ra.reports[0].percent_flicker.value, 100 * sa.depth, 3.0, "frame a percent flicker");
        CHECK_NEAR(rb.reports[0].percent_flicker.value, 100 * sb.depth, 3.0, "frame b percent flicker");
        CHECK_NEAR(ra.reports[0].x, STAR.cx, 0.5, "frame a source x");
        CHECK(same_report(&ra.reports[0], &ra2.reports[0]), "frame a analysed twice gives two answers");
        /* The second run read the kernel rows the analyser kept from the first: the samples
         * are the library's plain recovery's (sc_recover_signal, no kept rows), bit for bit. */
        sc_recover_options ro = *sc_analyser_recover_options(an);
        sc_point at = {cal.psfs[0].x, cal.psfs[0].y};
        ro.others = &at;
        ro.n_others = 1;
        sc_signal sig;
        CHECK(sc_recover_signal(&fa, &cal, at.x, at.y, &o.rotation, &ro, &sig, &err) == SC_OK,
              "plain recovery: %s", err.message);
        CHECK(sig.n == ra2.reports[0].samples &&
                  !memcmp(sig.value, ra2.reports[0].value, sig.n * sizeof *sig.value),
              "the analyser's kept kernel rows change the samples (%zu against %zu)", sig.n,
              ra2.reports[0].samples);
        sc_signal_free(&sig);
        CHECK(ra.reports[0].saturated_pixels == 0, "float frame: %zu saturated pixels",
              ra.reports[0].saturated_pixels);
    }

    /* Concurrent runs on the one analyser give the single-threaded answers. */
    job ja = {an, &fa, {0}, SC_OK, {0}}, jb = {an, &fb, {0}, SC_OK, {0}};
    pthread_t ta, tb;
    int ca = pthread_create(&ta, NULL, run_job, &ja), cb = pthread_create(&tb, NULL, run_job, &jb);
    CHECK(ca == 0 && cb == 0, "cannot start two threads");
    if (ca == 0)
        pthread_join(ta, NULL);
    if (cb == 0)
        pthread_join(tb, NULL);
    CHECK(ja.st == SC_OK && jb.st == SC_OK, "threads: %s / %s", ja.err.message, jb.err.message);
    if (ja.out.count == 1 && jb.out.count == 1 && ra.count == 1 && rb.count == 1) {
        CHECK(same_report(&ja.out.reports[0], &ra.reports[0]), "thread 1 differs from the single-threaded run");
        CHECK(same_report(&jb.out.reports[0], &rb.reports[0]), "thread 2 differs from the single-threaded run");
    }
    sc_frame_reports_free(&ja.out);
    sc_frame_reports_free(&jb.out);
    sc_frame_reports_free(&ra);
    sc_frame_reports_free(&rb);
    sc_frame_reports_free(&ra2);

    /* Saturation: as a 16-bit frame it is analysed with no clipped pixel (its maximum is
     * the DC spot's single peak pixel); clipped below the lobes' peak, the guard counts the
     * clipped lobe pixels and the level metrics become n/a. */
    double lobe_peak = 0;
    for (size_t y = 0; y < fa.height; y++)
        for (size_t x = 0; x < fa.width; x++) {
            double r = hypot((double)x - STAR.cx, (double)y - STAR.cy);
            if (r > STAR.radius - 10 && r < STAR.radius + 10)
                lobe_peak = fmax(lobe_peak, fa.data[y * fa.width + x]);
        }
    double gain = 20000.0 / lobe_peak;
    sc_image fi, fc;
    sc_image_alloc(&fi, fa.width, fa.height, NULL);
    sc_image_alloc(&fc, fa.width, fa.height, NULL);
    memcpy(fi.data, fa.data, fa.width * fa.height * sizeof *fa.data);
    memcpy(fc.data, fa.data, fa.width * fa.height * sizeof *fa.data);
    to_integer(&fi, gain, 0);
    to_integer(&fc, gain, 0.7 * 20000.0);
    sc_frame_reports ri, rc;
    CHECK(sc_analyser_run(an, &fi, "integer", &ri, &err) == SC_OK, "integer frame: %s", err.message);
    CHECK(sc_analyser_run(an, &fc, "clipped", &rc, &err) == SC_OK, "clipped frame: %s", err.message);
    CHECK(ri.count == 1 && rc.count == 1, "integer / clipped frames: %zu / %zu sources", ri.count, rc.count);
    if (ri.count == 1 && rc.count == 1) {
        CHECK(ri.reports[0].saturated_pixels == 0 && ri.reports[0].percent_flicker.available,
              "unclipped frame: %zu saturated pixels, percent flicker %s", ri.reports[0].saturated_pixels,
              ri.reports[0].percent_flicker.reason);
        CHECK(rc.reports[0].saturated_pixels > 10 && !rc.reports[0].percent_flicker.available,
              "clipped lobes: %zu saturated pixels, percent flicker available %d", rc.reports[0].saturated_pixels,
              rc.reports[0].percent_flicker.available);
    }
    sc_frame_reports_free(&ri);
    sc_frame_reports_free(&rc);
    sc_image_free(&fi);
    sc_image_free(&fc);
    sc_analyser_free(an);

    /* The reference: the source itself at its true frequency calibrates the time base; a
     * reference where no source is refuses the frame, naming the distance. */
    options(&o);
    o.reference_given = 1;
    o.reference = (sc_point){STAR.cx, STAR.cy};
    o.reference_hz = sa.f;
    CHECK(sc_analyser_new(&cal, &o, &an, &err) == SC_OK, "reference analyser: %s", err.message);
    if (an) {
        sc_frame_reports r;
        CHECK(sc_analyser_run(an, &fa, "a", &r, &err) == SC_OK, "reference run: %s", err.message);
        if (r.count == 1) {
            CHECK(r.reports[0].timebase_reference, "the time base was not calibrated on the reference");
            CHECK_NEAR(r.reports[0].fundamental.frequency_hz, sa.f, 1e-6 * sa.f, "referenced fundamental");
        }
        sc_frame_reports_free(&r);
        sc_analyser_free(an);
    }
    o.reference = (sc_point){20, 20};
    CHECK(sc_analyser_new(&cal, &o, &an, &err) == SC_OK, "far reference analyser: %s", err.message);
    if (an) {
        sc_frame_reports r;
        CHECK(sc_analyser_run(an, &fa, "a", &r, &err) == SC_ERR_INVALID && r.count == 0, "a reference 255 px "
              "from every source accepted");
        CHECK_CONTAINS(err.message, "a: --reference 20.0,20.0: no analysed source within 5 px");
        sc_frame_reports_free(&r);
        sc_analyser_free(an);
    }
    sc_image_free(&fa);
    sc_image_free(&fb);
    sc_calibration_free(&cal);
    return test_report("test_analyser");
}
