/* Report writers: JSON round trip (schema, contract fields, null + reason for n/a, never
 * NaN), CSV layout, text report contents. */
#define _XOPEN_SOURCE 700
#include <spincam/report.h>
#include <spincam/digest.h>
#include <spincam/fileio.h>

#include <math.h>
#include <stdlib.h>

#include "flicker_synth.h"
#include "testutil.h"

static void make_reports(sc_flicker_report r[2])
{
    sc_error err;
    double p[3] = {0.3, 120, 0};
    sc_signal s;
    synth_make(&s, 1000, 20000, wave_sine, p, 0, NULL);
    s.x = 10.5;
    s.y = 20.25;
    CHECK(sc_flicker_analyze(NULL, &s, "tv", NULL, &r[0], &err) == SC_OK, "%s", err.message);
    synth_free(&s);
    double q[3] = {0, 100, 0};
    synth_make(&s, 1000, 20000, wave_sine, q, 0, NULL); /* DC: no flicker */
    CHECK(sc_flicker_analyze(NULL, &s, "direct", NULL, &r[1], &err) == SC_OK, "%s", err.message);
    synth_free(&s);
}

static void test_json(const sc_report_entry *e, const char *dir)
{
    char path[512];
    snprintf(path, sizeof path, "%s/report.json", dir);
    sc_error err;
    CHECK(sc_report_write_json(path, NULL, e, 2, &err) == SC_OK, "%s", err.message);
    char *text = NULL;
    size_t size = 0;
    CHECK(sc_file_read_all(path, 1 << 24, &text, &size, &err) == SC_OK, "%s", err.message);
    if (!text)
        return;
    CHECK(!strstr(text, "nan") && !strstr(text, "NaN") && !strstr(text, "inf"), "NaN/inf in JSON");
    cJSON *root = cJSON_Parse(text);
    CHECK(root != NULL, "JSON does not parse");
    cJSON *schema = cJSON_GetObjectItem(root, "schema");
    CHECK(cJSON_IsString(schema) && !strcmp(schema->valuestring, SC_REPORT_SCHEMA), "schema");
    cJSON *src = cJSON_GetObjectItem(root, "sources");
    CHECK(cJSON_GetArraySize(src) == 2, "two sources");
    cJSON *a = cJSON_GetArrayItem(src, 0), *b = cJSON_GetArrayItem(src, 1);
    const char *contract[] = {"x", "y", "sample_rate_hz", "sweep_deg", "fundamental_hz", "percent_flicker",
                              "flicker_index", "resolvable_hz", "ieee1789", NULL};
    for (int i = 0; contract[i]; i++)
        CHECK(cJSON_GetObjectItem(a, contract[i]) && cJSON_GetObjectItem(b, contract[i]),
              "missing %s", contract[i]);
    CHECK_NEAR(cJSON_GetObjectItem(a, "x")->valuedouble, 10.5, 0, "x");
    CHECK_NEAR(cJSON_GetObjectItem(a, "fundamental_hz")->valuedouble, 120, 1e-6, "fundamental_hz");
    CHECK_NEAR(cJSON_GetObjectItem(a, "percent_flicker")->valuedouble, 30, 0.05, "percent_flicker");
    CHECK(!strcmp(cJSON_GetObjectItem(a, "ieee1789")->valuestring, "high risk"), "verdict");
    CHECK(cJSON_IsArray(cJSON_GetObjectItem(a, "harmonics")), "harmonics array");
    CHECK(cJSON_GetArraySize(cJSON_GetObjectItem(a, "ja10")) == SC_JA10_BANDS, "ja10 bands");
    CHECK(cJSON_IsNull(cJSON_GetObjectItem(a, "pstlm")), "pstlm not null");
    CHECK(cJSON_IsString(cJSON_GetObjectItem(a, "pstlm_na")), "pstlm_na");
    CHECK(cJSON_IsObject(cJSON_GetObjectItem(a, "solver")), "solver object");
    /* The DC source: null fundamental, n/a reasons, verdict n/a. */
    CHECK(cJSON_IsNull(cJSON_GetObjectItem(b, "fundamental_hz")), "DC fundamental not null");
    CHECK(cJSON_IsFalse(cJSON_GetObjectItem(b, "flicker_detected")), "DC detected");
    CHECK(cJSON_IsNull(cJSON_GetObjectItem(b, "flicker_index")), "DC FI not null");
    cJSON *why = cJSON_GetObjectItem(b, "flicker_index_na");
    CHECK(cJSON_IsString(why) && strstr(why->valuestring, "no flicker"), "DC FI reason");
    CHECK(!strcmp(cJSON_GetObjectItem(b, "ieee1789")->valuestring, "n/a"), "DC verdict");
    CHECK(cJSON_GetObjectItem(b, "percent_flicker")->valuedouble < 1, "DC percent flicker");
    cJSON_Delete(root);
    free(text);
    CHECK(sc_report_write_json("/nonexistent-dir/x.json", NULL, e, 2, &err) != SC_OK, "write to a missing dir");
}

static void test_series(const sc_report_entry *e, const char *dir)
{
    char path[512];
    snprintf(path, sizeof path, "%s/series.csv", dir);
    sc_error err;
    CHECK(sc_report_write_series(path, e, 2, &err) == SC_OK, "%s", err.message);
    FILE *fp = fopen(path, "r");
    CHECK(fp != NULL, "CSV missing");
    if (!fp)
        return;
    char line[256];
    size_t rows = 0, signal = 0, spectrum = 0;
    CHECK(fgets(line, sizeof line, fp) && !strcmp(line, "frame,source,series,index,x,y\n"), "header");
    while (fgets(line, sizeof line, fp)) {
        rows++;
        signal += strstr(line, ",signal,") != NULL;
        spectrum += strstr(line, ",spectrum,") != NULL;
    }
    fclose(fp);
    size_t want_spec = e[0].report->spectrum_bins + e[1].report->spectrum_bins;
    CHECK(signal == 2000, "signal rows %zu", signal);
    CHECK(spectrum == want_spec, "spectrum rows %zu, want %zu", spectrum, want_spec);
    CHECK(rows == signal + spectrum, "other rows");
}

/* Splits one CSV line (no quoted commas in these rows) into at most max cells. */
static size_t split(char *line, char **cells, size_t max)
{
    size_t n = 0;
    line[strcspn(line, "\r\n")] = 0;
    for (char *p = line; n < max;) {
        cells[n++] = p;
        char *c = strchr(p, ',');
        if (!c)
            break;
        *c = 0;
        p = c + 1;
    }
    return n;
}

/* --csv: the header is the JSON keys, each row's cells the JSON values (empty = null). */
static void test_metrics_table(const sc_report_entry *e, const char *dir)
{
    char path[512], jpath[512];
    snprintf(path, sizeof path, "%s/metrics.csv", dir);
    snprintf(jpath, sizeof jpath, "%s/metrics.json", dir);
    sc_error err;
    CHECK(sc_report_write_csv(path, e, 2, &err) == SC_OK, "%s", err.message);
    CHECK(sc_report_write_json(jpath, NULL, e, 2, &err) == SC_OK, "%s", err.message);
    char *text = NULL, *json = NULL;
    size_t size;
    CHECK(sc_file_read_all(path, 1 << 20, &text, &size, &err) == SC_OK, "%s", err.message);
    CHECK(sc_file_read_all(jpath, 1 << 24, &json, &size, &err) == SC_OK, "%s", err.message);
    if (!text || !json)
        return;
    cJSON *root = cJSON_Parse(json);
    cJSON *src = cJSON_GetObjectItem(root, "sources");
    char *lines[4] = {0};
    size_t nl = 0;
    for (char *p = strtok(text, "\n"); p && nl < 4; p = strtok(NULL, "\n"))
        lines[nl++] = p;
    CHECK(nl == 3, "header and two rows, got %zu lines", nl);
    char *head[64], *row[64];
    size_t nh = split(lines[0], head, 64);
    const char *const *cols = sc_report_csv_columns();
    size_t nc = 0;
    while (cols[nc])
        nc++;
    CHECK(nh == nc && nc >= 20, "header has %zu columns, the table %zu", nh, nc);
    for (size_t k = 0; k < 2 && k + 1 < nl; k++) {
        cJSON *o = cJSON_GetArrayItem(src, (int)k);
        size_t nr = split(lines[k + 1], row, 64);
        CHECK(nr == nh, "row %zu has %zu cells", k, nr);
        for (size_t c = 0; c < nh && c < nr; c++) {
            const cJSON *v = cJSON_GetObjectItem(o, head[c]);
            CHECK(v != NULL, "column %s is not a JSON key", head[c]);
            if (!v)
                continue;
            if (cJSON_IsNull(v))
                CHECK(row[c][0] == 0, "%s: null in JSON, '%s' in CSV", head[c], row[c]);
            else if (cJSON_IsNumber(v))
                CHECK(fabs(strtod(row[c], NULL) - v->valuedouble) <= 1e-8 * fabs(v->valuedouble) + 1e-12,
                      "%s row %zu: %s vs %.17g", head[c], k, row[c], v->valuedouble);
            else if (cJSON_IsBool(v))
                CHECK(!strcmp(row[c], cJSON_IsTrue(v) ? "true" : "false"), "%s: %s", head[c], row[c]);
            else if (cJSON_IsString(v))
                CHECK(!strcmp(row[c], v->valuestring), "%s: '%s' vs '%s'", head[c], row[c], v->valuestring);
        }
    }
    /* One unit convention: no fraction hides under a bare name. */
    cJSON *a = cJSON_GetArrayItem(src, 0);
    CHECK(cJSON_GetObjectItem(a, "duty_cycle_percent") && !cJSON_GetObjectItem(a, "duty_cycle"),
          "duty cycle key");
    CHECK_NEAR(cJSON_GetObjectItem(a, "resolvable_tolerance_percent")->valuedouble, 10, 1e-12, "tolerance %%");
    cJSON_Delete(root);
    free(text);
    free(json);
}

/* The run object: rig settings with their origins, the calibration's SHA-256. */
static void test_run(const sc_report_entry *e, const char *dir)
{
    char path[512], cal[512];
    snprintf(path, sizeof path, "%s/run.json", dir);
    snprintf(cal, sizeof cal, "%s/abc.json", dir);
    FILE *fp = fopen(cal, "w");
    fputs("abc", fp);
    fclose(fp);
    sc_report_run run;
    memset(&run, 0, sizeof run);
    run.command = "flicker";
    run.version = "9.9";
    run.rpm = 15000;
    run.rpm_origin = SC_ORIGIN_CALIBRATION;
    run.direction = -1;
    run.direction_origin = SC_ORIGIN_OPTION;
    run.exposure_s = 0.95e-3;
    run.exposure_origin = SC_ORIGIN_EXIF;
    run.calibration_file = cal;
    run.method = "tv";
    sc_error err;
    CHECK(sc_file_sha256(cal, run.calibration_sha256, &err) == SC_OK, "%s", err.message);
    /* FIPS 180-2's first example. */
    CHECK(!strcmp(run.calibration_sha256, "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"),
          "sha256(abc) = %s", run.calibration_sha256);
    CHECK(sc_file_sha256("/nonexistent/x", run.calibration_sha256 + 0 * 0, &err) == SC_ERR_IO &&
          strstr(err.message, "/nonexistent/x"), "missing file named");
    CHECK(sc_file_sha256(cal, run.calibration_sha256, &err) == SC_OK, "%s", err.message);
    setenv("SOURCE_DATE_EPOCH", "1700000000", 1);
    sc_report_run_stamp(&run);
    CHECK(!strcmp(run.timestamp_utc, "2023-11-14T22:13:20Z"), "stamp %s", run.timestamp_utc);
    CHECK(sc_report_write_json(path, &run, e, 2, &err) == SC_OK, "%s", err.message);
    char *text = NULL;
    size_t size;
    CHECK(sc_file_read_all(path, 1 << 24, &text, &size, &err) == SC_OK, "%s", err.message);
    cJSON *root = text ? cJSON_Parse(text) : NULL;
    cJSON *r = cJSON_GetObjectItem(root, "run");
    CHECK(cJSON_IsObject(r), "run object");
    CHECK(!strcmp(cJSON_GetObjectItem(r, "direction")->valuestring, "cw"), "direction");
    CHECK(!strcmp(cJSON_GetObjectItem(r, "rpm_origin")->valuestring, "calibration"), "rpm origin");
    CHECK(!strcmp(cJSON_GetObjectItem(r, "exposure_origin")->valuestring, "exif"), "exposure origin");
    CHECK_NEAR(cJSON_GetObjectItem(r, "rpm")->valuedouble, 15000, 0, "rpm");
    cJSON *c = cJSON_GetObjectItem(r, "calibration");
    CHECK(!strcmp(cJSON_GetObjectItem(c, "sha256")->valuestring, run.calibration_sha256), "sha in JSON");
    CHECK(cJSON_IsObject(cJSON_GetObjectItem(r, "options")), "options");
    cJSON_Delete(root);
    free(text);
}

static void test_text(const sc_report_entry *e, const char *dir)
{
    char path[512];
    snprintf(path, sizeof path, "%s/report.txt", dir);
    FILE *fp = fopen(path, "w+");
    sc_error err;
    CHECK(sc_report_text(fp, &e[0], &err) == SC_OK, "%s", err.message);
    CHECK(sc_report_text(fp, &e[1], &err) == SC_OK, "%s", err.message);
    CHECK(sc_report_summary(fp, e, 2, &err) == SC_OK, "%s", err.message);
    rewind(fp);
    static char buf[1 << 16];
    size_t got = fread(buf, 1, sizeof buf - 1, fp);
    buf[got] = 0;
    fclose(fp);
    const char *must[] = {"sample rate", "exposure", "sweep", "samples", "resolvable limit",
                          "fundamental", "120.000000 Hz", "periods captured", "harmonics",
                          "percent flicker", "flicker index", "IEEE 1789-2015", "high risk",
                          "SVM", "PstLM", "n/a: needs a record of >= 20 s", "JA10", "duty cycle",
                          "min / mean / max", "no flicker", "ieee1789", "percent_flicker",
                          "flicker_index", "fundamental_hz", NULL};
    for (int i = 0; must[i]; i++)
        CHECK_CONTAINS(buf, must[i]);
    CHECK(!strstr(buf, "nan"), "nan in text report");
}

/* A refused source (report NULL) is in the text, JSON and CSV reports: where it is and
 * why, nothing measured; an analysed source's "refused" is null (an empty CSV cell). */
static void test_refused(const sc_report_entry *analysed, const char *dir)
{
    const char *why = "source (7.0, 8.0): its lobe arcs lie on other sources' light: 21 % clear";
    sc_report_entry e[2] = {*analysed, {"a.tif", 1, NULL, NULL, why, 7.0, 8.0}};
    char path[512], jpath[512], tpath[512];
    snprintf(path, sizeof path, "%s/refused.csv", dir);
    snprintf(jpath, sizeof jpath, "%s/refused.json", dir);
    snprintf(tpath, sizeof tpath, "%s/refused.txt", dir);
    sc_error err;
    CHECK(sc_report_write_csv(path, e, 2, &err) == SC_OK, "%s", err.message);
    CHECK(sc_report_write_json(jpath, NULL, e, 2, &err) == SC_OK, "%s", err.message);
    FILE *fp = fopen(tpath, "w");
    CHECK(fp != NULL, "%s", tpath);
    if (!fp)
        return;
    CHECK(sc_report_text(fp, &e[1], &err) == SC_OK, "%s", err.message);
    CHECK(sc_report_summary(fp, e, 2, &err) == SC_OK, "%s", err.message);
    fclose(fp);
    char *csv = NULL, *json = NULL, *text = NULL;
    size_t size;
    CHECK(sc_file_read_all(path, 1 << 20, &csv, &size, &err) == SC_OK, "%s", err.message);
    CHECK(sc_file_read_all(jpath, 1 << 20, &json, &size, &err) == SC_OK, "%s", err.message);
    CHECK(sc_file_read_all(tpath, 1 << 20, &text, &size, &err) == SC_OK, "%s", err.message);
    if (!csv || !json || !text)
        return;
    CHECK_CONTAINS(text, "a.tif, source 1 at (7.00, 8.00)");
    CHECK_CONTAINS(text, why);
    CHECK(strstr(text, "refused") && !strstr(text, "nan"), "text: %s", text);
    cJSON *root = cJSON_Parse(json);
    cJSON *src = cJSON_GetObjectItem(root, "sources");
    cJSON *a = cJSON_GetArrayItem(src, 0), *b = cJSON_GetArrayItem(src, 1);
    CHECK(a && cJSON_IsNull(cJSON_GetObjectItem(a, "refused")), "analysed source: refused is not null");
    const cJSON *rj = b ? cJSON_GetObjectItem(b, "refused") : NULL;
    CHECK(rj && cJSON_IsString(rj) && !strcmp(rj->valuestring, why), "refused source: no reason in the JSON");
    CHECK(b && cJSON_GetObjectItem(b, "x")->valuedouble == 7.0 && cJSON_GetObjectItem(b, "y")->valuedouble == 8.0,
          "refused source: position");
    CHECK(b && !cJSON_GetObjectItem(b, "fundamental_hz"), "refused source: a metric in the JSON");
    cJSON_Delete(root);
    /* the CSV's last column is the reason, the metrics' cells empty */
    char *row = strchr(csv, '\n');
    row = row ? strchr(row + 1, '\n') : NULL;
    CHECK(row != NULL, "CSV: no second row");
    if (row) {
        char want[256];
        snprintf(want, sizeof want, "a.tif,1,7,8,,,,,,,,,,,,,,,,,,,,,,,,,,\"%s\"\n", why); /* quoted: a comma */
        CHECK(!strcmp(row + 1, want), "CSV refused row '%s', want '%s'", row + 1, want);
    }
    free(csv);
    free(json);
    free(text);
}

int main(void)
{
    char dir[] = "/tmp/spincam-report-XXXXXX";
    CHECK(mkdtemp(dir) != NULL, "mkdtemp");
    sc_flicker_report r[2];
    make_reports(r);
    sc_report_entry e[2] = {{"a.tif", 0, &r[0], SC_ORIGIN_OPTION, NULL, 0, 0}, {"b.tif", 0, &r[1], SC_ORIGIN_EXIF, NULL, 0, 0}};
    test_json(e, dir);
    test_series(e, dir);
    test_metrics_table(e, dir);
    test_run(e, dir);
    test_text(e, dir);
    test_refused(&e[0], dir);
    char cmd[600];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", dir);
    CHECK(system(cmd) == 0, "cleanup");
    sc_flicker_report_free(&r[0]);
    sc_flicker_report_free(&r[1]);
    return test_report("test_flicker_report");
}
