/* The polar problem of one point source, shared by the 1D solver's files.
 *
 * The unknown x lives on a circle of n samples covering one PSF period (P = 90 deg for a
 * double-axis grating), x[m] = light at grating angle psi_ref + m dphi (mod P). Each used
 * (lobe q, radius r) row gives data d[j] = frame at display angle alpha_q + psi_ref + j dphi
 * and a kernel k[d] = calibrated lobe q at angle offset d dphi, so d = k (*) x circularly.
 * In Fourier the normal operator is diagonal: G(m) = sum w |K(m)|^2, b(m) = sum w conj(K) D. */
#ifndef SPINCAM_SOLVE1D_INTERNAL_H
#define SPINCAM_SOLVE1D_INTERNAL_H

#include <complex.h>
#include <fftw3.h>
#include <stddef.h>

typedef struct polar_problem {
    size_t n;          /* samples on the period circle */
    size_t nf;         /* n / 2 + 1 frequencies */
    double dphi_deg;
    double lobe_fwhm_deg; /* the calibrated lobe's angular FWHM */
    double kernel_noise_floor; /* the calibration noise's share of G (flat, per frequency) */
    int kernel_modelled;       /* the kernel's lobes are psf_smooth.c's model (issue 12 point 6) */
    double psi_ref_deg;  /* grating angle of x[0], modulo the period */
    size_t win0, nwin; /* the sweep window: x[win0 .. win0 + nwin) (indices mod n) */
    double *G;         /* nf */
    double *G_over_n;  /* nf: G / n, what A applies per frequency, once G is final (NULL:
                          divided per application) */
    double *G_frame;   /* nf: G with every row weighted by the frame's own noise (the noise
                          the samples carry, before the residual reweighting) */
    fftw_complex *b;   /* nf */
    double *h;         /* n: weighted lobe profile (angular impulse response), unit sum, index 0 = centre */
    size_t rows;       /* (lobe, radius) rows used */
    size_t lobes;      /* lobes with clear rows in lobe_D / lobe_K (0: none kept) */
    fftw_complex *lobe_D, *lobe_K; /* lobes x nf: each lobe's clear rows' weighted sums of
                          D and K, for the residual the recovered x leaves across radii */
    fftw_plan fwd, inv;  /* r2c / c2r of length n on buf/spec */
    double *buf;
    fftw_complex *spec;
} polar_problem;

/* x (n) -> A x = IFFT(G FFT(x)) into out (n). */
void polar_apply_normal(polar_problem *p, const double *x, double *out);
/* out = IFFT(H .* b) for a real filter H (nf) ; H NULL means 1. */
void polar_filter_b(polar_problem *p, const double *H, double *out);

#endif
