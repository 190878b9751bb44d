/* Accuracy vs time of the video solvers (analysis/video.md is made from its output).
 *   bench_video scene PSNR.png MOTION.png   PSNR, motion correlation and objective vs CPU
 *                                seconds, ADMM and FISTA side by side; ADMM at every
 *                                iteration around the crossings of FISTA 2000's PSNR and
 *                                objective (each a timed solve of its own)
 *   bench_video threads          1 vs 2 workers (ADMM), with the cores actually obtained
 *   bench_video paper [N]        the paper's 400x300x146 problem, N ADMM iterations (default
 *                                10): time and peak RSS
 *   bench_video profile SOLVER ITERATIONS THREADS [RHO]   one run, for a profiler */
#include <config.h>

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <unistd.h>

#include "../tests/video_scenes.h"
#include <spincam/solve2d.h>

#ifdef HAVE_CAIRO
#include <cairo.h>
#endif

typedef struct point {
    int solver;
    size_t iterations;
    double seconds, cpu, psnr, motion, objective; /* wall s, CPU s of this process */
} point;

static double cpu_seconds(void);

static size_t W = 160, H = 120, N = 32;

static void render(sc_image *frame, float *truth, sc_psfdict *dict, unsigned long seed)
{
    sc_image k;
    vt_star_kernel(&k, 49, 20.0, 0.25, 5.0);
    size_t sub = 4;
    double sweep = 85;
    double *ang = malloc(N * sub * sizeof(double));
    for (size_t i = 0; i < N * sub; i++) ang[i] = sweep * ((double)i + 0.5) / (double)(N * sub);
    sc_psfdict fine;
    sc_error err;
    sc_psfdict_build(&k, 24, 24, ang, N * sub, 1, 4, 0, &fine, &err);
    /* fine-time rendering with the FFT operator on the sub-step dictionary */
    float *x = calloc(W * H * N * sub, sizeof(float));
    memset(truth, 0, W * H * N * sizeof(float));
    for (size_t kk = 0; kk < N; kk++)
        for (size_t s = 0; s < sub; s++)
            for (size_t y = 0; y < H; y++)
                for (size_t i = 0; i < W; i++) {
                    double v = vt_scene_value(VT_BALL, W, H, N, kk, ((double)s + 0.5) / (double)sub, i, y);
                    x[((kk * sub + s) * H + y) * W + i] = (float)(v / (double)sub);
                    truth[(kk * H + y) * W + i] += (float)(v / (double)sub);
                }
    sc_video_op *op;
    sc_video_op_create(W, H, &fine, 1, &op, &err);
    frame->width = W, frame->height = H, frame->bits_per_sample = 32, frame->is_float = 1;
    frame->data = malloc(W * H * sizeof(float));
    sc_video_op_forward(op, x, frame->data);
    gsl_rng *rng = gsl_rng_alloc(gsl_rng_mt19937);
    gsl_rng_set(rng, seed); /* 0: GSL's default seed */
    for (size_t i = 0; i < W * H; i++) frame->data[i] += (float)gsl_ran_gaussian(rng, 0.002);
    gsl_rng_free(rng);
    sc_video_op_free(op);
    for (size_t i = 0; i < N; i++) ang[i] = sweep * ((double)i + 0.5) / (double)N;
    sc_psfdict_build(&k, 24, 24, ang, N, 1, 4, 0, dict, &err);
    sc_psfdict_free(&fine);
    free(ang), free(x), free(k.data);
}

static double bench_rho = 0; /* 0: the library's default penalty */

static point solve(const sc_image *frame, const sc_psfdict *dict, const float *truth, sc_solver s,
                   size_t iters, size_t threads, int plain)
{
    sc_solve2d_params p;
    sc_solve2d_params_init(&p);
    if (plain) p.relaxation = 1;
    if (bench_rho > 0) p.rho = bench_rho;
    p.solver = s;
    p.max_iterations = iters;
    p.check_every = iters; /* objective only at the end: time the solver, not the bookkeeping */
    p.threads = threads;
    sc_solve2d_result r;
    sc_error err;
    double c0 = cpu_seconds();
    if (sc_solve2d(frame, dict, &p, &r, &err)) {
        fprintf(stderr, "bench_video: %s\n", err.message);
        exit(1);
    }
    point pt = {(int)s, iters, r.seconds, cpu_seconds() - c0, vt_psnr(r.video, truth, W * H * N),
                vt_motion_corr(r.video, truth, N, W * H), r.objective};
    sc_solve2d_result_free(&r);
    return pt;
}

static int cmpd(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return x < y ? -1 : x > y;
}

static double field_of(const point *p, int motion) { return motion ? p->motion : p->psnr; }

static void plot(const char *path, const point *pts, size_t n, int motion)
{
#ifdef HAVE_CAIRO
    int w = 640, h = 420, l = 60, r = 20, t = 30, b = 50;
    cairo_surface_t *s = cairo_image_surface_create(CAIRO_FORMAT_RGB24, w, h);
    cairo_t *cr = cairo_create(s);
    cairo_set_source_rgb(cr, 1, 1, 1);
    cairo_paint(cr);
    double tmin = 1e30, tmax = 0, pmin = 1e30, pmax = -1e30;
    for (size_t i = 0; i < n; i++) {
        tmin = fmin(tmin, pts[i].cpu), tmax = fmax(tmax, pts[i].cpu);
        pmin = fmin(pmin, field_of(&pts[i], motion)), pmax = fmax(pmax, field_of(&pts[i], motion));
    }
    double lt0 = floor(log10(tmin)), lt1 = ceil(log10(tmax));
    double tick = motion ? 0.05 : 2;
    pmin = tick * (floor(pmin / tick) - 1), pmax = tick * (ceil(pmax / tick) + 1);
#define PX(tt) (l + (w - l - r) * (log10(tt) - lt0) / (lt1 - lt0))
#define PY(pp) (h - b - (h - t - b) * ((pp) - pmin) / (pmax - pmin))
    cairo_set_source_rgb(cr, 0, 0, 0);
    cairo_set_line_width(cr, 1);
    cairo_rectangle(cr, l, t, w - l - r, h - t - b);
    cairo_stroke(cr);
    cairo_set_font_size(cr, 12);
    char lab[64];
    for (double e = lt0; e <= lt1; e++) {
        snprintf(lab, sizeof lab, "%g s", pow(10, e));
        cairo_move_to(cr, PX(pow(10, e)) - 10, h - b + 16);
        cairo_show_text(cr, lab);
    }
    for (double p = pmin; p <= pmax + 1e-9; p += tick) {
        snprintf(lab, sizeof lab, motion ? "%.2f" : "%.0f", p);
        cairo_move_to(cr, 25, PY(p) + 4);
        cairo_show_text(cr, lab);
    }
    cairo_move_to(cr, w / 2 - 60, h - 12);
    cairo_show_text(cr, "CPU seconds, one thread (log)");
    cairo_move_to(cr, l, 20);
    cairo_show_text(cr, motion ? "motion correlation vs CPU s: ADMM (blue), FISTA as the paper (red)"
                               : "PSNR (dB) vs CPU s: ADMM (blue), FISTA as the paper (red)");
    for (int sv = 0; sv < 2; sv++) {
        cairo_set_source_rgb(cr, sv ? 0.8 : 0.1, 0.1, sv ? 0.1 : 0.8);
        cairo_set_line_width(cr, 2);
        int first = 1;
        for (size_t i = 0; i < n; i++) {
            if (pts[i].solver != sv) continue;
            if (first) cairo_move_to(cr, PX(pts[i].cpu), PY(field_of(&pts[i], motion)));
            else cairo_line_to(cr, PX(pts[i].cpu), PY(field_of(&pts[i], motion)));
            first = 0;
        }
        cairo_stroke(cr);
        for (size_t i = 0; i < n; i++)
            if (pts[i].solver == sv) {
                cairo_arc(cr, PX(pts[i].cpu), PY(field_of(&pts[i], motion)), 3, 0, 6.3);
                cairo_fill(cr);
            }
    }
    cairo_surface_write_to_png(s, path);
    cairo_destroy(cr);
    cairo_surface_destroy(s);
#else
    (void)pts, (void)n, (void)motion;
    fprintf(stderr, "bench_video: rebuilt without cairo, no plot %s\n", path);
#endif
}

/* ADMM and FISTA side by side in one run, one thread each, interleaved (the load of a
 * shared machine hits both alike); time is CPU seconds of the solve (one thread: what it
 * costs, whatever else the machine runs), the median of REPS runs, wall seconds beside it.
 * Plain ADMM (relaxation 1, the solver before over-relaxation) runs alongside as the
 * baseline. FISTA's 100-1000 points are curve points, run once. */
enum { REPS = 3 };

static const char *solver_label(int s) { return s == 1 ? "fista" : s == 2 ? "admm (plain)" : "admm"; }

/* The first point of the solver at or past the reference's PSNR minus tol (dB) and at or
 * below its objective: the first measured point (every iteration near the crossings, see
 * fine_window), not an interpolated crossing. */
static void report_reach(const char *what, const point *pts, size_t np, int solver, const point *ref, double tol)
{
    int hit_psnr = 0, hit_obj = 0;
    for (size_t i = 0; i < np; i++) {
        if (pts[i].solver != solver) continue;
        if (!hit_psnr && pts[i].psnr >= ref->psnr - tol) {
            printf("%s reaches FISTA 2000's PSNR%s at %zu iterations (%.3f dB) in %.3f CPU s: %.1fx sooner.\n",
                   what, tol > 0 ? " minus the tolerance" : "", pts[i].iterations, pts[i].psnr, pts[i].cpu,
                   ref->cpu / pts[i].cpu);
            hit_psnr = 1;
        }
        if (tol == 0 && !hit_obj && pts[i].objective <= ref->objective) {
            printf("%s reaches FISTA 2000's objective at %zu iterations in %.3f CPU s: %.1fx sooner.\n", what,
                   pts[i].iterations, pts[i].cpu, ref->cpu / pts[i].cpu);
            hit_obj = 1;
        }
    }
    double best = 0;
    size_t at = 0;
    for (size_t i = 0; i < np; i++)
        if (pts[i].solver == solver && pts[i].psnr > best) best = pts[i].psnr, at = pts[i].iterations;
    if (!hit_psnr)
        printf("%s does not reach FISTA 2000's PSNR%s within its last point (best %.2f dB at %zu iterations).\n",
               what, tol > 0 ? " minus the tolerance" : "", best, at);
    if (tol == 0 && !hit_obj) printf("%s does not reach FISTA 2000's objective within its last point.\n", what);
}

/* The spread of the PSNR over noise draws: the converged ADMM (300 iterations) on SEEDS
 * renderings that differ only in the noise's seed. A PSNR difference below it is not a
 * difference in quality this scene can show. */
enum { SEEDS = 5 };

static double noise_spread(void)
{
    double ps[SEEDS], mean = 0, var = 0, lo = 1e30, hi = -1e30;
    for (unsigned long sd = 0; sd < SEEDS; sd++) {
        sc_image frame;
        float *truth = malloc(W * H * N * sizeof(float));
        sc_psfdict dict;
        render(&frame, truth, &dict, sd);
        ps[sd] = solve(&frame, &dict, truth, SC_SOLVER_ADMM, 300, 1, 0).psnr;
        free(truth), free(frame.data);
        sc_psfdict_free(&dict);
        mean += ps[sd] / SEEDS, lo = fmin(lo, ps[sd]), hi = fmax(hi, ps[sd]);
    }
    for (int i = 0; i < SEEDS; i++) var += (ps[i] - mean) * (ps[i] - mean) / (SEEDS - 1);
    printf("Noise draws (ADMM 300 iterations, %d noise seeds, the same scene): PSNR %.3f..%.3f dB, "
           "standard deviation %.3f dB.\n", SEEDS, lo, hi, sqrt(var));
    return sqrt(var);
}

static void print_load(const char *when)
{
    double load[3] = {0, 0, 0};
    FILE *f = fopen("/proc/loadavg", "r");
    if (f) {
        if (fscanf(f, "%lf %lf %lf", &load[0], &load[1], &load[2]) != 3) load[0] = -1;
        fclose(f);
    }
    printf("Load average %s: %.2f (1 min), %.2f (5 min) on %ld cores.\n", when, load[0], load[1],
           sysconf(_SC_NPROCESSORS_ONLN));
}

static int cmp_point(const void *a, const void *b)
{
    const point *x = a, *y = b;
    if (x->solver != y->solver) return x->solver < y->solver ? -1 : 1;
    return x->iterations < y->iterations ? -1 : x->iterations > y->iterations;
}

/* Fine points: every iteration strictly inside each coarse bracket (lo, hi] where the
 * ADMM curve (coarse points ai) first reaches a target, so that a crossing is the first
 * iteration at or past it, not the next multiple of 10. Appends to it[] and returns the
 * new count (no duplicates of coarse points). */
static size_t fine_window(const point *coarse, size_t na, double target, int objective, size_t *it, size_t cnt,
                          size_t cap)
{
    for (size_t i = 0; i < na; i++) {
        int hit = objective ? coarse[i].objective <= target : coarse[i].psnr >= target;
        if (!hit) continue;
        size_t lo = i ? coarse[i - 1].iterations : 0;
        for (size_t k = lo + 1; k < coarse[i].iterations && cnt < cap; k++) {
            int dup = 0;
            for (size_t j = 0; j < cnt; j++) dup |= it[j] == k;
            if (!dup) it[cnt++] = k;
        }
        break;
    }
    return cnt;
}

static int scene(const char *png_psnr, const char *png_motion)
{
    print_load("before the scene runs");
    sc_image frame;
    float *truth = malloc(W * H * N * sizeof(float));
    sc_psfdict dict;
    render(&frame, truth, &dict, 0);
    size_t ai[] = {10, 20, 30, 40, 60, 70, 80, 90, 100, 110, 120, 130, 140, 150, 200, 300}, fi[] = {100, 300, 1000, 2000}, pi[] = {40, 80, 200};
    size_t na = sizeof ai / sizeof ai[0], nf = sizeof fi / sizeof fi[0], npl = sizeof pi / sizeof pi[0];
    size_t np = na + nf + npl;
    enum { MAXP = 160, FREPS = 2 * REPS };
    point pts[MAXP];
    double cpu[MAXP][REPS], wall[MAXP][REPS], fcpu[FREPS], fwall[FREPS];
    size_t nfista = 0;
    for (int rep = 0; rep < REPS; rep++) {
        size_t longest = na > nf ? na : nf;
        for (size_t i = 0; i < longest; i++) {
            if (i < nf && (rep == 0 || i + 1 == nf)) {
                point q = solve(&frame, &dict, truth, SC_SOLVER_FISTA, fi[i], 1, 0);
                pts[na + i] = q, cpu[na + i][rep] = q.cpu, wall[na + i][rep] = q.seconds;
                if (i + 1 == nf) fcpu[nfista] = q.cpu, fwall[nfista++] = q.seconds;
            }
            if (i < na) {
                point q = solve(&frame, &dict, truth, SC_SOLVER_ADMM, ai[i], 1, 0);
                pts[i] = q, cpu[i][rep] = q.cpu, wall[i][rep] = q.seconds;
            }
            if (i < npl) {
                point q = solve(&frame, &dict, truth, SC_SOLVER_ADMM, pi[i], 1, 1);
                q.solver = 2;
                pts[na + nf + i] = q, cpu[na + nf + i][rep] = q.cpu, wall[na + nf + i][rep] = q.seconds;
            }
        }
    }
    double sd = noise_spread();
    /* Fine points around the crossings of FISTA 2000's PSNR (exactly, minus one noise-draw
     * sd, minus 0.1 dB) and its objective: every iteration, each a solve of its own whose
     * CPU time is measured (the PSNR is computed after the timed solve), REPS times,
     * interleaved with FISTA 2000 again (its time is the median of all its runs). The
     * iterates do not depend on the run (one thread), so the coarse points place the
     * windows. */
    const point *fref = &pts[na + nf - 1];
    size_t fit[MAXP], nfine = 0;
    nfine = fine_window(pts, na, fref->psnr, 0, fit, nfine, MAXP - np);
    nfine = fine_window(pts, na, fref->psnr - sd, 0, fit, nfine, MAXP - np);
    nfine = fine_window(pts, na, fref->psnr - 0.1, 0, fit, nfine, MAXP - np);
    nfine = fine_window(pts, na, fref->objective, 1, fit, nfine, MAXP - np);
    for (int rep = 0; rep < REPS; rep++) {
        for (size_t j = 0; j < nfine; j++) {
            if (j == nfine / 2) {
                point q = solve(&frame, &dict, truth, SC_SOLVER_FISTA, fi[nf - 1], 1, 0);
                fcpu[nfista] = q.cpu, fwall[nfista++] = q.seconds;
            }
            point q = solve(&frame, &dict, truth, SC_SOLVER_ADMM, fit[j], 1, 0);
            pts[np + j] = q, cpu[np + j][rep] = q.cpu, wall[np + j][rep] = q.seconds;
        }
        if (nfine == 0) {
            point q = solve(&frame, &dict, truth, SC_SOLVER_FISTA, fi[nf - 1], 1, 0);
            fcpu[nfista] = q.cpu, fwall[nfista++] = q.seconds;
        }
    }
    size_t nall = np + nfine;
    for (size_t i = 0; i < nall; i++) {
        int once = pts[i].solver == 1 && i + 1 != na + nf;
        if (once) continue;
        qsort(cpu[i], REPS, sizeof(double), cmpd);
        qsort(wall[i], REPS, sizeof(double), cmpd);
        pts[i].cpu = cpu[i][REPS / 2], pts[i].seconds = wall[i][REPS / 2];
    }
    qsort(fcpu, nfista, sizeof(double), cmpd);
    qsort(fwall, nfista, sizeof(double), cmpd);
    /* median of an even count: the mean of the middle two */
    pts[na + nf - 1].cpu = 0.5 * (fcpu[(nfista - 1) / 2] + fcpu[nfista / 2]);
    pts[na + nf - 1].seconds = 0.5 * (fwall[(nfista - 1) / 2] + fwall[nfista / 2]);
    float *flat = malloc(W * H * N * sizeof(float));
    for (size_t i = 0; i < W * H; i++) {
        double m = 0;
        for (size_t k = 0; k < N; k++) m += truth[k * W * H + i];
        for (size_t k = 0; k < N; k++) flat[k * W * H + i] = (float)(m / (double)N);
    }
    printf("Static video (every frame the truth's temporal mean, no motion): %.2f dB, motion correlation 0.\n\n",
           vt_psnr(flat, truth, W * H * N));
    free(flat);
    printf("| solver | iterations | CPU s (median of %d) | wall s | PSNR (dB) | motion corr. | objective |\n"
           "|---|---:|---:|---:|---:|---:|---:|\n", REPS);
    for (size_t i = 0; i < np; i++) {
        int once = pts[i].solver == 1 && i + 1 != na + nf, f2k = i + 1 == na + nf;
        char cpus[48];
        if (f2k) snprintf(cpus, sizeof cpus, "%.3f (median of %zu)", pts[i].cpu, nfista);
        else snprintf(cpus, sizeof cpus, "%.3f%s", pts[i].cpu, once ? " (1 run)" : "");
        printf("| %s | %zu | %s | %.3f | %.2f | %.3f | %.6g |\n", solver_label(pts[i].solver), pts[i].iterations,
               cpus, pts[i].seconds, pts[i].psnr, pts[i].motion, pts[i].objective);
    }
    point f2000 = pts[na + nf - 1];
    qsort(pts + np, nfine, sizeof(point), cmp_point);
    printf("\nFine points (ADMM, every iteration inside the coarse brackets of the crossings; CPU s the "
           "median of %d solves of that many iterations):\n\n| iterations | CPU s | PSNR (dB) | objective |\n"
           "|---:|---:|---:|---:|\n", REPS);
    for (size_t i = np; i < nall; i++)
        printf("| %zu | %.3f | %.3f | %.6f |\n", pts[i].iterations, pts[i].cpu, pts[i].psnr, pts[i].objective);
    qsort(pts, nall, sizeof(point), cmp_point);
    printf("\nFISTA 2000 iterations: %.3f dB, motion correlation %.3f, objective %.6g, in %.2f CPU s (median of "
           "%zu runs: %.2f..%.2f).\n", f2000.psnr, f2000.motion, f2000.objective, f2000.cpu, nfista, fcpu[0],
           fcpu[nfista - 1]);
    report_reach("ADMM (relaxation 1.8)", pts, nall, 0, &f2000, 0);
    report_reach("Plain ADMM", pts, nall, 2, &f2000, 0);
    double tols[2] = {sd, 0.1};
    for (int i = 0; i < 2; i++) {
        printf("Tolerance %.3f dB (%.1f standard deviations of the noise draws' PSNR):\n", tols[i], tols[i] / sd);
        report_reach("ADMM (relaxation 1.8)", pts, nall, 0, &f2000, tols[i]);
        report_reach("Plain ADMM", pts, nall, 2, &f2000, tols[i]);
    }
    print_load("after the scene runs");
    plot(png_psnr, pts, nall, 0);
    plot(png_motion, pts, nall, 1);
    free(truth), free(frame.data);
    sc_psfdict_free(&dict);
    return 0;
}

static int paper(size_t iters)
{
    W = 400, H = 300, N = 146;
    sc_image k;
    vt_star_kernel(&k, 201, 80.0, 0.25, 5.0);
    double *ang = malloc(N * sizeof(double));
    for (size_t i = 0; i < N; i++) ang[i] = 90.0 * ((double)i + 0.5) / (double)N;
    sc_psfdict dict;
    sc_error err;
    sc_psfdict_build(&k, 100, 100, ang, N, 1, 1, 0, &dict, &err);
    sc_image frame = {W, H, calloc(W * H, sizeof(float)), 32, 1};
    for (size_t y = 100; y < 200; y++)
        for (size_t x = 150; x < 250; x++) frame.data[y * W + x] = 1.0f;
    sc_solve2d_params p;
    sc_solve2d_params_init(&p);
    p.max_iterations = iters;
    p.check_every = iters;
    p.max_memory_bytes = (size_t)2 << 30;
    p.threads = 2;
    sc_solve2d_result r;
    double c0 = cpu_seconds();
    if (sc_solve2d(&frame, &dict, &p, &r, &err)) {
        fprintf(stderr, "bench_video: %s\n", err.message);
        return 1;
    }
    double cpu = cpu_seconds() - c0;
    struct rusage ru;
    getrusage(RUSAGE_SELF, &ru);
    printf("Paper size %zux%zux%zu, PSF radius %zu, within the 2 GiB limit: ADMM estimate %.0f MiB, peak "
           "RSS %.0f MiB; %zu iterations (2 threads) %.1f s wall, %.1f CPU s, setup included: %.2f s wall "
           "per iteration. FISTA estimate %.0f MiB.\n",
           W, H, N, dict.radius, (double)r.memory_bytes / 1048576.0, (double)ru.ru_maxrss / 1024.0,
           iters, r.seconds, cpu, r.seconds / (double)iters,
           (double)sc_solve2d_memory_bytes(W, H, &dict, SC_SOLVER_FISTA) / 1048576.0);
    sc_solve2d_result_free(&r);
    sc_psfdict_free(&dict);
    free(ang), free(k.data), free(frame.data);
    return 0;
}

static double cpu_seconds(void)
{ /* this process, all threads */
    struct rusage ru;
    getrusage(RUSAGE_SELF, &ru);
    return (double)ru.ru_utime.tv_sec + 1e-6 * (double)ru.ru_utime.tv_usec + (double)ru.ru_stime.tv_sec +
           1e-6 * (double)ru.ru_stime.tv_usec;
}

/* 1 vs 2 workers: medians of 7 interleaved runs of ADMM, 50 iterations, with the cores the
 * process actually got (CPU seconds / wall seconds) and the load average: on a shared
 * machine a second worker only helps when a core is free. */
static int threads(void)
{
    sc_image frame;
    float *truth = malloc(W * H * N * sizeof(float));
    sc_psfdict dict;
    render(&frame, truth, &dict, 0);
    enum { TREPS = 7 };
    double t1[TREPS], t2[TREPS], cpu[2] = {0, 0}, wall[2] = {0, 0};
    for (int rep = 0; rep < TREPS; rep++) {
        double c0 = cpu_seconds();
        t1[rep] = solve(&frame, &dict, truth, SC_SOLVER_ADMM, 50, 1, 0).seconds;
        double c1 = cpu_seconds();
        t2[rep] = solve(&frame, &dict, truth, SC_SOLVER_ADMM, 50, 2, 0).seconds;
        double c2 = cpu_seconds();
        cpu[0] += c1 - c0, cpu[1] += c2 - c1, wall[0] += t1[rep], wall[1] += t2[rep];
    }
    qsort(t1, TREPS, sizeof(double), cmpd);
    qsort(t2, TREPS, sizeof(double), cmpd);
    double load[3] = {0, 0, 0};
    FILE *f = fopen("/proc/loadavg", "r");
    if (f) {
        if (fscanf(f, "%lf %lf %lf", &load[0], &load[1], &load[2]) != 3) load[0] = -1;
        fclose(f);
    }
    printf("Threads (ADMM, 50 iterations, median of %d interleaved runs): 1 worker %.3f s, 2 workers "
           "%.3f s, speed-up %.2fx. Cores the process got (CPU s / wall s): %.2f with 1 worker, %.2f "
           "with 2; load average %.2f on %ld cores.\n",
           TREPS, t1[TREPS / 2], t2[TREPS / 2], t1[TREPS / 2] / t2[TREPS / 2], cpu[0] / wall[0], cpu[1] / wall[1],
           load[0], sysconf(_SC_NPROCESSORS_ONLN));
    free(truth), free(frame.data);
    sc_psfdict_free(&dict);
    return 0;
}

/* One solver for a given number of iterations on the benchmark scene (for a profiler). */
static int profile(const char *solver, size_t iters, size_t threads)
{
    sc_image frame;
    float *truth = malloc(W * H * N * sizeof(float));
    sc_psfdict dict;
    render(&frame, truth, &dict, 0);
    point pt = solve(&frame, &dict, truth, strcmp(solver, "fista") == 0 ? SC_SOLVER_FISTA : SC_SOLVER_ADMM,
                     iters, threads, 0);
    printf("%s %zu iterations, %zu threads: %.3f s wall, %.3f CPU s (%.2f CPU ms per iteration), PSNR %.3f dB, "
           "objective %.6g\n",
           solver, iters, threads, pt.seconds, pt.cpu, 1e3 * pt.cpu / (double)iters, pt.psnr, pt.objective);
    free(truth), free(frame.data);
    sc_psfdict_free(&dict);
    return 0;
}

int main(int argc, char **argv)
{
    if ((argc == 5 || argc == 6) && strcmp(argv[1], "profile") == 0) {
        if (argc == 6) bench_rho = atof(argv[5]);
        return profile(argv[2], (size_t)atol(argv[3]), (size_t)atol(argv[4]));
    }
    if (argc == 4 && strcmp(argv[1], "scene") == 0) return scene(argv[2], argv[3]);
    if ((argc == 2 || argc == 3) && strcmp(argv[1], "paper") == 0)
        return paper(argc == 3 ? (size_t)atol(argv[2]) : 10);
    if (argc == 2 && strcmp(argv[1], "threads") == 0) return threads();
    fprintf(stderr, "usage: bench_video scene PSNR.png MOTION.png | bench_video paper [ITERATIONS] | "
                    "bench_video threads | bench_video profile admm|fista ITERATIONS THREADS [RHO]\n");
    return 2;
}
