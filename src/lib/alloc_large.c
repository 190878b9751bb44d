/* Large working buffers backed by transparent huge pages where the kernel offers them. */
/* MADV_HUGEPAGE is a Linux extension, outside _XOPEN_SOURCE. */
#define _DEFAULT_SOURCE
#include "config.h"

#include "internal/alloc_large.h"

#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#ifdef HAVE_SYS_MMAN_H
#include <sys/mman.h>
#endif

enum {
    HUGE_PAGE = 2 << 20,       /* x86-64 and arm64 (4 KiB base pages) THP size */
    SIMD_ALIGN = 64,           /* what FFTW's widest SIMD (AVX-512) asks of its arrays */
    LARGE_MIN = 1 << 20        /* below this, rounding up to a huge page wastes too much */
};

void *sci_alloc_large(size_t count, size_t size)
{
    if (size && count > SIZE_MAX / size)
        return NULL;
    size_t bytes = count * size;
    if (bytes < LARGE_MIN) {
        void *p;
        return posix_memalign(&p, SIMD_ALIGN, bytes ? bytes : 1) ? NULL : p;
    }
#if defined(HAVE_SYS_MMAN_H) && defined(MADV_HUGEPAGE)
    /* Whole huge pages, so that the tail is not left to 4 KiB faults either. */
    if (bytes > SIZE_MAX - HUGE_PAGE)
        return NULL;
    size_t whole = (bytes + HUGE_PAGE - 1) & ~(size_t)(HUGE_PAGE - 1);
    void *p;
    if (posix_memalign(&p, HUGE_PAGE, whole))
        return NULL;
    (void)madvise(p, whole, MADV_HUGEPAGE); /* advice: failing (THP off) changes nothing */
    return p;
#else
    void *p;
    return posix_memalign(&p, SIMD_ALIGN, bytes) ? NULL : p;
#endif
}

void *sci_calloc_large(size_t count, size_t size)
{
    void *p = sci_alloc_large(count, size);
    if (p) /* non-NULL: count * size did not overflow */
        memset(p, 0, count * size);
    return p;
}
