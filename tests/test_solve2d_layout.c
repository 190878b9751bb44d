/* ADMM's two layouts of the x-update's spectra (the standard r2c layout, used for large
 * frames, and the transposed one, sci_admm_transposed) solve the same systems: on a unit
 * scene both give the same objective trace and video to float rounding, and so does the
 * transposed layout with two worker threads (the rhs pass in two frame blocks, x's inverse
 * not deferred). The unit scenes of the other tests are small and take the transposed
 * layout only. */
#include "internal/solve2d_solvers.h"
#include "testutil.h"
#include "video_scenes.h"

#include <math.h>
#include <spincam/solve2d.h>

enum { ITERS = 60 };

static void solve(sc_video_op *op, const sc_image *frame, const sc_solve2d_params *p, int transposed,
                  sc_solve2d_result *r)
{
    memset(r, 0, sizeof *r);
    r->video = calloc(op->w * op->h * op->n, sizeof(float));
    sc_error err;
    sc_status st = sci_solve2d_admm_layout(op, frame->data, p, r, sci_now_seconds(), transposed, &err);
    CHECK(st == SC_OK, "ADMM (%s layout): %s", transposed ? "transposed" : "standard", err.message);
}

int main(void)
{
    size_t w = 48, h = 40, n = 8, ks = 27;
    sc_image k, frame;
    vt_star_kernel(&k, ks, 9.0, 0.25, 5.0);
    float *truth = malloc(w * h * n * sizeof(float));
    sc_psfdict dict;
    vt_render(VT_BALL, &k, (double)(ks - 1) / 2, w, h, n, 80, 6, 0.002, 7, &frame, truth, &dict);
    sc_solve2d_params rel, p;
    sc_solve2d_params_init(&rel);
    sc_solve2d_applied_params(&frame, n, &rel, &p);
    p.max_iterations = ITERS;
    p.check_every = 10;
    sc_video_op *op;
    sc_error err;
    CHECK(sc_video_op_create(w, h, &dict, 1, &op, &err) == SC_OK, "operator: %s", err.message);
    sc_solve2d_result rs, rt;
    solve(op, &frame, &p, 0, &rs);
    solve(op, &frame, &p, 1, &rt);
    CHECK(rs.trace_count == rt.trace_count && rs.trace_count == ITERS / 10 + 1, "trace lengths %zu, %zu",
          rs.trace_count, rt.trace_count);
    /* float rounding differs between the two FFT decompositions (about 1e-7 relative per
     * transform); 1e-5 is far below what a wrong index or scale gives (the objective falls
     * by a factor of 60 over these iterations) */
    for (size_t i = 0; i < rs.trace_count && i < rt.trace_count; i++) {
        double a = rs.trace[i].objective, b = rt.trace[i].objective;
        CHECK(fabs(a - b) <= 1e-5 * a, "iteration %zu: objective %.9g (standard) vs %.9g (transposed)",
              rs.trace[i].iteration, a, b);
    }
    CHECK(rs.trace[rs.trace_count - 1].objective < 0.1 * rs.trace[0].objective, "little decrease: %.6g -> %.6g",
          rs.trace[0].objective, rs.trace[rs.trace_count - 1].objective);
    double dmax = 0, vmax = 0;
    for (size_t i = 0; i < w * h * n; i++) {
        dmax = fmax(dmax, fabs((double)rs.video[i] - rt.video[i]));
        vmax = fmax(vmax, fabs((double)rs.video[i]));
    }
    CHECK(dmax <= 1e-4 * vmax, "videos differ by %.3g (largest voxel %.3g)", dmax, vmax);
    sc_video_op *op2;
    CHECK(sc_video_op_create(w, h, &dict, 2, &op2, &err) == SC_OK, "operator: %s", err.message);
    sc_solve2d_result r2;
    solve(op2, &frame, &p, 1, &r2);
    CHECK(r2.trace_count == rt.trace_count, "trace lengths %zu, %zu (2 threads)", r2.trace_count, rt.trace_count);
    for (size_t i = 0; i < r2.trace_count && i < rt.trace_count; i++) {
        double a = rt.trace[i].objective, b = r2.trace[i].objective;
        CHECK(fabs(a - b) <= 1e-5 * a, "iteration %zu: objective %.9g (1 thread) vs %.9g (2 threads)",
              rt.trace[i].iteration, a, b);
    }
    sc_solve2d_result_free(&r2);
    sc_video_op_free(op2);
    if (getenv("VT_VERBOSE"))
        fprintf(stderr, "objective %.9g / %.9g, video max diff %.3g of %.3g\n", rs.objective, rt.objective, dmax,
                vmax);
    sc_solve2d_result_free(&rs);
    sc_solve2d_result_free(&rt);
    sc_video_op_free(op);
    free(k.data), free(frame.data), free(truth);
    sc_psfdict_free(&dict);
    return test_report("test_solve2d_layout");
}
