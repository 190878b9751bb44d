#include "png_out.h"

#ifdef HAVE_CAIRO
#include <stdio.h>

static cairo_status_t write_stream(void *closure, const unsigned char *data, unsigned int length)
{
    return fwrite(data, 1, length, (FILE *)closure) == length ? CAIRO_STATUS_SUCCESS : CAIRO_STATUS_WRITE_ERROR;
}

sc_status cli_png_write_to(cairo_surface_t *surf, sc_atomic_file *out, sc_error *err)
{
    cairo_status_t cs = cairo_surface_write_to_png_stream(surf, write_stream, out->fp);
    if (cs != CAIRO_STATUS_SUCCESS)
        return sc_error_set(err, SC_ERR_IO, "%s: cannot write the PNG: %s",
                            sc_atomic_name(out), cairo_status_to_string(cs));
    return SC_OK;
}

sc_status cli_png_write(cairo_surface_t *surf, const char *path, sc_error *err)
{
    sc_atomic_file af;
    sc_status st = sc_atomic_begin(&af, path, SC_OUTPUT_BINARY, err);
    if (st)
        return st;
    if ((st = cli_png_write_to(surf, &af, err))) {
        sc_atomic_abort(&af);
        return st;
    }
    return sc_atomic_commit(&af, err);
}
#endif
