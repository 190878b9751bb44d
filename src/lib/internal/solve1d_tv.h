/* The tv recovery, its debiasing refit and the recovery model that probes its transfer
 * (internal to the 1D solver's files). */
#ifndef SPINCAM_SOLVE1D_TV_H
#define SPINCAM_SOLVE1D_TV_H

#include <spincam/solve1d.h>

#include "solve1d_internal.h"

/* The parameters of one tv solve. */
typedef struct tv_params {
    double lambda_tv, lambda_l1;
    size_t max_iterations;
    double tolerance;
} tv_params;

/* What a tv solve stopped on. */
typedef struct tv_stats {
    size_t iterations;
    double relative_change, objective;
    const char *stop_reason;
} tv_stats;

/* FISTA on 1/2 x'Ax - beta'x + lambda_tv TV + lambda_l1 |x|_1 + [x >= 0] over the window,
 * x = 0 outside it; x holds the start on entry and the solution on return. */
sc_status tv_solve(polar_problem *p, const double *beta, const tv_params *tp, double *x,
                   tv_stats *stats, sc_error *err);

/* Debiasing refit: the tv solution's piecewise-constant pieces (its support) kept, their
 * levels re-estimated by least squares (conjugate gradients on the pieces), so that the
 * penalty's shrinkage of jumps and crests is undone. Pieces at exactly 0 and pieces of
 * one sample keep their tv values. */
sc_status tv_debias(polar_problem *p, const double *beta, double *x, sc_error *err);

/* Linear methods' transfer: recovered amplitude over true amplitude at frequency bin m
 * before compensation (direct: G/G0; wiener: G/(G + lambda)). */
double linear_transfer(const polar_problem *p, sc_method method, double lambda, size_t m);

/* The compensation gain of a linear method at bin m: 1/T up to SC_COMPENSATION_MAX_GAIN. */
#define SC_COMPENSATION_MAX_GAIN 1.5
double linear_compensation(const polar_problem *p, sc_method method, double lambda, size_t m);

/* Takes ownership of *p (zeroed on return) and records what a probe needs to push a
 * sinusoid through the same recovery: method and weights, the recovered level, the
 * samples trimmed at each end. */
sc_status recovery_model_new(polar_problem *p, sc_method method, double lambda,
                             const tv_params *tp, double level, size_t trim,
                             struct sc_recovery_model **out, sc_error *err);
void recovery_model_free(struct sc_recovery_model *m);
/* The light the recovered x (n, the whole period circle) leaves unexplained in the
 * frame, per frequency bin: |b - G_lobe X|^2 over its noise-only expectation (see
 * sc_signal_residual_peak). */
sc_status recovery_model_residual(struct sc_recovery_model *m, const double *x, sc_error *err);

#endif
