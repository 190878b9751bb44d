/* JSON files on cJSON: parsing with line:column errors, located getters, atomic writes. */
#include <spincam/json.h>

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <spincam/fileio.h>

/* "FILE: PATH: " or "FILE: " for the root, so every message names where it points. */
static const char *where(const sc_json_field *f, char *buf, size_t size)
{
    if (f->path[0])
        snprintf(buf, size, "%s: %s", f->file, f->path);
    else
        snprintf(buf, size, "%s: top level", f->file);
    return buf;
}

static const char *type_name(const cJSON *node)
{
    if (cJSON_IsString(node)) return "a string";
    if (cJSON_IsNumber(node)) return "a number";
    if (cJSON_IsBool(node)) return "true/false";
    if (cJSON_IsNull(node)) return "null";
    if (cJSON_IsArray(node)) return "an array";
    if (cJSON_IsObject(node)) return "an object";
    return "an invalid value";
}

static sc_status wrong_type(const sc_json_field *f, const char *want, sc_error *err)
{
    char w[SC_JSON_PATH_MAX + 512];
    return sc_error_set(err, SC_ERR_INVALID, "%s: must be %s (got %s)", where(f, w, sizeof w), want,
                        type_name(f->node));
}

static sc_status absent(const sc_json_field *f, sc_error *err)
{
    char w[SC_JSON_PATH_MAX + 512];
    return sc_error_set(err, SC_ERR_INVALID, "%s: missing", where(f, w, sizeof w));
}

/* Levenshtein distance, for "did you mean" hints; keys are short, so O(n*m) is nothing. */
static size_t edit_distance(const char *a, const char *b)
{
    size_t n = strlen(a), m = strlen(b);
    if (n > 64 || m > 64)
        return (size_t)-1;
    size_t row[65];
    for (size_t j = 0; j <= m; j++)
        row[j] = j;
    for (size_t i = 1; i <= n; i++) {
        size_t diag = row[0];
        row[0] = i;
        for (size_t j = 1; j <= m; j++) {
            size_t up = row[j];
            size_t best = diag + (a[i - 1] != b[j - 1]);
            if (up + 1 < best) best = up + 1;
            if (row[j - 1] + 1 < best) best = row[j - 1] + 1;
            row[j] = best;
            diag = up;
        }
    }
    return row[m];
}

/* The choice closest to word, or NULL when none is close enough to be a likely typo. */
static const char *closest(const char *word, const char *const *choices)
{
    const char *best = NULL;
    size_t best_d = (size_t)-1;
    for (size_t i = 0; choices[i]; i++) {
        size_t d = edit_distance(word, choices[i]);
        if (d < best_d) {
            best_d = d;
            best = choices[i];
        }
    }
    size_t len = strlen(word);
    size_t tolerance = len <= 3 ? 1 : len <= 8 ? 2 : 3;
    return best_d <= tolerance ? best : NULL;
}

/* "'a', 'b', 'c'" into buf, truncated politely when long. */
static void list_choices(const char *const *choices, char *buf, size_t size)
{
    size_t used = 0;
    buf[0] = '\0';
    for (size_t i = 0; choices[i] && used + 1 < size; i++) {
        int n = snprintf(buf + used, size - used, "%s'%s'", i ? ", " : "", choices[i]);
        if (n < 0)
            break;
        used += (size_t)n;
    }
}

static void child_path(char *out, const char *parent, const char *key)
{
    if (parent[0])
        snprintf(out, SC_JSON_PATH_MAX, "%s.%s", parent, key);
    else
        snprintf(out, SC_JSON_PATH_MAX, "%s", key);
}

/* Line and column (1-based; columns count UTF-8 characters) of byte offset pos. */
static void line_col(const char *text, size_t pos, size_t *line, size_t *col)
{
    *line = 1;
    *col = 1;
    for (size_t i = 0; i < pos && text[i]; i++) {
        unsigned char c = (unsigned char)text[i];
        if (c == '\n') {
            (*line)++;
            *col = 1;
        } else if ((c & 0xC0) != 0x80) {
            (*col)++;
        }
    }
}

/* Duplicate keys: cJSON keeps both and lookups see only the first, so the second
 * would be silently ignored. Each object's keys are sorted (with their positions) and
 * neighbours compared, so the check is O(n log n) in the document however wide an
 * object is; the scratch array is shared by the whole walk. */
typedef struct key_ref {
    const char *key;
    size_t pos; /* position among the object's members: ties sort in document order */
} key_ref;

typedef struct dup_scratch {
    key_ref *refs;
    size_t cap;
} dup_scratch;

static int key_ref_cmp(const void *a, const void *b)
{
    const key_ref *x = a, *y = b;
    int c = strcmp(x->key, y->key);
    if (c)
        return c;
    return (x->pos > y->pos) - (x->pos < y->pos);
}

/* The first duplicate in document order (the later of the two members), or NULL. */
static const char *first_duplicate(const cJSON *obj, dup_scratch *sc, sc_error *err, int *nomem)
{
    size_t n = 0;
    for (const cJSON *c = obj->child; c; c = c->next)
        n++;
    if (n < 2)
        return NULL;
    if (n > sc->cap) {
        key_ref *grown = realloc(sc->refs, n * sizeof *grown);
        if (!grown) {
            *nomem = 1;
            sc_error_set(err, SC_ERR_NOMEM, "out of memory checking for duplicate keys");
            return NULL;
        }
        sc->refs = grown;
        sc->cap = n;
    }
    size_t i = 0;
    for (const cJSON *c = obj->child; c; c = c->next, i++)
        sc->refs[i] = (key_ref){ c->string ? c->string : "", i };
    qsort(sc->refs, n, sizeof *sc->refs, key_ref_cmp);
    const char *dup = NULL;
    size_t dup_pos = (size_t)-1;
    for (i = 1; i < n; i++)
        if (strcmp(sc->refs[i].key, sc->refs[i - 1].key) == 0 && sc->refs[i].pos < dup_pos) {
            dup = sc->refs[i].key;
            dup_pos = sc->refs[i].pos;
        }
    return dup;
}

static sc_status check_duplicates(const char *file, const cJSON *node, const char *path, dup_scratch *sc,
                                  sc_error *err)
{
    char sub[SC_JSON_PATH_MAX];
    if (cJSON_IsObject(node)) {
        int nomem = 0;
        const char *dup = first_duplicate(node, sc, err, &nomem);
        if (nomem)
            return SC_ERR_NOMEM;
        if (dup) {
            child_path(sub, path, dup);
            return sc_error_set(err, SC_ERR_FORMAT, "%s: %s: duplicate key", file, sub);
        }
    }
    size_t i = 0;
    for (const cJSON *c = node->child; c; c = c->next, i++) {
        if (!cJSON_IsObject(c) && !cJSON_IsArray(c))
            continue;
        if (cJSON_IsObject(node))
            child_path(sub, path, c->string ? c->string : "");
        else
            snprintf(sub, sizeof sub, "%s[%zu]", path, i);
        sc_status st = check_duplicates(file, c, sub, sc, err);
        if (st)
            return st;
    }
    return SC_OK;
}

sc_status sc_json_read_file(const char *path, cJSON **root, sc_error *err)
{
    *root = NULL;
    char *text = NULL;
    size_t size = 0;
    sc_status st = sc_file_read_all(path, SC_JSON_MAX_BYTES, &text, &size, err);
    if (st)
        return st;
    const char *nul = memchr(text, '\0', size);
    if (nul) {
        size_t line, col;
        line_col(text, (size_t)(nul - text), &line, &col);
        free(text);
        return sc_error_set(err, SC_ERR_FORMAT, "%s:%zu:%zu: invalid JSON: NUL byte in the file", path,
                            line, col);
    }
    size_t lead = strspn(text, " \t\r\n");
    if (text[lead] == '\0') {
        free(text);
        return sc_error_set(err, SC_ERR_FORMAT, "%s: invalid JSON: the file is empty", path);
    }
    const char *end = NULL;
    /* The length includes the terminating NUL: cJSON checks for it after the value,
     * which is how trailing garbage is caught. */
    cJSON *doc = cJSON_ParseWithLengthOpts(text, size + 1, &end, 1);
    if (!doc) {
        size_t pos = end && end >= text && end <= text + size ? (size_t)(end - text) : size;
        size_t line, col;
        line_col(text, pos, &line, &col);
        char near[24];
        size_t k = 0;
        for (size_t i = pos; i < size && k < 16 && text[i] != '\n' && text[i] != '\r'; i++)
            near[k++] = text[i];
        near[k] = '\0';
        if (k)
            sc_error_set(err, SC_ERR_FORMAT, "%s:%zu:%zu: invalid JSON near '%s'", path, line, col, near);
        else
            sc_error_set(err, SC_ERR_FORMAT, "%s:%zu:%zu: invalid JSON: unexpected end of %s", path, line,
                         col, pos >= size ? "file" : "line");
        free(text);
        return SC_ERR_FORMAT;
    }
    free(text);
    dup_scratch scratch = { NULL, 0 };
    st = check_duplicates(path, doc, "", &scratch, err);
    free(scratch.refs);
    if (st) {
        cJSON_Delete(doc);
        return st;
    }
    *root = doc;
    return SC_OK;
}

sc_status sc_json_write_to(sc_atomic_file *out, const cJSON *root, sc_error *err)
{
    const char *path = sc_atomic_name(out);
    char *text = cJSON_Print(root);
    if (!text)
        return sc_error_set(err, SC_ERR_NOMEM, "%s: out of memory while formatting JSON", path);
    size_t n = strlen(text);
    int bad = fwrite(text, 1, n, out->fp) != n || fputc('\n', out->fp) == EOF;
    int e = errno;
    free(text);
    if (bad)
        return sc_error_set(err, SC_ERR_IO, "%s: cannot write output file: %s", path, strerror(e));
    return SC_OK;
}

sc_status sc_json_write_file(const char *path, const cJSON *root, sc_error *err)
{
    sc_atomic_file af;
    sc_status st = sc_atomic_begin(&af, path, SC_OUTPUT_TEXT, err);
    if (st)
        return st;
    if ((st = sc_json_write_to(&af, root, err))) {
        sc_atomic_abort(&af);
        return st;
    }
    return sc_atomic_commit(&af, err);
}

void sc_json_root(sc_json_field *out, const char *file, const cJSON *root)
{
    out->file = file;
    out->path[0] = '\0';
    out->node = root;
}

sc_status sc_json_check_object(const sc_json_field *obj, const char *const *allowed, sc_error *err)
{
    if (!obj->node)
        return absent(obj, err);
    if (!cJSON_IsObject(obj->node))
        return wrong_type(obj, "an object", err);
    for (const cJSON *c = obj->node->child; c; c = c->next) {
        int known = 0;
        for (size_t i = 0; allowed[i] && !known; i++)
            known = strcmp(c->string, allowed[i]) == 0;
        if (known)
            continue;
        sc_json_field bad = { obj->file, "", c };
        child_path(bad.path, obj->path, c->string);
        char w[SC_JSON_PATH_MAX + 512];
        const char *hint = closest(c->string, allowed);
        if (hint)
            return sc_error_set(err, SC_ERR_INVALID, "%s: unknown key (did you mean '%s'?)",
                                where(&bad, w, sizeof w), hint);
        char list[512];
        list_choices(allowed, list, sizeof list);
        return sc_error_set(err, SC_ERR_INVALID, "%s: unknown key (expected one of %s)",
                            where(&bad, w, sizeof w), list);
    }
    return SC_OK;
}

sc_status sc_json_member(const sc_json_field *obj, const char *key, int required, sc_json_field *out,
                         sc_error *err)
{
    out->file = obj->file;
    child_path(out->path, obj->path, key);
    out->node = NULL;
    if (!obj->node)
        return absent(obj, err);
    if (!cJSON_IsObject(obj->node))
        return wrong_type(obj, "an object", err);
    out->node = cJSON_GetObjectItemCaseSensitive(obj->node, key);
    if (!out->node && required)
        return absent(out, err);
    return SC_OK;
}

sc_status sc_json_array(const sc_json_field *f, size_t *count, sc_error *err)
{
    if (!f->node)
        return absent(f, err);
    if (!cJSON_IsArray(f->node))
        return wrong_type(f, "an array", err);
    *count = (size_t)cJSON_GetArraySize(f->node);
    return SC_OK;
}

void sc_json_element(const sc_json_field *arr, size_t i, const cJSON *node, sc_json_field *out)
{
    out->file = arr->file;
    snprintf(out->path, sizeof out->path, "%s[%zu]", arr->path, i);
    out->node = node;
}

sc_status sc_json_number(const sc_json_field *f, double *out, sc_error *err)
{
    if (!f->node)
        return absent(f, err);
    if (!cJSON_IsNumber(f->node))
        return wrong_type(f, "a number", err);
    double v = f->node->valuedouble;
    if (!isfinite(v)) {
        char w[SC_JSON_PATH_MAX + 512];
        return sc_error_set(err, SC_ERR_INVALID, "%s: number is out of range", where(f, w, sizeof w));
    }
    *out = v;
    return SC_OK;
}

/* "in (0,1)", "> 0", "<= 5": the allowed range as a reader would write it. */
static void describe_range(double lo, int lo_open, double hi, int hi_open, char *buf, size_t size)
{
    int has_lo = isfinite(lo), has_hi = isfinite(hi);
    if (has_lo && has_hi)
        snprintf(buf, size, "in %c%.15g,%.15g%c", lo_open ? '(' : '[', lo, hi, hi_open ? ')' : ']');
    else if (has_lo)
        snprintf(buf, size, "%s %.15g", lo_open ? ">" : ">=", lo);
    else if (has_hi)
        snprintf(buf, size, "%s %.15g", hi_open ? "<" : "<=", hi);
    else
        snprintf(buf, size, "finite");
}

static int in_range(double v, double lo, int lo_open, double hi, int hi_open)
{
    if (isfinite(lo) && (lo_open ? !(v > lo) : !(v >= lo)))
        return 0;
    if (isfinite(hi) && (hi_open ? !(v < hi) : !(v <= hi)))
        return 0;
    return 1;
}

sc_status sc_json_number_in(const sc_json_field *f, double lo, int lo_open, double hi, int hi_open,
                            double *out, sc_error *err)
{
    double v;
    sc_status st = sc_json_number(f, &v, err);
    if (st)
        return st;
    if (!in_range(v, lo, lo_open, hi, hi_open)) {
        char w[SC_JSON_PATH_MAX + 512], range[128];
        describe_range(lo, lo_open, hi, hi_open, range, sizeof range);
        return sc_error_set(err, SC_ERR_INVALID, "%s: must be %s (got %.15g)", where(f, w, sizeof w), range, v);
    }
    *out = v;
    return SC_OK;
}

sc_status sc_json_size(const sc_json_field *f, size_t max, size_t *out, sc_error *err)
{
    double v;
    sc_status st = sc_json_number(f, &v, err);
    if (st)
        return st;
    if (v < 0 || v != floor(v) || v > (double)max) {
        char w[SC_JSON_PATH_MAX + 512];
        return sc_error_set(err, SC_ERR_INVALID, "%s: must be a whole number in [0,%zu] (got %.15g)",
                            where(f, w, sizeof w), max, v);
    }
    *out = (size_t)v;
    return SC_OK;
}

sc_status sc_json_bool(const sc_json_field *f, int *out, sc_error *err)
{
    if (!f->node)
        return absent(f, err);
    if (!cJSON_IsBool(f->node))
        return wrong_type(f, "true or false", err);
    *out = cJSON_IsTrue(f->node);
    return SC_OK;
}

sc_status sc_json_string(const sc_json_field *f, const char **out, sc_error *err)
{
    if (!f->node)
        return absent(f, err);
    if (!cJSON_IsString(f->node) || !f->node->valuestring)
        return wrong_type(f, "a string", err);
    *out = f->node->valuestring;
    return SC_OK;
}

sc_status sc_json_enum(const sc_json_field *f, const char *const *choices, int *index, sc_error *err)
{
    const char *s;
    sc_status st = sc_json_string(f, &s, err);
    if (st)
        return st;
    for (int i = 0; choices[i]; i++)
        if (strcmp(s, choices[i]) == 0) {
            *index = i;
            return SC_OK;
        }
    char w[SC_JSON_PATH_MAX + 512], list[512], hint[128] = "";
    list_choices(choices, list, sizeof list);
    const char *near = closest(s, choices);
    if (near)
        snprintf(hint, sizeof hint, "; did you mean '%s'?", near);
    return sc_error_set(err, SC_ERR_INVALID, "%s: must be one of %s (got '%.64s'%s)", where(f, w, sizeof w),
                        list, s, hint);
}

sc_status sc_json_quantity(const sc_json_field *f, sc_unit_kind kind, sc_sign_rule sign, double *out,
                           sc_error *err)
{
    char w[SC_JSON_PATH_MAX + 512];
    if (!f->node)
        return absent(f, err);
    if (cJSON_IsString(f->node))
        return sc_units_parse(f->node->valuestring, kind, sign, where(f, w, sizeof w), out, err);
    if (!cJSON_IsNumber(f->node)) {
        char want[160];
        snprintf(want, sizeof want, "a number or a string with a unit (%s)", sc_units_names(kind));
        return wrong_type(f, want, err);
    }
    double v;
    sc_status st = sc_json_number(f, &v, err);
    if (st)
        return st;
    if (sign == SC_POSITIVE && !(v > 0))
        return sc_error_set(err, SC_ERR_INVALID, "%s: must be greater than zero (got %.15g)",
                            where(f, w, sizeof w), v);
    if (sign == SC_NONNEGATIVE && !(v >= 0))
        return sc_error_set(err, SC_ERR_INVALID, "%s: must not be negative (got %.15g)", where(f, w, sizeof w), v);
    *out = v;
    return SC_OK;
}

sc_status sc_json_numbers(const sc_json_field *f, size_t n, double *out, sc_error *err)
{
    size_t count;
    sc_status st = sc_json_array(f, &count, err);
    if (st)
        return st;
    if (count != n) {
        char w[SC_JSON_PATH_MAX + 512];
        return sc_error_set(err, SC_ERR_INVALID, "%s: must be an array of %zu numbers (got %zu elements)",
                            where(f, w, sizeof w), n, count);
    }
    size_t i = 0;
    const cJSON *node;
    cJSON_ArrayForEach(node, f->node) {
        sc_json_field e;
        sc_json_element(f, i, node, &e);
        st = sc_json_number(&e, &out[i], err);
        if (st)
            return st;
        i++;
    }
    return SC_OK;
}

sc_status sc_json_opt_number_in(const sc_json_field *obj, const char *key, double lo, int lo_open, double hi,
                                int hi_open, double *out, sc_error *err)
{
    sc_json_field f;
    sc_status st = sc_json_member(obj, key, 0, &f, err);
    if (st || !f.node)
        return st;
    return sc_json_number_in(&f, lo, lo_open, hi, hi_open, out, err);
}

sc_status sc_json_opt_quantity(const sc_json_field *obj, const char *key, sc_unit_kind kind, sc_sign_rule sign,
                               double *out, sc_error *err)
{
    sc_json_field f;
    sc_status st = sc_json_member(obj, key, 0, &f, err);
    if (st || !f.node)
        return st;
    return sc_json_quantity(&f, kind, sign, out, err);
}

sc_status sc_json_opt_bool(const sc_json_field *obj, const char *key, int *out, sc_error *err)
{
    sc_json_field f;
    sc_status st = sc_json_member(obj, key, 0, &f, err);
    if (st || !f.node)
        return st;
    return sc_json_bool(&f, out, err);
}

cJSON *sc_json_add_number(cJSON *obj, const char *key, double v)
{
    if (!isfinite(v))
        return cJSON_AddNullToObject(obj, key);
    return cJSON_AddNumberToObject(obj, key, v);
}
