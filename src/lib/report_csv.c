/* The metrics table (--csv): one row per source and frame, the columns named by their
 * JSON keys, so a script can switch between the two without a mapping. */
#include <spincam/report.h>
#include <spincam/fileio.h>

#include <math.h>
#include <string.h>

typedef enum cell_kind { CELL_NUMBER, CELL_INTEGER, CELL_BOOL, CELL_STRING } cell_kind;

/* One cell: a number (NaN = empty cell, as null in the JSON), an integer, a flag or text. */
typedef struct cell {
    cell_kind kind;
    double number;
    size_t integer;
    const char *text;
} cell;

static cell num(double v) { return (cell){CELL_NUMBER, v, 0, NULL}; }
static cell metric(const sc_metric *m) { return num(m->available ? m->value : NAN); }
static cell flag(int v) { return (cell){CELL_BOOL, 0, (size_t)(v != 0), NULL}; }
static cell str(const char *s) { return (cell){CELL_STRING, 0, 0, s ? s : ""}; }
static cell integer(size_t v) { return (cell){CELL_INTEGER, 0, v, NULL}; }

/* The columns in order; the names are keys of sc_report_json_source's object. */
static const char *const columns[] = {
    "frame", "source", "x", "y", "exposure_s", "exposure_origin", "sample_rate_hz", "sweep_deg",
    "start_angle_deg", "samples", "flicker_detected", "verdict", "fundamental_hz",
    "fundamental_sigma_hz", "periods", "whole_periods", "resolvable_hz", "percent_flicker",
    "flicker_index", "ieee1789", "svm", "duty_cycle_percent", "min", "mean", "max", "noise_sigma",
    "saturated_pixels", "aliasing_warning", "unresolved_flicker", "refused", NULL};

static cell column(const sc_report_entry *e, size_t c)
{
    const sc_flicker_report *r = e->report;
    /* A refused source: where it is and why; every metric cell empty. */
    if (!r)
        return c == 0 ? str(e->frame) : c == 1 ? integer(e->source) : c == 2 ? num(e->x) : c == 3 ? num(e->y)
               : c == 29 ? str(e->refused) : num(NAN);
    int f = r->flicker_detected;
    switch (c) {
    case 0: return str(e->frame);
    case 1: return integer(e->source);
    case 2: return num(r->x);
    case 3: return num(r->y);
    case 4: return num(r->exposure_s);
    case 5: return str(e->exposure_origin);
    case 6: return num(r->sample_rate_hz);
    case 7: return num(r->sweep_deg);
    case 8: return num(r->start_angle_deg);
    case 9: return integer(r->samples);
    case 10: return flag(f);
    case 11: return str(r->verdict);
    case 12: return num(f ? r->fundamental.frequency_hz : NAN);
    case 13: return num(f ? r->sigma_total_hz : NAN);
    case 14: return num(r->periods);
    case 15: return integer(r->whole_periods);
    case 16: return num(r->resolvable_hz);
    case 17: return metric(&r->percent_flicker);
    case 18: return metric(&r->flicker_index);
    case 19: return str(sc_ieee1789_name(r->ieee1789.verdict));
    case 20: return metric(&r->svm);
    case 21: return num(r->duty_cycle.available ? 100 * r->duty_cycle.value : NAN);
    case 22: return num(r->min);
    case 23: return num(r->mean);
    case 24: return num(r->max);
    case 25: return num(r->noise_sigma);
    case 26: return integer(r->saturated_pixels);
    case 27: return flag(r->aliasing_warning);
    case 28: return flag(r->unresolved_flicker);
    default: return str(NULL); /* refused: empty for an analysed source */
    }
}

const char *const *sc_report_csv_columns(void)
{
    return columns;
}

/* Text is quoted when it holds a separator, a quote or a line break (RFC 4180), quotes
 * doubled. */
static void write_text(FILE *fp, const char *s)
{
    if (!strpbrk(s, ",\"\r\n")) {
        fputs(s, fp);
        return;
    }
    fputc('"', fp);
    for (; *s; s++) {
        if (*s == '"')
            fputc('"', fp);
        fputc(*s, fp);
    }
    fputc('"', fp);
}

static void write_cell(FILE *fp, cell v)
{
    switch (v.kind) {
    case CELL_NUMBER:
        if (isfinite(v.number))
            fprintf(fp, "%.10g", v.number);
        break;
    case CELL_INTEGER: fprintf(fp, "%zu", v.integer); break;
    case CELL_BOOL: fputs(v.integer ? "true" : "false", fp); break;
    case CELL_STRING: write_text(fp, v.text); break;
    }
}

sc_status sc_report_write_csv(const char *path, const sc_report_entry *entries, size_t n,
                              sc_error *err)
{
    sc_atomic_file af;
    sc_status st = sc_atomic_begin(&af, path, SC_OUTPUT_TEXT, err);
    if (st != SC_OK)
        return st;
    FILE *fp = af.fp;
    for (size_t c = 0; columns[c]; c++)
        fprintf(fp, "%s%s", c ? "," : "", columns[c]);
    fputc('\n', fp);
    for (size_t e = 0; e < n; e++) {
        for (size_t c = 0; columns[c]; c++) {
            if (c)
                fputc(',', fp);
            write_cell(fp, column(&entries[e], c));
        }
        fputc('\n', fp);
    }
    if (ferror(fp)) {
        sc_atomic_abort(&af);
        return sc_error_set(err, SC_ERR_IO, "%s: write failed", path);
    }
    return sc_atomic_commit(&af, err);
}
