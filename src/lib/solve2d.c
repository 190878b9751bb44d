/* The video solver's entry point: parameters, memory budget, objective, dispatch. */
#include "internal/alloc_large.h"
#include "internal/solve2d_internal.h"
#include "internal/solve2d_solvers.h"

#include <gsl/gsl_statistics_float.h>
#include <math.h>
#include <stdint.h>
#include <spincam/prox3d.h>
#include <stdlib.h>
#include <string.h>

/* Below this share of the kernel energy varying with angle, the frames are indistinguishable. */
#define SC_MIN_TEMPORAL_SPREAD 1e-2

void sc_solve2d_params_init(sc_solve2d_params *p)
{
    memset(p, 0, sizeof *p);
    p->solver = SC_SOLVER_ADMM;
    p->scale_free = 1;
    p->lambda_x = p->lambda_y = SC_SOLVE2D_LAMBDA_TV;
    p->lambda_t = SC_SOLVE2D_LAMBDA_T;
    p->check_every = 10;
    p->threads = 1;
    p->tolerance = 0;
}

static int cmp_float(const void *a, const void *b)
{
    float x = *(const float *)a, y = *(const float *)b;
    return (x > y) - (x < y);
}

double sc_solve2d_frame_scale(const sc_image *frame)
{
    size_t n = frame->width * frame->height;
    float *v = n ? malloc(n * sizeof *v) : NULL;
    double s = 0, mx = 0;
    for (size_t i = 0; i < n; i++) mx = fmax(mx, fabs((double)frame->data[i]));
    if (v) {
        memcpy(v, frame->data, n * sizeof *v);
        qsort(v, n, sizeof *v, cmp_float);
        s = gsl_stats_float_quantile_from_sorted_data(v, 1, n, 0.999);
        free(v);
    }
    if (!(s > 0) || !isfinite(s)) s = mx; /* mostly dark or negative frames */
    return s > 0 && isfinite(s) ? s : 1.0;
}

void sc_solve2d_applied_params(const sc_image *frame, size_t frames, const sc_solve2d_params *p,
                               sc_solve2d_params *a)
{
    *a = *p;
    if (!p->scale_free) return;
    double s = sc_solve2d_frame_scale(frame);
    a->scale_free = 0;
    a->lambda_l1 = p->lambda_l1 * s;
    a->lambda_x = p->lambda_x * s;
    a->lambda_y = p->lambda_y * s;
    a->lambda_t = p->lambda_t * s * (double)frames;
}

const char *sc_solver_name(sc_solver s)
{
    return s == SC_SOLVER_FISTA ? "fista" : "admm";
}

sc_status sc_solver_parse(const char *text, sc_solver *out, sc_error *err)
{
    if (strcmp(text, "admm") == 0) *out = SC_SOLVER_ADMM;
    else if (strcmp(text, "fista") == 0) *out = SC_SOLVER_FISTA;
    else return sc_error_set(err, SC_ERR_INVALID, "solver '%s': must be admm or fista", text);
    return SC_OK;
}

size_t sc_solve2d_memory_bytes(size_t width, size_t height, const sc_psfdict *dict, sc_solver solver)
{
    size_t r = dict->radius, n = dict->count;
    size_t wp = sci_solve2d_good_size(width + (r < width ? r : width - 1), 1);
    size_t hp = sci_solve2d_good_size(height + (r < height ? r : height - 1), 0);
    double pf = (double)hp * (double)(2 * (wp / 2 + 1)); /* floats per padded frame */
    double s = (double)width * (double)height;
    double fl = sizeof(float);
    double op = 2 * n * pf * fl + 4 * pf * fl;          /* table + work + frame buffers */
    double extra = solver == SC_SOLVER_FISTA ? 4 * n * s * fl  /* x, x_prev, y, gradient */
                                             : 2 * n * pf * fl + 4 * n * s * fl; /* x, dw; 3 TV splits, w */
    if (solver == SC_SOLVER_ADMM && sci_admm_transposed((size_t)pf))
        extra += n * pf * fl + 2 * pf * fl; /* the transposed kernel spectra, two frame buffers */
    double total = op + extra + 2.0 * (double)n * (double)dict->size * (double)dict->size * fl;
    return total > (double)SIZE_MAX ? SIZE_MAX : (size_t)total;
}

double sci_solve2d_regulariser(const sc_solve2d_params *p, const float *x, size_t w, size_t h,
                              size_t n)
{
    double l1 = 0;
    if (p->lambda_l1 > 0)
        for (size_t i = 0; i < w * h * n; i++) l1 += fabs((double)x[i]);
    return p->lambda_l1 * l1 + sc_tv3d_value_f(x, w, h, n, p->lambda_x, p->lambda_y, p->lambda_t);
}

double sci_solve2d_eval(sc_video_op *op, const float *frame, const float *x,
                       const sc_solve2d_params *p, float *mx, double *data_term)
{
    sc_video_op_forward(op, x, mx);
    double d = 0;
    for (size_t i = 0; i < op->w * op->mh; i++) {
        double r = (double)frame[i] - mx[i];
        d += r * r;
    }
    if (data_term) *data_term = d;
    return d + sci_solve2d_regulariser(p, x, op->w, op->h, op->n);
}

sc_status sci_solve2d_trace_push(sc_solve2d_result *r, size_t it, double obj, double data,
                                double t0, sc_error *err)
{
    if ((r->trace_count & (r->trace_count - 1)) == 0) {
        size_t cap = r->trace_count ? 2 * r->trace_count : 1;
        sc_solve2d_trace *t = realloc(r->trace, cap * sizeof *t);
        if (!t) return sc_error_set(err, SC_ERR_NOMEM, "out of memory");
        r->trace = t;
    }
    double s = (double)(r->width * r->height);
    r->trace[r->trace_count++] =
        (sc_solve2d_trace){it, obj, data, sqrt(data / s), sci_now_seconds() - t0};
    r->objective = obj;
    r->data_term = data;
    r->residual_rms = sqrt(data / s);
    return SC_OK;
}

int sci_solve2d_should_stop(const sc_solve2d_params *p, sc_solve2d_result *r, double prev_obj,
                           double obj, size_t it, double t0)
{
    if (p->progress && p->progress(p->progress_data, it, p->max_iterations, obj,
                                   sci_now_seconds() - t0)) {
        r->stop_reason = "cancelled";
        return 1;
    }
    if (p->tolerance > 0 && isfinite(prev_obj) &&
        fabs(prev_obj - obj) <= p->tolerance * fmax(fabs(obj), 1e-300)) {
        r->stop_reason = "tolerance";
        return 1;
    }
    return 0;
}

static sc_status check_inputs(const sc_image *frame, const sc_psfdict *dict, const sc_solve2d_params *p,
                              sc_error *err)
{
    if (!frame || !frame->data || frame->width < 1 || frame->height < 1)
        return sc_error_set(err, SC_ERR_INVALID, "empty frame");
    if (!dict || dict->count < 1 || !dict->kernels)
        return sc_error_set(err, SC_ERR_INVALID, "empty PSF dictionary");
    double lams[4] = {p->lambda_l1, p->lambda_x, p->lambda_y, p->lambda_t};
    for (int i = 0; i < 4; i++)
        if (!(lams[i] >= 0) || !isfinite(lams[i]))
            return sc_error_set(err, SC_ERR_INVALID, "regularisation weights must be finite and >= 0");
    if (!(p->relaxation >= 0) || !(p->relaxation < 2))
        return sc_error_set(err, SC_ERR_INVALID, "ADMM relaxation %g must be in (0, 2) (0: the default)", p->relaxation);
    if (!(p->rho >= 0) || !isfinite(p->rho))
        return sc_error_set(err, SC_ERR_INVALID, "ADMM penalty rho must be finite and >= 0");
    for (size_t i = 0; i < frame->width * frame->height; i++)
        if (!isfinite(frame->data[i]))
            return sc_error_set(err, SC_ERR_INVALID, "frame pixel (%zu, %zu) is not finite",
                                i % frame->width, i / frame->width);
    return SC_OK;
}

sc_status sc_solve2d(const sc_image *frame, const sc_psfdict *dict, const sc_solve2d_params *pin,
                     sc_solve2d_result *out, sc_error *err)
{
    return sc_solve2d_gated(frame, dict, NULL, pin, out, err);
}

sc_status sc_solve2d_gated(const sc_image *frame, const sc_psfdict *dict, const sc_video_gate *gate,
                           const sc_solve2d_params *pin, sc_solve2d_result *out, sc_error *err)
{
    memset(out, 0, sizeof *out);
    sc_solve2d_params p = *pin;
    if (p.max_iterations == 0) p.max_iterations = p.solver == SC_SOLVER_FISTA ? 2000 : 200;
    if (p.check_every == 0) p.check_every = 10;
    if (p.threads == 0) p.threads = 1;
    sc_status st = check_inputs(frame, dict, &p, err);
    if (st) return st;
    if (gate && frame->height != gate->rows_out)
        return sc_error_set(err, SC_ERR_INVALID, "the frame has %zu rows but the capture's gate reads %zu",
                            frame->height, gate->rows_out);
    if (gate && p.solver == SC_SOLVER_ADMM)
        return sc_error_set(err, SC_ERR_INVALID, "ADMM's closed-form x-update holds for the spinning grating's sum "
                            "of convolutions only; solve a row-gated (rolling-shutter, ROI) frame with FISTA");
    size_t vh = gate ? gate->height : frame->height; /* the video's rows */
    size_t need = sc_solve2d_memory_bytes(frame->width, vh, dict, p.solver);
    if (p.max_memory_bytes && need > p.max_memory_bytes)
        return sc_error_set(err, SC_ERR_LIMIT,
                            "%zu x %zu x %zu frames needs %.0f MiB with the %s solver, over the "
                            "limit of %.0f MiB: downsample, use fewer frames or raise the limit",
                            frame->width, frame->height, dict->count, (double)need / 1048576.0,
                            sc_solver_name(p.solver), (double)p.max_memory_bytes / 1048576.0);
    out->frame_scale = p.scale_free ? sc_solve2d_frame_scale(frame) : 1.0;
    sc_solve2d_params relative = p;
    sc_solve2d_applied_params(frame, dict->count, &relative, &p);
    out->lambda_l1 = p.lambda_l1, out->lambda_x = p.lambda_x;
    out->lambda_y = p.lambda_y, out->lambda_t = p.lambda_t;
    double t0 = sci_now_seconds();
    out->width = frame->width;
    out->height = vh;
    out->frames = dict->count;
    out->memory_bytes = need;
    out->stop_reason = "iterations";
    sc_video_op *op = NULL;
    st = gate ? sc_video_op_create_gated(frame->width, dict, gate, p.threads, &op, err)
              : sc_video_op_create(frame->width, frame->height, dict, p.threads, &op, err);
    if (st) return st;
    out->lipschitz = op->lipschitz;
    out->temporal_spread = op->temporal_spread;
    if (dict->count > 1 && op->temporal_spread < SC_MIN_TEMPORAL_SPREAD) {
        sc_video_op_free(op);
        return sc_error_set(err, SC_ERR_NODATA,
                            "the PSF looks the same at every angle (a single DC spot?): the frame "
                            "holds no temporal information to split it into %zu frames",
                            dict->count);
    }
    if (!(op->lipschitz > 0) || !isfinite(op->lipschitz)) {
        sc_video_op_free(op);
        return sc_error_set(err, SC_ERR_NODATA, "the PSF dictionary holds no light");
    }
    out->video = sci_calloc_large(frame->width * vh * dict->count, sizeof(float));
    if (!out->video) {
        sc_video_op_free(op);
        return sc_error_set(err, SC_ERR_NOMEM, "out of memory for the %zu-frame video", dict->count);
    }
    if (p.solver == SC_SOLVER_FISTA) st = sci_solve2d_fista(op, frame->data, &p, out, t0, err);
    else st = sci_solve2d_admm(op, frame->data, &p, out, t0, err);
    sc_video_op_free(op);
    out->seconds = sci_now_seconds() - t0;
    if (st == SC_OK) {
        for (size_t i = 0; i < frame->width * vh * dict->count; i++)
            if (!isfinite(out->video[i])) {
                st = sc_error_set(err, SC_ERR_NUMERIC, "the %s solver diverged (non-finite voxel)",
                                  sc_solver_name(p.solver));
                break;
            }
    }
    if (st) sc_solve2d_result_free(out);
    return st;
}

sc_status sc_solve2d_objective(const sc_image *frame, const sc_psfdict *dict,
                               const sc_solve2d_params *p, const float *x, double *objective,
                               double *data_term, sc_error *err)
{
    sc_video_op *op = NULL;
    sc_status st = sc_video_op_create(frame->width, frame->height, dict, 1, &op, err);
    if (st) return st;
    float *mx = malloc(frame->width * frame->height * sizeof *mx);
    if (!mx) {
        sc_video_op_free(op);
        return sc_error_set(err, SC_ERR_NOMEM, "out of memory");
    }
    sc_solve2d_params applied;
    sc_solve2d_applied_params(frame, dict->count, p, &applied);
    *objective = sci_solve2d_eval(op, frame->data, x, &applied, mx, data_term);
    free(mx);
    sc_video_op_free(op);
    return SC_OK;
}

void sc_solve2d_result_free(sc_solve2d_result *r)
{
    if (!r) return;
    free(r->video);
    free(r->trace);
    sc_notes_free(&r->notes);
    memset(r, 0, sizeof *r);
}
