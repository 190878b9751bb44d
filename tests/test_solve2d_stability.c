/* Stability of the video solver: zero and pure-noise frames, a PSF with only a DC spot,
 * lambdas at 0 and huge, N = 2 and N = 400, the memory refusal, thread count invariance. */
#include "testutil.h"
#include "video_scenes.h"

#include <spincam/solve2d.h>

static sc_image star;

static void dict_for(size_t n, double sweep, const sc_image *k, sc_psfdict *d)
{
    double *ang = malloc(n * sizeof(double));
    for (size_t i = 0; i < n; i++) ang[i] = sweep * ((double)i + 0.5) / (double)n;
    sc_error err;
    CHECK(sc_psfdict_build(k, (double)(k->width - 1) / 2, (double)(k->height - 1) / 2, ang, n, 1, 4, 0, d, &err) == SC_OK,
          "dict: %s", err.message);
    free(ang);
}

static sc_status solve(const sc_image *frame, size_t n, const sc_image *k, sc_solver s, double lam,
                       size_t iters, size_t threads, sc_solve2d_result *r, sc_error *err)
{
    sc_psfdict d;
    dict_for(n, 80, k, &d);
    sc_solve2d_params p;
    sc_solve2d_params_init(&p);
    p.solver = s;
    p.lambda_x = p.lambda_y = p.lambda_t = p.lambda_l1 = lam;
    p.max_iterations = iters;
    p.threads = threads;
    sc_status st = sc_solve2d(frame, &d, &p, r, err);
    sc_psfdict_free(&d);
    return st;
}

static int all_finite(const sc_solve2d_result *r)
{
    for (size_t i = 0; i < r->width * r->height * r->frames; i++)
        if (!isfinite(r->video[i]) || r->video[i] < 0) return 0;
    return isfinite(r->objective);
}

static sc_image make_frame(size_t w, size_t h, double noise, unsigned long seed)
{
    sc_image f = {w, h, calloc(w * h, sizeof(float)), 32, 1};
    gsl_rng *rng = gsl_rng_alloc(gsl_rng_mt19937);
    gsl_rng_set(rng, seed);
    for (size_t i = 0; i < w * h; i++) f.data[i] = (float)(noise > 0 ? fabs(gsl_ran_gaussian(rng, noise)) : 0);
    gsl_rng_free(rng);
    return f;
}

int main(void)
{
    sc_error err;
    sc_solve2d_result r;
    vt_star_kernel(&star, 25, 9.0, 0.25, 5.0);
    sc_image zero = make_frame(32, 24, 0, 1), noise = make_frame(32, 24, 1.0, 2);
    for (int s = 0; s < 2; s++) {
        sc_solver solver = s ? SC_SOLVER_FISTA : SC_SOLVER_ADMM;
        const char *name = sc_solver_name(solver);
        /* zero frame: the answer is the zero video */
        CHECK(solve(&zero, 6, &star, solver, 1e-3, 50, 1, &r, &err) == SC_OK, "%s zero: %s", name, err.message);
        double mx = 0;
        for (size_t i = 0; i < 32 * 24 * 6; i++) mx = fmax(mx, fabs(r.video[i]));
        CHECK(mx == 0 && r.objective == 0, "%s zero frame: max %g objective %g", name, mx, r.objective);
        sc_solve2d_result_free(&r);
        /* pure noise: finite, below the objective of the zero video */
        CHECK(solve(&noise, 6, &star, solver, 1e-3, 60, 1, &r, &err) == SC_OK, "%s noise: %s", name, err.message);
        CHECK(all_finite(&r) && r.objective < r.trace[0].objective, "%s noise: objective %g from %g", name,
              r.objective, r.trace[0].objective);
        sc_solve2d_result_free(&r);
        /* lambdas 0 and huge */
        CHECK(solve(&noise, 6, &star, solver, 0, 60, 1, &r, &err) == SC_OK && all_finite(&r), "%s lambda 0", name);
        sc_solve2d_result_free(&r);
        CHECK(solve(&noise, 6, &star, solver, 1e8, 60, 1, &r, &err) == SC_OK && all_finite(&r), "%s lambda huge", name);
        double sum = 0;
        for (size_t i = 0; i < 32 * 24 * 6; i++) sum += r.video[i];
        CHECK(sum < 1e-3, "%s huge lambda keeps light %g (the l1 term must win)", name, sum);
        sc_solve2d_result_free(&r);
        /* N = 2 and N = 400 on a small image */
        CHECK(solve(&noise, 2, &star, solver, 1e-3, 30, 1, &r, &err) == SC_OK && all_finite(&r), "%s N=2: %s", name, err.message);
        sc_solve2d_result_free(&r);
        sc_image small = make_frame(12, 10, 1.0, 3);
        CHECK(solve(&small, 400, &star, solver, 1e-3, 20, 1, &r, &err) == SC_OK && all_finite(&r), "%s N=400: %s", name, err.message);
        sc_solve2d_result_free(&r);
        free(small.data);
    }
    /* a PSF that is only a DC spot holds no temporal information: a clear error */
    sc_image dc;
    vt_star_kernel(&dc, 9, 3.0, 1.0, 0.0);
    CHECK(solve(&noise, 6, &dc, SC_SOLVER_ADMM, 1e-3, 10, 1, &r, &err) == SC_ERR_NODATA, "DC-only PSF must be refused (spread %g)", r.temporal_spread);
    CHECK_CONTAINS(err.message, "no temporal information");
    /* a single frame from a DC PSF is fine (plain deconvolution) */
    CHECK(solve(&noise, 1, &dc, SC_SOLVER_ADMM, 1e-3, 10, 1, &r, &err) == SC_OK && all_finite(&r), "N=1 DC PSF");
    sc_solve2d_result_free(&r);
    free(dc.data);
    /* memory: refused before allocating, with the numbers */
    sc_psfdict d;
    dict_for(146, 90, &star, &d);
    sc_solve2d_params p;
    sc_solve2d_params_init(&p);
    p.max_memory_bytes = 1 << 20;
    sc_image big = {400, 300, noise.data, 32, 1}; /* data never read: refused first */
    size_t need = sc_solve2d_memory_bytes(400, 300, &d, SC_SOLVER_ADMM);
    CHECK(need > (size_t)400 * 300 * 146 * 16 && need < ((size_t)2 << 30), "ADMM estimate %zu for the paper's size", need);
    big.data = calloc(400 * 300, sizeof(float));
    CHECK(sc_solve2d(&big, &d, &p, &r, &err) == SC_ERR_LIMIT, "memory limit not enforced");
    CHECK_CONTAINS(err.message, "MiB");
    free(big.data);
    sc_psfdict_free(&d);
    /* threads: same answer with 2 and 3 workers (frame blocks meet at t edges) */
    sc_solve2d_result r2, r3;
    CHECK(solve(&noise, 6, &star, SC_SOLVER_ADMM, 1e-3, 40, 1, &r, &err) == SC_OK, "t1");
    CHECK(solve(&noise, 6, &star, SC_SOLVER_ADMM, 1e-3, 40, 2, &r2, &err) == SC_OK, "t2");
    CHECK(r.temporal_spread > 0.1, "star PSF temporal spread %g", r.temporal_spread);
    CHECK(fabs(r.objective - r2.objective) <= 1e-4 * r.objective, "threads change the objective %g vs %g",
          r.objective, r2.objective);
    CHECK(solve(&noise, 6, &star, SC_SOLVER_ADMM, 1e-3, 40, 3, &r3, &err) == SC_OK, "t3");
    CHECK(fabs(r.objective - r3.objective) <= 1e-4 * r.objective, "3 threads change the objective %g vs %g",
          r.objective, r3.objective);
    sc_solve2d_result_free(&r);
    sc_solve2d_result_free(&r2);
    sc_solve2d_result_free(&r3);
    free(zero.data), free(noise.data), free(star.data);
    return test_report("test_solve2d_stability");
}
