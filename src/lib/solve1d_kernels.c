/* The kernel rows kept across frames (internal/solve1d_kernels.h). */
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "internal/alloc_large.h"
#include "internal/solve1d_kernels.h"

sci_kernel_lobe *sci_kernel_cache_find(sci_kernel_cache *c, const sc_psf *psf, size_t lobe, size_t n,
                                       double dphi_deg, double angle_deg, size_t r0, size_t nr)
{
    for (size_t k = 0; k < c->count; k++) {
        sci_kernel_lobe *e = &c->lobes[k];
        /* the kernel's pixels too: the same sc_psf may be refilled with another kernel */
        if (e->psf == psf && e->kernel_data == psf->kernel.data && e->lobe == lobe && e->n == n &&
            e->dphi_deg == dphi_deg && e->angle_deg == angle_deg && e->r0 == r0 && e->nr == nr)
            return e;
    }
    return NULL;
}

static void lobe_free(sci_kernel_lobe *e)
{
    free(e->K);
    free(e->snr);
    free(e->spectra);
    free(e->sum);
    free(e->have);
}

sci_kernel_lobe *sci_kernel_cache_add(sci_kernel_cache *c, const sc_psf *psf, size_t lobe, size_t n,
                                      double dphi_deg, double angle_deg, size_t r0, size_t nr)
{
    sci_kernel_lobe *grown = realloc(c->lobes, (c->count + 1) * sizeof *grown);
    if (!grown)
        return NULL;
    c->lobes = grown;
    sci_kernel_lobe *e = &c->lobes[c->count];
    memset(e, 0, sizeof *e);
    *e = (sci_kernel_lobe){.psf = psf, .kernel_data = psf->kernel.data, .lobe = lobe, .n = n, .r0 = r0,
                           .nr = nr, .dphi_deg = dphi_deg, .angle_deg = angle_deg};
    /* the same stride as the recovery's own spectra (solve1d_setup.c, rows_work_alloc) */
    e->stride = (n / 2 + 1 + 3) & ~(size_t)3;
    e->K = sci_alloc_large(nr * n, sizeof *e->K);
    e->snr = malloc(nr * sizeof *e->snr);
    e->spectra = sci_alloc_large(nr * e->stride, sizeof *e->spectra);
    e->sum = malloc(nr * sizeof *e->sum);
    e->have = calloc(nr, 1);
    if (!e->K || !e->snr || !e->spectra || !e->sum || !e->have) {
        lobe_free(e);
        return NULL;
    }
    c->count++;
    return e;
}

void *sci_kernel_cache_work(sci_kernel_cache *c, int which, size_t count, size_t size)
{
    if (size && count > SIZE_MAX / size)
        return NULL;
    size_t bytes = count * size;
    if (c->work[which] && c->work_bytes[which] >= bytes)
        return c->work[which];
    free(c->work[which]);
    c->work[which] = sci_alloc_large(bytes, 1);
    c->work_bytes[which] = c->work[which] ? bytes : 0;
    return c->work[which];
}

void sci_kernel_cache_free(sci_kernel_cache *c)
{
    for (size_t k = 0; k < c->count; k++)
        lobe_free(&c->lobes[k]);
    free(c->lobes);
    for (int k = 0; k < SCI_WORK_BLOCKS; k++)
        free(c->work[k]);
    memset(c, 0, sizeof *c);
}
