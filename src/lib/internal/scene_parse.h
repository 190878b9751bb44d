/* Internal: the pieces of the scene parser shared between its files. */
#ifndef SPINCAM_SCENE_PARSE_H
#define SPINCAM_SCENE_PARSE_H

#include <spincam/json.h>
#include <spincam/scene.h>

#define SC_TRY(expr)                  \
    do {                              \
        sc_status st_ = (expr);       \
        if (st_ != SC_OK)             \
            return st_;               \
    } while (0)

/* sources[] of the scene file; `dir` is the scene's folder for relative file names. */
sc_status sci_scene_parse_sources(const sc_json_field *arr, const char *dir, sc_scene *scene,
                                 sc_error *err);
/* The "capture" object (after sensor, rotation and sources: its defaults use them). */
sc_status sci_scene_parse_capture(const sc_json_field *obj, const char *dir, sc_scene *scene,
                                 sc_error *err);
sc_status sci_scene_parse_waveform(const sc_json_field *f, sc_waveform *w, sc_error *err);
/* A path relative to dir (dir "" or NULL: unchanged); malloc'd. */
char *sci_scene_join_path(const char *dir, const char *name);
/* Fills err with "FILE: PATH: message" and returns SC_ERR_INVALID. */
sc_status sci_scene_fail(sc_error *err, const sc_json_field *f, const char *fmt, ...) SC_PRINTF(3, 4);
/* Integer member in [lo, hi]; absent leaves *out. */
sc_status sci_scene_opt_int(const sc_json_field *obj, const char *key, long lo, long hi, long *out,
                           sc_error *err);

#endif
