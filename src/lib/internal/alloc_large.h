/* Allocation of large working buffers (internal to libspincam).
 *
 * A full frame is 12 MB of floats and the calibration and recovery touch several such
 * buffers once each, so with 4 KiB pages the page faults alone were a fifth of a
 * `spincam flicker` run (10 000 faults at ~6 us on a virtual machine). Buffers of 1 MiB
 * and more are therefore rounded up to whole 2 MiB pages, 2 MiB aligned, and offered to
 * the kernel for transparent huge pages (madvise; a no-op where THP is off or
 * unsupported): analysis/flicker-e2e.md. Every block is aligned to at least 64 bytes, so
 * FFTW may execute its plans on them. Free them with free(). */
#ifndef SPINCAM_ALLOC_LARGE_H
#define SPINCAM_ALLOC_LARGE_H

#include <stddef.h>

/* Like malloc(count * size) (contents undefined); NULL on overflow or out of memory. */
void *sci_alloc_large(size_t count, size_t size);

/* Like calloc(count, size); NULL on overflow or out of memory. */
void *sci_calloc_large(size_t count, size_t size);

#endif
