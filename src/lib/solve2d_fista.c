/* FISTA as the paper runs it: gradient step 1/L with the exact L, then the approximate
 * (Kamilov) anisotropic TV prox, the l1 soft threshold and the clamp to x >= 0. */
#include "internal/hot_loops.h" /* first: its #pragma applies to the whole file */
#include "internal/alloc_large.h"
#include "internal/solve2d_solvers.h"

#include <math.h>
#include <spincam/prox3d.h>
#include <stdlib.h>
#include <string.h>

/* g = y - c g (the gradient step, g holding M^T (M y - I)) */
SCI_HOT_CLONES static void gradient_step(const float *restrict y, float *restrict g, size_t vol, float c)
{
    for (size_t i = 0; i < vol; i++) g[i] = y[i] - c * g[i];
}

/* (y - z).(z - x), the restart test */
SCI_HOT_CLONES static double restart_dot(const float *y, const float *z, const float *x, size_t vol)
{
    double dot = 0;
    for (size_t i = 0; i < vol; i++) dot += ((double)y[i] - z[i]) * ((double)z[i] - x[i]);
    return dot;
}

/* y = z + beta (z - x) */
SCI_HOT_CLONES static void momentum(float *restrict y, const float *restrict z, const float *restrict x,
                                    size_t vol, float beta)
{
    for (size_t i = 0; i < vol; i++) y[i] = z[i] + beta * (z[i] - x[i]);
}

sc_status sci_solve2d_fista(sc_video_op *op, const float *frame, const sc_solve2d_params *p,
                           sc_solve2d_result *out, double t0, sc_error *err)
{
    size_t w = op->w, h = op->h, n = op->n, vol = w * h * n;
    size_t s = w * op->mh; /* measured pixels (the sensor's unless a row gate reads fewer or more) */
    float *x = out->video; /* current iterate, returned */
    float *x_old = sci_calloc_large(vol, sizeof(float));
    float *y = sci_calloc_large(vol, sizeof(float));
    float *g = sci_calloc_large(vol, sizeof(float));
    float *r = calloc(s, sizeof(float));
    if (!x_old || !y || !g || !r) {
        free(x_old), free(y), free(g), free(r);
        return sc_error_set(err, SC_ERR_NOMEM, "FISTA: out of memory");
    }
    const double L = op->lipschitz, step = 1.0 / L;
    double t = 1.0, prev_obj = INFINITY, data = 0;
    double obj = sci_solve2d_eval(op, frame, x, p, r, &data);
    sc_status st = sci_solve2d_trace_push(out, 0, obj, data, t0, err);
    prev_obj = obj;
    size_t it = 0;
    while (st == SC_OK && it < p->max_iterations) {
        it++;
        /* g = y - (2/L) M^T (M y - I) */
        sc_video_op_forward(op, y, r);
        for (size_t i = 0; i < s; i++) r[i] -= frame[i];
        sc_video_op_adjoint(op, r, g);
        gradient_step(y, g, vol, (float)(2.0 * step));
        /* new iterate into x_old's memory; the previous one becomes x_old */
        sc_prox3d_tv_haar_f(g, x_old, w, h, n, step * p->lambda_x, step * p->lambda_y,
                            step * p->lambda_t);
        sc_prox3d_l1_nonneg_f(x_old, vol, step * p->lambda_l1);
        float *z = x_old;
        int evaluate = p->monotone || it % p->check_every == 0 || it == p->max_iterations;
        double zobj = 0, zdata = 0;
        if (evaluate) zobj = sci_solve2d_eval(op, frame, z, p, r, &zdata);
        if (p->monotone && zobj > obj) {
            /* reject the uphill step and restart the momentum from x */
            memcpy(y, x, vol * sizeof(float));
            t = 1.0;
        } else {
            /* O'Donoghue-Candes restart: momentum pointing uphill, (y - z).(z - x) > 0 */
            double dot = restart_dot(y, z, x, vol);
            double t_new = 0.5 * (1.0 + sqrt(1.0 + 4.0 * t * t));
            double beta = dot > 0 ? 0.0 : (t - 1.0) / t_new;
            t = dot > 0 ? 1.0 : t_new;
            momentum(y, z, x, vol, (float)beta);
            memcpy(x, z, vol * sizeof(float)); /* x lives in out->video */
            if (evaluate) {
                obj = zobj;
                data = zdata;
            }
        }
        if (evaluate && (it % p->check_every == 0 || it == p->max_iterations)) {
            st = sci_solve2d_trace_push(out, it, obj, data, t0, err);
            if (st == SC_OK && sci_solve2d_should_stop(p, out, prev_obj, obj, it, t0)) break;
            prev_obj = obj;
        }
    }
    out->iterations = it;
    if (st == SC_OK && out->trace_count && out->trace[out->trace_count - 1].iteration != it) {
        obj = sci_solve2d_eval(op, frame, x, p, r, &data);
        st = sci_solve2d_trace_push(out, it, obj, data, t0, err);
    }
    free(x_old), free(y), free(g), free(r);
    return st;
}
