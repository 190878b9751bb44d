/* libtiff client procedures over a memory buffer (see tiff_memory.h). */
#include "internal/tiff_memory.h"

#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static tmsize_t mem_read(thandle_t h, void *buf, tmsize_t n)
{
    sci_tiff_memory *m = h;
    size_t left = m->pos < m->size ? m->size - m->pos : 0;
    size_t k = (size_t)n < left ? (size_t)n : left;
    memcpy(buf, m->data + m->pos, k);
    m->pos += k;
    return (tmsize_t)k;
}

static tmsize_t mem_write(thandle_t h, void *buf, tmsize_t n)
{
    sci_tiff_memory *m = h;
    if (n < 0 || (size_t)n > SIZE_MAX - m->pos)
        return -1;
    size_t end = m->pos + (size_t)n;
    if (end > m->cap) {
        size_t cap = m->cap ? m->cap : 65536;
        while (cap < end)
            cap = cap > SIZE_MAX / 2 ? end : 2 * cap;
        unsigned char *d = realloc(m->data, cap);
        if (!d)
            return -1;
        m->data = d;
        m->cap = cap;
    }
    if (m->pos > m->size) /* a seek past the end leaves a hole of zeros, as a file would */
        memset(m->data + m->size, 0, m->pos - m->size);
    memcpy(m->data + m->pos, buf, (size_t)n);
    m->pos = end;
    if (end > m->size)
        m->size = end;
    return n;
}

static toff_t mem_seek(thandle_t h, toff_t off, int whence)
{
    sci_tiff_memory *m = h;
    uint64_t base = whence == SEEK_CUR ? m->pos : whence == SEEK_END ? m->size : 0;
    if (off > UINT64_MAX - base || base + off > SIZE_MAX / 2)
        return (toff_t)-1;
    m->pos = (size_t)(base + off);
    return (toff_t)m->pos;
}

static int mem_close(thandle_t h)
{
    (void)h;
    return 0;
}

static toff_t mem_size(thandle_t h)
{
    return (toff_t)((sci_tiff_memory *)h)->size;
}

static int mem_map(thandle_t h, void **base, toff_t *size)
{
    (void)h, (void)base, (void)size;
    return 0;
}

static void mem_unmap(thandle_t h, void *base, toff_t size)
{
    (void)h, (void)base, (void)size;
}

TIFF *sci_tiff_memory_open(sci_tiff_memory *m, const char *name, const char *mode)
{
    memset(m, 0, sizeof *m);
    return TIFFClientOpen(name, mode, (thandle_t)m, mem_read, mem_write, mem_seek, mem_close, mem_size,
                          mem_map, mem_unmap);
}
