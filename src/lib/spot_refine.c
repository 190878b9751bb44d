/* A frame's DC spot located against the calibration's: the calibration's own spot (its
 * kernel image about kernel_cx, kernel_cy) fitted to the frame's by a shift, a scale and an
 * offset, on the pixels the frame did not saturate. */
#include <gsl/gsl_errno.h>
#include <gsl/gsl_multifit.h>
#include <math.h>

#include "internal/calib_internal.h"
#include "internal/polar.h"

/* The fit's radius: the DC spot's core and shoulders (lens blur of a pixel or two), far
 * inside the first orders. */
#define REFINE_RADIUS_PX 5
#define REFINE_ITERATIONS 4

int sci_spot_refine(const sc_image *frame, const sc_psf *psf, double frame_max, double *cx, double *cy)
{
    if (psf->dc_saturated || !(psf->dc_peak_dn > 0))
        return 0; /* the calibration's spot has no top to fit */
    enum { MAXP = (2 * REFINE_RADIUS_PX + 1) * (2 * REFINE_RADIUS_PX + 1) };
    gsl_matrix *X = gsl_matrix_alloc(MAXP, 4), *cov = gsl_matrix_alloc(4, 4);
    gsl_vector *y = gsl_vector_alloc(MAXP), *c = gsl_vector_alloc(4);
    gsl_multifit_linear_workspace *ws = gsl_multifit_linear_alloc(MAXP, 4);
    int ok = X && cov && y && c && ws;
    double x0 = *cx, y0 = *cy;
    long ix = lround(x0), iy = lround(y0);
    gsl_error_handler_t *old = gsl_set_error_handler_off();
    for (int it = 0; ok && it < REFINE_ITERATIONS; it++) {
        size_t np = 0;
        for (long v = iy - REFINE_RADIUS_PX; v <= iy + REFINE_RADIUS_PX; v++)
            for (long u = ix - REFINE_RADIUS_PX; u <= ix + REFINE_RADIUS_PX; u++) {
                if (u < 0 || v < 0 || u >= (long)frame->width || v >= (long)frame->height)
                    continue;
                double f = frame->data[(size_t)v * frame->width + (size_t)u];
                if (f >= 0.98 * frame_max)
                    continue; /* saturated: the spot's shape is lost there */
                /* the calibration's spot at the same offset from its centre */
                double kx = psf->kernel_cx + ((double)u - x0), ky = psf->kernel_cy + ((double)v - y0), t, tl, tr,
                       tu, td;
                if (!sci_polar_sample_point_fine(&psf->kernel, kx, ky, &t) ||
                    !sci_polar_sample_point_fine(&psf->kernel, kx - 0.5, ky, &tl) ||
                    !sci_polar_sample_point_fine(&psf->kernel, kx + 0.5, ky, &tr) ||
                    !sci_polar_sample_point_fine(&psf->kernel, kx, ky - 0.5, &tu) ||
                    !sci_polar_sample_point_fine(&psf->kernel, kx, ky + 0.5, &td))
                    continue;
                gsl_matrix_set(X, np, 0, t);
                gsl_matrix_set(X, np, 1, 1.0);
                gsl_matrix_set(X, np, 2, tr - tl);
                gsl_matrix_set(X, np, 3, td - tu);
                gsl_vector_set(y, np, f);
                np++;
            }
        if (np < 12) {
            ok = 0;
            break;
        }
        gsl_matrix_view Xv = gsl_matrix_submatrix(X, 0, 0, np, 4);
        gsl_vector_view yv = gsl_vector_subvector(y, 0, np);
        gsl_multifit_linear_workspace *w = gsl_multifit_linear_alloc(np, 4);
        double chi2;
        ok = w && gsl_multifit_linear(&Xv.matrix, &yv.vector, c, cov, &chi2, w) == GSL_SUCCESS;
        gsl_multifit_linear_free(w);
        double a = gsl_vector_get(c, 0);
        if (!ok || !(a > 0)) {
            ok = 0;
            break;
        }
        /* f = a T(p - s) + b ~ a T - a s . grad T: the gradient's coefficients are -a s */
        double sx = -gsl_vector_get(c, 2) / a, sy = -gsl_vector_get(c, 3) / a;
        if (!(fabs(sx) < 1.0 && fabs(sy) < 1.0)) {
            ok = 0;
            break;
        }
        x0 += sx;
        y0 += sy;
    }
    gsl_set_error_handler(old);
    gsl_matrix_free(X);
    gsl_matrix_free(cov);
    gsl_vector_free(y);
    gsl_vector_free(c);
    gsl_multifit_linear_free(ws);
    /* a fit that wandered more than a pixel from the centroid is not trusted */
    if (!ok || hypot(x0 - *cx, y0 - *cy) > 1.0)
        return 0;
    *cx = x0;
    *cy = y0;
    return 1;
}
