/* Writing a cairo image surface as a PNG file, atomically (built with cairo only). */
#ifndef SPINCAM_PNG_OUT_H
#define SPINCAM_PNG_OUT_H

#include "config.h"
#ifdef HAVE_CAIRO
#include <cairo.h>
#include <spincam/error.h>
#include <spincam/fileio.h>

/* Writes surf to path as one output (spincam/fileio.h); the surface stays the caller's. */
sc_status cli_png_write(cairo_surface_t *surf, const char *path, sc_error *err);
/* Writes surf into an output opened by sc_atomic_begin, without committing it. */
sc_status cli_png_write_to(cairo_surface_t *surf, sc_atomic_file *out, sc_error *err);
#endif

#endif
