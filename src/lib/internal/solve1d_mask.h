/* Rows of the polar problem with samples on another source's light (internal).
 *
 * Such samples get zero weight: the least-squares signal is fitted to the clear samples
 * of every row (conjugate gradients, the operator applied by FFTs row by row), and the
 * masked samples are then replaced by that fit, so that the rows are again consistent
 * circular convolutions and the diagonal normal equations of solve1d_internal.h (and every
 * method built on them) hold for the clear data alone. */
#ifndef SPINCAM_SOLVE1D_MASK_H
#define SPINCAM_SOLVE1D_MASK_H

#include <spincam/error.h>

#include "solve1d_internal.h"

/* Mask codes: 1 + 4 b + k for order k (0 first, 1 (1, 1), 2 (2, 0)) of the b-th other
 * source, k = 3 its DC spot; the last code is shared by every source past it. */
#define MASK_CODE_MANY 254
#define MASK_CODE_IS_DC(c) ((c) < MASK_CODE_MANY && ((c) - 1) % 4 == 3)

typedef struct masked_row {
    const fftw_complex *K;      /* nf: the row's kernel spectrum */
    fftw_complex *D;            /* nf: the row's data spectrum, rewritten with the fill */
    double *d;                  /* n: the row's data (values on other light arbitrary) */
    unsigned char *clear;       /* n: 1 where the sample is clear of other sources' light */
    unsigned char *who;         /* n: 0 clear, else which light masks it (MASK_CODE_*) */
} masked_row;

/* cov (n): for each signal sample, the share of its information (sum over rows of the
 * squared kernel landing on it) that falls on clear samples, 1 with no masked sample.
 * G_all (nf): sum over every row used of |K(m)|^2. */
sc_status polar_mask_coverage(polar_problem *p, const double *G_all, const masked_row *mr, size_t nm,
                              double *cov, sc_error *err);

/* Fits x (n) on the support [s0, s0 + sn) (indices mod n, the sweep window) to the clear
 * samples: the clear rows enter through G_clean (nf, sum of |K|^2) and b_clean (nf, sum
 * of conj(K) D), the masked ones sample by sample (conjugate gradients; iterations gets
 * the steps taken). */
sc_status polar_mask_fit(polar_problem *p, const double *G_clean, const fftw_complex *b_clean,
                         const double *G_all, const masked_row *mr, size_t nm, long s0, size_t sn,
                         double *x, size_t *iterations, sc_error *err);

/* Rewrites each masked row's masked samples with the fit x's prediction, and its D. */
sc_status polar_mask_refill(polar_problem *p, const double *x, masked_row *mr, size_t nm, sc_error *err);

/* The geometry masks every pixel another source's orders may reach, however faint its
 * light there. Each masking light (code) is judged by the misfit of its samples to x
 * where x is seen at all (cov, as polar_mask_coverage gives it, at least 0.1): the misfit's
 * local mean along the row, less what the noise (sigma per sample) gives such a mean, over
 * the brightest masked row's peak level (so it bounds the bias it would bring in); a light
 * whose 90th percentile of that stays under rel is let in, all its samples clear. DC spots are never let in. released counts the samples. */
sc_status polar_mask_release(polar_problem *p, const double *x, const double *cov, masked_row *mr, size_t nm,
                             double rel, double sigma, size_t *released, sc_error *err);

#endif
