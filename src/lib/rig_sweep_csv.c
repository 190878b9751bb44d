/* The sweep's CSV: one line per step, appended as the sweep goes (so an interrupted
 * sweep can be resumed and reported), text fields quoted as RFC 4180 says. */
#include <spincam/rigsweep.h>

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

enum {
    F_STEP, F_STATUS, F_COMMANDED, F_COMMANDED_DUTY, F_CLOCK, F_TOLERANCE, F_ACHIEVED, F_PERIOD, F_DUTY,
    F_MEASURED, F_REL_ERROR, F_PERCENT, F_AMPLITUDE, F_WITHIN, F_SOURCE_X, F_SOURCE_Y, F_FRAME, F_REASON,
    F_COUNT
};

/* The tolerance is in percent, as in the JSON report and on the command line. Sweeps
 * written before that (spincam 0.1.0 up to this change) held it as a ratio in a column
 * named "tolerance": they are still read, the ratio taken as it is. */
static const char header[] = "step,status,commanded_hz,commanded_duty,clock_hz,tolerance_percent,achieved_hz,"
                             "period_cycles,duty,measured_hz,relative_error,percent_flicker,amplitude_response,"
                             "within_tolerance,source_x,source_y,frame,reason";
static const char header_ratio[] = "step,status,commanded_hz,commanded_duty,clock_hz,tolerance,achieved_hz,"
                                   "period_cycles,duty,measured_hz,relative_error,percent_flicker,amplitude_response,"
                                   "within_tolerance,source_x,source_y,frame,reason";

const char *sc_rigsweep_csv_header(void)
{
    return header;
}

static int starts_with_line(const char *text, size_t len, const char *line)
{
    size_t l = strlen(line);
    return len >= l + 1 && memcmp(text, line, l) == 0 && (text[l] == '\n' || text[l] == '\r');
}

sc_rigsweep_csv_layout_kind sc_rigsweep_csv_layout(const char *text, size_t len)
{
    if (starts_with_line(text, len, header))
        return SC_RIGSWEEP_CSV_CURRENT;
    if (starts_with_line(text, len, header_ratio))
        return SC_RIGSWEEP_CSV_TOLERANCE_RATIO;
    return SC_RIGSWEEP_CSV_UNKNOWN;
}

typedef struct out_buf {
    char *p;
    size_t size, n;
    int full;
} out_buf;

static void put(out_buf *o, const char *fmt, ...) SC_PRINTF(2, 3);
static void put(out_buf *o, const char *fmt, ...)
{
    if (o->full)
        return;
    va_list ap;
    va_start(ap, fmt);
    int k = vsnprintf(o->p + o->n, o->size - o->n, fmt, ap);
    va_end(ap);
    if (k < 0 || (size_t)k >= o->size - o->n)
        o->full = 1;
    else
        o->n += (size_t)k;
}

enum { F3, F6, F9, G6 };

/* A number, or nothing when it is not known (never "nan"). */
static void put_num(out_buf *o, int style, double v)
{
    if (isfinite(v)) {
        switch (style) {
        case F3: put(o, "%.3f", v); break;
        case F6: put(o, "%.6f", v); break;
        case F9: put(o, "%.9f", v); break;
        default: put(o, "%.6g", v); break;
        }
    }
    put(o, ",");
}

/* A quoted text field: inner quotes doubled; line breaks become spaces (a reason is
 * one line), except in the frame name, which is kept exactly (quoting holds it). */
static void put_text(out_buf *o, const char *s, int keep_breaks)
{
    put(o, "\"");
    for (; *s; s++) {
        if (*s == '"')
            put(o, "\"\"");
        else if (!keep_breaks && (*s == '\n' || *s == '\r'))
            put(o, " ");
        else
            put(o, "%c", *s);
    }
    put(o, "\"");
}

sc_status sc_rigsweep_csv_format(const sc_rigsweep_record *rec, char *buf, size_t size, sc_error *err)
{
    const sc_rigsweep_row *r = &rec->row;
    out_buf o = {buf, size, 0, 0};
    put(&o, "%zu,%s,", rec->step, rec->failed ? "failed" : "ok");
    put_num(&o, F6, r->commanded_hz);
    put_num(&o, F6, rec->commanded_duty);
    put_num(&o, F3, rec->clock_hz);
    put_num(&o, G6, 100 * rec->tolerance);
    put_num(&o, F9, r->achieved_hz);
    if (r->period_cycles)
        put(&o, "%lu", r->period_cycles);
    put(&o, ",");
    put_num(&o, F6, r->duty);
    put_num(&o, F9, r->measured_hz);
    put_num(&o, G6, r->rel_error);
    put_num(&o, G6, r->percent_flicker);
    put_num(&o, G6, r->amplitude);
    put(&o, "%d,", r->within);
    put_num(&o, G6, r->source_x);
    put_num(&o, G6, r->source_y);
    put_text(&o, rec->frame, 1);
    put(&o, ",");
    put_text(&o, rec->reason, 0);
    put(&o, "\n");
    if (o.full)
        return sc_error_set(err, SC_ERR_LIMIT, "sweep CSV line of step %zu longer than %zu bytes", rec->step, size);
    return SC_OK;
}

/* Splits one CSV record starting at text[*pos] into fields (unquoted in place into
 * store). Returns the field count, 0 when the record is not complete (no newline
 * outside quotes before len), -1 when there are more than max fields. */
static int split_record(const char *text, size_t len, size_t *pos, char *store, size_t store_size, char **fields,
                        int max)
{
    size_t i = *pos, w = 0;
    int nf = 0, quoted = 0, at_start = 1;
    fields[nf++] = store;
    while (i < len) {
        char c = text[i++];
        if (quoted) {
            if (c == '"' && i < len && text[i] == '"') {
                i++;
            } else if (c == '"') {
                quoted = 0;
                continue;
            }
        } else if (c == '"' && at_start) {
            quoted = 1;
            at_start = 0;
            continue;
        } else if (c == ',' || c == '\n') {
            if (w + 1 > store_size)
                return -1;
            store[w++] = 0;
            if (c == '\n') {
                if (w >= 2 && store[w - 2] == '\r')
                    store[w - 2] = 0;
                *pos = i;
                return nf;
            }
            if (nf == max)
                return -1;
            fields[nf++] = store + w;
            at_start = 1;
            continue;
        }
        at_start = 0;
        if (w + 2 > store_size)
            return -1;
        store[w++] = c;
    }
    return 0;
}

static int parse_number(const char *s, double *v)
{
    if (!*s) {
        *v = NAN;
        return 0;
    }
    char *end;
    *v = strtod(s, &end);
    return *end || !isfinite(*v) ? -1 : 0;
}

static sc_status bad_field(sc_error *err, const char *name, size_t line, const char *field, const char *value)
{
    return sc_error_set(err, SC_ERR_FORMAT, "%s: line %zu: %s '%.40s' is not a number", name, line, field, value);
}

static const char *const field_names[F_COUNT] = {
    "step", "status", "commanded_hz", "commanded_duty", "clock_hz", "tolerance_percent", "achieved_hz", "period_cycles",
    "duty", "measured_hz", "relative_error", "percent_flicker", "amplitude_response", "within_tolerance",
    "source_x", "source_y", "frame", "reason"};

static sc_status parse_fields(char **f, const char *name, size_t line, int ratio_layout, sc_rigsweep_record *rec,
                              sc_error *err)
{
    memset(rec, 0, sizeof *rec);
    double v[F_COUNT];
    for (int k = 0; k < F_COUNT; k++) {
        if (k == F_STATUS || k == F_FRAME || k == F_REASON)
            continue;
        if (parse_number(f[k], &v[k]) != 0)
            return bad_field(err, name, line, k == F_TOLERANCE && ratio_layout ? "tolerance" : field_names[k], f[k]);
    }
    if (!(v[F_STEP] >= 0 && v[F_STEP] < 1e6 && v[F_STEP] == floor(v[F_STEP])))
        return sc_error_set(err, SC_ERR_FORMAT, "%s: line %zu: step '%s' is not a step number", name, line, f[F_STEP]);
    if (strcmp(f[F_STATUS], "ok") != 0 && strcmp(f[F_STATUS], "failed") != 0)
        return sc_error_set(err, SC_ERR_FORMAT, "%s: line %zu: status '%.40s': expected ok or failed", name, line,
                            f[F_STATUS]);
    if (!(v[F_COMMANDED] > 0))
        return sc_error_set(err, SC_ERR_FORMAT, "%s: line %zu: commanded_hz must be a positive number", name, line);
    double period = v[F_PERIOD];
    if (!(isnan(period) || (period >= 1 && period < 4294967296.0 && period == floor(period))))
        return sc_error_set(err, SC_ERR_FORMAT, "%s: line %zu: period_cycles '%.40s' is not a cycle count", name, line,
                            f[F_PERIOD]);
    if (!(v[F_WITHIN] == 0 || v[F_WITHIN] == 1))
        return sc_error_set(err, SC_ERR_FORMAT, "%s: line %zu: within_tolerance must be 0 or 1", name, line);
    rec->step = (size_t)v[F_STEP];
    rec->failed = strcmp(f[F_STATUS], "failed") == 0;
    rec->commanded_duty = v[F_COMMANDED_DUTY];
    rec->clock_hz = v[F_CLOCK];
    rec->tolerance = ratio_layout ? v[F_TOLERANCE] : v[F_TOLERANCE] / 100;
    sc_rigsweep_row *r = &rec->row;
    sc_rigsweep_row_init(r, v[F_COMMANDED]);
    r->achieved_hz = v[F_ACHIEVED];
    r->period_cycles = isnan(period) ? 0 : (unsigned long)period;
    r->duty = v[F_DUTY];
    r->measured_hz = v[F_MEASURED];
    r->rel_error = v[F_REL_ERROR];
    r->percent_flicker = v[F_PERCENT];
    r->amplitude = v[F_AMPLITUDE];
    r->within = (int)v[F_WITHIN];
    r->source_x = v[F_SOURCE_X];
    r->source_y = v[F_SOURCE_Y];
    if (strlen(f[F_FRAME]) >= sizeof rec->frame || strlen(f[F_REASON]) >= sizeof rec->reason)
        return sc_error_set(err, SC_ERR_FORMAT, "%s: line %zu: frame or reason too long", name, line);
    strcpy(rec->frame, f[F_FRAME]);
    strcpy(rec->reason, f[F_REASON]);
    return SC_OK;
}

sc_status sc_rigsweep_csv_parse(const char *text, size_t len, const char *name, sc_rigsweep_record **recs,
                                size_t *n, size_t *complete, sc_error *err)
{
    *recs = NULL;
    *n = 0;
    *complete = 0;
    sc_rigsweep_csv_layout_kind layout = sc_rigsweep_csv_layout(text, len);
    int ratio_layout = layout == SC_RIGSWEEP_CSV_TOLERANCE_RATIO;
    size_t hl = strlen(ratio_layout ? header_ratio : header);
    if (layout == SC_RIGSWEEP_CSV_UNKNOWN) {
        if (len >= 5 && memcmp(text, "step,", 5) == 0)
            return sc_error_set(err, SC_ERR_FORMAT,
                                "%s: a sweep CSV of another layout (an older spincam?): its header is not '%s'",
                                name, header);
        return sc_error_set(err, SC_ERR_FORMAT, "%s: not a spincam rig sweep CSV (the first line is not '%s')", name,
                            header);
    }
    size_t pos = hl + (text[hl] == '\r' ? 2 : 1);
    size_t cap = 16, count = 0, line = 1;
    sc_rigsweep_record *out = malloc(cap * sizeof *out);
    char *store = malloc(len + 1);
    if (!out || !store) {
        free(out);
        free(store);
        return sc_error_set(err, SC_ERR_NOMEM, "%s: out of memory", name);
    }
    sc_status st = SC_OK;
    while (pos < len) {
        char *fields[F_COUNT];
        size_t start = pos;
        int nf = split_record(text, len, &pos, store, len + 1, fields, F_COUNT);
        line++;
        if (nf == 0) {
            pos = start; /* an unfinished last line */
            break;
        }
        if (nf != F_COUNT) {
            st = sc_error_set(err, SC_ERR_FORMAT, "%s: line %zu: %s fields, expected %d", name, line,
                              nf < 0 ? "too many" : "too few", F_COUNT);
            break;
        }
        if (count == cap) {
            sc_rigsweep_record *grown = realloc(out, 2 * cap * sizeof *out);
            if (!grown) {
                st = sc_error_set(err, SC_ERR_NOMEM, "%s: out of memory", name);
                break;
            }
            out = grown;
            cap *= 2;
        }
        if ((st = parse_fields(fields, name, line, ratio_layout, &out[count], err)) != SC_OK)
            break;
        count++;
    }
    free(store);
    if (st != SC_OK) {
        free(out);
        return st;
    }
    *recs = out;
    *n = count;
    *complete = pos;
    return SC_OK;
}

size_t sc_rigsweep_records_latest(sc_rigsweep_record *recs, size_t n)
{
    /* insertion by step, a later record of a step replacing the earlier one */
    size_t m = 0;
    for (size_t i = 0; i < n; i++) {
        size_t j = 0;
        while (j < m && recs[j].step < recs[i].step)
            j++;
        if (j < m && recs[j].step == recs[i].step) {
            if (j != i)
                recs[j] = recs[i];
            continue;
        }
        sc_rigsweep_record tmp = recs[i];
        memmove(&recs[j + 1], &recs[j], (m - j) * sizeof *recs);
        recs[j] = tmp;
        m++;
    }
    return m;
}
