/* The sweep's report as JSON: {"schema": "spincam-rig-sweep/1", ..., "steps": [...]}.
 * Unknown numbers are null; NaN is never written. */
#include <spincam/rigsweep.h>
#include <spincam/json.h>

#include <math.h>
#include <stdlib.h>

static cJSON *step_object(const sc_rigsweep_row *r, const sc_rigsweep_record *rec)
{
    cJSON *s = cJSON_CreateObject();
    if (!s)
        return NULL;
    if (rec) {
        sc_json_add_number(s, "step", (double)rec->step);
        sc_json_add_number(s, "clock_hz", rec->clock_hz);
        if (!cJSON_AddStringToObject(s, "status", rec->failed ? "failed" : "ok") ||
            (rec->failed && !cJSON_AddStringToObject(s, "reason", rec->reason)) ||
            (rec->frame[0] && !cJSON_AddStringToObject(s, "frame", rec->frame))) {
            cJSON_Delete(s);
            return NULL;
        }
    }
    sc_json_add_number(s, "commanded_hz", r->commanded_hz);
    sc_json_add_number(s, "achieved_hz", r->achieved_hz);
    sc_json_add_number(s, "period_cycles", (double)r->period_cycles);
    sc_json_add_number(s, "duty", r->duty);
    sc_json_add_number(s, "measured_hz", r->measured_hz);
    sc_json_add_number(s, "relative_error", r->rel_error);
    sc_json_add_number(s, "percent_flicker", r->percent_flicker);
    sc_json_add_number(s, "amplitude_response", r->amplitude);
    sc_json_add_number(s, "source_x", r->source_x);
    sc_json_add_number(s, "source_y", r->source_y);
    sc_json_add_number(s, "sources_in_frame", (double)r->sources);
    if (!cJSON_AddBoolToObject(s, "within_tolerance", r->within)) {
        cJSON_Delete(s);
        return NULL;
    }
    return s;
}

static sc_status report_json(const sc_rigsweep_row *rows, const sc_rigsweep_record *recs, size_t n,
                             double tolerance, char **text, sc_error *err)
{
    *text = NULL;
    sc_rigsweep_summary sum;
    sc_rigsweep_row *tmp = NULL;
    if (!rows && n) {
        if (!(tmp = malloc(n * sizeof *tmp)))
            return sc_error_set(err, SC_ERR_NOMEM, "out of memory for the sweep report");
        for (size_t i = 0; i < n; i++)
            tmp[i] = recs[i].row;
    }
    sc_rigsweep_summarize(rows ? rows : tmp, n, &sum);
    free(tmp);
    cJSON *root = cJSON_CreateObject();
    cJSON *steps = root ? cJSON_CreateArray() : NULL;
    int ok = root && steps && cJSON_AddStringToObject(root, "schema", SC_RIGSWEEP_SCHEMA);
    if (ok) {
        sc_json_add_number(root, "tolerance_percent", 100 * tolerance);
        sc_json_add_number(root, "highest_within_tolerance_hz", sum.highest_within_hz);
        sc_json_add_number(root, "contiguous_within_tolerance_hz", sum.contiguous_within_hz);
        sc_json_add_number(root, "amplitude_at_highest", sum.amplitude_at_highest);
        sc_json_add_number(root, "steps_measured", (double)sum.measured);
        sc_json_add_number(root, "steps_within_tolerance", (double)sum.within);
        ok = cJSON_AddItemToObject(root, "steps", steps);
        if (!ok)
            cJSON_Delete(steps);
        steps = NULL;
    } else {
        cJSON_Delete(steps);
    }
    cJSON *arr = ok ? cJSON_GetObjectItemCaseSensitive(root, "steps") : NULL;
    for (size_t i = 0; ok && i < n; i++) {
        cJSON *s = step_object(rows ? &rows[i] : &recs[i].row, recs ? &recs[i] : NULL);
        ok = s && cJSON_AddItemToArray(arr, s);
        if (!ok)
            cJSON_Delete(s);
    }
    *text = ok ? cJSON_Print(root) : NULL;
    cJSON_Delete(root);
    if (!*text)
        return sc_error_set(err, SC_ERR_NOMEM, "out of memory for the sweep report");
    return SC_OK;
}

sc_status sc_rigsweep_report_json(const sc_rigsweep_row *rows, size_t n, double tolerance, char **text,
                                  sc_error *err)
{
    return report_json(rows, NULL, n, tolerance, text, err);
}

sc_status sc_rigsweep_report_json_records(const sc_rigsweep_record *recs, size_t n, double tolerance, char **text,
                                          sc_error *err)
{
    return report_json(NULL, recs, n, tolerance, text, err);
}
