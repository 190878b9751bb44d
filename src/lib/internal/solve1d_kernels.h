/* The calibrated kernel's polar rows and their spectra, kept across frames (internal).
 *
 * A source's kernel rows depend on the calibration and the sampling only (the lobe, the
 * samples per period, the radial band), not on the frame: an analyser reading many frames
 * with one calibration reads and transforms them once per lobe and keeps them here. A
 * cache belongs to one thread at a time (the analyser gives each run its own). */
#ifndef SPINCAM_SOLVE1D_KERNELS_H
#define SPINCAM_SOLVE1D_KERNELS_H

#include <complex.h>
#include <fftw3.h>
#include <stddef.h>
#include <spincam/psf.h>
#include <spincam/solve1d.h>

/* One lobe's kernel on one polar grid. */
typedef struct sci_kernel_lobe {
    /* what the rows were read from and on (the key) */
    const sc_psf *psf;
    const float *kernel_data;
    size_t lobe, n, r0, nr;
    double dphi_deg, angle_deg;
    /* the rows */
    double *K;             /* nr x n: row i, k[d] at angle offset d dphi from kc - n/2 dphi */
    double *snr;           /* nr: each row's lobe peak over the calibration's noise */
    size_t stride;         /* of one spectrum in spectra (64-byte aligned rows) */
    fftw_complex *spectra; /* nr x stride: row i centred at index 0, transformed (once have[i]) */
    double *sum;           /* nr: row i's sum (once have[i]) */
    unsigned char *have;   /* nr */
} sci_kernel_lobe;

/* The recovery's large working blocks (its coarse polar samples, their sensor flags and
 * the rows' spectra), kept with the rows so that the next frame reuses them: fresh, each
 * was ~8 MB of pages the kernel zeroed per frame (~3 % of a batch). */
enum { SCI_WORK_COARSE, SCI_WORK_FLAGS, SCI_WORK_SPECTRA, SCI_WORK_BLOCKS };

typedef struct sci_kernel_cache {
    sci_kernel_lobe *lobes;
    size_t count;
    void *work[SCI_WORK_BLOCKS];
    size_t work_bytes[SCI_WORK_BLOCKS];
} sci_kernel_cache;

/* The entry read from psf's lobe on the grid (n samples of dphi_deg from angle_deg - n/2
 * dphi, radii r0 .. r0 + nr - 1), or NULL when there is none. */
sci_kernel_lobe *sci_kernel_cache_find(sci_kernel_cache *c, const sc_psf *psf, size_t lobe, size_t n,
                                       double dphi_deg, double angle_deg, size_t r0, size_t nr);
/* A new entry for that key with its arrays allocated (K and snr to be filled by the
 * caller, no spectra yet); NULL when out of memory. */
sci_kernel_lobe *sci_kernel_cache_add(sci_kernel_cache *c, const sc_psf *psf, size_t lobe, size_t n,
                                      double dphi_deg, double angle_deg, size_t r0, size_t nr);
void sci_kernel_cache_free(sci_kernel_cache *c);

/* Working block `which` of at least count x size bytes (contents undefined, as
 * sci_alloc_large's; 64-byte aligned), owned by the cache: valid until the next call for
 * the same block or sci_kernel_cache_free; NULL on overflow or out of memory. One user
 * at a time (the recovery takes each block for the length of one problem build). */
void *sci_kernel_cache_work(sci_kernel_cache *c, int which, size_t count, size_t size);

/* sc_recover_signal with the kernel rows taken from (and added to) kernels; kernels NULL
 * is sc_recover_signal. The caller keeps the calibration unchanged while kernels holds its
 * rows. */
sc_status sci_recover_signal_cached(const sc_image *frame, const sc_calibration *cal, double x, double y,
                                    const sc_rotation *rot, const sc_recover_options *opts,
                                    sci_kernel_cache *kernels, sc_signal *out, sc_error *err);

#endif
