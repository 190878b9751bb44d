/* Proximal operators on 3D float volumes (width x height x depth, x fastest), for the
 * video solver. Exact 1D TV proxes live in <spincam/prox.h>. */
#ifndef SPINCAM_PROX3D_H
#define SPINCAM_PROX3D_H
#include <spincam/export.h>

#include <stddef.h>

/* Anisotropic TV of a volume: sum lx |Dx v| + ly |Dy v| + lz |Dz v|, forward differences
 * without wrap, accumulated in double. */
#ifdef __cplusplus
extern "C" {
#endif

SC_API double sc_tv3d_value_f(const float *v, size_t nx, size_t ny, size_t nz, double lx, double ly,
                       double lz);

/* Approximate prox of the anisotropic TV (Kamilov, "A parallel proximal algorithm for
 * anisotropic total variation minimization", IEEE TIP 2017 = the paper's ref. [15]):
 * TV = sum over axes a and shifts s in {0,1} of sqrt(2) lambda_a ||detail(W_{a,s} v)||_1,
 * W_{a,s} the one-level orthonormal Haar transform along a on pairs starting at s (an
 * unpaired end sample passes unchanged). The prox of the sum is replaced by the mean of
 * the 2D proxes of its terms, each exact: transform, soft-threshold the details by
 * 2 D sqrt(2) lambda_a (D = number of axes with lambda > 0), invert. O(n), no inner
 * loop; error O(lambda^2) as lambda -> 0. in and out must not overlap; axes with
 * lambda = 0 are skipped. */
SC_API void sc_prox3d_tv_haar_f(const float *in, float *out, size_t nx, size_t ny, size_t nz, double lx,
                         double ly, double lz);

/* v <- max(v - mu, 0): prox of mu ||v||_1 + [v >= 0]. */
SC_API void sc_prox3d_l1_nonneg_f(float *v, size_t n, double mu);

#ifdef __cplusplus
}
#endif
#endif
