/* 3D prox pieces against brute force: the Kamilov approximate TV prox vs the exact prox
 * (a dual projected-gradient solve run long) on small random volumes, its O(lambda^2)
 * accuracy, and the TV value against a direct sum. */
#include "testutil.h"

#include <gsl/gsl_rng.h>
#include <spincam/prox3d.h>

/* Exact anisotropic TV prox by projected gradient on the dual:
 * x = v - D^T p, p_a in [-lambda_a, lambda_a], step 1/||D||^2 <= 1/12. */
static void exact_prox(const float *v, float *x, size_t nx, size_t ny, size_t nz, const double lam[3])
{
    size_t n = nx * ny * nz, st[3] = {1, nx, nx * ny}, len[3] = {nx, ny, nz};
    double *p = calloc(3 * n, sizeof(double)), *xd = malloc(n * sizeof(double));
    for (int it = 0; it < 20000; it++) {
        for (size_t i = 0; i < n; i++) xd[i] = v[i];
        for (int a = 0; a < 3; a++)
            for (size_t i = 0; i < n; i++) {
                size_t c = (i / st[a]) % len[a];
                if (c + 1 < len[a]) {
                    xd[i] += p[a * n + i];
                    xd[i + st[a]] -= p[a * n + i];
                }
            }
        for (int a = 0; a < 3; a++)
            for (size_t i = 0; i < n; i++) {
                size_t c = (i / st[a]) % len[a];
                if (c + 1 < len[a]) {
                    double q = p[a * n + i] + (xd[i + st[a]] - xd[i]) / 12.0;
                    p[a * n + i] = q > lam[a] ? lam[a] : (q < -lam[a] ? -lam[a] : q);
                }
            }
    }
    for (size_t i = 0; i < n; i++) x[i] = (float)xd[i];
    free(p), free(xd);
}

static double prox_objective(const float *x, const float *v, size_t nx, size_t ny, size_t nz, const double l[3])
{
    double s = 0;
    for (size_t i = 0; i < nx * ny * nz; i++) s += 0.5 * ((double)x[i] - v[i]) * ((double)x[i] - v[i]);
    return s + sc_tv3d_value_f(x, nx, ny, nz, l[0], l[1], l[2]);
}

int main(void)
{
    gsl_rng *rng = gsl_rng_alloc(gsl_rng_mt19937);
    size_t nx = 6, ny = 5, nz = 4, n = nx * ny * nz;
    float v[120], xa[120], xe[120];
    for (size_t i = 0; i < n; i++) v[i] = (float)gsl_rng_uniform(rng);

    /* TV value vs a direct sum on a ramp: |Dx| = 1 per x edge etc. */
    float ramp[120];
    for (size_t z = 0; z < nz; z++)
        for (size_t y = 0; y < ny; y++)
            for (size_t x = 0; x < nx; x++) ramp[(z * ny + y) * nx + x] = (float)(x + 2 * y + 3 * z);
    CHECK_NEAR(sc_tv3d_value_f(ramp, nx, ny, nz, 1, 1, 1),
               (double)((nx - 1) * ny * nz + 2 * nx * (ny - 1) * nz + 3 * nx * ny * (nz - 1)), 1e-9,
               "TV of a ramp");

    /* The approximation must achieve most of the decrease the exact prox achieves from
     * the do-nothing answer x = v (which any prox beats): (fa - fe) <= 0.25 (fv - fe); it
     * keeps 12.5 %, 2.6 % and 0.4 % of that gap at the three lambdas, x = v keeps 100 %.
     * (A check that fe <= fa would hold for any output of the approximation.) */
    double errs[3];
    double lams[3] = {0.04, 0.01, 0.0025};
    for (int s = 0; s < 3; s++) {
        double l[3] = {lams[s], 0.7 * lams[s], 1.3 * lams[s]};
        exact_prox(v, xe, nx, ny, nz, l);
        sc_prox3d_tv_haar_f(v, xa, nx, ny, nz, l[0], l[1], l[2]);
        double fe = prox_objective(xe, v, nx, ny, nz, l), fa = prox_objective(xa, v, nx, ny, nz, l);
        double fv = prox_objective(v, v, nx, ny, nz, l);
        fprintf(stderr, "lambda %g: objective exact %.9g, approximation %.9g, x = v %.9g\n", lams[s], fe, fa, fv);
        CHECK(fv > fe && fa - fe <= 0.25 * (fv - fe), "lambda %g: the approximation's objective %.9g keeps more "
              "than 25 %% of the gap between x = v (%.9g) and the exact prox (%.9g)", lams[s], fa, fv, fe);
        double e = 0, dv = 0;
        for (size_t i = 0; i < n; i++) {
            e += ((double)xa[i] - xe[i]) * ((double)xa[i] - xe[i]);
            dv += ((double)v[i] - xe[i]) * ((double)v[i] - xe[i]);
        }
        errs[s] = sqrt(e);
        /* first-order exact: the error is a small part of the prox's own displacement */
        CHECK(errs[s] <= 0.5 * sqrt(dv), "lambda %g: error %g vs displacement %g", lams[s], errs[s], sqrt(dv));
    }
    /* O(lambda^2): quartering lambda cuts the error by well over 4 (16 ideally) */
    CHECK(errs[1] < errs[0] / 6 && errs[2] < errs[1] / 6, "errors %g %g %g do not fall as lambda^2",
          errs[0], errs[1], errs[2]);

    /* Exact on one pair: 2 samples along x, lambda below half the gap, matches the closed form
     * v1 + lambda, v2 - lambda (the average of the two shifts' proxes: one shift has no pair). */
    float two[2] = {0.0f, 1.0f}, two_out[2];
    sc_prox3d_tv_haar_f(two, two_out, 2, 1, 1, 0.1, 0, 0);
    CHECK_NEAR(two_out[0], 0.1, 1e-6, "pair prox low");
    CHECK_NEAR(two_out[1], 0.9, 1e-6, "pair prox high");

    /* lambda = 0 is the identity; huge lambda flattens each line pair to its mean */
    sc_prox3d_tv_haar_f(v, xa, nx, ny, nz, 0, 0, 0);
    CHECK(memcmp(v, xa, sizeof v) == 0, "lambda 0 must copy");
    sc_prox3d_tv_haar_f(v, xa, nx, ny, nz, 1e30, 1e30, 1e30);
    double mv = 0, ma = 0;
    for (size_t i = 0; i < n; i++) {
        mv += v[i];
        ma += xa[i];
        CHECK(isfinite(xa[i]), "finite voxel %zu", i);
    }
    CHECK_NEAR(ma, mv, 1e-3, "huge lambda keeps the mean");

    float w[4] = {-1.0f, 0.2f, 0.5f, 3.0f};
    sc_prox3d_l1_nonneg_f(w, 4, 0.3);
    CHECK(w[0] == 0 && w[1] == 0 && fabs(w[2] - 0.2f) < 1e-7 && fabs(w[3] - 2.7f) < 1e-6, "l1 nonneg");
    gsl_rng_free(rng);
    return test_report("test_prox3d");
}
