/* The sweep analysis (spincam/rigsweep.h) on synthetic steps: which source is the LED,
 * relative error and tolerance, amplitude response, the summary and the JSON report. */
#include <math.h>
#include <stdio.h>
#include <string.h>
#include <cjson/cJSON.h>
#include <spincam/rigsweep.h>
#include <stdlib.h>

#include "rig_plan.h"

#include "testutil.h"

/* A flicker report with the LED at (lx, ly) and a steadier lamp at (50, 40) flickering
 * 8 % at 100 Hz; a third source (a reflection, flickering more than the LED) when
 * reflection is set. f_led NaN: no flicker found at the LED. */
static void report(char *out, size_t size, double lx, double ly, double f_led, double pf_led, int reflection)
{
    char led[256];
    if (isnan(f_led))
        snprintf(led, sizeof led, "{\"x\": %g, \"y\": %g, \"fundamental_hz\": null, \"percent_flicker\": null}", lx, ly);
    else
        snprintf(led, sizeof led, "{\"x\": %g, \"y\": %g, \"fundamental_hz\": %.9f, \"percent_flicker\": %g}", lx, ly,
                 f_led, pf_led);
    snprintf(out, size,
             "{\"schema\": \"spincam-flicker/1\", \"sources\": ["
             "{\"x\": 50, \"y\": 40, \"fundamental_hz\": 100.0, \"percent_flicker\": 8}, %s%s]}",
             led, reflection ? ", {\"x\": 400, \"y\": 300, \"fundamental_hz\": 777.0, \"percent_flicker\": 99}" : "");
}

static double json_number(const cJSON *o, const char *key)
{
    const cJSON *v = cJSON_GetObjectItemCaseSensitive(o, key);
    return cJSON_IsNumber(v) ? v->valuedouble : NAN;
}

int main(void)
{
    sc_error err;
    sc_rigsweep sweep;
    CHECK(sc_rigsweep_init(&sweep, 0, NAN, NAN, &err) == SC_ERR_INVALID, "tolerance 0 refused");
    CHECK(sc_rigsweep_init(&sweep, 1.5, NAN, NAN, &err) == SC_ERR_INVALID, "tolerance 1.5 refused");
    CHECK(sc_rigsweep_init(&sweep, 0.01, 3, NAN, &err) == SC_ERR_INVALID, "half a position refused");
    CHECK(sc_rigsweep_init(&sweep, 0.005, NAN, NAN, &err) == SC_OK, "init: %s", err.message);

    /* Five steps. The LED drifts by a pixel per step (the sweep follows it); step 2 is
     * measured 1 % off (outside 0.5 %), step 3 has a reflection flickering more than
     * the LED (ignored: it is far from the LED), step 4 finds no flicker at the LED. */
    const double achieved[5] = {100.0, 1000.0, 2000.0, 10000.0, 95808.383233532934};
    const double measured[5] = {100.0 * 1.0004, 1000.0 * 0.9990, 2000.0 * 1.01, 10000.0 * 0.998, NAN};
    const double pf[5] = {80.0, 76.0, 60.0, 20.0, NAN};
    sc_rigsweep_row rows[5];
    char text[1024];
    for (int i = 0; i < 5; i++) {
        sc_rigsweep_row_init(&rows[i], achieved[i] * 1.001);
        rows[i].achieved_hz = achieved[i];
        report(text, sizeof text, 160 + i, 150 + i, measured[i], pf[i], i == 3);
        CHECK(sc_rigsweep_take_flicker(&sweep, text, "step.json", &rows[i], &err) == SC_OK, "step %d: %s", i,
              err.message);
        CHECK(rows[i].sources == (i == 3 ? 3u : 2u), "step %d: %zu sources", i, rows[i].sources);
        CHECK(rows[i].source_index == 1, "step %d: chose source %zu, want the LED (1)", i, rows[i].source_index);
        CHECK_NEAR(rows[i].source_x, 160 + i, 0, "LED x");
        CHECK_NEAR(rows[i].source_y, 150 + i, 0, "LED y");
    }
    for (int i = 0; i < 4; i++) {
        CHECK_NEAR(rows[i].measured_hz, measured[i], 1e-9, "measured");
        CHECK_NEAR(rows[i].rel_error, measured[i] / achieved[i] - 1, 1e-12, "relative error");
        CHECK_NEAR(rows[i].amplitude, pf[i] / pf[0], 1e-12, "amplitude response vs the first step");
    }
    CHECK(rows[0].within && rows[1].within && !rows[2].within && rows[3].within && !rows[4].within,
          "within: %d %d %d %d %d", rows[0].within, rows[1].within, rows[2].within, rows[3].within, rows[4].within);
    CHECK(isnan(rows[4].measured_hz) && isnan(rows[4].rel_error) && isnan(rows[4].amplitude),
          "no flicker: measured %g", rows[4].measured_hz);

    sc_rigsweep_summary sum;
    sc_rigsweep_summarize(rows, 5, &sum);
    CHECK(sum.steps == 5 && sum.measured == 4 && sum.within == 3, "summary counts %zu %zu %zu", sum.steps,
          sum.measured, sum.within);
    CHECK_NEAR(sum.highest_within_hz, 10000.0, 0, "highest within tolerance (step 3, past the failed step 2)");
    CHECK_NEAR(sum.contiguous_within_hz, 1000.0, 0, "every step within tolerance up to");
    CHECK_NEAR(sum.amplitude_at_highest, 20.0 / 80.0, 1e-12, "amplitude at the highest");

    /* the report as JSON: numbers, nulls for what is unknown, never NaN */
    char *json = NULL;
    CHECK(sc_rigsweep_report_json(rows, 5, 0.005, &json, &err) == SC_OK, "report: %s", err.message);
    cJSON *root = json ? cJSON_Parse(json) : NULL;
    CHECK(root != NULL, "the report parses");
    if (root) {
        const cJSON *schema = cJSON_GetObjectItemCaseSensitive(root, "schema");
        CHECK(cJSON_IsString(schema) && strcmp(schema->valuestring, SC_RIGSWEEP_SCHEMA) == 0, "schema");
        CHECK_NEAR(json_number(root, "highest_within_tolerance_hz"), 10000.0, 0, "JSON highest");
        CHECK_NEAR(json_number(root, "contiguous_within_tolerance_hz"), 1000.0, 0, "JSON contiguous");
        const cJSON *steps = cJSON_GetObjectItemCaseSensitive(root, "steps");
        CHECK(cJSON_GetArraySize(steps) == 5, "5 steps");
        const cJSON *s2 = cJSON_GetArrayItem(steps, 2), *s4 = cJSON_GetArrayItem(steps, 4);
        CHECK_NEAR(json_number(s2, "relative_error"), 0.01, 1e-12, "JSON step 2 error");
        CHECK(cJSON_IsFalse(cJSON_GetObjectItemCaseSensitive(s2, "within_tolerance")), "JSON step 2 outside");
        CHECK(cJSON_IsNull(cJSON_GetObjectItemCaseSensitive(s4, "measured_hz")), "JSON step 4 measured null");
        CHECK(cJSON_IsNull(cJSON_GetObjectItemCaseSensitive(s4, "amplitude_response")), "JSON step 4 amplitude null");
        CHECK_NEAR(json_number(s4, "achieved_hz"), 95808.383233532934, 1e-6, "JSON step 4 achieved");
    }
    CHECK(json && !strstr(json, "nan") && !strstr(json, "NaN"), "no NaN in the report");
    cJSON_Delete(root);
    free(json);

    /* the first step takes the source flickering most, unless a position is given */
    sc_rigsweep_init(&sweep, 0.005, NAN, NAN, &err);
    sc_rigsweep_row row;
    sc_rigsweep_row_init(&row, 777);
    row.achieved_hz = 777;
    report(text, sizeof text, 160, 150, 777, 30, 1);
    CHECK(sc_rigsweep_take_flicker(&sweep, text, "r.json", &row, &err) == SC_OK, "reflection: %s", err.message);
    CHECK(row.source_index == 2 && row.within, "no position: the most flickering source (2), got %zu", row.source_index);
    sc_rigsweep_init(&sweep, 0.005, 55, 45, &err);
    CHECK(sc_rigsweep_take_flicker(&sweep, text, "r.json", &row, &err) == SC_OK, "lamp: %s", err.message);
    CHECK(row.source_index == 0 && !row.within, "--source 55,45: the lamp (0), got %zu", row.source_index);
    CHECK_NEAR(row.rel_error, 100.0 / 777.0 - 1, 1e-12, "the lamp's error");

    /* reports that are not usable */
    sc_rigsweep_init(&sweep, 0.005, NAN, NAN, &err);
    CHECK(sc_rigsweep_take_flicker(&sweep, "{\"schema\": ", "bad.json", &row, &err) == SC_ERR_FORMAT, "not JSON");
    CHECK_CONTAINS(err.message, "bad.json: the flicker report is not JSON");
    CHECK(sc_rigsweep_take_flicker(&sweep, "{\"schema\": \"spincam-scene/1\", \"sources\": []}", "s.json", &row,
                                   &err) == SC_ERR_FORMAT,
          "another schema");
    CHECK_CONTAINS(err.message, "s.json: not a flicker report");
    CHECK(sc_rigsweep_take_flicker(&sweep, "{\"schema\": \"spincam-flicker/1\", \"sources\": []}", "e.json", &row,
                                   &err) == SC_ERR_NODATA,
          "no source");
    CHECK_CONTAINS(err.message, "e.json: the flicker analysis found no source");

    /* The timer plan's slack holds every plan the firmware makes (rig_plan.c, the
     * firmware's own code), 0.25 Hz to 8 MHz, and is far tighter than a reset: the
     * default 1 kHz plan (16000 cycles) for any other commanded frequency 0.01 % off. */
    double worst = 0;
    for (int i = 0; i <= 4000; i++) {
        double f = 0.25 * pow(8e6 / 0.25, i / 4000.0);
        rig_plan plan;
        uint64_t uhz = (uint64_t)llround(f * 1e6);
        if (rig_plan_make(uhz, 500000, &plan) != 0)
            continue;
        unsigned long period = rig_plan_period_cycles(&plan);
        double made = 16e6 / (double)period, gap = fabs(made / f - 1), slack = sc_rigsweep_plan_slack(f, period);
        CHECK(gap <= slack, "%.6f Hz: the plan makes %.6f Hz (%lu cycles), %.3g off, slack %.3g", f, made, period, gap,
              slack);
        if (gap / slack > worst)
            worst = gap / slack;
    }
    fprintf(stderr, "plan slack: the worst plan uses %.3f of it\n", worst);
    CHECK(worst > 0.5, "the slack is loose: the worst plan uses only %.3f of it", worst);
    const double not_1k[] = {100, 500, 999.8, 1000.2, 2000, 96000};
    for (int i = 0; i < 6; i++)
        CHECK(fabs(1000.0 / not_1k[i] - 1) > sc_rigsweep_plan_slack(not_1k[i], 16000), "a reset to 1 kHz passes for %g Hz",
              not_1k[i]);
    /* scored: a step whose rig reset to its 1 kHz default is never within tolerance,
     * even when the camera measures the 1 kHz the LED really made */
    sc_rigsweep_init(&sweep, 0.005, NAN, NAN, &err);
    sc_rigsweep_row_init(&row, 100);
    row.achieved_hz = 1000;
    row.period_cycles = 16000;
    row.measured_hz = 1000;
    sc_rigsweep_score(&sweep, &row);
    CHECK(!row.within && fabs(row.rel_error) < 1e-12, "achieved 1000 Hz for 100 Hz counted within tolerance");
    sc_rigsweep_row_init(&row, 96000);
    row.achieved_hz = 16e6 / 167;
    row.period_cycles = 167;
    row.measured_hz = row.achieved_hz * 1.001;
    sc_rigsweep_score(&sweep, &row);
    CHECK(row.within, "96 kHz as 16 MHz / 167 (0.2 %% off the command) is the plan: within");

    /* the CSV: quoted text fields survive a round trip; an unfinished last line is not
     * taken; the last line of a step counts */
    static sc_rigsweep_record recs[4];
    static char csv[8192];
    size_t len = (size_t)snprintf(csv, sizeof csv, "%s\n", sc_rigsweep_csv_header());
    const size_t steps[4] = {0, 1, 0, 2};
    for (int i = 0; i < 4; i++) {
        memset(&recs[i], 0, sizeof recs[i]);
        recs[i].step = steps[i];
        recs[i].failed = i == 0 || i == 3;
        recs[i].commanded_duty = 0.5;
        recs[i].clock_hz = 16e6;
        recs[i].tolerance = 0.005;
        sc_rigsweep_row_init(&recs[i].row, 100.0 * (double)(steps[i] + 1));
        if (!recs[i].failed) {
            recs[i].row.achieved_hz = recs[i].row.commanded_hz;
            recs[i].row.period_cycles = (unsigned long)(16e6 / recs[i].row.achieved_hz);
            recs[i].row.measured_hz = recs[i].row.commanded_hz * 1.001;
            recs[i].row.within = 1;
        }
        snprintf(recs[i].frame, sizeof recs[i].frame, "dir, \"quoted\"\nline/step-%zu.tif", steps[i]);
        if (recs[i].failed)
            snprintf(recs[i].reason, sizeof recs[i].reason, "the rig said \"no\",\nthen nothing");
        CHECK(sc_rigsweep_csv_format(&recs[i], csv + len, sizeof csv - len, &err) == SC_OK, "format: %s", err.message);
        len += strlen(csv + len);
    }
    size_t full = len;
    len += (size_t)snprintf(csv + len, sizeof csv - len, "3,ok,400.000000,0.5");
    sc_rigsweep_record *back = NULL;
    size_t nback = 0, complete = 0;
    CHECK(sc_rigsweep_csv_parse(csv, len, "t.csv", &back, &nback, &complete, &err) == SC_OK, "parse: %s", err.message);
    CHECK(nback == 4 && complete == full, "parsed %zu records, %zu of %zu bytes complete (want 4, %zu)", nback, complete,
          len, full);
    if (nback == 4) {
        CHECK(strcmp(back[1].frame, recs[1].frame) == 0, "frame '%s'", back[1].frame);
        CHECK(strcmp(back[0].reason, "the rig said \"no\", then nothing") == 0, "reason '%s'", back[0].reason);
        CHECK(back[0].failed && !back[1].failed && back[1].row.period_cycles == 80000 && back[1].row.within,
              "fields back");
        CHECK(isnan(back[0].row.achieved_hz) && isnan(back[0].row.measured_hz), "unknown numbers stay unknown");
        CHECK_NEAR(back[2].row.measured_hz, 100.1, 1e-9, "measured back");
        size_t m = sc_rigsweep_records_latest(back, nback);
        CHECK(m == 3 && back[0].step == 0 && !back[0].failed && back[1].step == 1 && back[2].step == 2 && back[2].failed,
              "latest per step: %zu records", m);
    }
    free(back);

    /* the tolerance column is in percent (as the JSON and the command line say it); a CSV
     * of the older layout, the tolerance a ratio in a column named "tolerance", is read
     * with the same meaning */
    CHECK(strstr(sc_rigsweep_csv_header(), ",clock_hz,tolerance_percent,achieved_hz,") != NULL, "header '%s'",
          sc_rigsweep_csv_header());
    CHECK(strncmp(csv + strlen(sc_rigsweep_csv_header()) + 1, "0,failed,100.000000,0.500000,16000000.000,0.5,", 46) == 0,
          "0.5 %% written as 0.5: '%.60s'", csv + strlen(sc_rigsweep_csv_header()) + 1);
    CHECK(sc_rigsweep_csv_layout(csv, len) == SC_RIGSWEEP_CSV_CURRENT, "the current layout not recognised");
    static const char old_csv[] =
        "step,status,commanded_hz,commanded_duty,clock_hz,tolerance,achieved_hz,period_cycles,duty,measured_hz,"
        "relative_error,percent_flicker,amplitude_response,within_tolerance,source_x,source_y,frame,reason\n"
        "0,ok,100.000000,0.500000,16000000.000,0.02,100.000000000,160000,0.500000,100.100000000,0.001,99,1,1,10,10,"
        "\"a.tif\",\"\"\n";
    CHECK(sc_rigsweep_csv_layout(old_csv, strlen(old_csv)) == SC_RIGSWEEP_CSV_TOLERANCE_RATIO, "older layout not seen");
    CHECK(sc_rigsweep_csv_parse(old_csv, strlen(old_csv), "old.csv", &back, &nback, &complete, &err) == SC_OK,
          "older layout: %s", err.message);
    if (nback == 1) {
        CHECK_NEAR(back[0].tolerance, 0.02, 1e-12, "older layout: the ratio 0.02 is 2 %%");
        char line[512];
        CHECK(sc_rigsweep_csv_format(&back[0], line, sizeof line, &err) == SC_OK, "format: %s", err.message);
        CHECK(strncmp(line, "0,ok,100.000000,0.500000,16000000.000,2,", 40) == 0, "rewritten: '%s'", line);
    }
    free(back);
    /* a tolerance_percent of 2 is 2 %, not 200 % */
    char cur[1024];
    snprintf(cur, sizeof cur, "%s\n%s", sc_rigsweep_csv_header(), strchr(old_csv, '\n') + 1);
    CHECK(sc_rigsweep_csv_parse(cur, strlen(cur), "new.csv", &back, &nback, &complete, &err) == SC_OK, "parse: %s",
          err.message);
    if (nback == 1)
        CHECK_NEAR(back[0].tolerance, 0.0002, 1e-15, "current layout: 0.02 %% is the ratio 0.0002");
    free(back);
    CHECK(sc_rigsweep_csv_layout("step,status\n", 12) == SC_RIGSWEEP_CSV_UNKNOWN, "a foreign header recognised");

    char bad[512];
    snprintf(bad, sizeof bad, "%s\n0,maybe,100,0.5,16000000,0.5,,,,,,,,0,,,\"\",\"\"\n", sc_rigsweep_csv_header());
    CHECK(sc_rigsweep_csv_parse(bad, strlen(bad), "bad.csv", &back, &nback, &complete, &err) == SC_ERR_FORMAT,
          "status 'maybe' accepted");
    CHECK_CONTAINS(err.message, "bad.csv: line 2: status 'maybe': expected ok or failed");
    snprintf(bad, sizeof bad, "%s\n0,ok,100,0.5,16000000,0.5,nan,,,,,,,0,,,\"\",\"\"\n", sc_rigsweep_csv_header());
    CHECK(sc_rigsweep_csv_parse(bad, strlen(bad), "bad.csv", &back, &nback, &complete, &err) == SC_ERR_FORMAT,
          "nan accepted");
    CHECK_CONTAINS(err.message, "bad.csv: line 2: achieved_hz 'nan' is not a number");
    CHECK(sc_rigsweep_csv_parse("step,commanded_hz\n", 18, "old.csv", &back, &nback, &complete, &err) == SC_ERR_FORMAT,
          "an older layout accepted");
    CHECK_CONTAINS(err.message, "old.csv: a sweep CSV of another layout");
    return test_report("test_rig_sweep");
}
