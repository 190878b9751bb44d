/* The sweep's analysis: which source is the LED, the step's scores, the summary. */
#include <spincam/rigsweep.h>

#include <math.h>
#include <string.h>
#include <cjson/cJSON.h>

sc_status sc_rigsweep_init(sc_rigsweep *sweep, double tolerance, double x, double y, sc_error *err)
{
    if (!(tolerance > 0 && tolerance < 1))
        return sc_error_set(err, SC_ERR_INVALID, "sweep tolerance %g: must be in (0,1)", tolerance);
    if (isfinite(x) != isfinite(y))
        return sc_error_set(err, SC_ERR_INVALID, "sweep source position: give both x and y, or neither");
    sweep->tolerance = tolerance;
    sweep->reference_percent = NAN;
    sweep->track_x = isfinite(x) ? x : NAN;
    sweep->track_y = isfinite(y) ? y : NAN;
    return SC_OK;
}

void sc_rigsweep_row_init(sc_rigsweep_row *row, double commanded_hz)
{
    memset(row, 0, sizeof *row);
    row->commanded_hz = commanded_hz;
    row->achieved_hz = row->duty = NAN;
    row->measured_hz = row->percent_flicker = row->amplitude = row->rel_error = NAN;
    row->source_x = row->source_y = NAN;
}

void sc_rigsweep_score(sc_rigsweep *sweep, sc_rigsweep_row *row)
{
    row->rel_error = NAN;
    row->within = 0;
    row->amplitude = NAN;
    if (isfinite(row->measured_hz) && isfinite(row->achieved_hz) && row->achieved_hz > 0) {
        row->rel_error = row->measured_hz / row->achieved_hz - 1;
        row->within = fabs(row->rel_error) <= sweep->tolerance;
        if (row->period_cycles &&
            !(fabs(row->achieved_hz / row->commanded_hz - 1) <= sc_rigsweep_plan_slack(row->commanded_hz, row->period_cycles)))
            row->within = 0; /* the rig made something else than was asked */
    }
    if (isnan(sweep->reference_percent) && isfinite(row->measured_hz) && isfinite(row->percent_flicker) &&
        row->percent_flicker > 0)
        sweep->reference_percent = row->percent_flicker;
    if (isfinite(sweep->reference_percent) && isfinite(row->percent_flicker))
        row->amplitude = row->percent_flicker / sweep->reference_percent;
}

/* A number member, NaN when absent, null or not a number. */
static double number_or_nan(const cJSON *obj, const char *key)
{
    const cJSON *v = cJSON_GetObjectItemCaseSensitive(obj, key);
    return cJSON_IsNumber(v) && isfinite(v->valuedouble) ? v->valuedouble : NAN;
}

/* The index of the LED among the sources (and its node in *chosen): nearest (x, y) when known, else the one with
 * the largest percent flicker (a source without flicker counts as 0). */
static size_t choose_source(const cJSON *sources, double x, double y, const cJSON **chosen)
{
    size_t best = 0, i = 0;
    double best_score = -INFINITY;
    const cJSON *s;
    *chosen = sources->child;
    cJSON_ArrayForEach(s, sources) {
        double score;
        if (isfinite(x)) {
            double sx = number_or_nan(s, "x"), sy = number_or_nan(s, "y");
            score = isfinite(sx) && isfinite(sy) ? -hypot(sx - x, sy - y) : -INFINITY;
        } else {
            double pf = number_or_nan(s, "percent_flicker");
            score = isfinite(number_or_nan(s, "fundamental_hz")) && isfinite(pf) ? pf : 0;
        }
        if (score > best_score) {
            best_score = score;
            best = i;
            *chosen = s;
        }
        i++;
    }
    return best;
}

sc_status sc_rigsweep_take_flicker(sc_rigsweep *sweep, const char *json_text, const char *name,
                                   sc_rigsweep_row *row, sc_error *err)
{
    cJSON *root = cJSON_Parse(json_text);
    if (!root)
        return sc_error_set(err, SC_ERR_FORMAT, "%s: the flicker report is not JSON", name);
    const cJSON *schema = cJSON_GetObjectItemCaseSensitive(root, "schema");
    const cJSON *sources = cJSON_GetObjectItemCaseSensitive(root, "sources");
    sc_status st = SC_OK;
    if (!cJSON_IsString(schema) || strncmp(schema->valuestring, "spincam-flicker/", 16) != 0)
        st = sc_error_set(err, SC_ERR_FORMAT, "%s: not a flicker report (schema spincam-flicker/1)", name);
    else if (!cJSON_IsArray(sources))
        st = sc_error_set(err, SC_ERR_FORMAT, "%s: sources: missing or not an array", name);
    else if (cJSON_GetArraySize(sources) == 0)
        st = sc_error_set(err, SC_ERR_NODATA, "%s: the flicker analysis found no source in the frame", name);
    if (st != SC_OK) {
        cJSON_Delete(root);
        return st;
    }
    size_t n = (size_t)cJSON_GetArraySize(sources);
    const cJSON *src;
    size_t k = choose_source(sources, sweep->track_x, sweep->track_y, &src);
    row->sources = n;
    row->source_index = k;
    row->measured_hz = number_or_nan(src, "fundamental_hz");
    row->percent_flicker = number_or_nan(src, "percent_flicker");
    row->source_x = number_or_nan(src, "x");
    row->source_y = number_or_nan(src, "y");
    cJSON_Delete(root);
    if (isfinite(row->source_x) && isfinite(row->source_y)) {
        sweep->track_x = row->source_x;
        sweep->track_y = row->source_y;
    }
    sc_rigsweep_score(sweep, row);
    return SC_OK;
}

double sc_rigsweep_plan_slack(double commanded_hz, unsigned long period_cycles)
{
    /* Prescaler 1: the period is k cycles, the nearest of k and k + 1 in frequency is
     * within 1/(2k) of the request (relative), below 0.5/(k-1). A larger prescaler is
     * taken only when the previous one (at most 8x smaller) cannot reach, so its
     * period has more than 65536/8 = 8192 ticks. The request travels with 6 decimals. */
    double ticks = period_cycles < 8192 ? (double)period_cycles : 8192.0;
    if (ticks < 2)
        ticks = 2;
    return 0.5 / (ticks - 1) + 1e-6 / commanded_hz + 1e-9;
}

void sc_rigsweep_resume(sc_rigsweep *sweep, const sc_rigsweep_record *recs, size_t n)
{
    for (size_t i = 0; i < n; i++) {
        const sc_rigsweep_row *r = &recs[i].row;
        if (recs[i].failed)
            continue;
        if (isnan(sweep->reference_percent) && isfinite(r->measured_hz) && isfinite(r->percent_flicker) &&
            r->percent_flicker > 0 && isfinite(r->amplitude) && r->amplitude > 0)
            sweep->reference_percent = r->percent_flicker / r->amplitude;
        if (isfinite(r->source_x) && isfinite(r->source_y)) {
            sweep->track_x = r->source_x;
            sweep->track_y = r->source_y;
        }
    }
}

void sc_rigsweep_summarize(const sc_rigsweep_row *rows, size_t n, sc_rigsweep_summary *out)
{
    memset(out, 0, sizeof *out);
    out->steps = n;
    out->highest_within_hz = out->contiguous_within_hz = out->amplitude_at_highest = NAN;
    out->lowest_hz = n == 0 ? NAN : isfinite(rows[0].achieved_hz) ? rows[0].achieved_hz : rows[0].commanded_hz;
    int broken = 0;
    for (size_t i = 0; i < n; i++) {
        if (isfinite(rows[i].measured_hz))
            out->measured++;
        if (!rows[i].within) {
            broken = 1;
            continue;
        }
        out->within++;
        if (isnan(out->highest_within_hz) || rows[i].achieved_hz > out->highest_within_hz) {
            out->highest_within_hz = rows[i].achieved_hz;
            out->amplitude_at_highest = rows[i].amplitude;
        }
        if (!broken)
            out->contiguous_within_hz = rows[i].achieved_hz;
    }
}
