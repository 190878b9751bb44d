/* Internal: a TIFF written into a growing memory buffer, for outputs that cannot seek
 * (standard output, a FIFO, a device): libtiff goes back to patch offsets, so the whole
 * file is assembled first and then written out in one pass. */
#ifndef SPINCAM_TIFF_MEMORY_H
#define SPINCAM_TIFF_MEMORY_H

#include <stddef.h>
#include <tiffio.h>

typedef struct sci_tiff_memory {
    unsigned char *data; /* size bytes of file (malloc'd; the caller frees it) */
    size_t size, cap, pos;
} sci_tiff_memory;

/* Opens a TIFF for writing into m (zeroed by this call); name is for libtiff's messages. */
TIFF *sci_tiff_memory_open(sci_tiff_memory *m, const char *name, const char *mode);

#endif
