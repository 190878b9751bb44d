#include "png_out.h"

#ifdef HAVE_CAIRO
#include <stdio.h>

#include <spincam/fileio.h>

static cairo_status_t write_stream(void *closure, const unsigned char *data, unsigned int length)
{
    return fwrite(data, 1, length, (FILE *)closure) == length ? CAIRO_STATUS_SUCCESS : CAIRO_STATUS_WRITE_ERROR;
}

sc_status cli_png_write(cairo_surface_t *surf, const char *path, sc_error *err)
{
    sc_atomic_file af;
    sc_status st = sc_atomic_begin(&af, path, err);
    if (st)
        return st;
    cairo_status_t cs = cairo_surface_write_to_png_stream(surf, write_stream, af.fp);
    if (cs != CAIRO_STATUS_SUCCESS) {
        sc_atomic_abort(&af);
        return sc_error_set(err, SC_ERR_IO, "%s: cannot write the PNG: %s", path, cairo_status_to_string(cs));
    }
    return sc_atomic_commit(&af, err);
}
#endif
