/* Batch throughput of the analyser (issue 17, point 6): distinct frames of one rig with a
 * saved calibration, against decoding the same frames, in the same run, interleaved.
 *
 *   bench_batch CALIB.json EXPOSURE_S RPM DIRECTION RUNS FRAME.tif...
 *
 * The frames should differ (waveform, brightness, start angle, noise: see
 * bench_batch_frames.sh), so a cache of per-frame results cannot pass for speed. Each
 * run: decode every frame once (the baseline); then one analyser, made once, reads and
 * analyses every frame on one thread; then the same on two threads (one analyser shared,
 * each thread reading and analysing the next frame). Prints each frame's fundamental once
 * (so the frames are seen to differ), the medians of CPU and wall time and their ratios to
 * the baseline per run. */
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <spincam/analyser.h>

#include "bench_util.h"

typedef struct work {
    sc_analyser *an;
    char **paths;
    size_t frames, next, failed;
    int print;                 /* print each frame's fundamental */
    pthread_mutex_t lock;
} work;

static void *worker(void *arg)
{
    work *w = arg;
    for (;;) {
        pthread_mutex_lock(&w->lock);
        size_t f = w->next < w->frames ? w->next++ : w->frames;
        pthread_mutex_unlock(&w->lock);
        if (f == w->frames)
            return NULL;
        sc_image img = {0};
        sc_frame_reports fr;
        sc_error err = {SC_OK, "no report"};
        int bad = sc_image_read(w->paths[f], NULL, 0, &img, &err) != SC_OK ||
                  sc_analyser_run(w->an, &img, w->paths[f], &fr, &err) != SC_OK || fr.count == 0;
        if (bad)
            fprintf(stderr, "%s: %s\n", w->paths[f], err.message);
        else {
            if (w->print)
                printf("  %s: %.1f Hz, flicker index %.4f\n", w->paths[f], fr.reports[0].fundamental.frequency_hz,
                       fr.reports[0].flicker_index.value);
            sc_frame_reports_free(&fr);
        }
        sc_image_free(&img);
        pthread_mutex_lock(&w->lock);
        w->failed += (size_t)bad;
        pthread_mutex_unlock(&w->lock);
    }
}

static void batch(sc_analyser *an, char **paths, size_t frames, int threads, int print, double *cpu,
                  double *wall, size_t *failed)
{
    work w = {an, paths, frames, 0, 0, print, PTHREAD_MUTEX_INITIALIZER};
    double c0 = bench_cpu_now(), t0 = bench_now();
    pthread_t tid[8];
    int started = 0;
    for (; started < threads - 1 && started < 8; started++)
        if (pthread_create(&tid[started], NULL, worker, &w))
            break;
    worker(&w);
    for (int i = 0; i < started; i++)
        pthread_join(tid[i], NULL);
    *cpu = bench_cpu_now() - c0;
    *wall = bench_now() - t0;
    *failed = w.failed;
}

int main(int argc, char **argv)
{
    if (argc < 7) {
        fprintf(stderr, "usage: bench_batch CALIB.json EXPOSURE_S RPM ccw|cw RUNS FRAME.tif...\n");
        return 2;
    }
    sc_error err;
    sc_calibration cal;
    if (sc_calibration_load(argv[1], &cal, &err)) {
        fprintf(stderr, "%s\n", err.message);
        return 1;
    }
    sc_analyser_options o;
    sc_analyser_options_init(&o);
    o.rotation.exposure_s = atof(argv[2]);
    o.rotation.rpm = atof(argv[3]);
    o.rotation.direction = strcmp(argv[4], "cw") ? SC_CCW : SC_CW;
    size_t runs = (size_t)atol(argv[5]), frames = (size_t)(argc - 6);
    char **paths = argv + 6;
    sc_analyser *an;
    if (sc_analyser_new(&cal, &o, &an, &err)) {
        fprintf(stderr, "%s\n", err.message);
        return 1;
    }
    double *dc = calloc(runs, sizeof *dc), *dw = calloc(runs, sizeof *dw);
    double *b1c = calloc(runs, sizeof *b1c), *b1w = calloc(runs, sizeof *b1w);
    double *b2c = calloc(runs, sizeof *b2c), *b2w = calloc(runs, sizeof *b2w);
    double *r1 = calloc(runs, sizeof *r1), *r2 = calloc(runs, sizeof *r2);
    size_t failed = 0;
    for (size_t r = 0; r < runs; r++) {
        double c0 = bench_cpu_now(), t0 = bench_now();
        for (size_t f = 0; f < frames; f++) {
            sc_image img = {0};
            failed += sc_image_read(paths[f], NULL, 0, &img, &err) != SC_OK;
            sc_image_free(&img);
        }
        dc[r] = bench_cpu_now() - c0;
        dw[r] = bench_now() - t0;
        size_t fail;
        batch(an, paths, frames, 1, r == 0, &b1c[r], &b1w[r], &fail);
        failed += fail;
        batch(an, paths, frames, 2, 0, &b2c[r], &b2w[r], &fail);
        failed += fail;
        r1[r] = b1c[r] / dc[r];
        r2[r] = b2w[r] / dw[r];
    }
    printf("%zu distinct frames with %s, %zu runs (medians):\n", frames, argv[1], runs);
    printf("  decode only:            %.3f s CPU, %.3f s wall\n", bench_median(dc, runs), bench_median(dw, runs));
    printf("  analyser, 1 thread:     %.3f s CPU, %.3f s wall\n", bench_median(b1c, runs), bench_median(b1w, runs));
    printf("  analyser, 2 threads:    %.3f s CPU, %.3f s wall\n", bench_median(b2c, runs), bench_median(b2w, runs));
    printf("  1 thread / decode (CPU, per run):   %.2fx\n", bench_median(r1, runs));
    printf("  2 threads / decode (wall, per run): %.2fx\n", bench_median(r2, runs));
    if (failed)
        printf("  %zu frames failed\n", failed);
    sc_analyser_free(an);
    sc_calibration_free(&cal);
    free(dc), free(dw), free(b1c), free(b1w), free(b2c), free(b2w), free(r1), free(r2);
    return failed ? 1 : 0;
}
