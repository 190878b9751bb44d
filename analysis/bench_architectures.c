/* The capture architectures side by side (analysis/architectures.md is written from its
 * output): the same scene, photons, sensor and noise through the spinning grating, a
 * rolling shutter behind a diffuser, an ROI behind a stationary grating and a phone's
 * rolling-shutter banding.
 *
 *   bench_architectures OUTDIR [full]
 *
 * (a) point source: waveform and frequency error against photons per exposure;
 * (b) the highest flicker frequency each resolves at two light levels (real row times);
 * (c) video PSNR and motion correlation on a dense strobed scene (the Fig. 4 case).
 * Writes OUTDIR/architectures-results.md and OUTDIR/architectures-{points,fmax,video}.png;
 * `full` runs more photon levels, repetitions and iterations, and the video at 256x192. */
#include <config.h>

#include <math.h>
#include <spincam/capture.h>
#include <spincam/psf.h>
#include <spincam/psfdict.h>
#include <spincam/rowsignal.h>
#include <spincam/scene.h>
#include <spincam/simulate.h>
#include <spincam/solve1d.h>
#include <spincam/solve2d.h>
#include <spincam/spectrum.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "../tests/video_testlib.h"
#include "bench_arch.h"

static char tmpdir[] = "/tmp/spincam-bench-arch-XXXXXX";
static int full = 0;

/* ---- (a), (b): one point source ---- */

/* Point-source rig: the paper's 531 lines/mm grating and 16 mm lens on a Canon 5D Mark III
 * (ISO 800) cut to 1024x832, shot and read noise; blue LED, 15000 rpm, 0.95 ms. */
typedef struct point_arch {
    const char *label;
    const char *capture;   /* capture object (NULL: the spinning grating) */
    int centred;           /* the lamp at the sensor centre (diffuser, banding) */
} point_arch;

static const point_arch point_archs[] = {
    {"spinning grating", NULL, 0},
    {"RS + diffuser", "{\"architecture\": \"rolling-shutter-diffuser\", \"diffuser\": {\"caustic\": "
                      "{\"size_px\": 416, \"correlation_px\": 8}}}", 1},
    {"ROI 2 rows + grating", "{\"architecture\": \"roi-grating\", \"rows\": 2}", 0},
    {"ROI 16 rows + grating", "{\"architecture\": \"roi-grating\", \"rows\": 16}", 0},
    /* diffraction line imaging proper: the ROI on the (0, 1) order 652 px below the lamp,
     * its DC spot off the ROI */
    {"ROI 2 rows on a 1st order", "{\"architecture\": \"roi-grating\", \"rows\": 2, \"first_row\": 791}", 0},
    {"RS banding (phone app)", "{\"architecture\": \"rolling-shutter-banding\", \"defocus_radius_px\": 208}", 1},
};
enum { NPA = sizeof point_archs / sizeof point_archs[0] };
#define LAMP_X 150.0
#define LAMP_Y 140.0
#define DEPTH 0.8

static int load_text(const char *text, sc_scene *s)
{
    char path[256];
    snprintf(path, sizeof path, "%s/scene.json", tmpdir);
    FILE *f = fopen(path, "w");
    if (!f) return -1;
    fputs(text, f);
    fclose(f);
    sc_error err = {0};
    if (sc_scene_load(path, s, NULL, &err) != SC_OK || sc_simulate_resolve_brightness(s, &err) != SC_OK) {
        fprintf(stderr, "bench_architectures: %s\n%s\n", err.message, text);
        return -1;
    }
    return 0;
}

static int point_scene(const point_arch *a, double photons, double f_hz, const char *row_time, sc_scene *s)
{
    char cap[512] = "", text[4096];
    /* the row time goes first in the capture object ("{" + member + the rest) */
    if (a->capture && row_time)
        snprintf(cap, sizeof cap, "\"capture\": {\"row_time\": \"%s\", %s,", row_time, a->capture + 1);
    else if (a->capture)
        snprintf(cap, sizeof cap, "\"capture\": %s,", a->capture);
    double x = a->centred ? 512 : LAMP_X, y = a->centred ? 416 : LAMP_Y;
    snprintf(text, sizeof text,
             "{\"sensor\": {\"preset\": \"canon-5d3-iso800\", \"width\": 1024, \"height\": 832,"
             " \"effects\": [\"shot_noise\", \"read_noise\"]},"
             " \"optics\": {\"psf\": \"grating\", \"lines_per_mm\": 531, \"focal_length\": \"16mm\", \"blur_sigma_px\": 1.0},"
             " \"rotation\": {\"rpm\": 15000, \"exposure\": \"0.95ms\", \"direction\": \"ccw\", \"start_angle\": \"-87deg\"},"
             " %s \"calibration\": {\"frames_averaged\": 16, \"peak_fraction\": 0.85},"
             " \"sources\": [{\"position\": [%g, %g], \"spectrum\": \"blue\", \"photons\": %g,"
             " \"waveform\": {\"type\": \"sine\", \"frequency\": %g, \"depth\": %g, \"phase_cycles\": 0.13}}]}",
             cap, x, y, photons, f_hz, DEPTH);
    return load_text(text, s);
}

typedef struct point_result {
    int refused;         /* the grating's recovery refused the frame with its checks on */
    double werr, ferr;   /* NaN: failed */
    double fs_hz;
    size_t n;
} point_result;

/* Waveform error: rms over the samples of (recovered - true box average over each
 * sample's interval), each over its own mean, divided by the rms of the lamp's
 * instantaneous modulation over the captured span (16 points per sample): a flat answer
 * scores 1 when the sampling follows the waveform, less when its box averages smooth the
 * truth (a tone above the sample rate: then only the frequency test can fail it). */
static void measure(const sc_scene *s, const sc_signal *sig, double f0, point_result *r)
{
    const sc_waveform *w = &s->sources[0].waveform;
    double dt = 1 / sig->sample_rate_hz, mt = 0, mv = 0, e2 = 0;
    double *tr = malloc(sig->n * sizeof *tr);
    for (size_t k = 0; k < sig->n; k++) {
        tr[k] = sc_waveform_integral(w, sig->t_s[k] - 0.5 * dt, sig->t_s[k] + 0.5 * dt) / dt;
        mt += tr[k];
        mv += sig->value[k];
    }
    mt /= (double)sig->n, mv /= (double)sig->n;
    for (size_t k = 0; k < sig->n; k++) {
        double a = mv != 0 ? sig->value[k] / mv : 0, b = tr[k] / mt;
        e2 += (a - b) * (a - b);
    }
    free(tr);
    double m2 = 0, lm = 0;
    size_t np = 16 * sig->n;
    double t0 = sig->t_s[0] - 0.5 * dt, span = (double)sig->n * dt;
    for (size_t i = 0; i < np; i++) lm += sc_waveform_value(w, t0 + ((double)i + 0.5) * span / (double)np);
    lm /= (double)np;
    for (size_t i = 0; i < np; i++) {
        double v = sc_waveform_value(w, t0 + ((double)i + 0.5) * span / (double)np) / lm - 1;
        m2 += v * v;
    }
    m2 /= (double)np;
    r->werr = m2 > 0 ? sqrt(e2 / (double)sig->n / m2) : NAN;
    r->fs_hz = sig->sample_rate_hz;
    r->n = sig->n;
    sc_spectrum_context *ctx;
    sc_spectrum spec;
    sc_fundamental fu;
    sc_error err = {0};
    r->ferr = NAN;
    if (sc_spectrum_context_new(&ctx, &err) != SC_OK) return;
    if (sc_spectrum_compute(ctx, sig->value, sig->n, sig->sample_rate_hz, sig->noise_sigma, 1e-3, &spec, &err) == SC_OK) {
        if (sc_spectrum_fundamental(sig->value, sig->n, sig->sample_rate_hz, &spec, 0, &fu, &err) == SC_OK && fu.detected)
            r->ferr = fabs(fu.frequency_hz - f0) / f0;
        sc_spectrum_free(&spec);
    }
    sc_spectrum_context_free(ctx);
}

static void run_point(const point_arch *a, double photons, double f0, const char *row_time, unsigned long seed,
                      point_result *r)
{
    r->werr = r->ferr = NAN;
    r->refused = 0;
    r->fs_hz = 0;
    r->n = 0;
    sc_scene s;
    if (point_scene(a, photons, f0, row_time, &s)) return;
    sc_simulate_options so;
    sc_simulate_options_init(&so);
    so.seed = seed;
    sc_image frame, cal;
    sc_error err = {0};
    if (sc_simulate_frame(&s, &so, &frame, NULL, NULL, &err) != SC_OK) {
        fprintf(stderr, "%s: %s\n", a->label, err.message);
        sc_scene_free(&s);
        return;
    }
    if (sc_simulate_calibration(&s, &so, &cal, NULL, &err) != SC_OK) {
        sc_image_free(&frame);
        sc_scene_free(&s);
        return;
    }
    sc_signal sig;
    sc_status st;
    if (!a->capture) {
        sc_calibration calib;
        sc_calibrate_options co;
        sc_calibrate_options_init(&co);
        st = sc_calibrate(&cal, NULL, "calibration", &co, &calib, &err);
        if (st == SC_OK) {
            sc_rotation rot = s.rotation.schedule;
            sc_recover_options ro;
            sc_recover_options_init(&ro);
            ro.start_angle_given = 1; /* the gated captures know their timing too */
            st = sc_recover_signal(&frame, &calib, LAMP_X, LAMP_Y, &rot, &ro, &sig, &err);
            if (st != SC_OK) {
                /* refused (no DC spot 30 sigma up, lobes not where calibrated): note it and
                 * recover anyway, as the row-gated recoveries (which check nothing) do */
                r->refused = 1;
                ro.skip_checks = 1;
                st = sc_recover_signal(&frame, &calib, LAMP_X, LAMP_Y, &rot, &ro, &sig, &err);
            }
            sc_calibration_free(&calib);
        }
    } else {
        sc_capture_gate g;
        st = sc_capture_gate_build(&s, &g, &err);
        if (st == SC_OK) st = sc_recover_rows_signal(&frame, &cal, &g, NULL, &sig, &err);
        sc_capture_gate_free(&g);
    }
    if (st == SC_OK) {
        measure(&s, &sig, f0, r);
        sc_signal_free(&sig);
    } else if (getenv("BENCH_ARCH_VERBOSE")) {
        fprintf(stderr, "%s at %g photons: %s\n", a->label, photons, err.message);
    }
    sc_image_free(&frame);
    sc_image_free(&cal);
    sc_scene_free(&s);
}

static int cmp_d(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    if (isnan(x)) return isnan(y) ? 0 : 1; /* failures sort last (worst) */
    if (isnan(y)) return -1;
    return (x > y) - (x < y);
}

static double median(double *v, size_t n)
{
    qsort(v, n, sizeof *v, cmp_d);
    return v[n / 2]; /* a failure counts as the worst value */
}

/* ---- (c): the dense strobed scene ---- */

typedef struct video_arch {
    const char *label;
    const char *capture; /* NULL: spinning grating; %d is replaced by arguments below */
    int solver;          /* SC_SOLVER_* */
} video_arch;

typedef struct video_result {
    double psnr, motion, lambda;
    size_t iterations;
    double seconds;
} video_result;

static void strobe_text(char *text, size_t cap_len, const char *capture, double sc, int point_only)
{
    int W = (int)lround(256 * sc), H = (int)lround(192 * sc);
    double cx = 128 * sc, cy = 96 * sc;
    char src[4096] = "";
    const char *flash = "{\"type\": \"strobe\", \"flashes\": [[0.00015, 0.00005], [0.00065, 0.00005]]}";
    if (point_only) {
        snprintf(src, sizeof src, "{\"position\": [%g, %g], \"photons\": 1e6}", cx, cy);
    } else {
        /* nine disks turning about the centre like a fan (fixtures/scenes/strobe-dense.json) */
        struct { double r, ring, period, phase; } d[9] = {{9, 0, 0.01, 0}, {7, 22, 0.004, 0}, {7, 22, 0.004, 90},
            {7, 22, 0.004, 180}, {7, 22, 0.004, 270}, {6, 44, 0.004, 45}, {6, 44, 0.004, 135}, {6, 44, 0.004, 225},
            {6, 44, 0.004, 315}};
        size_t off = 0;
        for (int i = 0; i < 9; i++)
            off += (size_t)snprintf(src + off, sizeof src - off,
                                    "%s{\"type\": \"disk\", \"radius_px\": %g, \"photons\": 1e6, \"path\": {\"type\": \"circle\","
                                    " \"centre\": [%g, %g], \"radius_px\": %g, \"period_s\": %g, \"phase_deg\": %g}, \"waveform\": %s}",
                                    i ? ", " : "", d[i].r * sc, cx, cy, d[i].ring * sc, d[i].period, d[i].phase, flash);
    }
    snprintf(text, cap_len,
             "{\"sensor\": {\"width\": %d, \"height\": %d, \"read_noise_e\": 2, \"effects\": [\"shot_noise\", \"read_noise\"]},"
             " \"optics\": {\"psf\": \"star\", \"lobes\": 4, \"radius_px\": %g, \"width_px\": %g, \"dc_fraction\": 0.4},"
             " \"rotation\": {\"rpm\": 15000, \"exposure\": \"0.95ms\", \"direction\": \"ccw\", \"start_angle\": \"0deg\"},"
             " %s%s%s \"video_frames\": 16, \"sources\": [%s]}",
             W, H, 40 * sc, 1.5 * fmax(sc, 0.67), capture ? "\"capture\": " : "", capture ? capture : "",
             capture ? "," : "", src);
}

/* The kernel: the calibration image of a point at the centre, cut to radius rk. */
static int video_kernel(const char *capture, double sc, size_t rk, sc_image *k)
{
    char text[8192];
    strobe_text(text, sizeof text, capture, sc, 1);
    sc_scene s;
    if (load_text(text, &s)) return -1;
    s.sensor.effects = 0; /* a calibration averaged to noise-free */
    sc_image cal;
    sc_error err = {0};
    if (sc_simulate_calibration(&s, NULL, &cal, NULL, &err) != SC_OK) {
        sc_scene_free(&s);
        return -1;
    }
    size_t ks = 2 * rk + 1;
    long cx = lround(128 * sc), cy = lround(96 * sc);
    sc_image_alloc(k, ks, ks, &err);
    for (size_t j = 0; j < ks; j++)
        for (size_t i = 0; i < ks; i++) {
            long y = cy + (long)j - (long)rk, x = cx + (long)i - (long)rk;
            k->data[j * ks + i] = x >= 0 && y >= 0 && x < (long)cal.width && y < (long)cal.height ? cal.data[y * (long)cal.width + x] : 0;
        }
    sc_image_free(&cal);
    sc_scene_free(&s);
    return 0;
}

static int read_truth(double sc, float **video, size_t *frames)
{
    char text[8192], path[300];
    strobe_text(text, sizeof text, NULL, sc, 0);
    sc_scene s;
    if (load_text(text, &s)) return -1;
    snprintf(path, sizeof path, "%s/truth.json", tmpdir);
    sc_error err = {0};
    if (sc_simulate_write_truth(&s, NULL, path, &err) != SC_OK) {
        fprintf(stderr, "truth: %s\n", err.message);
        sc_scene_free(&s);
        return -1;
    }
    sc_scene_free(&s);
    snprintf(path, sizeof path, "%s/truth.video.tif", tmpdir);
    sc_image *pages;
    size_t n;
    if (sc_image_read_all(path, NULL, &pages, &n, &err) != SC_OK) return -1;
    size_t px = pages[0].width * pages[0].height;
    *video = malloc(n * px * sizeof **video);
    for (size_t k = 0; k < n; k++) {
        memcpy(*video + k * px, pages[k].data, px * sizeof(float));
        sc_image_free(&pages[k]);
    }
    free(pages);
    *frames = n;
    return 0;
}

static void run_video(const char *label, const char *capture, int solver, size_t rk, double sc, const float *truth,
                      size_t N, video_result *r)
{
    memset(r, 0, sizeof *r);
    r->psnr = r->motion = NAN;
    char text[8192];
    strobe_text(text, sizeof text, capture, sc, 0);
    sc_scene s;
    if (load_text(text, &s)) return;
    sc_image frame, kern;
    sc_error err = {0};
    sc_simulate_options so;
    sc_simulate_options_init(&so);
    so.seed = 4;
    if (sc_simulate_frame(&s, &so, &frame, NULL, NULL, &err) != SC_OK || video_kernel(capture, sc, rk, &kern)) {
        fprintf(stderr, "%s: %s\n", label, err.message);
        sc_scene_free(&s);
        return;
    }
    double E = s.rotation.schedule.exposure_s, *ang = malloc(N * sizeof *ang);
    for (size_t k = 0; k < N; k++)
        ang[k] = capture ? 0 : sc_rotation_angle_at(&s.rotation.schedule, ((double)k + 0.5) * E / (double)N);
    sc_psfdict dict;
    sc_status st = sc_psfdict_build(&kern, (double)rk, (double)rk, ang, N, 1, 4, 0, &dict, &err);
    free(ang);
    sc_capture_gate g = {0};
    double *wts = NULL;
    sc_video_gate vg = {0};
    if (st == SC_OK && capture) {
        st = sc_capture_gate_build(&s, &g, &err);
        if (st == SC_OK) st = sc_capture_gate_weights(&g, N, E / (double)N, &wts, &err);
        vg = (sc_video_gate){g.sensor_height, g.rows_out, g.src_row, wts};
    }
    const double lambdas_small[] = {1e-3, 3e-3, 1e-2}, lambdas_full[] = {3e-4, 1e-3, 3e-3, 1e-2, 3e-2};
    const double *lambdas = full ? lambdas_full : lambdas_small;
    size_t nlam = full ? 5 : 3;
    size_t S = s.sensor.width * s.sensor.height;
    for (size_t li = 0; st == SC_OK && li < nlam; li++) {
        sc_solve2d_params p;
        sc_solve2d_params_init(&p);
        p.solver = (sc_solver)solver;
        p.lambda_x = p.lambda_y = lambdas[li];
        p.max_iterations = solver == SC_SOLVER_ADMM ? (full ? 400 : 150) : (full ? 1500 : 250);
        sc_solve2d_result res;
        if (sc_solve2d_gated(&frame, &dict, capture ? &vg : NULL, &p, &res, &err) != SC_OK) {
            fprintf(stderr, "%s: %s\n", label, err.message);
            break;
        }
        double psnr = vt_psnr(res.video, truth, S * N);
        if (!(psnr <= r->psnr)) {
            r->psnr = psnr;
            r->motion = vt_motion_corr(res.video, truth, N, S);
            r->lambda = lambdas[li];
            r->iterations = res.iterations;
            r->seconds = res.seconds;
        }
        sc_solve2d_result_free(&res);
    }
    free(wts);
    sc_capture_gate_free(&g);
    if (st == SC_OK) sc_psfdict_free(&dict);
    sc_image_free(&kern);
    sc_image_free(&frame);
    sc_scene_free(&s);
}

/* ---- main ---- */

static void cleanup(void)
{
    char cmd[400];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", tmpdir);
    if (system(cmd) != 0) fprintf(stderr, "bench_architectures: could not remove %s\n", tmpdir);
}

int main(int argc, char **argv)
{
    if (argc < 2) {
        fprintf(stderr, "usage: bench_architectures OUTDIR [full]\n");
        return 2;
    }
    full = argc > 2 && strcmp(argv[2], "full") == 0;
    if (!mkdtemp(tmpdir)) {
        perror("mkdtemp");
        return 1;
    }
    atexit(cleanup);
    char path[1024];
    snprintf(path, sizeof path, "%s/architectures-results.md", argv[1]);
    FILE *md = fopen(path, "w");
    if (!md) {
        perror(path);
        return 1;
    }
    time_t t0 = time(NULL);
    fprintf(md, "<!-- written by bench_architectures%s; do not edit -->\n\n", full ? " full" : "");

    /* (a) */
    const double lv_small[] = {1e4, 1e5, 1e6, 1e7, 1e8, 1e9};
    const double lv_full[] = {3e3, 1e4, 3e4, 1e5, 3e5, 1e6, 3e6, 1e7, 3e7, 1e8, 1e9};
    const double *lv = full ? lv_full : lv_small;
    size_t nl = full ? sizeof lv_full / sizeof *lv_full : sizeof lv_small / sizeof *lv_small;
    size_t reps = full ? 5 : 3;
    double f0 = 10e3;
    double werr[NPA][16], ferr[NPA][16], fs[NPA];
    size_t refused[16] = {0};
    size_t ns[NPA];
    fprintf(md, "## (a) Point source: 10 kHz sine, 80 %% depth, against photons per exposure\n\n");
    fprintf(md, "Median of %zu noise draws (a failed recovery or an undetected tone counts as the worst).\n\n", reps);
    fprintf(md, "| photons / exposure |");
    for (size_t a = 0; a < NPA; a++) fprintf(md, " %s |", point_archs[a].label);
    fprintf(md, "\n|---|");
    for (size_t a = 0; a < NPA; a++) fprintf(md, "---|");
    fprintf(md, "\n");
    for (size_t l = 0; l < nl; l++) {
        fprintf(md, "| %.0e |", lv[l]);
        for (size_t a = 0; a < NPA; a++) {
            double we[8], fe[8];
            point_result r = {0};
            for (size_t k = 0; k < reps; k++) {
                run_point(&point_archs[a], lv[l], f0, NULL, 1000 + k, &r);
                we[k] = r.werr;
                fe[k] = r.ferr;
                refused[l] += (size_t)r.refused;
                if (r.n) fs[a] = r.fs_hz, ns[a] = r.n;
            }
            werr[a][l] = median(we, reps);
            ferr[a][l] = median(fe, reps);
            char wc[32], fc[32];
            if (werr[a][l] > 10) snprintf(wc, sizeof wc, "> 10");
            else snprintf(wc, sizeof wc, "%.3g", werr[a][l]);
            if (isfinite(ferr[a][l])) snprintf(fc, sizeof fc, "%.2g", ferr[a][l]);
            else snprintf(fc, sizeof fc, "not found");
            fprintf(md, " %s / %s%s |", wc, fc, a == 0 && refused[l] ? " (r)" : "");
            fprintf(stderr, "(a) %-24s %8.0e photons: waveform error %.3g, frequency error %.2g\n", point_archs[a].label,
                    lv[l], werr[a][l], ferr[a][l]);
        }
        fprintf(md, "\n");
    }
    fprintf(md, "\n(r): spincam's grating recovery refused these frames with its checks on (no DC spot 30 sigma "
                "above the noise, or lobes not at the calibrated radius); the numbers are its recovery with the "
                "checks off (sc_recover_options.skip_checks), as the row-gated recoveries check nothing.\n");
    fprintf(md, "\nCells: waveform error (rms of the recovered minus the true waveform, each over its mean, "
                "divided by the rms of the true modulation: a flat answer scores 1) / relative frequency error.\n\n");
    fprintf(md, "| architecture | samples | sample rate | photons per sample at 1e6 / exposure |\n|---|---|---|---|\n");
    for (size_t a = 0; a < NPA; a++)
        fprintf(md, "| %s | %zu | %.4g S/s | %.3g |\n", point_archs[a].label, ns[a], fs[a], 1e6 / (double)ns[a]);
    arch_series ser[NPA];
    for (size_t a = 0; a < NPA; a++) ser[a] = (arch_series){point_archs[a].label, nl, lv, werr[a]};
    snprintf(path, sizeof path, "%s/architectures-waveform.png", argv[1]);
    arch_plot_lines(path, "(a) point source, 10 kHz sine: waveform error (1 = a flat answer)",
                    "photons per exposure (0.95 ms) sent by the lamp", "waveform error", ser, NPA, 1e-3, 3);
    for (size_t a = 0; a < NPA; a++) ser[a].y = ferr[a];
    snprintf(path, sizeof path, "%s/architectures-frequency.png", argv[1]);
    arch_plot_lines(path, "(a) point source, 10 kHz sine: relative frequency error (top: not found)",
                    "photons per exposure (0.95 ms) sent by the lamp", "|f - f0| / f0", ser, NPA, 1e-7, 1);

    /* (b) */
    const double fgrid[] = {2e3, 5e3, 1e4, 2e4, 5e4, 1e5, 2e5, 4e5};
    size_t nfg = sizeof fgrid / sizeof *fgrid;
    const double levels_b[] = {1e5, 1e7};
    double fmax[NPA][2], fwav[NPA][2];
    fprintf(md, "\n## (b) Highest flicker frequency resolved (real row times: 10 us per row)\n\n");
    fprintf(md, "A sine of 80 %% depth on the grid 2, 5, 10, 20, 50, 100, 200, 400 kHz, one noise draw per point. "
                "Frequency: the tone found within 1 %%; waveform: also the waveform error under 0.5. "
                "Rolling shutters read one row per 10 us (100 kS/s, a phone's 10-30 us), the ROIs one row per 10 us "
                "too (2 rows: 50 kS/s, 16 rows: 6.25 kS/s), the grating spins at 15000 rpm.\n\n");
    fprintf(md, "| architecture | photons / exposure | frequency found (kHz) | waveform too (kHz) | highest: frequency / waveform |\n"
                "|---|---|---|---|---|\n");
    for (size_t a = 0; a < NPA; a++)
        for (size_t l = 0; l < 2; l++) {
            char list[256] = "", wl[256] = "";
            size_t off = 0, woff = 0;
            fmax[a][l] = fwav[a][l] = NAN;
            for (size_t i = 0; i < nfg; i++) {
                point_result r;
                run_point(&point_archs[a], levels_b[l], fgrid[i], point_archs[a].capture ? "10us" : NULL, 77, &r);
                int ok = isfinite(r.ferr) && r.ferr < 0.01, wok = ok && r.werr < 0.5;
                if (ok) {
                    fmax[a][l] = fgrid[i];
                    off += (size_t)snprintf(list + off, sizeof list - off, "%s%g", off ? ", " : "", fgrid[i] / 1e3);
                }
                if (wok) {
                    fwav[a][l] = fgrid[i];
                    woff += (size_t)snprintf(wl + woff, sizeof wl - woff, "%s%g", woff ? ", " : "", fgrid[i] / 1e3);
                }
                fprintf(stderr, "(b) %-24s %8.0e photons %7.0f Hz: werr %.3g ferr %.2g %s\n", point_archs[a].label,
                        levels_b[l], fgrid[i], r.werr, r.ferr, wok ? "resolved" : ok ? "frequency only" : "");
            }
            char hi[64];
            snprintf(hi, sizeof hi, "%s / %s", isfinite(fmax[a][l]) ? "" : "none", isfinite(fwav[a][l]) ? "" : "none");
            if (isfinite(fmax[a][l]) || isfinite(fwav[a][l])) {
                char f1[24] = "none", f2[24] = "none";
                if (isfinite(fmax[a][l])) snprintf(f1, sizeof f1, "%.0f kHz", fmax[a][l] / 1e3);
                if (isfinite(fwav[a][l])) snprintf(f2, sizeof f2, "%.0f kHz", fwav[a][l] / 1e3);
                snprintf(hi, sizeof hi, "%s / %s", f1, f2);
            }
            fprintf(md, "| %s | %.0e | %s | %s | %s |\n", point_archs[a].label, levels_b[l], off ? list : "none",
                    woff ? wl : "none", hi);
        }
    const char *labels[NPA];
    double bars[NPA * 2];
    for (size_t a = 0; a < NPA; a++) {
        labels[a] = point_archs[a].label;
        bars[2 * a] = fwav[a][0];
        bars[2 * a + 1] = fwav[a][1];
    }
    const char *bn[] = {"1e5 photons / exposure", "1e7 photons / exposure"};
    snprintf(path, sizeof path, "%s/architectures-fmax.png", argv[1]);
    arch_plot_bars(path, "(b) highest flicker frequency resolved, waveform error < 0.5 (Hz, log)", labels, NPA, bars, 2, bn, 1, 1e3, 1e6);

    /* (c) */
    double sc = full ? 1.0 : 0.5;
    int H = (int)lround(192 * sc);
    float *truth;
    size_t N;
    char cap[7][256];
    snprintf(cap[0], 256, "{\"architecture\": \"rolling-shutter-diffuser\", \"diffuser\": {\"caustic\": {\"size_px\": %d, \"correlation_px\": 4}}}", H);
    snprintf(cap[1], 256, "{\"architecture\": \"rolling-shutter-diffuser\", \"exposure_rows\": %d, \"diffuser\": {\"caustic\": {\"size_px\": %d, \"correlation_px\": 4}}}", H / 3, H);
    snprintf(cap[2], 256, "{\"architecture\": \"roi-grating\", \"rows\": 2}");
    snprintf(cap[3], 256, "{\"architecture\": \"roi-grating\", \"rows\": 16}");
    snprintf(cap[4], 256, "{\"architecture\": \"rolling-shutter-banding\", \"defocus_radius_px\": %d}", H / 8);
    char l1[64];
    snprintf(l1, sizeof l1, "RS + diffuser, %d-row exposure", H / 3);
    struct { const char *label; const char *capture; int solver; size_t rk; } va[] = {
        {"spinning grating (ADMM)", NULL, SC_SOLVER_ADMM, (size_t)lround(40 * sc) + 6},
        {"spinning grating (FISTA)", NULL, SC_SOLVER_FISTA, (size_t)lround(40 * sc) + 6},
        {"RS + diffuser, 1-row exposure", cap[0], SC_SOLVER_FISTA, (size_t)H / 2 + 12},
        {l1, cap[1], SC_SOLVER_FISTA, (size_t)H / 2 + 12},
        {"ROI 2 rows + grating", cap[2], SC_SOLVER_FISTA, (size_t)lround(40 * sc) + 6},
        {"ROI 16 rows + grating", cap[3], SC_SOLVER_FISTA, (size_t)lround(40 * sc) + 6},
        {"RS banding (defocus)", cap[4], SC_SOLVER_FISTA, (size_t)H / 8 + 3},
    };
    size_t nva = sizeof va / sizeof va[0];
    fprintf(md, "\n## (c) Video: nine disks turning, lit by two 50 us strobe flashes (%dx%d, 16 frames)\n\n",
            (int)lround(256 * sc), H);
    fprintf(md, "Best PSNR over lambda_tv in {%s} (relative weights, lambda_t 1e-5) for each; "
                "PSNR and motion correlation against the truth video (tests/video_testlib.h). "
                "ADMM %d iterations, FISTA %d.\n\n", full ? "3e-4, 1e-3, 3e-3, 1e-2, 3e-2" : "1e-3, 3e-3, 1e-2",
            full ? 400 : 150, full ? 1500 : 250);
    fprintf(md, "| architecture | solver | PSNR (dB) | motion correlation | lambda_tv | iterations | seconds |\n"
                "|---|---|---|---|---|---|---|\n");
    double vbars[16 * 2];
    const char *vlabels[16];
    if (read_truth(sc, &truth, &N) == 0) {
        size_t S = (size_t)lround(256 * sc) * (size_t)H;
        float *zero = calloc(S * N, sizeof *zero);
        fprintf(md, "| (a black video, for scale) | - | %.2f | 0 | - | - | - |\n", vt_psnr(zero, truth, S * N));
        free(zero);
        for (size_t i = 0; i < nva; i++) {
            video_result r;
            run_video(va[i].label, va[i].capture, va[i].solver, va[i].rk, sc, truth, N, &r);
            fprintf(md, "| %s | %s | %.2f | %.3f | %g | %zu | %.1f |\n", va[i].label, sc_solver_name((sc_solver)va[i].solver),
                    r.psnr, r.motion, r.lambda, r.iterations, r.seconds);
            fprintf(stderr, "(c) %-32s PSNR %.2f dB, motion %.3f (lambda %g)\n", va[i].label, r.psnr, r.motion, r.lambda);
            vlabels[i] = va[i].label;
            vbars[2 * i] = r.psnr;
            vbars[2 * i + 1] = 40 * r.motion;
        }
        free(truth);
    }
    const char *vbn[] = {"PSNR (dB)", "40 x motion correlation"};
    snprintf(path, sizeof path, "%s/architectures-video.png", argv[1]);
    arch_plot_bars(path, "(c) dense strobed scene: PSNR and motion correlation", vlabels, nva, vbars, 2, vbn, 0, 0, 40);
    fprintf(md, "\nRun time %ld s (wall).\n", (long)(time(NULL) - t0));
    fclose(md);
    return 0;
}
