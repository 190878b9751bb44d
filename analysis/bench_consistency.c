/* make bench-consistency: what the consistency checks (src/lib/consistency*.c) cost on the
 * default fixture, in process: the per-source checks (--source snap, lobe radius, sweep
 * against the lit arc) and the calibration's stationary check, CPU time of this thread,
 * medians of 31 runs. Numbers in analysis/consistency-cost.md. */
#include <spincam/consistency.h>
#include <spincam/image.h>
#include <spincam/psf.h>

#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#include "internal/calib_internal.h"

static double cpu_now(void)
{
    struct timespec t;
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

static int by_value(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

int main(int argc, char **argv)
{
    if (argc != 6) {
        fprintf(stderr, "usage: %s FRAME PSF EXPOSURE_S RPM X,Y\n", argv[0]);
        return 2;
    }
    sc_image f = {0}, p = {0};
    sc_error e;
    sc_image_read_options ro;
    sc_image_read_options_init(&ro);
    sc_calibration cal;
    if (sc_image_read(argv[1], &ro, 0, &f, &e) || sc_image_read(argv[2], &ro, 0, &p, &e) ||
        sc_calibrate(&p, NULL, argv[2], NULL, &cal, &e)) {
        fprintf(stderr, "%s\n", e.message);
        return 1;
    }
    double bg, sigma, x0, y0;
    if (sci_image_background(&f, &bg, &sigma, &e) || sscanf(argv[5], "%lf,%lf", &x0, &y0) != 2) {
        fprintf(stderr, "background or position\n");
        return 1;
    }
    sc_rotation rot = {atof(argv[4]), atof(argv[3]), SC_CCW, 0, 0};
    enum { N = 31 };
    double ts[N], tc[N];
    for (int i = 0; i < N; i++) {
        double x = x0, y = y0;
        sc_notes notes = {0};
        double t0 = cpu_now();
        if (sc_source_snap(&f, &cal, bg, sigma, &x, &y, &notes, &e) ||
            sc_frame_check_source(&f, sc_calibration_for(&cal, x, y), x, y, &rot, 0, bg, sigma, &e)) {
            fprintf(stderr, "%s\n", e.message);
            return 1;
        }
        ts[i] = cpu_now() - t0;
        sc_notes_free(&notes);
        t0 = cpu_now();
        sc_calibration_check_stationary(&cal, argv[2], &e);
        tc[i] = cpu_now() - t0;
    }
    qsort(ts, N, sizeof *ts, by_value);
    qsort(tc, N, sizeof *tc, by_value);
    printf("per-source checks (snap, lobe radius, sweep): median %.3f ms CPU\n", 1e3 * ts[N / 2]);
    printf("calibration stationary check: median %.3f ms CPU (%d runs)\n", 1e3 * tc[N / 2], N);
    sc_calibration_free(&cal);
    sc_image_free(&f);
    sc_image_free(&p);
    return 0;
}
