/* Internals shared by the video solver's files (not installed). */
#ifndef SPINCAM_SOLVE2D_INTERNAL_H
#define SPINCAM_SOLVE2D_INTERNAL_H

#include <fftw3.h>
#include <stddef.h>
#include <spincam/solve2d.h>

/* The FFT form of M on a padded grid. A padded volume holds n frames of hp rows of
 * wr = 2 (wp / 2 + 1) floats (the layout of FFTW's in-place r2c); the sensor occupies
 * rows 0..h-1, columns 0..w-1. The spectrum of frame k is the same memory read as
 * hp x (wp / 2 + 1) complex numbers.
 *
 * table: the kernel spectra H_k / (wp hp) (so c2r(H X) is the convolution). */
struct sc_video_op {
    size_t w, h, n;         /* sensor width, height, frames */
    size_t wp, hp, wr, fc;  /* padded width, height, row stride (floats), complex per frame */
    size_t frame_floats;    /* hp * wr */
    size_t threads;
    float *table;           /* n * frame_floats */
    float *work;            /* n * frame_floats */
    float *frame;           /* frame_floats: one padded frame */
    /* row gate (NULL src_row: none, mh = h): frame row m = sum_k gate_w[k mh + m] x
     * (C_k x_k) row src_row[m] */
    size_t mh;              /* rows of the measured frame */
    size_t *src_row;        /* mh */
    float *gate_w;          /* n * mh */
    double kernel_gain2;    /* max_k max_w |H_k(w)|^2: ||C_k||^2 of the largest kernel */
    double lipschitz;       /* 2 max_w sum_k |H_k(w)|^2 */
    double temporal_spread; /* share of the kernels' spectral energy that varies with angle */
    fftwf_plan r2c_many, c2r_many, r2c_frame, c2r_frame;
};

/* Padded size for m = sensor pixels + kernel reach: the smallest 2^a 3^b 5^c >= m, even
 * when asked (the r2c dimension). Factors of 7 and odd r2c lengths run FFTW's slower
 * codelets: a 144 x 189 x 32 r2c/c2r pair takes 14.8 ms, 144 x 192 x 32 8.5 ms (FFTW 3.3.10,
 * FFTW_ESTIMATE, one thread). */
size_t sci_solve2d_good_size(size_t m, int even);
/* Zero-pads n sensor frames into a padded volume (whole volume written). */
void sci_video_pad(const sc_video_op *op, const float *x, float *vol, size_t n);
/* Copies the sensor part of n padded frames out, multiplied by scale. */
void sci_video_crop(const sc_video_op *op, const float *vol, float *x, size_t n, float scale);
/* op->frame (padded, real) = M applied to the spectra in op->work (already r2c in space);
 * the frame is left in real form. */
void sci_video_op_apply_spectra(sc_video_op *op);
/* Runs fn(begin, end, data) over [0, count) split into sci_parallel_parts(threads, count)
 * contiguous parts, part i = [count i / parts, count (i + 1) / parts). */
void sci_parallel_for(size_t threads, size_t count, void (*fn)(size_t, size_t, void *), void *data);
/* The number of parts (threads used) sci_parallel_for makes of count items: <= threads. */
size_t sci_parallel_parts(size_t threads, size_t count);
/* The index of sci_parallel_for's part of count items that starts at begin. */
size_t sci_parallel_part(size_t threads, size_t count, size_t begin);
#include "lib_init.h" /* sci_fftw_lock: every plan is made under it */
double sci_now_seconds(void);

#endif
