/* Benchmark: recovery of one source on a full frame after the TIFFs are read.
 * Usage: bench_recover FRAME.tif PSF.tif EXPOSURE_S RPM ccw|cw [RUNS]
 * Prints the median wall time of TIFF decoding, calibration and recovery (per method,
 * at several sample counts), and ratios to the decoding time measured in the same run. */
#include <spincam/solve1d.h>

#include <gsl/gsl_sort.h>
#include <gsl/gsl_statistics_double.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "bench_util.h"

int main(int argc, char **argv)
{
    if (argc < 6) {
        fprintf(stderr, "usage: bench_recover FRAME.tif PSF.tif EXPOSURE_S RPM ccw|cw [RUNS]\n");
        return 2;
    }
    int runs = argc > 6 ? atoi(argv[6]) : 11;
    double *t = malloc((size_t)runs * sizeof *t);
    sc_error err;
    sc_image frame, psf;
    for (int r = 0; r < runs; r++) {
        double t0 = bench_now();
        if (sc_image_read(argv[1], NULL, 0, &frame, &err) || sc_image_read(argv[2], NULL, 0, &psf, &err)) {
            fprintf(stderr, "%s\n", err.message);
            return 1;
        }
        t[r] = bench_now() - t0;
        if (r + 1 < runs) {
            sc_image_free(&frame);
            sc_image_free(&psf);
        }
    }
    double decode = bench_median(t, (size_t)runs);
    printf("decode both TIFFs: %.1f ms (median of %d)\n", 1e3 * decode, runs);
    sc_calibration cal;
    for (int r = 0; r < runs; r++) {
        double t0 = bench_now();
        if (sc_calibrate(&psf, NULL, argv[2], NULL, &cal, &err)) {
            fprintf(stderr, "%s\n", err.message);
            return 1;
        }
        t[r] = bench_now() - t0;
        if (r + 1 < runs)
            sc_calibration_free(&cal);
    }
    printf("calibrate: %.1f ms (%.2fx decode)\n", 1e3 * bench_median(t, (size_t)runs), bench_median(t, (size_t)runs) / decode);
    sc_point *pts;
    size_t np;
    if (sc_sources_find(&frame, &cal, &pts, &np, &err)) {
        fprintf(stderr, "%s\n", err.message);
        return 1;
    }
    sc_rotation rot = {atof(argv[4]), atof(argv[3]), strcmp(argv[5], "cw") == 0 ? SC_CW : SC_CCW, 0, 0};
    printf("%-7s %8s %8s %10s %12s %8s\n", "method", "samples", "n", "iterations", "median_ms", "x_decode");
    const sc_method methods[] = {SC_METHOD_DIRECT, SC_METHOD_WIENER, SC_METHOD_TV};
    const size_t samples[] = {0, 512, 4096, 16384};
    for (int mi = 0; mi < 3; mi++)
        for (int si = 0; si < 4; si++) {
            sc_recover_options o;
            sc_recover_options_init(&o);
            o.method = methods[mi];
            o.samples = samples[si];
            size_t n = 0, it = 0;
            for (int r = 0; r < runs; r++) {
                sc_signal s;
                double t0 = bench_now();
                if (sc_recover_signal(&frame, &cal, pts[0].x, pts[0].y, &rot, &o, &s, &err)) {
                    fprintf(stderr, "%s\n", err.message);
                    return 1;
                }
                t[r] = bench_now() - t0;
                n = s.n;
                it = s.iterations;
                sc_signal_free(&s);
            }
            double m = bench_median(t, (size_t)runs);
            char label[16];
            snprintf(label, sizeof label, "%zu", samples[si]);
            printf("%-7s %8s %8zu %10zu %12.1f %8.2f\n", sc_method_name(methods[mi]),
                   samples[si] ? label : "auto", n, it, 1e3 * m, m / decode);
        }
    free(pts);
    free(t);
    sc_calibration_free(&cal);
    sc_image_free(&frame);
    sc_image_free(&psf);
    return 0;
}
