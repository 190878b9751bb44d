/* Proximal operators against brute force: the exact 1D TV prox (Condat) and the
 * TV + l1 + non-negativity composition, on random inputs, compared with a dual
 * projected-gradient solver run to convergence. */
#include <spincam/prox.h>

#include <gsl/gsl_randist.h>
#include <gsl/gsl_rng.h>

#include "testutil.h"

static double objective(const double *x, const double *y, size_t n, double lambda, double mu)
{
    double f = 0;
    for (size_t i = 0; i < n; i++)
        f += 0.5 * (x[i] - y[i]) * (x[i] - y[i]) + mu * fabs(x[i]);
    for (size_t i = 0; i + 1 < n; i++)
        f += lambda * fabs(x[i + 1] - x[i]);
    return f;
}

/* Dual of min_x 1/2||x - v||^2 + lambda ||Dx||_1 (+ [x >= 0]): minimise over |z| <= lambda
 * the smooth function f*(-D^T z), whose gradient is -D x(z), x(z) = v - D^T z (clamped at
 * 0 when nonneg). Accelerated projected gradient with step 1/4 (||D||^2 <= 4). */
static void reference(const double *v, size_t n, double lambda, int nonneg, double *x)
{
    size_t m = n - 1;
    double *z = calloc(m, sizeof *z), *zp = calloc(m, sizeof *zp), *w = calloc(m, sizeof *w);
    double t = 1;
    for (int it = 0; it < 400000; it++) {
        for (size_t i = 0; i < n; i++) {
            double dtz = (i < m ? -w[i] : 0) + (i > 0 ? w[i - 1] : 0);
            x[i] = v[i] - dtz;
            if (nonneg && x[i] < 0)
                x[i] = 0;
        }
        double change = 0;
        for (size_t i = 0; i < m; i++) {
            double g = -(x[i + 1] - x[i]);
            double zn = w[i] - 0.25 * g;
            zn = zn > lambda ? lambda : (zn < -lambda ? -lambda : zn);
            change = fmax(change, fabs(zn - z[i]));
            zp[i] = z[i];
            z[i] = zn;
        }
        double tn = 0.5 * (1 + sqrt(1 + 4 * t * t));
        for (size_t i = 0; i < m; i++)
            w[i] = z[i] + (t - 1) / tn * (z[i] - zp[i]);
        t = tn;
        if (it % 1000 == 999)
            t = 1; /* restart: keeps the accelerated scheme monotone near the end */
        if (change < 1e-15 && it > 1000)
            break;
    }
    for (size_t i = 0; i < n; i++) {
        double dtz = (i < m ? -z[i] : 0) + (i > 0 ? z[i - 1] : 0);
        x[i] = v[i] - dtz;
        if (nonneg && x[i] < 0)
            x[i] = 0;
    }
    free(z);
    free(zp);
    free(w);
}

int main(void)
{
    gsl_rng *rng = gsl_rng_alloc(gsl_rng_mt19937);
    gsl_rng_set(rng, 20231001);
    const size_t sizes[] = {2, 3, 5, 8, 13, 30};
    double y[64], x[64], ref[64], v[64];
    int cases = 0;
    for (size_t si = 0; si < sizeof sizes / sizeof sizes[0]; si++) {
        size_t n = sizes[si];
        for (int trial = 0; trial < 6; trial++) {
            double lambda = 0.05 + 0.6 * gsl_rng_uniform(rng);
            for (size_t i = 0; i < n; i++)
                y[i] = (trial % 2 ? (i < n / 2 ? 1.0 : -0.5) : 0) + gsl_ran_gaussian(rng, 1.0);
            /* Plain TV prox, out of place and in place. */
            sc_prox_tv1d(y, n, lambda, x);
            reference(y, n, lambda, 0, ref);
            double err = 0;
            for (size_t i = 0; i < n; i++)
                err = fmax(err, fabs(x[i] - ref[i]));
            CHECK(err < 1e-6, "tv1d n=%zu lambda=%g: max error %g", n, lambda, err);
            CHECK(objective(x, y, n, lambda, 0) <= objective(ref, y, n, lambda, 0) + 1e-12,
                  "tv1d n=%zu: objective above the reference", n);
            for (size_t i = 0; i < n; i++)
                v[i] = y[i];
            sc_prox_tv1d(v, n, lambda, v);
            for (size_t i = 0; i < n; i++)
                CHECK(v[i] == x[i], "in-place result differs at %zu", i);
            /* TV + l1 + nonneg: max(prox_TV(y) - mu, 0) equals the prox of the sum. */
            double mu = 0.3 * gsl_rng_uniform(rng);
            sc_prox_tv1d_l1_nonneg(y, n, lambda, mu, x);
            for (size_t i = 0; i < n; i++)
                v[i] = y[i] - mu; /* on x >= 0, mu |x| = mu x shifts the data term */
            reference(v, n, lambda, 1, ref);
            err = 0;
            for (size_t i = 0; i < n; i++)
                err = fmax(err, fabs(x[i] - ref[i]));
            CHECK(err < 1e-6, "tv+l1+nonneg n=%zu: max error %g", n, err);
            CHECK(objective(x, y, n, lambda, mu) <= objective(ref, y, n, lambda, mu) + 1e-12,
                  "tv+l1+nonneg n=%zu: objective above the reference", n);
            cases++;
        }
    }
    /* Large lambda flattens to the mean; lambda = 0 is the identity. */
    for (size_t i = 0; i < 10; i++)
        y[i] = (double)i * i;
    sc_prox_tv1d(y, 10, 1e6, x);
    for (size_t i = 0; i < 10; i++)
        CHECK_NEAR(x[i], 28.5, 1e-9, "huge lambda gives the mean");
    sc_prox_tv1d(y, 10, 0, x);
    for (size_t i = 0; i < 10; i++)
        CHECK(x[i] == y[i], "lambda 0 is the identity");
    /* Long input: linear-time scan handles 1e6 samples; result is piecewise constant
     * and satisfies the optimality bound |cumsum(y - x)| <= lambda. */
    size_t big = 1000000;
    double *by = malloc(big * sizeof *by), *bx = malloc(big * sizeof *bx);
    for (size_t i = 0; i < big; i++)
        by[i] = sin(i * 1e-4) + gsl_ran_gaussian(rng, 0.3);
    sc_prox_tv1d(by, big, 2.0, bx);
    double cum = 0, worst = 0;
    for (size_t i = 0; i + 1 < big; i++) {
        cum += by[i] - bx[i];
        worst = fmax(worst, fabs(cum));
    }
    CHECK(worst <= 2.0 * (1 + 1e-9), "dual feasibility on 1e6 samples: %g", worst);
    free(by);
    free(bx);
    /* Strided float variant matches the double one. */
    float f[30];
    double work[30];
    for (size_t i = 0; i < 10; i++)
        f[3 * i] = (float)y[i];
    sc_prox_tv1d_strided_f(f, 10, 3, 5.0, work);
    sc_prox_tv1d(y, 10, 5.0, x);
    for (size_t i = 0; i < 10; i++)
        CHECK_NEAR(f[3 * i], x[i], 1e-4 * (1 + fabs(x[i])), "strided float");
    gsl_rng_free(rng);
    fprintf(stderr, "%d random cases\n", cases);
    return test_report("test_prox");
}
