/* Benchmark: `spincam flicker` end to end on a full frame, and where its time goes.
 * Usage: bench_flicker_e2e SPINCAM FRAME.tif PSF.tif EXPOSURE_S RPM ccw|cw [RUNS]
 * Prints medians over RUNS of: decoding the two TIFFs (the baseline), each stage of the
 * flicker path run in this process (calibrate, find sources, recover, analyse, write JSON),
 * and the wall and CPU time of the whole CLI (SPINCAM flicker ... --json to a temporary
 * file, a child process), with ratios to the decoding time measured in the same run.
 * The process pins itself (and so the child) to one CPU: the target is for one core.
 * SPINCAM should be the real executable, not libtool's wrapper script (make
 * bench-flicker-e2e runs this under libtool --mode=execute, which passes the binary). */
#define _GNU_SOURCE /* sched_setaffinity, CPU_SET */
#include <spincam/flicker.h>
#include <spincam/report.h>
#include <spincam/solve1d.h>

#include <gsl/gsl_sort.h>
#include <gsl/gsl_statistics_double.h>
#include <sched.h>
#include <sys/prctl.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include "bench_util.h"

extern char **environ;

static double children_cpu(void)
{
    struct rusage ru;
    getrusage(RUSAGE_CHILDREN, &ru);
    return (double)ru.ru_utime.tv_sec + 1e-6 * (double)ru.ru_utime.tv_usec +
           (double)ru.ru_stime.tv_sec + 1e-6 * (double)ru.ru_stime.tv_usec;
}

/* Runs argv as a child with stdout/stderr left alone; returns its exit status. With
 * no_thp the child runs with transparent huge pages disabled (prctl), as on a kernel
 * without them, to show what spincam's huge-page buffers buy. */
static int run(char **argv, int no_thp)
{
    pid_t pid = fork();
    if (pid < 0)
        return -1;
    if (pid == 0) {
        if (no_thp && prctl(PR_SET_THP_DISABLE, 1, 0, 0, 0))
            _exit(126);
        execve(argv[0], argv, environ);
        _exit(127);
    }
    int status;
    if (waitpid(pid, &status, 0) < 0)
        return -1;
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

/* Restricts this process (and its children) to the first CPU it may run on; returns that
 * CPU, or -1. */
static int pin_to_one_cpu(void)
{
    cpu_set_t set;
    if (sched_getaffinity(0, sizeof set, &set))
        return -1;
    for (int c = 0; c < CPU_SETSIZE; c++) {
        if (!CPU_ISSET(c, &set))
            continue;
        cpu_set_t one;
        CPU_ZERO(&one);
        CPU_SET(c, &one);
        return sched_setaffinity(0, sizeof one, &one) ? -1 : c;
    }
    return -1;
}

static void fail(const sc_error *err)
{
    fprintf(stderr, "bench_flicker_e2e: %s\n", err->message);
    exit(1);
}

int main(int argc, char **argv)
{
    if (argc < 7) {
        fprintf(stderr, "usage: bench_flicker_e2e SPINCAM FRAME.tif PSF.tif EXPOSURE_S RPM ccw|cw [RUNS]\n");
        return 2;
    }
    int runs = argc > 7 ? atoi(argv[7]) : 9;
    if (runs < 1)
        runs = 1;
    int cpu = pin_to_one_cpu();
    if (cpu < 0)
        fprintf(stderr, "bench_flicker_e2e: could not pin to one CPU; timing on all allowed\n");
    else
        printf("pinned to CPU %d (the child process inherits it)\n\n", cpu);
    enum { DECODE, CALIBRATE, FIND, RECOVER, ANALYSE, JSON, STAGES };
    static const char *const names[STAGES] = {"decode both TIFFs", "calibrate (sc_calibrate)",
                                              "find sources (sc_sources_select)",
                                              "recover (sc_recover_signal, default tv)",
                                              "analyse (sc_flicker_analyze)", "write JSON"};
    double *t[STAGES];
    for (int s = 0; s < STAGES; s++)
        t[s] = malloc((size_t)runs * sizeof *t[s]);
    double *cli_wall = malloc((size_t)runs * sizeof *cli_wall);
    double *cli_cpu = malloc((size_t)runs * sizeof *cli_cpu);
    double *cli_wall_nothp = malloc((size_t)runs * sizeof *cli_wall_nothp);
    char json[] = "/tmp/bench-flicker-XXXXXX";
    int fd = mkstemp(json);
    if (fd < 0) {
        perror("mkstemp");
        return 1;
    }
    close(fd);
    sc_rotation rot = {atof(argv[5]), atof(argv[4]), strcmp(argv[6], "cw") == 0 ? SC_CW : SC_CCW, 0, 0};
    sc_spectrum_context *ctx;
    sc_error err;
    if (sc_spectrum_context_new(&ctx, &err))
        fail(&err);
    for (int r = 0; r < runs; r++) {
        sc_image frame, psf;
        double t0 = bench_now();
        if (sc_image_read(argv[2], NULL, 0, &frame, &err) || sc_image_read(argv[3], NULL, 0, &psf, &err))
            fail(&err);
        double t1 = bench_now();
        sc_calibration cal;
        if (sc_calibrate(&psf, NULL, argv[3], NULL, &cal, &err))
            fail(&err);
        double t2 = bench_now();
        sc_point *pts;
        size_t np;
        /* as spincam flicker chooses them: the calibration's, re-centroided */
        if (sc_sources_select(&frame, &cal, NULL, &pts, &np, NULL, &err))
            fail(&err);
        double t3 = bench_now();
        sc_recover_options o;
        sc_recover_options_init(&o);
        sc_signal sig;
        if (sc_recover_signal(&frame, &cal, pts[0].x, pts[0].y, &rot, &o, &sig, &err))
            fail(&err);
        double t4 = bench_now();
        sc_flicker_options fo;
        sc_flicker_options_init(&fo);
        fo.exposure_s = rot.exposure_s;
        sc_flicker_report rep;
        if (sc_flicker_analyze(ctx, &sig, sc_method_name(o.method), &fo, &rep, &err))
            fail(&err);
        double t5 = bench_now();
        sc_report_entry e = {argv[2], 0, &rep, NULL, NULL, 0, 0};
        if (sc_report_write_json(json, NULL, &e, 1, &err))
            fail(&err);
        double t6 = bench_now();
        t[DECODE][r] = t1 - t0;
        t[CALIBRATE][r] = t2 - t1;
        t[FIND][r] = t3 - t2;
        t[RECOVER][r] = t4 - t3;
        t[ANALYSE][r] = t5 - t4;
        t[JSON][r] = t6 - t5;
        sc_flicker_report_free(&rep);
        sc_signal_free(&sig);
        free(pts);
        sc_calibration_free(&cal);
        sc_image_free(&frame);
        sc_image_free(&psf);

        static char flicker[] = "flicker", psf_opt[] = "--psf", exp_opt[] = "--exposure",
                    rpm_opt[] = "--rpm", dir_opt[] = "--direction", json_opt[] = "--json", quiet[] = "-q";
        char *cmd[] = {argv[1], flicker, argv[2], psf_opt, argv[3], exp_opt, argv[4], rpm_opt,
                       argv[5], dir_opt, argv[6], json_opt, json, quiet, NULL};
        double c0 = children_cpu(), w0 = bench_now();
        int rc = run(cmd, 0);
        cli_wall[r] = bench_now() - w0;
        cli_cpu[r] = children_cpu() - c0;
        w0 = bench_now();
        int rc2 = run(cmd, 1);
        cli_wall_nothp[r] = bench_now() - w0;
        if (rc != 0 || rc2 != 0) {
            fprintf(stderr, "bench_flicker_e2e: %s flicker exited with %d\n", argv[1], rc ? rc : rc2);
            return 1;
        }
    }
    double m[STAGES], sum = 0;
    for (int s = 0; s < STAGES; s++) {
        m[s] = bench_median(t[s], (size_t)runs);
        if (s)
            sum += m[s];
    }
    printf("| stage (in process, median of %d) | ms | x decode |\n|---|---:|---:|\n", runs);
    for (int s = 0; s < STAGES; s++)
        printf("| %s | %.1f | %.2f |\n", names[s], 1e3 * m[s], m[s] / m[DECODE]);
    printf("| sum after decoding | %.1f | %.2f |\n", 1e3 * sum, sum / m[DECODE]);
    double w = bench_median(cli_wall, (size_t)runs), c = bench_median(cli_cpu, (size_t)runs);
    printf("\nspincam flicker --json (child process, median of %d): %.3f s wall, %.3f s CPU; "
           "%.2fx decode (wall), target 0.3 s\n", runs, w, c, w / m[DECODE]);
    double wn = bench_median(cli_wall_nothp, (size_t)runs);
    printf("the same with transparent huge pages disabled (prctl): %.3f s wall, %.2fx decode, "
           "%.2fx the run with them\n", wn, wn / m[DECODE], wn / w);
    unlink(json);
    sc_spectrum_context_free(ctx);
    for (int s = 0; s < STAGES; s++)
        free(t[s]);
    free(cli_wall);
    free(cli_cpu);
    free(cli_wall_nothp);
    return 0;
}
