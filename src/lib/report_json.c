/* The JSON report: {"schema": "spincam-flicker/2", "run": {...}, "sources": [ ... ]}.
 * Numbers that are not available are null with a "<name>_na" string saying why; NaN is
 * never written. Units: see spincam/report.h (a percentage has "percent" in its key). */
#include <spincam/report.h>
#include <spincam/json.h>

#include <math.h>

static void add_scaled_metric(cJSON *o, const char *name, const sc_metric *m, double scale)
{
    sc_json_add_number(o, name, m->available ? scale * m->value : NAN);
    if (!m->available) {
        char key[64];
        snprintf(key, sizeof key, "%s_na", name);
        cJSON_AddStringToObject(o, key, m->reason);
    }
}

static void add_metric(cJSON *o, const char *name, const sc_metric *m)
{
    add_scaled_metric(o, name, m, 1.0);
}

/* An ambiguous start's cuts (null when the start was not ambiguous): how many dark runs
 * were tried, whether the record's periodicity picked one, and, when not, the other cuts
 * and how far the analysis differs across them. */
static void start_search_json(cJSON *o, const sc_start_cuts *c)
{
    if (!c->cuts) {
        cJSON_AddNullToObject(o, "start_angle_search");
        return;
    }
    cJSON *s = cJSON_AddObjectToObject(o, "start_angle_search");
    if (!s)
        return;
    cJSON_AddNumberToObject(s, "cuts", (double)c->cuts);
    cJSON_AddBoolToObject(s, "found", c->found);
    sc_json_add_number(s, "margin", c->margin);
    sc_json_add_number(s, "halfwidth_deg", c->halfwidth_deg);
    cJSON *alt = cJSON_AddArrayToObject(s, "alternatives_deg");
    for (size_t i = 0; alt && i < c->alternatives; i++)
        cJSON_AddItemToArray(alt, cJSON_CreateNumber(c->alternative_deg[i]));
    /* flat spread_ names: a "fundamental_hz" here would be read as the source's own by
     * scripts that grep the report */
    int na = c->found;
    sc_json_add_number(s, "spread_fundamental_hz", na ? NAN : c->spread_fundamental_hz);
    sc_json_add_number(s, "spread_percent_flicker", na ? NAN : c->spread_percent_flicker);
    sc_json_add_number(s, "spread_flicker_index", na ? NAN : c->spread_flicker_index);
    sc_json_add_number(s, "spread_svm", na ? NAN : c->spread_svm);
}

static cJSON *ieee_object(const sc_ieee1789 *v)
{
    cJSON *o = cJSON_CreateObject();
    if (!o)
        return NULL;
    sc_json_add_number(o, "frequency_hz", v->frequency_hz);
    sc_json_add_number(o, "percent_flicker", v->percent_flicker);
    sc_json_add_number(o, "no_effect_limit_percent", v->no_effect_limit_percent);
    sc_json_add_number(o, "low_risk_limit_percent", v->low_risk_limit_percent);
    sc_json_add_number(o, "margin_percent", v->margin_percent);
    if (v->reason[0])
        cJSON_AddStringToObject(o, "remark", v->reason);
    return o;
}

/* The recording: rate, exposure, sweep, start angle and what of it was read. */
static void json_recording(cJSON *o, const sc_report_entry *e, const sc_flicker_report *r)
{
    sc_json_add_number(o, "sample_rate_hz", r->sample_rate_hz);
    sc_json_add_number(o, "exposure_s", r->exposure_s);
    if (e->exposure_origin)
        cJSON_AddStringToObject(o, "exposure_origin", e->exposure_origin);
    sc_json_add_number(o, "record_s", r->record_s);
    sc_json_add_number(o, "sweep_deg", r->sweep_deg);
    sc_json_add_number(o, "start_angle_deg", r->start_angle_deg);
    cJSON_AddBoolToObject(o, "start_angle_estimated", r->start_angle_estimated);
    start_search_json(o, &r->start_search);
    if (r->lit_arc_deg > 0)
        sc_json_add_number(o, "lit_arc_deg", r->lit_arc_deg);
    else
        cJSON_AddNullToObject(o, "lit_arc_deg");
    sc_json_add_number(o, "usable_fraction", r->usable_fraction);
    cJSON_AddNumberToObject(o, "samples", (double)r->samples);
}

/* The fundamental with its error budget and time base. */
static void json_frequency(cJSON *o, const sc_flicker_report *r)
{
    const sc_fundamental *f = &r->fundamental;
    cJSON_AddBoolToObject(o, "flicker_detected", r->flicker_detected);
    sc_json_add_number(o, "fundamental_hz", r->flicker_detected ? f->frequency_hz : NAN);
    sc_json_add_number(o, "fundamental_sigma_hz", r->flicker_detected ? r->sigma_total_hz : NAN);
    sc_json_add_number(o, "fundamental_sigma_noise_hz", r->flicker_detected ? r->sigma_noise_hz : NAN);
    sc_json_add_number(o, "fundamental_sigma_timebase_hz",
                       r->flicker_detected ? r->sigma_timebase_hz : NAN);
    cJSON_AddBoolToObject(o, "timebase_reference", r->timebase_reference);
    sc_json_add_number(o, "timebase_scale", r->timebase_scale);
    sc_json_add_number(o, "periods", r->periods);
    cJSON_AddNumberToObject(o, "whole_periods", (double)r->whole_periods);
}

/* The resolvable limit, the verdict and what lies above the limit. */
static void json_limits(cJSON *o, const sc_flicker_report *r)
{
    sc_json_add_number(o, "resolvable_hz", r->resolvable_hz);
    sc_json_add_number(o, "resolvable_factor", r->resolvable_factor);
    sc_json_add_number(o, "resolvable_tolerance_percent", 100 * r->resolvable_tolerance);
    cJSON_AddStringToObject(o, "resolvable_basis", r->resolvable_basis ? r->resolvable_basis : "");
    sc_json_add_number(o, "transfer_fundamental", r->transfer_fundamental);
    cJSON_AddStringToObject(o, "verdict", r->verdict ? r->verdict : "");
    cJSON_AddBoolToObject(o, "aliasing_warning", r->aliasing_warning);
    cJSON_AddBoolToObject(o, "unresolved_flicker", r->unresolved_flicker);
    sc_json_add_number(o, "residual_score", r->residual_score);
    sc_json_add_number(o, "residual_hz", r->residual_hz);
}

/* Levels and the scalar metrics. */
static void json_levels(cJSON *o, const sc_flicker_report *r)
{
    cJSON_AddNumberToObject(o, "saturated_pixels", (double)r->saturated_pixels);
    sc_json_add_number(o, "noise_sigma", r->noise_sigma);
    sc_json_add_number(o, "min", r->min);
    sc_json_add_number(o, "mean", r->mean);
    sc_json_add_number(o, "max", r->max);
    sc_json_add_number(o, "robust_min", r->robust_low);
    sc_json_add_number(o, "robust_max", r->robust_high);
    add_metric(o, "percent_flicker", &r->percent_flicker);
    add_metric(o, "flicker_index", &r->flicker_index);
    cJSON_AddStringToObject(o, "ieee1789", sc_ieee1789_name(r->ieee1789.verdict));
    cJSON_AddItemToObject(o, "ieee1789_detail", ieee_object(&r->ieee1789));
    add_metric(o, "svm", &r->svm);
    add_metric(o, "pstlm", &r->pstlm);
    add_scaled_metric(o, "duty_cycle_percent", &r->duty_cycle, 100.0);
}

/* The JA10 bands and the harmonics. */
static void json_bands_harmonics(cJSON *o, const sc_flicker_report *r)
{
    const sc_fundamental *f = &r->fundamental;
    cJSON *ja = cJSON_AddArrayToObject(o, "ja10");
    for (size_t b = 0; ja && b < SC_JA10_BANDS; b++) {
        cJSON *band = cJSON_CreateObject();
        if (!band)
            break;
        sc_json_add_number(band, "cutoff_hz", sc_ja10_cutoff_hz[b]);
        add_metric(band, "percent_flicker", &r->ja10[b]);
        cJSON_AddItemToArray(ja, band);
    }
    cJSON *harm = cJSON_AddArrayToObject(o, "harmonics");
    for (size_t h = 0; harm && r->flicker_detected && h < f->harmonic_count; h++) {
        const sc_harmonic *hh = &f->harmonics[h];
        cJSON *ho = cJSON_CreateObject();
        if (!ho)
            break;
        cJSON_AddNumberToObject(ho, "order", hh->order);
        sc_json_add_number(ho, "frequency_hz", hh->frequency_hz);
        sc_json_add_number(ho, "relative_amplitude", hh->relative_amplitude);
        sc_json_add_number(ho, "phase_deg", hh->phase_deg);
        cJSON_AddBoolToObject(ho, "significant", hh->significant);
        sc_json_add_number(ho, "transfer", r->transfer_harmonic[h]);
        cJSON_AddItemToArray(harm, ho);
    }
}

/* The solver's run and the report's notes. */
static void json_solver_notes(cJSON *o, const sc_flicker_report *r)
{
    const sc_fundamental *f = &r->fundamental;
    cJSON *solver = cJSON_AddObjectToObject(o, "solver");
    if (solver) {
        cJSON_AddStringToObject(solver, "method", r->method ? r->method : "");
        cJSON_AddStringToObject(solver, "stop_reason", r->stop_reason ? r->stop_reason : "");
        cJSON_AddNumberToObject(solver, "iterations", (double)r->iterations);
        sc_json_add_number(solver, "relative_change", r->relative_change);
        sc_json_add_number(solver, "objective", r->objective);
        cJSON_AddNumberToObject(solver, "frequency_fit_evaluations", (double)f->evaluations);
    }
    cJSON *notes = cJSON_AddArrayToObject(o, "notes");
    for (size_t i = 0; notes && i < r->notes.count; i++)
        cJSON_AddItemToArray(notes, cJSON_CreateString(r->notes.items[i]));
}

cJSON *sc_report_json_source(const sc_report_entry *e)
{
    const sc_flicker_report *r = e->report;
    cJSON *o = cJSON_CreateObject();
    if (!o)
        return NULL;
    cJSON_AddStringToObject(o, "frame", e->frame ? e->frame : "");
    cJSON_AddNumberToObject(o, "source", (double)e->source);
    if (!r) { /* refused: where and why, nothing measured */
        sc_json_add_number(o, "x", e->x);
        sc_json_add_number(o, "y", e->y);
        cJSON_AddStringToObject(o, "refused", e->refused ? e->refused : "");
        return o;
    }
    cJSON_AddNullToObject(o, "refused");
    sc_json_add_number(o, "x", r->x);
    sc_json_add_number(o, "y", r->y);
    json_recording(o, e, r);
    json_frequency(o, r);
    json_limits(o, r);
    json_levels(o, r);
    json_bands_harmonics(o, r);
    json_solver_notes(o, r);
    return o;
}

sc_status sc_report_write_json(const char *path, const sc_report_run *run,
                               const sc_report_entry *entries, size_t n, sc_error *err)
{
    cJSON *root = cJSON_CreateObject();
    int ok = root && cJSON_AddStringToObject(root, "schema", SC_REPORT_SCHEMA);
    if (ok && run) {
        cJSON *ro = sc_report_json_run(run);
        ok = ro && cJSON_AddItemToObject(root, "run", ro);
        if (!ok)
            cJSON_Delete(ro);
    }
    cJSON *arr = ok ? cJSON_AddArrayToObject(root, "sources") : NULL;
    if (!arr) {
        cJSON_Delete(root);
        return sc_error_set(err, SC_ERR_NOMEM, "%s: out of memory for the JSON report", path);
    }
    for (size_t i = 0; i < n; i++) {
        cJSON *s = sc_report_json_source(&entries[i]);
        if (!s) {
            cJSON_Delete(root);
            return sc_error_set(err, SC_ERR_NOMEM, "%s: out of memory for the JSON report", path);
        }
        cJSON_AddItemToArray(arr, s);
    }
    sc_status st = sc_json_write_file(path, root, err);
    cJSON_Delete(root);
    return st;
}
