/* The video solvers on synthetic scenes: objective decrease, both solvers reaching the
 * same objective, and PSNR against the truth on a bouncing ball and a strobed dense scene. */
#include "testutil.h"
#include "video_scenes.h"

#include <spincam/solve2d.h>

static double static_psnr;

static double run(vt_scene_kind kind, sc_solver solver, size_t iters, double lt, double ltv,
                  double rho, int monotone, double *objective, sc_solve2d_result *keep)
{
    size_t w = 48, h = 40, n = 8;
    sc_image k, frame;
    double kr = getenv("VT_R") ? atof(getenv("VT_R")) : 9.0;
    size_t ks = 2 * (size_t)(kr + 4) + 1;
    vt_star_kernel(&k, ks, kr, 0.25, 5.0);
    float *truth = malloc(w * h * n * sizeof(float));
    sc_psfdict dict;
    vt_render(kind, &k, (double)(ks - 1) / 2, w, h, n, 80, 6, 0.002, 7, &frame, truth, &dict);
    sc_solve2d_params p;
    sc_solve2d_params_init(&p);
    p.solver = solver;
    p.max_iterations = iters;
    if (ltv >= 0) p.lambda_x = p.lambda_y = ltv; /* < 0: the defaults */
    if (lt >= 0) p.lambda_t = lt;
    p.rho = rho;
    p.monotone = monotone;
    if (getenv("VT_L1")) p.lambda_l1 = atof(getenv("VT_L1"));
    sc_solve2d_result r;
    sc_error err;
    sc_status st = sc_solve2d(&frame, &dict, &p, &r, &err);
    CHECK(st == SC_OK, "solve: %s", err.message);
    double psnr = st == SC_OK ? vt_psnr(r.video, truth, w * h * n) : 0;
    /* the best video without temporal information: every frame the truth's time mean */
    float *flat = malloc(w * h * n * sizeof(float));
    for (size_t i = 0; i < w * h; i++) {
        double m = 0;
        for (size_t j = 0; j < n; j++) m += truth[j * w * h + i];
        for (size_t j = 0; j < n; j++) flat[j * w * h + i] = (float)(m / (double)n);
    }
    static_psnr = vt_psnr(flat, truth, w * h * n);
    free(flat);
    *objective = r.objective;
    if (getenv("VT_VERBOSE"))
        fprintf(stderr, "%s %s it %zu lt %g rho %g: obj %.6g psnr %.2f dB (static %.2f) %.3f s\n",
                kind == VT_BALL ? "ball" : "strobe", sc_solver_name(solver), r.iterations, lt, rho,
                r.objective, psnr, static_psnr, r.seconds);
    if (keep) *keep = r;
    else sc_solve2d_result_free(&r);
    free(k.data), free(frame.data), free(truth);
    sc_psfdict_free(&dict);
    return psnr;
}

static void test_scene(vt_scene_kind kind, double over_static, int same_objective)
{
    const char *name = kind == VT_BALL ? "ball" : "strobe";
    double oa, of, om;
    sc_solve2d_result ra, rf, rm;
    double pa = run(kind, SC_SOLVER_ADMM, 200, -1, -1, 0, 0, &oa, &ra);
    double sp = static_psnr;
    double pf = run(kind, SC_SOLVER_FISTA, 2000, -1, -1, 0, 0, &of, &rf);
    run(kind, SC_SOLVER_FISTA, 300, -1, -1, 0, 1, &om, &rm);
    /* the static video (the truth's temporal mean, computed above from the truth) is what
     * a reconstruction without motion scores at best */
    CHECK(pa >= sp + over_static, "%s ADMM PSNR %.2f dB not %.1f dB over the static video's %.2f", name,
          pa, over_static, sp);
    CHECK(pf >= sp + over_static, "%s FISTA PSNR %.2f dB not %.1f dB over the static video's %.2f", name,
          pf, over_static, sp);
    /* both solvers minimise the same objective. FISTA's approximate (Kamilov) TV prox stalls
     * above the minimum (ball 0.27 %, strobe 0.6 %: the same at 6000 iterations), so ADMM
     * must be no higher than FISTA, and at the minimum: within 1e-3 of its own 1000-iteration
     * value (ball). */
    CHECK(oa <= of * (1 + 1e-3), "%s: ADMM 200 objective %.8g above FISTA 2000's %.8g", name, oa, of);
    if (same_objective) {
        double olong;
        run(kind, SC_SOLVER_ADMM, 1000, -1, -1, 0, 0, &olong, NULL);
        CHECK(fabs(oa - olong) <= 1e-3 * olong, "%s: ADMM 200 objective %.8g vs ADMM 1000's %.8g (rel %.2g)", name,
              oa, olong, fabs(oa - olong) / olong);
        CHECK(olong <= oa * (1 + 1e-6), "%s: ADMM 1000 objective %.8g above ADMM 200's %.8g", name, olong, oa);
    }
    /* objective decrease: ADMM from iteration 30 on (within float noise), monotone FISTA everywhere */
    for (size_t i = 1; i < ra.trace_count; i++) {
        if (ra.trace[i].iteration < 30) continue;
        CHECK(ra.trace[i].objective <= ra.trace[i - 1].objective * (1 + 1e-4), "%s ADMM objective rose at %zu: %.9g -> %.9g",
              name, ra.trace[i].iteration, ra.trace[i - 1].objective, ra.trace[i].objective);
    }
    CHECK(ra.trace[ra.trace_count - 1].objective < 0.5 * ra.trace[0].objective, "%s ADMM: little decrease", name);
    for (size_t i = 1; i < rm.trace_count; i++)
        CHECK(rm.trace[i].objective <= rm.trace[i - 1].objective, "%s monotone FISTA rose at %zu", name,
              rm.trace[i].iteration);
    CHECK(rm.objective < 0.5 * rm.trace[0].objective, "%s monotone FISTA: little decrease", name);
    CHECK(rf.trace[rf.trace_count - 1].objective < rf.trace[1].objective, "%s FISTA: no decrease", name);
    sc_solve2d_result_free(&ra);
    sc_solve2d_result_free(&rf);
    sc_solve2d_result_free(&rm);
}

int main(int argc, char **argv)
{
    double obj;
    if (argc > 1) { /* tuning: test_solve2d SOLVER ITERS LT LTV RHO */
        sc_solver s = strcmp(argv[1], "fista") == 0 ? SC_SOLVER_FISTA : SC_SOLVER_ADMM;
        for (int kind = 0; kind < 2; kind++)
            run((vt_scene_kind)kind, s, (size_t)atoi(argv[2]), atof(argv[3]), atof(argv[4]), atof(argv[5]), 0, &obj, NULL);
        return 0;
    }
    /* default (scale-free) weights; margins over the static video measured in
     * analysis/video.md ("Unit scenes") */
    test_scene(VT_BALL, 2.0, 1);  /* measured +7.4 dB; ADMM 200 7e-4 above ADMM 1000, 0.2 % below FISTA 2000 */
    test_scene(VT_STROBE, 0.2, 0); /* measured +0.47 dB: 9-px lobes do not separate the dense strobe */
    return test_report("test_solve2d");
}
