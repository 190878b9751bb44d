/* JSON helpers: syntax errors with line:column, unknown and duplicate keys, missing and
 * mistyped fields, ranges, quantities with units, enums, nested paths, atomic writes.
 * A small scene-like reader exercises the getters the way the real readers will. */
#include <spincam/json.h>

#include <dirent.h>
#include <spincam/fileio.h>
#include <unistd.h>
#include "testutil.h"

static char dir[64];

static const char *tmp_path(const char *name)
{
    static char buf[256];
    snprintf(buf, sizeof buf, "%s/%s", dir, name);
    return buf;
}

static const char *put(const char *name, const char *text)
{
    const char *p = tmp_path(name);
    FILE *fp = fopen(p, "wb");
    CHECK(fp && fputs(text, fp) >= 0 && fclose(fp) == 0, "cannot write %s", p);
    return p;
}

typedef struct mini_scene {
    double exposure_s;
    size_t nsources;
    double duty[4], freq_hz[4], pos[4][2];
    int shape[4];
    int verbose;
} mini_scene;

static const char *const shapes[] = { "sine", "square", "triangle", NULL };

/* Reads {"schema", "exposure", "verbose"?, "sources": [{"position", "waveform":
 * {"shape", "frequency", "duty"?}}]}. */
static sc_status read_scene(const char *path, mini_scene *s, sc_error *err)
{
    static const char *const top_keys[] = { "schema", "exposure", "verbose", "sources", NULL };
    static const char *const src_keys[] = { "position", "waveform", NULL };
    static const char *const wave_keys[] = { "shape", "frequency", "duty", NULL };
    memset(s, 0, sizeof *s);
    cJSON *doc = NULL;
    sc_status st = sc_json_read_file(path, &doc, err);
    if (st)
        return st;
    sc_json_field root, f, arr;
    sc_json_root(&root, path, doc);
    size_t schema = 0;
    if ((st = sc_json_check_object(&root, top_keys, err)) || (st = sc_json_member(&root, "schema", 1, &f, err)) ||
        (st = sc_json_size(&f, 10, &schema, err)) || (st = sc_json_member(&root, "exposure", 1, &f, err)) ||
        (st = sc_json_quantity(&f, SC_UNIT_TIME, SC_POSITIVE, &s->exposure_s, err)) ||
        (st = sc_json_opt_bool(&root, "verbose", &s->verbose, err)) ||
        (st = sc_json_member(&root, "sources", 1, &arr, err)) || (st = sc_json_array(&arr, &s->nsources, err)))
        goto done;
    if (s->nsources > 4) {
        st = sc_error_set(err, SC_ERR_LIMIT, "too many sources");
        goto done;
    }
    size_t i = 0;
    const cJSON *node_i;
    cJSON_ArrayForEach(node_i, arr.node) {
        sc_json_field src, wave;
        sc_json_element(&arr, i, node_i, &src);
        s->duty[i] = 0.5;
        if ((st = sc_json_check_object(&src, src_keys, err)) || (st = sc_json_member(&src, "position", 1, &f, err)) ||
            (st = sc_json_numbers(&f, 2, s->pos[i], err)) || (st = sc_json_member(&src, "waveform", 1, &wave, err)) ||
            (st = sc_json_check_object(&wave, wave_keys, err)) || (st = sc_json_member(&wave, "shape", 1, &f, err)) ||
            (st = sc_json_enum(&f, shapes, &s->shape[i], err)) ||
            (st = sc_json_member(&wave, "frequency", 1, &f, err)) ||
            (st = sc_json_quantity(&f, SC_UNIT_FREQUENCY, SC_POSITIVE, &s->freq_hz[i], err)) ||
            (st = sc_json_opt_number_in(&wave, "duty", 0, 1, 1, 0, &s->duty[i], err)))
            break;
        i++;
    }
done:
    cJSON_Delete(doc);
    return st;
}

static const char *good =
    "{\n"
    "  \"schema\": 1,\n"
    "  \"exposure\": \"0.95ms\",\n"
    "  \"sources\": [\n"
    "    {\"position\": [10, 20.5], \"waveform\": {\"shape\": \"sine\", \"frequency\": 120}},\n"
    "    {\"position\": [-3, 4], \"waveform\": {\"shape\": \"square\", \"frequency\": \"1.5kHz\", \"duty\": 0.25}}\n"
    "  ]\n"
    "}\n";

/* The good scene with one substring replaced. */
static const char *variant(const char *name, const char *from, const char *to)
{
    static char text[4096];
    const char *at = strstr(good, from);
    CHECK(at != NULL, "test bug: '%s' not in the scene", from);
    if (!at)
        return put(name, good);
    snprintf(text, sizeof text, "%.*s%s%s", (int)(at - good), good, to, at + strlen(from));
    return put(name, text);
}

/* Reading path must fail with status want and a message holding each of the texts. */
static void refused(const char *path, sc_status want, const char *text, const char *text2)
{
    mini_scene s;
    sc_error err;
    sc_status st = read_scene(path, &s, &err);
    CHECK(st == want, "%s: status %s, want %s (%s)", path, sc_status_string(st), sc_status_string(want),
          st ? err.message : "accepted");
    if (st) {
        CHECK(strncmp(err.message, path, strlen(path)) == 0, "message does not start with the file: '%s'",
              err.message);
        CHECK_CONTAINS(err.message, text);
        if (text2)
            CHECK_CONTAINS(err.message, text2);
        if (getenv("SHOW_MESSAGES"))
            fprintf(stderr, "  %s\n", err.message);
    }
}

static void accepted(void)
{
    mini_scene s;
    sc_error err;
    sc_status st = read_scene(put("good.json", good), &s, &err);
    CHECK(st == SC_OK, "good scene refused: %s", err.message);
    if (st)
        return;
    CHECK_NEAR(s.exposure_s, 0.95e-3, 1e-15, "exposure from '0.95ms'");
    CHECK(s.nsources == 2, "%zu sources", s.nsources);
    CHECK_NEAR(s.freq_hz[0], 120, 0, "plain-number frequency");
    CHECK_NEAR(s.freq_hz[1], 1500, 1e-9, "'1.5kHz'");
    CHECK_NEAR(s.duty[0], 0.5, 0, "absent optional duty keeps the default");
    CHECK_NEAR(s.duty[1], 0.25, 0, "duty");
    CHECK(s.shape[0] == 0 && s.shape[1] == 1, "shapes %d %d", s.shape[0], s.shape[1]);
    CHECK_NEAR(s.pos[0][1], 20.5, 0, "position y");
    CHECK_NEAR(s.pos[1][0], -3, 0, "position x");
    CHECK(s.verbose == 0, "absent optional bool changed");
    /* Closed range ends are accepted, plain-number exposure is taken in seconds. */
    CHECK(read_scene(variant("duty1.json", "\"duty\": 0.25", "\"duty\": 1"), &s, &err) == SC_OK, "%s", err.message);
    CHECK_NEAR(s.duty[1], 1, 0, "duty at the closed end");
    CHECK(read_scene(variant("plain.json", "\"0.95ms\"", "0.00095"), &s, &err) == SC_OK, "%s", err.message);
    CHECK_NEAR(s.exposure_s, 0.00095, 0, "plain exposure");
    CHECK(read_scene(variant("bool.json", "\"schema\": 1,", "\"schema\": 1, \"verbose\": true,"), &s, &err) == SC_OK,
          "%s", err.message);
    CHECK(s.verbose == 1, "verbose");
}

static void syntax_errors(void)
{
    /* Missing comma at the end of line 3: the error is where the next key starts. */
    refused(put("comma.json", "{\n  \"a\": 1,\n  \"b\": 2\n  \"c\": 3\n}\n"), SC_ERR_FORMAT, "comma.json:4:3: invalid JSON near '\"c\": 3'", NULL);
    refused(put("garbage.json", "{\"schema\": 1} x\n"), SC_ERR_FORMAT, "garbage.json:1:15: invalid JSON near 'x'", NULL);
    refused(put("open.json", "{\"schema\": 1,\n \"sources\": [1, 2"), SC_ERR_FORMAT, "open.json:2:", "unexpected end of file");
    refused(put("empty.json", "  \n"), SC_ERR_FORMAT, "the file is empty", NULL);
    refused(put("word.json", "{\n\t\"schema\": tru\n}"), SC_ERR_FORMAT, "word.json:2:", "invalid JSON");
    /* Columns count characters, not bytes: "é" is one. */
    refused(put("utf8.json", "{\"\xc3\xa9\": 1 2}"), SC_ERR_FORMAT, "utf8.json:1:9:", NULL);
    refused(tmp_path("missing.json"), SC_ERR_IO, "missing.json: cannot open", NULL);
}

static void field_errors(void)
{
    refused(variant("typo.json", "\"waveform\": {\"shape\": \"square\"", "\"wavefrom\": {\"shape\": \"square\""),
            SC_ERR_INVALID, "typo.json: sources[1].wavefrom: unknown key (did you mean 'waveform'?)", NULL);
    refused(variant("alien.json", "\"schema\": 1,", "\"schema\": 1, \"zzzzzzzz\": 0,"), SC_ERR_INVALID,
            "alien.json: zzzzzzzz: unknown key (expected one of 'schema', 'exposure', 'verbose', 'sources')", NULL);
    refused(variant("nopos.json", "\"position\": [-3, 4], ", ""), SC_ERR_INVALID,
            "nopos.json: sources[1].position: missing", NULL);
    refused(variant("noexp.json", "\"exposure\": \"0.95ms\",", ""), SC_ERR_INVALID, "noexp.json: exposure: missing",
            NULL);
    refused(variant("type.json", "\"0.95ms\"", "true"), SC_ERR_INVALID,
            "type.json: exposure: must be a number or a string with a unit (s, ms, us", "(got true/false)");
    refused(variant("arr.json", "\"sources\": [", "\"sources\": {\"x\": ["), SC_ERR_FORMAT, "arr.json:", NULL);
    refused(put("notobj.json", "[1, 2]"), SC_ERR_INVALID, "notobj.json: top level: must be an object (got an array)",
            NULL);
    refused(variant("srcobj.json", "\"sources\": [", "\"x\": ["), SC_ERR_INVALID, "srcobj.json: x: unknown key", NULL);
    refused(variant("duty.json", "\"duty\": 0.25", "\"duty\": 1.5"), SC_ERR_INVALID,
            "duty.json: sources[1].waveform.duty: must be in (0,1] (got 1.5)", NULL);
    refused(variant("duty0.json", "\"duty\": 0.25", "\"duty\": 0"), SC_ERR_INVALID,
            "sources[1].waveform.duty: must be in (0,1] (got 0)", NULL);
    refused(variant("dutystr.json", "\"duty\": 0.25", "\"duty\": \"half\""), SC_ERR_INVALID,
            "sources[1].waveform.duty: must be a number (got a string)", NULL);
    refused(variant("unit.json", "\"1.5kHz\"", "\"1.5parsec\""), SC_ERR_INVALID,
            "unit.json: sources[1].waveform.frequency: '1.5parsec': unknown unit 'parsec'", NULL);
    refused(variant("neg.json", "\"frequency\": 120", "\"frequency\": -120"), SC_ERR_INVALID,
            "sources[0].waveform.frequency: must be greater than zero (got -120)", NULL);
    refused(variant("negstr.json", "\"0.95ms\"", "\"-0.95ms\""), SC_ERR_INVALID, "exposure: '-0.95ms': must be greater than zero", NULL);
    refused(variant("shape.json", "\"square\"", "\"squar\""), SC_ERR_INVALID,
            "sources[1].waveform.shape: must be one of 'sine', 'square', 'triangle' (got 'squar'; did you mean 'square'?)",
            NULL);
    refused(variant("shape2.json", "\"square\"", "\"blob\""), SC_ERR_INVALID,
            "must be one of 'sine', 'square', 'triangle' (got 'blob')", NULL);
    refused(variant("pos3.json", "[-3, 4]", "[-3, 4, 5]"), SC_ERR_INVALID,
            "sources[1].position: must be an array of 2 numbers (got 3 elements)", NULL);
    refused(variant("posstr.json", "[-3, 4]", "[-3, \"4\"]"), SC_ERR_INVALID,
            "sources[1].position[1]: must be a number (got a string)", NULL);
    refused(variant("schema.json", "\"schema\": 1", "\"schema\": 1.5"), SC_ERR_INVALID,
            "schema: must be a whole number in [0,10] (got 1.5)", NULL);
    refused(variant("schema2.json", "\"schema\": 1", "\"schema\": 11"), SC_ERR_INVALID,
            "schema: must be a whole number in [0,10] (got 11)", NULL);
    refused(variant("big.json", "\"frequency\": 120", "\"frequency\": 1e999"), SC_ERR_INVALID,
            "sources[0].waveform.frequency: number is out of range", NULL);
    refused(variant("verb.json", "\"schema\": 1,", "\"schema\": 1, \"verbose\": 1,"), SC_ERR_INVALID,
            "verbose: must be true or false (got a number)", NULL);
    refused(variant("dup.json", "\"duty\": 0.25", "\"duty\": 0.25, \"duty\": 0.75"), SC_ERR_FORMAT,
            "dup.json: sources[1].waveform.duty: duplicate key", NULL);
    refused(variant("dup2.json", "\"schema\": 1,", "\"schema\": 1, \"schema\": 2,"), SC_ERR_FORMAT,
            "dup2.json: schema: duplicate key", NULL);
}

static void ranges(void)
{
    /* Open and closed ends, one-sided ranges, through a parsed number. */
    cJSON *n = cJSON_CreateNumber(0);
    sc_json_field f;
    sc_json_root(&f, "r.json", n);
    snprintf(f.path, sizeof f.path, "x");
    double v = -1;
    sc_error err;
    CHECK(sc_json_number_in(&f, 0, 0, 1, 0, &v, &err) == SC_OK && v == 0, "0 in [0,1]");
    CHECK(sc_json_number_in(&f, 0, 1, 1, 1, &v, &err) == SC_ERR_INVALID, "0 in (0,1)");
    CHECK_CONTAINS(err.message, "r.json: x: must be in (0,1) (got 0)");
    CHECK(sc_json_number_in(&f, 0, 1, INFINITY, 0, &v, &err) == SC_ERR_INVALID, "0 > 0");
    CHECK_CONTAINS(err.message, "x: must be > 0 (got 0)");
    cJSON_SetNumberValue(n, 1);
    CHECK(sc_json_number_in(&f, 0, 1, 1, 1, &v, &err) == SC_ERR_INVALID, "1 in (0,1)");
    CHECK(sc_json_number_in(&f, -INFINITY, 0, 1, 1, &v, &err) == SC_ERR_INVALID, "1 < 1");
    CHECK_CONTAINS(err.message, "must be < 1 (got 1)");
    CHECK(sc_json_number_in(&f, -INFINITY, 0, 1, 0, &v, &err) == SC_OK && v == 1, "1 <= 1");
    cJSON_SetNumberValue(n, 0.5);
    CHECK(sc_json_number_in(&f, 0, 1, 1, 1, &v, &err) == SC_OK && v == 0.5, "0.5 in (0,1)");
    cJSON_Delete(n);
}

static int dir_entries(const char *d)
{
    DIR *dp = opendir(d);
    int count = 0;
    for (struct dirent *e; dp && (e = readdir(dp));)
        count += e->d_name[0] != '.';
    if (dp)
        closedir(dp);
    return count;
}

static void writing(void)
{
    cJSON *doc = cJSON_CreateObject();
    cJSON_AddStringToObject(doc, "schema", "spincam.test/1");
    sc_json_add_number(doc, "fundamental_hz", 119.875);
    sc_json_add_number(doc, "bad_hz", NAN);
    sc_json_add_number(doc, "tiny", 1e-300);
    const char *path = tmp_path("out.json");
    sc_error err;
    put("out.json", "old contents");
    CHECK(sc_json_write_file(path, doc, &err) == SC_OK, "%s", err.message);
    cJSON *back = NULL;
    CHECK(sc_json_read_file(path, &back, &err) == SC_OK, "%s", err.message);
    if (back) {
        const cJSON *hz = cJSON_GetObjectItemCaseSensitive(back, "fundamental_hz");
        CHECK(cJSON_IsNumber(hz) && hz->valuedouble == 119.875, "fundamental_hz did not round-trip");
        CHECK(cJSON_IsNull(cJSON_GetObjectItemCaseSensitive(back, "bad_hz")), "NaN not written as null");
        const cJSON *tiny = cJSON_GetObjectItemCaseSensitive(back, "tiny");
        CHECK(cJSON_IsNumber(tiny) && tiny->valuedouble == 1e-300, "1e-300 did not round-trip");
        const cJSON *schema = cJSON_GetObjectItemCaseSensitive(back, "schema");
        CHECK(cJSON_IsString(schema) && strcmp(schema->valuestring, "spincam.test/1") == 0, "schema");
        cJSON_Delete(back);
    }
    char *text = NULL;
    size_t size = 0;
    CHECK(sc_file_read_all(path, 1 << 20, &text, &size, &err) == SC_OK, "%s", err.message);
    CHECK(text && size > 2 && text[size - 1] == '\n' && strchr(text, '\n') < text + size - 1,
          "output is not pretty-printed with a final newline");
    free(text);

    int before = dir_entries(dir);
    char bad[256];
    snprintf(bad, sizeof bad, "%s/nowhere/out.json", dir);
    CHECK(sc_json_write_file(bad, doc, &err) == SC_ERR_IO, "write into a missing directory succeeded");
    CHECK_CONTAINS(err.message, bad);
    CHECK_CONTAINS(err.message, "No such file or directory");
    CHECK(dir_entries(dir) == before, "a failed write left a file behind");
    cJSON_Delete(doc);
}

static void remove_all(const char *d)
{
    DIR *dp = opendir(d);
    char p[512];
    for (struct dirent *e; dp && (e = readdir(dp));)
        if (e->d_name[0] != '.') {
            snprintf(p, sizeof p, "%s/%s", d, e->d_name);
            unlink(p);
        }
    if (dp)
        closedir(dp);
    rmdir(d);
}

int main(void)
{
    snprintf(dir, sizeof dir, "%s", "test_json.XXXXXX");
    if (!mkdtemp(dir)) {
        perror("mkdtemp");
        return 1;
    }
    accepted();
    syntax_errors();
    field_errors();
    ranges();
    writing();
    remove_all(dir);
    return test_report("test_json");
}
