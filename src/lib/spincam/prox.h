/* Proximal operators shared by the 1D (point source) and 2D (video) solvers.
 *
 * prox_f(y) = argmin_x 1/2 ||x - y||^2 + f(x). All functions allow out == in.
 * The exact 1D total-variation prox follows Condat, "A direct algorithm for 1D total
 * variation denoising", IEEE SPL 2013: one scan emitting constant segments. */
#ifndef SPINCAM_PROX_H
#define SPINCAM_PROX_H
#include <spincam/export.h>

#include <stddef.h>

#ifdef __cplusplus
extern "C" {
#endif

/* f(x) = lambda * sum_i |x[i+1] - x[i]|, lambda >= 0. */
SC_API void sc_prox_tv1d(const double *in, size_t n, double lambda, double *out);
/* The same in place on float data with a stride (a line of a 3D volume); computes in
 * double in `work` (n doubles, caller-provided so threads can each own one). */
SC_API void sc_prox_tv1d_strided_f(float *data, size_t n, ptrdiff_t stride, double lambda, double *work);
/* f = mu ||x||_1: soft threshold. */
SC_API void sc_prox_l1(const double *in, size_t n, double mu, double *out);
/* f = indicator of x >= 0. */
SC_API void sc_prox_nonneg(const double *in, size_t n, double *out);
/* f = lambda TV(x) + mu ||x||_1 + [x >= 0]: max(prox_TV(y) - mu, 0), exact for 1D TV. */
SC_API void sc_prox_tv1d_l1_nonneg(const double *in, size_t n, double lambda, double mu, double *out);

#ifdef __cplusplus
}
#endif
#endif
