/* The video forward operator: FFT form vs a direct double convolution, adjoint
 * identities on random data (the library's float FFT operator 1e-5, its double direct
 * operator sc_video_direct_* 1e-10, both table modes),
 * the exact Lipschitz constant vs a power iteration, and the PSF dictionary's rotation. */
#include "internal/solve2d_internal.h"
#include "testutil.h"
#include "video_testlib.h"

#include <gsl/gsl_rng.h>
#include <gsl/gsl_randist.h>
#include <spincam/solve2d.h>

static void make_dict(sc_psfdict *d, size_t n, double sweep)
{
    sc_image k;
    vt_star_kernel(&k, 17, 6.0, 0.3, 10.0);
    double *ang = malloc(n * sizeof(double));
    for (size_t i = 0; i < n; i++) ang[i] = sweep * ((double)i + 0.5) / (double)n;
    sc_error err;
    CHECK(sc_psfdict_build(&k, 8, 8, ang, n, 1, 4, 0, d, &err) == SC_OK, "dict: %s", err.message);
    free(ang);
    free(k.data);
}

static double dotf(const float *a, const float *b, size_t n)
{
    double s = 0;
    for (size_t i = 0; i < n; i++) s += (double)a[i] * b[i];
    return s;
}

static void test_against_direct(void)
{
    size_t w = 23, h = 19, n = 5;
    sc_psfdict d;
    make_dict(&d, n, 80);
    sc_video_op *op;
    sc_error err;
    CHECK(sc_video_op_create(w, h, &d, 1, &op, &err) == SC_OK, "op: %s", err.message);
    gsl_rng *rng = gsl_rng_alloc(gsl_rng_mt19937);
    size_t vol = w * h * n;
    float *x = malloc(vol * sizeof(float)), *xt = malloc(vol * sizeof(float));
    float *y = malloc(w * h * sizeof(float)), *mx = malloc(w * h * sizeof(float));
    double *xd = malloc(vol * sizeof(double)), *fd = malloc(w * h * sizeof(double));
    double *yd = malloc(w * h * sizeof(double)), *xtd = malloc(vol * sizeof(double));
    for (size_t i = 0; i < vol; i++) xd[i] = x[i] = (float)gsl_rng_uniform(rng);
    for (size_t i = 0; i < w * h; i++) yd[i] = y[i] = (float)gsl_ran_gaussian(rng, 1.0);
    sc_video_op_forward(op, x, mx);
    sc_video_op_adjoint(op, y, xt);
    /* the library's double operator pair, and the test's own independent copy */
    sc_video_direct_forward(&d, w, h, xd, fd);
    sc_video_direct_adjoint(&d, w, h, yd, xtd);
    double *fh = malloc(w * h * sizeof(double)), dh = 0;
    vt_forward_direct(&d, w, h, xd, fh);
    for (size_t i = 0; i < w * h; i++) dh = fmax(dh, fabs(fh[i] - fd[i]));
    CHECK(dh <= 1e-12 * 100, "library direct forward vs the test's: %g", dh);
    free(fh);
    double emax = 0, fbig = 0, amax = 0, gmax = 0;
    for (size_t i = 0; i < w * h; i++) {
        emax = fmax(emax, fabs(mx[i] - fd[i]));
        fbig = fmax(fbig, fabs(fd[i]));
    }
    for (size_t i = 0; i < vol; i++) {
        amax = fmax(amax, fabs(xt[i] - xtd[i]));
        gmax = fmax(gmax, fabs(xtd[i]));
    }
    CHECK(emax <= 1e-5 * fbig, "forward vs direct: max error %g of %g", emax, fbig);
    CHECK(amax <= 1e-5 * gmax, "adjoint vs direct: max error %g of %g", amax, gmax);
    double lhs = dotf(mx, y, w * h), rhs = dotf(x, xt, vol);
    CHECK(fabs(lhs - rhs) <= 1e-5 * fabs(lhs), "float adjoint: %.9g vs %.9g", lhs, rhs);
    double ld = 0, rd = 0;
    for (size_t i = 0; i < w * h; i++) ld += fd[i] * yd[i];
    for (size_t i = 0; i < vol; i++) rd += xd[i] * xtd[i];
    CHECK(fabs(ld - rd) <= 1e-10 * fabs(ld), "library double adjoint <Mx,y> %.15g vs <x,M'y> %.15g", ld, rd);
    free(x), free(xt), free(y), free(mx), free(xd), free(fd), free(yd), free(xtd);
    gsl_rng_free(rng);
    sc_video_op_free(op);
    sc_psfdict_free(&d);
}

static void test_lipschitz(void)
{
    size_t w = 64, h = 48, n = 6;
    sc_psfdict d;
    make_dict(&d, n, 90);
    sc_video_op *op;
    sc_error err;
    CHECK(sc_video_op_create(w, h, &d, 2, &op, &err) == SC_OK, "op: %s", err.message);
    size_t vol = w * h * n;
    float *x = malloc(vol * sizeof(float)), *f = malloc(w * h * sizeof(float));
    for (size_t i = 0; i < vol; i++) x[i] = 1.0f + (float)(i % 7) * 0.01f;
    double lam = 0;
    for (int it = 0; it < 300; it++) {
        double nrm = sqrt(dotf(x, x, vol));
        for (size_t i = 0; i < vol; i++) x[i] = (float)(x[i] / nrm);
        sc_video_op_forward(op, x, f);
        lam = dotf(f, f, w * h);
        sc_video_op_adjoint(op, f, x);
    }
    double L = sc_video_op_lipschitz(op);
    CHECK(2 * lam <= L * (1 + 1e-4), "power iteration 2||M||^2 = %g above L = %g", 2 * lam, L);
    CHECK(2 * lam >= 0.9 * L, "L = %g far above 2||M||^2 = %g (not tight)", L, 2 * lam);
    free(x), free(f);
    sc_video_op_free(op);
    sc_psfdict_free(&d);
}

/* Rotation: the lobe's light centroid angle follows the requested angle, and the radial
 * second moment stays the same at every angle (no aliasing loss or doubling). */
static void test_dictionary(void)
{
    sc_image k;
    vt_star_kernel(&k, 41, 14.0, 0.0, 0.0);
    double ang[6] = {0, 7.5, 22.5, 30, 45, 63};
    sc_psfdict d;
    sc_error err;
    CHECK(sc_psfdict_build(&k, 20, 20, ang, 6, 1, 4, 0, &d, &err) == SC_OK, "%s", err.message);
    double m2ref = 0;
    for (size_t a = 0; a < 6; a++) {
        const float *kk = d.kernels + a * d.size * d.size;
        double sum = 0, m2 = 0, cx = 0, cy = 0;
        for (size_t y = 0; y < d.size; y++)
            for (size_t x = 0; x < d.size; x++) {
                double dx = (double)x - (double)d.radius, dy = (double)y - (double)d.radius, v = kk[y * d.size + x];
                sum += v;
                m2 += v * (dx * dx + dy * dy);
                /* light of the lobe that starts at display angle 0: within 45 deg of ang */
                double phi = atan2(-dy, dx) * 180 / 3.14159265358979323846 - ang[a];
                phi = fmod(phi + 540, 360) - 180;
                if (fabs(phi) < 45 && dx * dx + dy * dy > 16) {
                    cx += v * dx;
                    cy += v * dy;
                }
            }
        double got = atan2(-cy, cx) * 180 / 3.14159265358979323846;
        CHECK_NEAR(sum, 1.0, 1e-5, "rotated kernel sum");
        CHECK_NEAR(got, ang[a], 0.3, "lobe centroid angle (deg)");
        if (a == 0) m2ref = m2;
        CHECK(fabs(m2 - m2ref) <= 0.01 * m2ref, "radial moment at %g deg: %g vs %g", ang[a], m2, m2ref);
    }
    sc_psfdict_free(&d);
    /* downsampled by 2: radius halves */
    CHECK(sc_psfdict_build(&k, 20, 20, ang, 1, 2, 4, 0, &d, &err) == SC_OK, "%s", err.message);
    CHECK(d.radius <= 12 && d.radius >= 9, "downsampled radius %zu", d.radius);
    sc_psfdict_free(&d);
    free(k.data);
}

int main(void)
{
    test_against_direct();
    test_lipschitz();
    test_dictionary();
    return test_report("test_solve2d_op");
}
