/* Temporal-resolution report of a rig sweep: text for people, JSON for programs. */
#include "cmd_rig_sweep.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <cjson/cJSON.h>
#include <spincam/fileio.h>
#include <string.h>

/* A number, or null when not finite (cJSON would print an invalid NaN otherwise). */
static void add_number(cJSON *obj, const char *key, double v)
{
    if (isfinite(v))
        cJSON_AddNumberToObject(obj, key, v);
    else
        cJSON_AddNullToObject(obj, key);
}

void sweep_summary(const sweep_row *rows, size_t n, double *highest_ok, double *contiguous_ok)
{
    *highest_ok = NAN;
    *contiguous_ok = NAN;
    int broken = 0;
    for (size_t i = 0; i < n; i++) {
        if (rows[i].within) {
            if (isnan(*highest_ok) || rows[i].achieved_hz > *highest_ok)
                *highest_ok = rows[i].achieved_hz;
            if (!broken)
                *contiguous_ok = rows[i].achieved_hz;
        } else {
            broken = 1;
        }
    }
}

sc_status sweep_report(const sweep_row *rows, size_t n, double tolerance, const char *json_path, sc_error *err)
{
    double hi, contiguous;
    sweep_summary(rows, n, &hi, &contiguous);
    printf("temporal-resolution sweep: %zu steps, tolerance %.3g %%\n", n, tolerance * 100);
    printf("%14s %16s %16s %10s %10s %s\n", "commanded_hz", "achieved_hz", "measured_hz", "error_%", "amplitude",
           "ok");
    for (size_t i = 0; i < n; i++) {
        const sweep_row *r = &rows[i];
        if (isnan(r->measured_hz))
            printf("%14.6f %16.6f %16s %10s %10s %s\n", r->commanded_hz, r->achieved_hz, "none", "-", "-", "no");
        else
            printf("%14.6f %16.6f %16.6f %10.4f %10.4f %s\n", r->commanded_hz, r->achieved_hz, r->measured_hz,
                   r->rel_error * 100, r->amplitude, r->within ? "yes" : "no");
    }
    if (isnan(hi))
        printf("no frequency was measured within %.3g %%\n", tolerance * 100);
    else
        printf("highest frequency measured within %.3g %%: %.6f Hz (every step up to %.6f Hz)\n", tolerance * 100, hi,
               contiguous);
    if (!json_path)
        return SC_OK;
    cJSON *root = cJSON_CreateObject();
    cJSON_AddStringToObject(root, "schema", "spincam-rig-sweep/1");
    cJSON_AddNumberToObject(root, "tolerance", tolerance);
    add_number(root, "highest_within_tolerance_hz", hi);
    add_number(root, "contiguous_within_tolerance_hz", contiguous);
    cJSON *steps = cJSON_AddArrayToObject(root, "steps");
    for (size_t i = 0; i < n; i++) {
        cJSON *s = cJSON_CreateObject();
        add_number(s, "commanded_hz", rows[i].commanded_hz);
        add_number(s, "achieved_hz", rows[i].achieved_hz);
        cJSON_AddNumberToObject(s, "period_cycles", (double)rows[i].period_cycles);
        add_number(s, "duty", rows[i].duty);
        add_number(s, "measured_hz", rows[i].measured_hz);
        add_number(s, "relative_error", rows[i].rel_error);
        add_number(s, "percent_flicker", rows[i].percent_flicker);
        add_number(s, "amplitude_response", rows[i].amplitude);
        cJSON_AddBoolToObject(s, "within_tolerance", rows[i].within);
        cJSON_AddItemToArray(steps, s);
    }
    char *text = cJSON_Print(root);
    cJSON_Delete(root);
    if (!text)
        return sc_error_set(err, SC_ERR_NOMEM, "%s: out of memory", json_path);
    sc_status st = sc_atomic_write(json_path, text, strlen(text), err);
    free(text);
    return st;
}
