/* JSON files on cJSON, with errors that say where.
 *
 * A sc_json_field is a located node: the file it came from, its path inside the document
 * ("sources[1].waveform.duty") and the cJSON node (NULL when an optional key is absent).
 * Every getter fills err with "FILE: PATH: what is wrong", e.g.
 *   "scene.json: sources[1].waveform.duty: must be in (0,1)".
 * Objects are checked against the list of keys they may hold: an unknown key is an
 * error (with a "did you mean" hint when a known key is close), so typos never pass.
 * Writing is atomic (temporary file + rename) and pretty-printed. */
#ifndef SPINCAM_JSON_H
#define SPINCAM_JSON_H
#include <spincam/export.h>

#include <stddef.h>
#include <cjson/cJSON.h>
#include <spincam/error.h>
#include <spincam/units.h>

#ifdef __cplusplus
extern "C" {
#endif

#define SC_JSON_PATH_MAX 256
/* Largest JSON file read: 64 MiB. */
#define SC_JSON_MAX_BYTES ((size_t)64 << 20)

typedef struct sc_json_field {
    const char *file;             /* not owned; used in messages */
    char path[SC_JSON_PATH_MAX];  /* "" for the root */
    const cJSON *node;            /* NULL = absent (optional key) */
} sc_json_field;

/* Parses a file; *root is freed by the caller with cJSON_Delete. Syntax errors give the
 * line and column. */
SC_API sc_status sc_json_read_file(const char *path, cJSON **root, sc_error *err);
/* Writes root to path as one output (spincam/fileio.h: "-", devices, atomic replace). */
SC_API sc_status sc_json_write_file(const char *path, const cJSON *root, sc_error *err);
struct sc_atomic_file;
/* Writes root into an output opened by sc_atomic_begin, without committing it. */
SC_API sc_status sc_json_write_to(struct sc_atomic_file *out, const cJSON *root, sc_error *err);

/* The root as a field. */
SC_API void sc_json_root(sc_json_field *out, const char *file, const cJSON *root);
/* Requires an object whose keys all appear in the NULL-terminated list `allowed`. */
SC_API sc_status sc_json_check_object(const sc_json_field *obj, const char *const *allowed, sc_error *err);
/* obj.key -> out. Absent and required: error "PATH.key: missing". Absent and optional:
 * out->node = NULL and SC_OK. obj must be an object. */
SC_API sc_status sc_json_member(const sc_json_field *obj, const char *key, int required,
                         sc_json_field *out, sc_error *err);
/* Requires an array; *count = its length. */
SC_API sc_status sc_json_array(const sc_json_field *f, size_t *count, sc_error *err);
/* The located element i of arr, whose node is `node` (the caller walks the array with
 * cJSON_ArrayForEach, so a loop over n elements costs O(n), not O(n^2)):
 *   size_t i = 0; const cJSON *node;
 *   cJSON_ArrayForEach(node, arr.node) { sc_json_element(&arr, i, node, &e); ...; i++; } */
SC_API void sc_json_element(const sc_json_field *arr, size_t i, const cJSON *node, sc_json_field *out);

/* Typed getters on a present node. */
SC_API sc_status sc_json_number(const sc_json_field *f, double *out, sc_error *err);
/* A number within [lo, hi] (open ends when lo_open / hi_open): "must be in (0,1)". */
SC_API sc_status sc_json_number_in(const sc_json_field *f, double lo, int lo_open, double hi,
                            int hi_open, double *out, sc_error *err);
/* A non-negative integer <= max. */
SC_API sc_status sc_json_size(const sc_json_field *f, size_t max, size_t *out, sc_error *err);
SC_API sc_status sc_json_bool(const sc_json_field *f, int *out, sc_error *err);
/* *out points into the document (valid while the tree lives). */
SC_API sc_status sc_json_string(const sc_json_field *f, const char **out, sc_error *err);
/* A string that must be one of the NULL-terminated choices; *index = its position. */
SC_API sc_status sc_json_enum(const sc_json_field *f, const char *const *choices, int *index, sc_error *err);
/* A number (taken in spincam's base unit) or a string with a unit suffix ("0.95ms"). */
SC_API sc_status sc_json_quantity(const sc_json_field *f, sc_unit_kind kind, sc_sign_rule sign,
                           double *out, sc_error *err);
/* An array of exactly n numbers (n = 2 for positions "[x, y]"). */
SC_API sc_status sc_json_numbers(const sc_json_field *f, size_t n, double *out, sc_error *err);

/* Optional-member conveniences: leave *out unchanged when the key is absent. */
SC_API sc_status sc_json_opt_number_in(const sc_json_field *obj, const char *key, double lo, int lo_open,
                                double hi, int hi_open, double *out, sc_error *err);
SC_API sc_status sc_json_opt_quantity(const sc_json_field *obj, const char *key, sc_unit_kind kind,
                               sc_sign_rule sign, double *out, sc_error *err);
SC_API sc_status sc_json_opt_bool(const sc_json_field *obj, const char *key, int *out, sc_error *err);

/* Writers: cJSON_AddNumberToObject refuses nothing, but a NaN would produce invalid
 * JSON ("null" silently). This adds a number, or null when !isfinite(v). */
SC_API cJSON *sc_json_add_number(cJSON *obj, const char *key, double v);

#ifdef __cplusplus
}
#endif
#endif
