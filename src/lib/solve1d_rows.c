/* Point-source signal of a row-gated capture (spincam/rowsignal.h). */
#include <spincam/prox.h>
#include <spincam/rowsignal.h>

#include <gsl/gsl_sort.h>
#include <gsl/gsl_statistics_double.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

void sc_rows_options_init(sc_rows_options *o)
{
    o->tv = 1;
    o->lambda_tv = 1;
    o->max_iterations = 500;
    o->tolerance = 1e-6;
}

/* The median absolute deviation of Gaussian noise times this is its sigma. */
#define MAD_TO_SIGMA 1.4826
/* Calibration pixels within this many sigmas of its background hold no light. */
#define CAL_LIGHT_SIGMAS 5.0
/* Fewer dark pixels than this give no background or noise estimate (both stay 0). */
#define MIN_DARK_PIXELS 16
/* Rows under this share of the median precision (the rim of a caustic or a disk: a few
 * dim pixels under the whole row's read noise) carry next to nothing and start far off. */
#define FAINT_ROW_PRECISION 0.01
/* The precision of a row read without noise (a noise-free frame), until it is set to
 * the largest real one. */
#define NOISE_FREE_PRECISION 1e300
/* The TV weight: this share of the per-sample noise of the least-squares signal. */
#define TV_WEIGHT_NOISE_SHARE 0.5

/* Median and MAD_TO_SIGMA x MAD of the n values (sorted in place). */
static void robust_level(double *v, size_t n, double *median, double *sigma)
{
    gsl_sort(v, 1, n);
    *median = gsl_stats_median_from_sorted_data(v, 1, n);
    for (size_t i = 0; i < n; i++)
        v[i] = fabs(v[i] - *median);
    gsl_sort(v, 1, n);
    *sigma = MAD_TO_SIGMA * gsl_stats_median_from_sorted_data(v, 1, n);
}

/* The calibration's light above its background: pixels within CAL_LIGHT_SIGMAS of it are
 * zero. */
static sc_status calibration_light(const sc_image *cal, double **out, sc_error *err)
{
    size_t n = cal->width * cal->height;
    double *k = malloc(n * sizeof *k), *tmp = malloc(n * sizeof *tmp);
    if (!k || !tmp) {
        free(k), free(tmp);
        return sc_error_set(err, SC_ERR_NOMEM, "out of memory");
    }
    for (size_t i = 0; i < n; i++)
        tmp[i] = cal->data[i];
    double b, s;
    robust_level(tmp, n, &b, &s);
    free(tmp);
    for (size_t i = 0; i < n; i++) {
        double v = cal->data[i] - b;
        k[i] = v > CAL_LIGHT_SIGMAS * s && v > 0 ? v : 0;
    }
    *out = k;
    return SC_OK;
}

typedef struct rows_problem {
    size_t nm, n, e;       /* rows used, unknown steps, window */
    size_t *start;         /* nm: first unknown of each row's window */
    double *y, *q;         /* nm: matched-filter readings and their precisions */
} rows_problem;

/* r = A a - y (nm); A sums e consecutive unknowns from start[m]. */
static void residual(const rows_problem *p, const double *a, double *r)
{
    for (size_t m = 0; m < p->nm; m++) {
        double s = 0;
        for (size_t j = 0; j < p->e; j++)
            s += a[p->start[m] + j];
        r[m] = s - p->y[m];
    }
}

static double objective(const rows_problem *p, const double *a, double *r, double lambda)
{
    residual(p, a, r);
    double f = 0, tv = 0;
    for (size_t m = 0; m < p->nm; m++)
        f += 0.5 * p->q[m] * r[m] * r[m];
    for (size_t k = 1; k < p->n; k++)
        tv += fabs(a[k] - a[k - 1]);
    return f + lambda * tv;
}

/* FISTA with the exact TV prox (restart when the objective rises). Returns iterations. */
static size_t solve(const rows_problem *p, double lambda, int nonneg, const sc_rows_options *o, double *a,
                    double *rel_change, sc_status *st, sc_error *err)
{
    size_t n = p->n;
    double *y = malloc(n * sizeof *y), *g = malloc(n * sizeof *g), *prev = malloc(n * sizeof *prev);
    double *r = malloc(p->nm * sizeof *r);
    *st = SC_OK;
    if (!y || !g || !prev || !r) {
        free(y), free(g), free(prev), free(r);
        *st = sc_error_set(err, SC_ERR_NOMEM, "out of memory");
        return 0;
    }
    /* L <= ||B||_1 ||B||_inf for B = Q^1/2 A (Schur's bound) */
    double *col = calloc(n, sizeof *col), rowmax = 0, colmax = 0;
    for (size_t m = 0; m < p->nm && col; m++) {
        double s = sqrt(p->q[m]);
        rowmax = fmax(rowmax, s * (double)p->e);
        for (size_t j = 0; j < p->e; j++)
            col[p->start[m] + j] += s;
    }
    for (size_t k = 0; k < n && col; k++)
        colmax = fmax(colmax, col[k]);
    free(col);
    double L = rowmax * colmax, t = 1;
    memcpy(y, a, n * sizeof *y);
    double obj = objective(p, a, r, lambda);
    size_t it = 0;
    *rel_change = 0;
    while (L > 0 && it < o->max_iterations) {
        it++;
        residual(p, y, r);
        memset(g, 0, n * sizeof *g);
        for (size_t m = 0; m < p->nm; m++)
            for (size_t j = 0; j < p->e; j++)
                g[p->start[m] + j] += p->q[m] * r[m];
        for (size_t k = 0; k < n; k++)
            g[k] = y[k] - g[k] / L;
        memcpy(prev, a, n * sizeof *prev);
        if (nonneg)
            sc_prox_tv1d_l1_nonneg(g, n, lambda / L, 0, a);
        else if (lambda > 0)
            sc_prox_tv1d(g, n, lambda / L, a);
        else
            memcpy(a, g, n * sizeof *a);
        double nobj = objective(p, a, r, lambda), dn = 0, an = 0;
        for (size_t k = 0; k < n; k++) {
            dn += (a[k] - prev[k]) * (a[k] - prev[k]);
            an += a[k] * a[k];
        }
        *rel_change = an > 0 ? sqrt(dn / an) : 0;
        double tn = 0.5 * (1 + sqrt(1 + 4 * t * t)), beta = (t - 1) / tn;
        if (nobj > obj) { /* momentum pointed uphill: restart */
            tn = 1;
            beta = 0;
        }
        t = tn;
        obj = nobj;
        for (size_t k = 0; k < n; k++)
            y[k] = a[k] + beta * (a[k] - prev[k]);
        if (*rel_change < o->tolerance)
            break;
    }
    free(y), free(g), free(prev), free(r);
    return it;
}

/* The frame and the calibration image match the capture's geometry. */
static sc_status inputs_check(const sc_image *frame, const sc_image *cal, const sc_capture_gate *gate,
                              sc_error *err)
{
    size_t W = gate->width;
    if (frame->width != W || frame->height != gate->rows_out)
        return sc_error_set(err, SC_ERR_INVALID, "the frame is %zux%zu but the %s capture writes %zux%zu",
                            frame->width, frame->height, sc_architecture_name(gate->arch), W, gate->rows_out);
    if (cal->width != W || cal->height != gate->sensor_height)
        return sc_error_set(err, SC_ERR_INVALID, "the calibration image is %zux%zu but the sensor is %zux%zu",
                            cal->width, cal->height, W, gate->sensor_height);
    return SC_OK;
}

/* The frame's background and read noise from the pixels the calibration leaves dark (0
 * and 0 with fewer than MIN_DARK_PIXELS). */
static sc_status frame_background(const sc_image *frame, const double *K, const sc_capture_gate *gate,
                                  double *bg, double *sigma, sc_error *err)
{
    size_t W = gate->width, nd = 0;
    double *dark = malloc(frame->width * frame->height * sizeof *dark);
    if (!dark)
        return sc_error_set(err, SC_ERR_NOMEM, "out of memory");
    for (size_t m = 0; m < gate->rows_out; m++)
        for (size_t c = 0; c < W; c++)
            if (K[gate->src_row[m] * W + c] == 0)
                dark[nd++] = frame->data[m * W + c];
    *bg = 0;
    *sigma = 0;
    if (nd >= MIN_DARK_PIXELS)
        robust_level(dark, nd, bg, sigma);
    free(dark);
    return SC_OK;
}

/* Each row's matched-filter reading of the light (the calibration row as the filter), its
 * precision (shot and read noise) and the first unknown step it sees; rows the
 * calibration leaves dark are skipped. */
static void rows_read(const sc_image *frame, const double *K, const sc_capture_gate *gate, double bg,
                      double sigma, rows_problem *p)
{
    size_t W = gate->width;
    for (size_t m = 0; m < gate->rows_out; m++) {
        const double *k = K + gate->src_row[m] * W;
        const float *f = frame->data + m * W;
        double kk = 0, kf = 0, var = 0;
        for (size_t c = 0; c < W; c++) {
            if (k[c] == 0)
                continue;
            double v = f[c] - bg;
            kk += k[c] * k[c];
            kf += k[c] * v;
            var += k[c] * k[c] * (sigma * sigma + fmax(v, 0));
        }
        if (!(kk > 0))
            continue;
        double vy = var / (kk * kk);
        p->y[p->nm] = kf / kk;
        p->q[p->nm] = vy > 0 ? 1 / vy : NOISE_FREE_PRECISION;
        p->start[p->nm] = gate->first_step[m];
        p->nm++;
    }
}

/* The rows kept (noise-free ones at the largest real precision, faint ones dropped), the
 * unknowns they see, [*s0, *s0 + p->n), and each row's start relative to *s0. */
static sc_status rows_keep(rows_problem *p, const sc_capture_gate *gate, size_t *s0, sc_error *err)
{
    double *qs = malloc(p->nm * sizeof *qs), qmax = 0;
    if (!qs)
        return sc_error_set(err, SC_ERR_NOMEM, "out of memory");
    for (size_t m = 0; m < p->nm; m++) {
        qs[m] = p->q[m];
        if (p->q[m] < NOISE_FREE_PRECISION)
            qmax = fmax(qmax, p->q[m]);
    }
    gsl_sort(qs, 1, p->nm);
    double qmed = gsl_stats_median_from_sorted_data(qs, 1, p->nm);
    free(qs);
    size_t kept = 0, lo = (size_t)-1, hi = 0;
    for (size_t m = 0; m < p->nm; m++) {
        if (p->q[m] >= NOISE_FREE_PRECISION)
            p->q[m] = qmax > 0 ? qmax : 1; /* a noise-free frame: equal weights */
        if (p->q[m] < FAINT_ROW_PRECISION * qmed)
            continue;
        p->q[kept] = p->q[m], p->y[kept] = p->y[m], p->start[kept] = p->start[m];
        lo = p->start[kept] < lo ? p->start[kept] : lo;
        hi = p->start[kept] + gate->window_steps > hi ? p->start[kept] + gate->window_steps : hi;
        kept++;
    }
    p->nm = kept;
    for (size_t m = 0; m < p->nm; m++)
        p->start[m] -= lo;
    p->e = gate->window_steps;
    p->n = hi - lo;
    *s0 = lo;
    return SC_OK;
}

/* The start a: each step's weighted mean reading (steps no row sees take the mean), and
 * the median per-sample precision of the least-squares signal (its noise is 1 / sqrt of
 * precision / e^2). */
static sc_status first_estimate(const rows_problem *p, double *a, double *pmed, sc_error *err)
{
    double *prec = calloc(p->n, sizeof *prec);
    if (!prec)
        return sc_error_set(err, SC_ERR_NOMEM, "out of memory");
    double ysum = 0, qsum = 0;
    for (size_t m = 0; m < p->nm; m++)
        for (size_t j = 0; j < p->e; j++) {
            a[p->start[m] + j] += p->q[m] * p->y[m] / (double)p->e;
            prec[p->start[m] + j] += p->q[m];
            ysum += p->q[m] * p->y[m] / (double)p->e;
            qsum += p->q[m];
        }
    for (size_t k = 0; k < p->n; k++)
        a[k] = prec[k] > 0 ? a[k] / prec[k] : ysum / qsum;
    for (size_t k = 0; k < p->n; k++)
        prec[k] /= (double)(p->e * p->e);
    gsl_sort(prec, 1, p->n);
    *pmed = gsl_stats_median_from_sorted_data(prec, 1, p->n);
    free(prec);
    return SC_OK;
}

/* The signal: a (taken) over its mean on the steps' time axis. */
static sc_status signal_fill(double **a, const rows_problem *p, size_t s0, const sc_capture_gate *gate,
                             double pmed, sc_signal *out, sc_error *err)
{
    double mean = 0;
    for (size_t k = 0; k < p->n; k++)
        mean += (*a)[k];
    mean /= (double)p->n;
    if (!(fabs(mean) > 0) || !isfinite(mean))
        return sc_error_set(err, SC_ERR_NODATA, "the %s frame holds no light of the source",
                            sc_architecture_name(gate->arch));
    out->n = p->n;
    out->t_s = malloc(p->n * sizeof *out->t_s);
    if (!out->t_s)
        return sc_error_set(err, SC_ERR_NOMEM, "out of memory");
    for (size_t k = 0; k < p->n; k++) {
        out->t_s[k] = ((double)(s0 + k) + 0.5) * gate->step_s;
        (*a)[k] /= mean;
    }
    out->value = *a;
    *a = NULL;
    out->sample_rate_hz = 1 / gate->step_s;
    out->noise_sigma = pmed > 0 ? 1 / sqrt(pmed) / fabs(mean) : 0;
    out->usable_fraction = (double)p->n / (double)gate->steps;
    out->speed_scale = 1;
    return SC_OK;
}

sc_status sc_recover_rows_signal(const sc_image *frame, const sc_image *cal, const sc_capture_gate *gate,
                                 const sc_rows_options *opts, sc_signal *out, sc_error *err)
{
    memset(out, 0, sizeof *out);
    sc_rows_options defaults;
    if (!opts) {
        sc_rows_options_init(&defaults);
        opts = &defaults;
    }
    sc_status st = inputs_check(frame, cal, gate, err);
    if (st != SC_OK)
        return st;
    double *K = NULL, *a = NULL;
    if ((st = calibration_light(cal, &K, err)) != SC_OK)
        return st;
    rows_problem p = {0};
    p.start = malloc(gate->rows_out * sizeof *p.start);
    p.y = malloc(gate->rows_out * sizeof *p.y);
    p.q = malloc(gate->rows_out * sizeof *p.q);
    double bg = 0, sigma = 0;
    if (!p.start || !p.y || !p.q) {
        st = sc_error_set(err, SC_ERR_NOMEM, "out of memory");
        goto done;
    }
    if ((st = frame_background(frame, K, gate, &bg, &sigma, err)) != SC_OK)
        goto done;
    rows_read(frame, K, gate, bg, sigma, &p);
    if (p.nm == 0) {
        st = sc_error_set(err, SC_ERR_NODATA, "no row the %s capture reads holds light in the calibration image",
                          sc_architecture_name(gate->arch));
        goto done;
    }
    size_t s0 = 0;
    double pmed = 0;
    if ((st = rows_keep(&p, gate, &s0, err)) != SC_OK)
        goto done;
    if (!(a = calloc(p.n, sizeof *a))) {
        st = sc_error_set(err, SC_ERR_NOMEM, "out of memory");
        goto done;
    }
    if ((st = first_estimate(&p, a, &pmed, err)) != SC_OK)
        goto done;
    double lambda = opts->tv ? (opts->lambda_tv >= 0 ? opts->lambda_tv : 1) * TV_WEIGHT_NOISE_SHARE * sqrt(pmed) : 0;
    double rel = 0;
    out->iterations = solve(&p, lambda, opts->tv, opts, a, &rel, &st, err);
    if (st != SC_OK)
        goto done;
    out->relative_change = rel;
    out->stop_reason = out->iterations >= opts->max_iterations ? "iteration limit" : "converged";
    st = signal_fill(&a, &p, s0, gate, pmed, out, err);
done:
    if (st != SC_OK)
        sc_signal_free(out);
    free(a);
    free(K);
    free(p.start), free(p.y), free(p.q);
    return st;
}
