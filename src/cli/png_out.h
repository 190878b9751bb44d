/* Writing a cairo image surface as a PNG file, atomically (built with cairo only). */
#ifndef SPINCAM_PNG_OUT_H
#define SPINCAM_PNG_OUT_H

#include "config.h"
#ifdef HAVE_CAIRO
#include <cairo.h>
#include <spincam/error.h>

/* Writes surf to path via a temporary file; the surface stays the caller's. */
sc_status cli_png_write(cairo_surface_t *surf, const char *path, sc_error *err);
#endif

#endif
