/* Internal: text sources' built-in font (scene_text.c), used when a scene is parsed (which
 * characters exist) and when it is rendered (the lit points). */
#ifndef SPINCAM_SCENE_TEXT_H
#define SPINCAM_SCENE_TEXT_H

#include <stddef.h>
#include <spincam/error.h>

/* Text sources: 1 when every character has a glyph (else *bad is the first that has not). */
int sci_text_supported(const char *text, char *bad);
/* The lit points of text drawn with dots of dot_px pixels, centred on (0, 0), weight 1
 * each (ox, oy, w triples, malloc'd). */
sc_status sci_text_points(const char *text, double dot_px, float **points, size_t *count, sc_error *err);

#endif
