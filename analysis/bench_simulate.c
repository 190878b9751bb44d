/* Benchmark of spincam's simulator: the paper's 96 kHz scene at 2056x1542 (render and
 * TIFF write timed apart, medians of repeated runs), then how the cost grows with the
 * number of sources and the exposure. Single-threaded, like the simulator.
 * Build and run: make -C _build bench-simulate  (results go in analysis/simulate.md). */
#include <spincam/scene.h>
#include <spincam/simulate.h>

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "bench_util.h"

/* CPU time of this process: on a shared machine it is the fairer figure. */
static double last_cpu; /* median CPU seconds of the last time_render */

/* Median render time of a scene over `runs` runs; the last frame's info in *info. */
static double time_render(const sc_scene *s, int runs, sc_render_info *info, sc_image *keep)
{
    double t[32], c[32];
    for (int r = 0; r < runs; r++) {
        sc_image img;
        sc_error err = {0};
        double t0 = bench_now(), c0 = bench_cpu_now();
        if (sc_simulate_frame(s, NULL, &img, info, NULL, &err) != SC_OK) {
            fprintf(stderr, "bench_simulate: %s\n", err.message);
            exit(1);
        }
        t[r] = bench_now() - t0;
        c[r] = bench_cpu_now() - c0;
        if (keep && r == runs - 1)
            *keep = img;
        else
            sc_image_free(&img);
    }
    last_cpu = bench_median(c, (size_t)(runs));
    return bench_median(t, (size_t)(runs));
}

int main(int argc, char **argv)
{
    const char *path = argc > 1 ? argv[1] : "fixtures/scenes/paper-96khz.json";
    const char *out = argc > 2 ? argv[2] : "/tmp/spincam-bench-frame.tif";
    const int runs = 7;
    sc_scene s;
    sc_error err = {0};
    if (sc_scene_load(path, &s, NULL, &err) != SC_OK || sc_simulate_resolve_brightness(&s, &err) != SC_OK) {
        fprintf(stderr, "bench_simulate: %s\n", err.message);
        return 1;
    }
    sc_render_info info;
    sc_image frame;
    double render = time_render(&s, runs, &info, &frame);
    double tw[32];
    for (int r = 0; r < runs; r++) {
        double t0 = bench_now();
        if (sc_image_write(out, &frame, 1, info.is_uint16 ? SC_SAMPLE_UINT16 : SC_SAMPLE_FLOAT32, &err) != SC_OK) {
            fprintf(stderr, "bench_simulate: %s\n", err.message);
            return 1;
        }
        tw[r] = bench_now() - t0;
    }
    sc_image_free(&frame);
    printf("scene %s: %zux%zu, %zu sub-steps (%zu lit), %zu splats\n", path, s.sensor.width, s.sensor.height,
           info.substeps, info.lit_substeps, info.splats);
    printf("render (median of %d): %.3f s wall, %.3f s CPU; TIFF write (%s): %.3f s wall\n\n", runs, render,
           last_cpu, info.is_uint16 ? "uint16 deflate" : "float32 deflate", bench_median(tw, (size_t)(runs)));

    /* The same without sensor effects and blur: the cost of placing the PSF alone. */
    unsigned effects = s.sensor.effects;
    double blur = s.optics.blur_sigma_px;
    s.sensor.effects = 0;
    s.optics.blur_sigma_px = 0;
    double bare = time_render(&s, runs, &info, NULL);
    printf("without noise, saturation, quantisation and blur: %.3f s wall, %.3f s CPU\n", bare, last_cpu);
    s.optics.blur_sigma_px = blur;
    double blurred = time_render(&s, runs, &info, NULL);
    printf("with blur only: %.3f s wall, %.3f s CPU\n\n", blurred, last_cpu);
    s.sensor.effects = effects;

    /* Cost against the number of sources: copies of the first source along a diagonal. */
    printf("| sources | sub-steps | splats | render s (wall) | render s (CPU) |\n|---|---|---|---|---|\n");
    sc_source *orig = s.sources;
    size_t orig_count = s.source_count;
    sc_source *many = calloc(8, sizeof *many);
    for (size_t n = 1; n <= 8; n *= 2) {
        for (size_t i = 0; i < n; i++) {
            many[i] = orig[0];
            many[i].name = NULL;
            many[i].path.start[0] = orig[0].path.start[0] + 40.0 * (double)i;
            many[i].path.start[1] = orig[0].path.start[1] + 30.0 * (double)i;
        }
        s.sources = many;
        s.source_count = n;
        double t = time_render(&s, 3, &info, NULL);
        printf("| %zu | %zu | %zu | %.3f | %.3f |\n", n, info.substeps, info.splats, t, last_cpu);
    }
    s.sources = orig;
    s.source_count = orig_count;
    free(many);

    /* Cost against the exposure at the same motor speed (sweep grows with it). */
    printf("\n| exposure ms | sweep deg | sub-steps | splats | render s (wall) | render s (CPU) |\n|---|---|---|---|---|---|\n");
    double E0 = s.rotation.schedule.exposure_s;
    for (double f = 0.25; f <= 2.01; f *= 2) {
        s.rotation.schedule.exposure_s = E0 * f;
        double t = time_render(&s, 3, &info, NULL);
        printf("| %.4g | %.4g | %zu | %zu | %.3f | %.3f |\n", 1e3 * E0 * f, sc_rotation_sweep_deg(&s.rotation.schedule),
               info.substeps, info.splats, t, last_cpu);
    }
    s.rotation.schedule.exposure_s = E0;
    sc_scene_free(&s);
    return 0;
}
