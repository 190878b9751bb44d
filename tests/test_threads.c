/* The library from two threads at once: the 1D recovery, the spectrum and the fundamental
 * fit on the same frame and on different frames, each thread with its own spectrum context
 * (its own FFTW plans, made while the other thread plans and executes). Every result must
 * equal, bit for bit, the one of a single-threaded run: nothing is shared but the FFTW
 * planner and GSL, and both are set up once by the library. */
#include <spincam/solve1d.h>
#include <spincam/spectrum.h>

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
static const double W = 85000.0, E = 1e-3; /* 85 deg over 1 ms */

/* What one run computes, kept for comparison. */
typedef struct result {
    sc_status status;
    char message[SC_ERROR_MESSAGE_MAX];
    size_t n, bins;
    double *value;     /* n recovered samples */
    double *amplitude; /* bins of the spectrum */
    double fundamental_hz, mean;
} result;

typedef struct job {
    const sc_image *frame;
    const sc_calibration *cal;
    sc_method method;
    int rounds; /* the whole computation repeated, to overlap the other thread more */
    result out;
} job;

static void result_free(result *r)
{
    free(r->value);
    free(r->amplitude);
    memset(r, 0, sizeof *r);
}

static void run_once(const job *j, result *r)
{
    sc_error err = {0};
    memset(r, 0, sizeof *r);
    sc_spectrum_context *ctx = NULL;
    sc_signal s;
    sc_spectrum spec;
    sc_recover_options o;
    sc_recover_options_init(&o);
    o.method = j->method;
    sc_rotation rot = {W / 6.0, E, SC_CCW, -40.0, 0};
    memset(&spec, 0, sizeof spec);
    r->status = sc_spectrum_context_new(&ctx, &err);
    if (!r->status)
        r->status = sc_recover_signal(j->frame, j->cal, STAR.cx, STAR.cy, &rot, &o, &s, &err);
    if (r->status) {
        snprintf(r->message, sizeof r->message, "%s", err.message);
        sc_spectrum_context_free(ctx);
        return;
    }
    r->status = sc_spectrum_compute(ctx, s.value, s.n, s.sample_rate_hz, s.noise_sigma, 1e-3, &spec, &err);
    sc_fundamental fund;
    memset(&fund, 0, sizeof fund);
    if (!r->status)
        r->status = sc_spectrum_fundamental(s.value, s.n, s.sample_rate_hz, &spec, 0.5 * s.sample_rate_hz, &fund,
                                            &err);
    if (r->status) {
        snprintf(r->message, sizeof r->message, "%s", err.message);
    } else {
        r->n = s.n;
        r->bins = spec.bins;
        r->value = malloc(s.n * sizeof *r->value);
        r->amplitude = malloc(spec.bins * sizeof *r->amplitude);
        if (r->value && r->amplitude) {
            memcpy(r->value, s.value, s.n * sizeof *r->value);
            memcpy(r->amplitude, spec.amplitude, spec.bins * sizeof *r->amplitude);
        }
        r->fundamental_hz = fund.frequency_hz;
        r->mean = spec.mean;
    }
    sc_spectrum_free(&spec);
    sc_signal_free(&s);
    sc_spectrum_context_free(ctx);
}

static void *run_job(void *arg)
{
    job *j = arg;
    for (int k = 0; k < j->rounds; k++) {
        result_free(&j->out);
        run_once(j, &j->out);
    }
    return NULL;
}

/* Bit-for-bit equality with the single-threaded reference. */
static void check_same(const result *got, const result *want, const char *what)
{
    CHECK(got->status == SC_OK, "%s: %s", what, got->message);
    if (got->status)
        return;
    CHECK(got->n == want->n && got->bins == want->bins, "%s: %zu samples, %zu bins; alone %zu, %zu", what,
          got->n, got->bins, want->n, want->bins);
    if (got->n != want->n || got->bins != want->bins)
        return;
    CHECK(got->value && got->amplitude, "%s: out of memory", what);
    if (!got->value || !got->amplitude)
        return;
    size_t diff = 0;
    for (size_t i = 0; i < got->n; i++)
        diff += memcmp(&got->value[i], &want->value[i], sizeof(double)) != 0;
    CHECK(diff == 0, "%s: %zu of %zu recovered samples differ from the single-threaded run", what, diff, got->n);
    diff = 0;
    for (size_t i = 0; i < got->bins; i++)
        diff += memcmp(&got->amplitude[i], &want->amplitude[i], sizeof(double)) != 0;
    CHECK(diff == 0, "%s: %zu of %zu spectrum bins differ from the single-threaded run", what, diff, got->bins);
    CHECK(memcmp(&got->fundamental_hz, &want->fundamental_hz, sizeof(double)) == 0,
          "%s: fundamental %.12g Hz, alone %.12g Hz", what, got->fundamental_hz, want->fundamental_hz);
    CHECK(memcmp(&got->mean, &want->mean, sizeof(double)) == 0, "%s: mean %.12g, alone %.12g", what, got->mean,
          want->mean);
}

static void run_pair(job *a, job *b, const result *want_a, const result *want_b, const char *what)
{
    pthread_t ta, tb;
    int ca = pthread_create(&ta, NULL, run_job, a);
    int cb = pthread_create(&tb, NULL, run_job, b);
    CHECK(ca == 0 && cb == 0, "%s: cannot start two threads", what);
    if (ca == 0)
        pthread_join(ta, NULL);
    if (cb == 0)
        pthread_join(tb, NULL);
    char name[128];
    snprintf(name, sizeof name, "%s, thread 1", what);
    check_same(&a->out, want_a, name);
    snprintf(name, sizeof name, "%s, thread 2", what);
    check_same(&b->out, want_b, name);
    result_free(&a->out);
    result_free(&b->out);
}

static sc_image make_frame(const sine_arg *sine)
{
    sc_image img;
    sc_image_alloc(&img, STAR.w, STAR.h, NULL);
    size_t nsub = (size_t)(16.0 * W * E / (180.0 / M_PI / STAR.radius)) + 16;
    synth_expose(&img, &STAR, -40.0, W, 1, E, nsub, sine_wave, sine);
    return img;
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
        return test_report("test_threads");

    const sine_arg sa = {5000, 0.3, 0.7}, sb = {3100, 0.5, 2.0};
    sc_image fa = make_frame(&sa), fb = make_frame(&sb);
    /* Both methods: the closed-form Wiener and the iterative TV (longer, more overlap). */
    const sc_method methods[] = {SC_METHOD_WIENER, SC_METHOD_TV};
    for (int m = 0; m < 2; m++) {
        job ja = {&fa, &cal, methods[m], 1, {0}}, jb = {&fb, &cal, methods[m], 1, {0}};
        result alone_a, alone_b;
        run_once(&ja, &alone_a);
        run_once(&jb, &alone_b);
        CHECK(alone_a.status == SC_OK && alone_b.status == SC_OK, "single-threaded runs: %s %s", alone_a.message,
              alone_b.message);
        if (alone_a.status || alone_b.status)
            continue;
        /* The reference itself is right: the recovered fundamental is the frame's sine
         * (within 2 % : the fit on about 85 samples over 1 ms; a wrong answer is kHz off). */
        CHECK_NEAR(alone_a.fundamental_hz, sa.f, 0.02 * sa.f, "frame A fundamental");
        CHECK_NEAR(alone_b.fundamental_hz, sb.f, 0.02 * sb.f, "frame B fundamental");
        /* Different frames must give different answers, or the comparison proves nothing. */
        CHECK(alone_a.fundamental_hz != alone_b.fundamental_hz, "frames A and B give the same answer");
        const char *mname = methods[m] == SC_METHOD_TV ? "tv" : "wiener";
        char what[64];
        ja.rounds = jb.rounds = 3;
        snprintf(what, sizeof what, "%s, same frame", mname);
        job ja2 = ja;
        run_pair(&ja, &ja2, &alone_a, &alone_a, what);
        snprintf(what, sizeof what, "%s, different frames", mname);
        run_pair(&ja, &jb, &alone_a, &alone_b, what);
        result_free(&alone_a);
        result_free(&alone_b);
    }
    sc_image_free(&fa);
    sc_image_free(&fb);
    sc_calibration_free(&cal);
    return test_report("test_threads");
}
