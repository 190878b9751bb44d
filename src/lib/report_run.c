/* The "run" object of the JSON report: what the numbers rest on, so that a report read
 * months later says which program, rig settings, calibration file and options made it. */
#include <spincam/report.h>
#include <spincam/json.h>

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

void sc_report_run_stamp(sc_report_run *run)
{
    time_t now = time(NULL);
    const char *sde = getenv("SOURCE_DATE_EPOCH");
    if (sde && *sde) {
        char *end;
        long long v = strtoll(sde, &end, 10);
        if (!*end && v >= 0)
            now = (time_t)v;
    }
    struct tm tm;
    if (gmtime_r(&now, &tm))
        strftime(run->timestamp_utc, sizeof run->timestamp_utc, "%Y-%m-%dT%H:%M:%SZ", &tm);
    else
        run->timestamp_utc[0] = '\0';
}

void sc_report_run_init(sc_report_run *run, const char *command, const char *version,
                        const sc_analyser_options *o, const sc_recover_options *ro)
{
    memset(run, 0, sizeof *run);
    run->command = command;
    run->version = version;
    sc_report_run_stamp(run);
    run->rpm = o->rotation.rpm;
    run->direction = (int)o->rotation.direction;
    run->exposure_s = o->rotation.exposure_s;
    run->rpm_origin = run->direction_origin = run->exposure_origin = SC_ORIGIN_OPTION;
    run->method = sc_method_name(ro ? ro->method : o->method);
    run->accuracy = sc_accuracy_name(o->accuracy);
    run->samples = ro ? ro->samples : o->samples;
    run->max_iterations = ro ? ro->max_iterations : 0;
    run->tolerance = ro ? ro->tolerance : NAN;
    run->start_angle_given = o->start_angle_given;
    run->start_angle_deg = o->rotation.start_angle_deg;
    run->rpm_uncertainty = o->rpm_uncertainty;
    run->exposure_uncertainty = o->exposure_uncertainty;
    run->reference_given = o->reference_given;
    run->reference_x = o->reference.x;
    run->reference_y = o->reference.y;
    run->reference_hz = o->reference_hz;
    run->find_sources = o->find_sources;
    run->sources_given = o->source_count;
    run->sources = o->sources;
    run->max_memory_bytes = o->max_memory_bytes;
}

static void add_string(cJSON *o, const char *key, const char *v)
{
    if (v)
        cJSON_AddStringToObject(o, key, v);
    else
        cJSON_AddNullToObject(o, key);
}

static cJSON *options_object(const sc_report_run *run)
{
    cJSON *o = cJSON_CreateObject();
    if (!o)
        return NULL;
    add_string(o, "method", run->method);
    add_string(o, "accuracy", run->accuracy);
    if (run->samples)
        cJSON_AddNumberToObject(o, "samples", (double)run->samples);
    else
        cJSON_AddStringToObject(o, "samples", "auto");
    cJSON_AddNumberToObject(o, "max_iterations", (double)run->max_iterations);
    sc_json_add_number(o, "tolerance", run->tolerance);
    sc_json_add_number(o, "start_angle_deg", run->start_angle_given ? run->start_angle_deg : NAN);
    sc_json_add_number(o, "rpm_uncertainty", run->rpm_uncertainty);
    sc_json_add_number(o, "exposure_uncertainty", run->exposure_uncertainty);
    if (run->reference_given) {
        cJSON *ref = cJSON_AddObjectToObject(o, "reference");
        if (ref) {
            sc_json_add_number(ref, "x", run->reference_x);
            sc_json_add_number(ref, "y", run->reference_y);
            sc_json_add_number(ref, "frequency_hz", run->reference_hz);
        }
    } else {
        cJSON_AddNullToObject(o, "reference");
    }
    cJSON_AddBoolToObject(o, "find_sources", run->find_sources);
    cJSON *src = cJSON_AddArrayToObject(o, "sources");
    for (size_t i = 0; src && i < run->sources_given; i++) {
        cJSON *p = cJSON_CreateArray();
        if (!p)
            break;
        cJSON_AddItemToArray(p, cJSON_CreateNumber(run->sources[i].x));
        cJSON_AddItemToArray(p, cJSON_CreateNumber(run->sources[i].y));
        cJSON_AddItemToArray(src, p);
    }
    add_string(o, "channel", run->channel);
    cJSON_AddNumberToObject(o, "max_pixels", (double)run->max_pixels);
    cJSON_AddNumberToObject(o, "max_memory_bytes", (double)run->max_memory_bytes);
    return o;
}

cJSON *sc_report_json_run(const sc_report_run *run)
{
    cJSON *o = cJSON_CreateObject();
    if (!o)
        return NULL;
    add_string(o, "command", run->command);
    add_string(o, "spincam_version", run->version);
    add_string(o, "timestamp_utc", run->timestamp_utc[0] ? run->timestamp_utc : NULL);
    sc_json_add_number(o, "rpm", run->rpm);
    add_string(o, "rpm_origin", run->rpm_origin);
    cJSON_AddStringToObject(o, "direction", run->direction < 0 ? "cw" : "ccw");
    add_string(o, "direction_origin", run->direction_origin);
    sc_json_add_number(o, "exposure_s", run->exposure_s);
    add_string(o, "exposure_origin", run->exposure_origin);
    cJSON *cal = cJSON_AddObjectToObject(o, "calibration");
    if (cal) {
        add_string(cal, "file", run->calibration_file);
        add_string(cal, "kind", run->calibration_kind);
        add_string(cal, "sha256", run->calibration_sha256[0] ? run->calibration_sha256 : NULL);
    }
    cJSON *opts = options_object(run);
    if (!opts || !cJSON_AddItemToObject(o, "options", opts)) {
        cJSON_Delete(opts);
        cJSON_Delete(o);
        return NULL;
    }
    return o;
}
