/* Report writers: JSON round trip (schema, contract fields, null + reason for n/a, never
 * NaN), CSV layout, text report contents. */
#define _XOPEN_SOURCE 700
#include <spincam/report.h>
#include <spincam/fileio.h>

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
    CHECK(sc_report_write_json(path, e, 2, &err) == SC_OK, "%s", err.message);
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
    CHECK(sc_report_write_json("/nonexistent-dir/x.json", e, 2, &err) != SC_OK, "write to a missing dir");
}

static void test_csv(const sc_report_entry *e, const char *dir)
{
    char path[512];
    snprintf(path, sizeof path, "%s/report.csv", dir);
    sc_error err;
    CHECK(sc_report_write_csv(path, e, 2, &err) == SC_OK, "%s", err.message);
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
                          "min / mean / max", "no flicker", "ieee1789", NULL};
    for (int i = 0; must[i]; i++)
        CHECK_CONTAINS(buf, must[i]);
    CHECK(!strstr(buf, "nan"), "nan in text report");
}

int main(void)
{
    char dir[] = "/tmp/spincam-report-XXXXXX";
    CHECK(mkdtemp(dir) != NULL, "mkdtemp");
    sc_flicker_report r[2];
    make_reports(r);
    sc_report_entry e[2] = {{"a.tif", 0, &r[0]}, {"b.tif", 0, &r[1]}};
    test_json(e, dir);
    test_csv(e, dir);
    test_text(e, dir);
    char cmd[600];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", dir);
    CHECK(system(cmd) == 0, "cleanup");
    sc_flicker_report_free(&r[0]);
    sc_flicker_report_free(&r[1]);
    return test_report("test_flicker_report");
}
