/* The tv recovery of the polar problem (FISTA with the exact 1D TV prox) and its
 * debiasing least-squares refit on the recovered support. */
#include <spincam/prox.h>

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "internal/solve1d_tv.h"

/* The objective at x, given ax = A x. */
static double window_objective(const polar_problem *p, const double *x, const double *ax,
                               const double *beta, double lambda_tv, double lambda_l1)
{
    double f = 0;
    for (size_t j = 0; j < p->n; j++)
        f += 0.5 * x[j] * ax[j] - beta[j] * x[j];
    for (size_t j = p->win0; j + 1 < p->win0 + p->nwin; j++)
        f += lambda_tv * fabs(x[j + 1] - x[j]);
    for (size_t j = p->win0; j < p->win0 + p->nwin; j++)
        f += lambda_l1 * fabs(x[j]);
    return f;
}

/* The exact Lipschitz constant max G and monotone restarts. A is linear, so A y follows
 * from A x and A x_old: one FFT pair per iteration. */
sc_status tv_solve(polar_problem *p, const double *beta, const tv_params *tp, double *x,
                   tv_stats *stats, sc_error *err)
{
    size_t n = p->n;
    double L = 0;
    for (size_t m = 0; m < p->nf; m++)
        L = fmax(L, p->G[m]); /* the eigenvalues of A are G(m) */
    double *buf = calloc(5 * n + p->nwin, sizeof *buf);
    if (!buf)
        return sc_error_set(err, SC_ERR_NOMEM, "out of memory");
    double *y = buf, *xo = buf + n, *ax = buf + 2 * n, *axo = buf + 3 * n, *ay = buf + 4 * n,
           *v = buf + 5 * n;
    double t = 1, fprev = INFINITY, change = 0;
    size_t it = 0;
    memcpy(y, x, n * sizeof *x);
    polar_apply_normal(p, x, ax);
    memcpy(ay, ax, n * sizeof *ax);
    stats->stop_reason = "iteration limit";
    for (it = 0; it < tp->max_iterations; it++) {
        memcpy(xo, x, n * sizeof *x);
        memcpy(axo, ax, n * sizeof *ax);
        for (size_t j = 0; j < p->nwin; j++) {
            size_t k = p->win0 + j;
            v[j] = y[k] - (ay[k] - beta[k]) / L;
        }
        sc_prox_tv1d_l1_nonneg(v, p->nwin, tp->lambda_tv / L, tp->lambda_l1 / L, v);
        for (size_t j = 0; j < p->nwin; j++)
            x[p->win0 + j] = v[j];
        polar_apply_normal(p, x, ax);
        double f = window_objective(p, x, ax, beta, tp->lambda_tv, tp->lambda_l1);
        double dn = 0, xn = 0;
        for (size_t j = 0; j < n; j++) {
            dn += (x[j] - xo[j]) * (x[j] - xo[j]);
            xn += x[j] * x[j];
        }
        change = sqrt(dn / fmax(xn, 1e-300));
        double tn = 0.5 * (1 + sqrt(1 + 4 * t * t));
        if (f > fprev) {
            /* Restart: momentum carried the iterate uphill. */
            tn = 1;
            memcpy(y, x, n * sizeof *x);
            memcpy(ay, ax, n * sizeof *ax);
        } else {
            double c = (t - 1) / tn;
            for (size_t j = 0; j < n; j++) {
                y[j] = x[j] + c * (x[j] - xo[j]);
                ay[j] = ax[j] + c * (ax[j] - axo[j]);
            }
        }
        t = tn;
        fprev = fmin(f, fprev);
        stats->objective = f;
        if (change < tp->tolerance && it > 2) {
            stats->stop_reason = "converged";
            it++;
            break;
        }
    }
    stats->iterations = it;
    stats->relative_change = change;
    free(buf);
    return SC_OK;
}

/* Pieces: maximal runs of equal values in the window (the TV prox returns merged samples
 * exactly equal). piece[j] = index of the free piece of window sample j, or -1 for a
 * sample held at its tv value: pieces at 0 (dark) and pieces of one sample, which sit on
 * steep flanks or in noise, where a free level would only trade the penalty's shrinkage
 * for noise amplified by the blur. Returns the number of free pieces. */
enum { MIN_PIECE = 2 };
static size_t find_pieces(const polar_problem *p, const double *x, long *piece)
{
    double top = 0;
    for (size_t j = 0; j < p->nwin; j++)
        top = fmax(top, fabs(x[p->win0 + j]));
    double eps = 1e-12 * top;
    size_t k = 0, j = 0;
    while (j < p->nwin) {
        size_t e = j + 1;
        while (e < p->nwin && fabs(x[p->win0 + e] - x[p->win0 + j]) <= eps)
            e++;
        long id = (e - j >= MIN_PIECE && x[p->win0 + j] > eps) ? (long)k++ : -1;
        for (size_t i = j; i < e; i++)
            piece[i] = id;
        j = e;
    }
    return k;
}

/* S'A S c for pieces c: scatter, apply A, gather. */
static void piece_normal(polar_problem *p, const long *piece, size_t k, const double *c,
                         double *xfull, double *afull, double *out)
{
    memset(xfull, 0, p->n * sizeof *xfull);
    for (size_t j = 0; j < p->nwin; j++)
        if (piece[j] >= 0)
            xfull[p->win0 + j] = c[piece[j]];
    polar_apply_normal(p, xfull, afull);
    memset(out, 0, k * sizeof *out);
    for (size_t j = 0; j < p->nwin; j++)
        if (piece[j] >= 0)
            out[piece[j]] += afull[p->win0 + j];
}

/* Conjugate gradients from the tv levels. A few dozen iterations reach the least-squares
 * levels of long pieces; the cap keeps runs of one-sample pieces (staircases on steep
 * flanks, where the blur makes the system ill-conditioned) near their tv values, which
 * acts as the regularisation the refit would otherwise lack. */
sc_status tv_debias(polar_problem *p, const double *beta, double *x, sc_error *err)
{
    enum { MAX_CG = 40 };
    size_t n = p->n, nw = p->nwin;
    long *piece = malloc(nw * sizeof *piece);
    double *buf = calloc(2 * n + 5 * nw, sizeof *buf);
    if (!piece || !buf) {
        free(piece);
        free(buf);
        return sc_error_set(err, SC_ERR_NOMEM, "out of memory for the debiasing refit");
    }
    size_t k = find_pieces(p, x, piece);
    double *xfull = buf, *afull = buf + n, *c = buf + 2 * n, *r = c + nw, *d = r + nw,
           *q = d + nw, *rhs = q + nw;
    if (k == 0)
        goto done;
    /* the held samples' contribution: rhs = S'(beta - A x_held) */
    memset(xfull, 0, n * sizeof *xfull);
    for (size_t j = 0; j < nw; j++)
        if (piece[j] < 0)
            xfull[p->win0 + j] = x[p->win0 + j];
    polar_apply_normal(p, xfull, afull);
    for (size_t j = 0; j < nw; j++)
        if (piece[j] >= 0) {
            c[piece[j]] = x[p->win0 + j];
            rhs[piece[j]] += beta[p->win0 + j] - afull[p->win0 + j];
        }
    piece_normal(p, piece, k, c, xfull, afull, q);
    double rr = 0, bb = 0;
    for (size_t i = 0; i < k; i++) {
        r[i] = rhs[i] - q[i];
        d[i] = r[i];
        rr += r[i] * r[i];
        bb += rhs[i] * rhs[i];
    }
    for (int it = 0; it < MAX_CG && rr > 1e-20 * bb; it++) {
        piece_normal(p, piece, k, d, xfull, afull, q);
        double dq = 0;
        for (size_t i = 0; i < k; i++)
            dq += d[i] * q[i];
        if (!(dq > 0))
            break;
        double alpha = rr / dq, rn = 0;
        for (size_t i = 0; i < k; i++) {
            c[i] += alpha * d[i];
            r[i] -= alpha * q[i];
            rn += r[i] * r[i];
        }
        for (size_t i = 0; i < k; i++)
            d[i] = r[i] + rn / rr * d[i];
        rr = rn;
    }
    /* Light is not negative: a piece the refit pushes below 0 is dark. */
    for (size_t j = 0; j < nw; j++)
        if (piece[j] >= 0)
            x[p->win0 + j] = isfinite(c[piece[j]]) && c[piece[j]] > 0 ? c[piece[j]] : 0;
done:
    free(piece);
    free(buf);
    return SC_OK;
}
