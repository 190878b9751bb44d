/* calib.json and its kernel TIFFs. */
#include <spincam/consistency.h>
#include <spincam/fileio.h>
#include <spincam/json.h>
#include <spincam/psf.h>

#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define CALIB_SCHEMA "spincam-calibration/1"
/* Range checks on load. Levels (DN) are the image's own numbers: 16-bit cameras reach
 * 65535, float images any scale, but nothing real comes near a billion; a larger level
 * (noise_dn 1e30) is a damaged or hostile file, and would overflow float kernels. */
#define CALIB_MAX_DN 1e9
#define CALIB_MAX_SIDE ((size_t)1 << 20)
#define CALIB_MAX_PX ((double)CALIB_MAX_SIDE)

/* A kernel's fingerprint (64-bit FNV-1a over its size and its float32 samples' bit
 * patterns, least significant byte first whatever the host's order), recorded in the JSON
 * so that a JSON moved beside another calibration's kernels is refused instead of
 * silently read with them. */
/* calib.json's "colour_from", indexed by SC_COLOUR_* (absent: unknown) */
static const char *const colour_from_names[] = {"unknown", "optics", "second_orders", "first_orders",
                                                "cross_orders", NULL};

static unsigned long long fnv1a_word(unsigned long long h, uint64_t w, int bytes)
{
    for (int i = 0; i < bytes; i++)
        h = (h ^ ((w >> (8 * i)) & 0xff)) * 0x100000001b3ULL;
    return h;
}

static unsigned long long kernel_checksum(const sc_image *k)
{
    unsigned long long h = 0xcbf29ce484222325ULL;
    h = fnv1a_word(h, k->width, 8);
    h = fnv1a_word(h, k->height, 8);
    for (size_t i = 0; i < k->width * k->height; i++) {
        uint32_t bits;
        memcpy(&bits, &k->data[i], sizeof bits);
        h = fnv1a_word(h, bits, 4);
    }
    return h;
}

/* "dir/calib.json" + i -> "dir/calib.kernel<i>.tif" (full path) and its base name. */
static void kernel_path(const char *json_path, size_t i, char *full, size_t size, const char **base)
{
    size_t n = strlen(json_path);
    if (n > 5 && strcmp(json_path + n - 5, ".json") == 0)
        n -= 5;
    snprintf(full, size, "%.*s.kernel%zu.tif", (int)n, json_path, i);
    const char *slash = strrchr(full, '/');
    *base = slash ? slash + 1 : full;
}

/* The JSON and its kernels are one transaction: every file is written to its temporary
 * first, the kernels are renamed into place, and the JSON last, so a failure leaves the old
 * calibration whole (no orphan kernels, no old JSON beside new kernels) and an unusable
 * path (a directory) is refused before anything is written. */
sc_status sc_calibration_save(const sc_calibration *cal, const char *json_path, sc_error *err)
{
    if (sc_output_is_stdout(json_path))
        return sc_error_set(err, SC_ERR_INVALID, "-: the calibration's kernels are written beside its "
                            "JSON; give a file name");
    sc_atomic_file *outs = calloc(cal->count + 1, sizeof *outs);
    cJSON *root = cJSON_CreateObject();
    if (!outs || !root) {
        free(outs);
        cJSON_Delete(root);
        return sc_error_set(err, SC_ERR_NOMEM, "%s: out of memory", json_path);
    }
    sc_atomic_file *json_out = &outs[cal->count];
    sc_status st = sc_atomic_begin(json_out, json_path, SC_OUTPUT_TEXT, err);
    cJSON_AddStringToObject(root, "schema", CALIB_SCHEMA);
    sc_json_add_number(root, "image_width", (double)cal->image_width);
    sc_json_add_number(root, "image_height", (double)cal->image_height);
    sc_json_add_number(root, "saturation_dn", cal->saturation_dn);
    cJSON *srcs = cJSON_AddArrayToObject(root, "sources");
    char path[4096];
    for (size_t i = 0; i < cal->count && !st; i++) {
        const sc_psf *p = &cal->psfs[i];
        const char *base;
        kernel_path(json_path, i, path, sizeof path, &base);
        if ((st = sc_atomic_begin(&outs[i], path, SC_OUTPUT_BINARY, err)) ||
            (st = sc_image_write_to(&outs[i], &p->kernel, 1, SC_SAMPLE_FLOAT32, NULL, err)))
            break;
        cJSON *s = cJSON_CreateObject();
        sc_json_add_number(s, "x", p->x);
        sc_json_add_number(s, "y", p->y);
        sc_json_add_number(s, "background_dn", p->background_dn);
        sc_json_add_number(s, "noise_dn", p->noise_dn);
        sc_json_add_number(s, "dc_peak_dn", p->dc_peak_dn);
        cJSON_AddBoolToObject(s, "dc_saturated", p->dc_saturated);
        sc_json_add_number(s, "saturated_pixels", (double)p->saturated_pixels);
        sc_json_add_number(s, "period_deg", p->period_deg);
        cJSON *lobes = cJSON_AddArrayToObject(s, "lobes");
        for (size_t k = 0; k < p->lobe_count; k++) {
            cJSON *l = cJSON_CreateObject();
            sc_json_add_number(l, "angle_deg", p->lobe_angle_deg[k]);
            sc_json_add_number(l, "radius_px", p->lobe_radius_px[k]);
            cJSON_AddBoolToObject(l, "measured", p->lobe_measured[k]);
            cJSON_AddItemToArray(lobes, l);
        }
        sc_json_add_number(s, "r_min_px", p->r_min_px);
        sc_json_add_number(s, "r_max_px", p->r_max_px);
        sc_json_add_number(s, "angular_fwhm_deg", p->angular_fwhm_deg);
        sc_json_add_number(s, "lobe_snr", p->lobe_snr);
        sc_json_add_number(s, "sin_diffraction", p->sin_diffraction);
        sc_json_add_number(s, "wavelength_nm", p->wavelength_nm);
        sc_json_add_number(s, "cross_order_ratio", p->cross_order_ratio);
        sc_json_add_number(s, "second_order_ratio", p->second_order_ratio);
        if (p->colour_from > SC_COLOUR_UNKNOWN && p->colour_from <= SC_COLOUR_CROSS_ORDERS)
            cJSON_AddStringToObject(s, "colour_from", colour_from_names[p->colour_from]);
        /* absent: the order could not be looked for */
        if (p->orders_looked & 1)
            sc_json_add_number(s, "cross_order_snr", p->cross_order_snr);
        if (p->orders_looked & 2)
            sc_json_add_number(s, "second_order_snr", p->second_order_snr);
        sc_json_add_number(s, "first_order_ratio", p->first_order_ratio);
        if (p->kernel_model_noise > 0) /* absent: the kernel is the raw crop */
            sc_json_add_number(s, "kernel_model_noise", p->kernel_model_noise);
        cJSON_AddStringToObject(s, "kernel", base);
        char sum[32];
        snprintf(sum, sizeof sum, "fnv1a64:%016llx", kernel_checksum(&p->kernel));
        cJSON_AddStringToObject(s, "kernel_checksum", sum);
        sc_json_add_number(s, "kernel_cx", p->kernel_cx);
        sc_json_add_number(s, "kernel_cy", p->kernel_cy);
        cJSON_AddItemToArray(srcs, s);
    }
    const sc_rig_defaults *rig = &cal->rig;
    if (rig->rpm > 0 || rig->exposure_s > 0 || rig->direction) {
        cJSON *ro = cJSON_AddObjectToObject(root, "rig");
        if (ro && rig->rpm > 0)
            sc_json_add_number(ro, "rpm", rig->rpm);
        if (ro && rig->exposure_s > 0)
            sc_json_add_number(ro, "exposure_s", rig->exposure_s);
        if (ro && rig->direction)
            cJSON_AddStringToObject(ro, "direction", rig->direction < 0 ? "cw" : "ccw");
    }
    cJSON *notes = cJSON_AddArrayToObject(root, "notes");
    for (size_t i = 0; i < cal->notes.count; i++)
        cJSON_AddItemToArray(notes, cJSON_CreateString(cal->notes.items[i]));
    if (!st)
        st = sc_json_write_to(json_out, root, err);
    cJSON_Delete(root);
    if (!st)
        st = sc_atomic_commit_all(outs, cal->count + 1, err);
    else
        for (size_t i = 0; i <= cal->count; i++)
            sc_atomic_abort(&outs[i]);
    free(outs);
    return st;
}

/* The kernel named in the JSON is a file beside it (what sc_calibration_save writes): a
 * bare name, resolved in the JSON's directory, its checksum (when recorded) matching. */
static sc_status load_kernel(const sc_json_field *f, const char *json_path, size_t index,
                             const sc_image_read_options *limits, sc_psf *p, sc_error *err)
{
    sc_json_field m;
    const char *kname, *sum = NULL;
    sc_status st;
    if ((st = sc_json_member(f, "kernel", 1, &m, err)) || (st = sc_json_string(&m, &kname, err)))
        return st;
    if (!kname[0] || strchr(kname, '/') || !strcmp(kname, ".") || !strcmp(kname, ".."))
        return sc_error_set(err, SC_ERR_INVALID, "%s: %s: '%s' is not a file name: a calibration's kernels "
                            "lie beside its JSON, named without a directory", json_path, m.path, kname);
    if ((st = sc_json_member(f, "kernel_checksum", 0, &m, err)) || (m.node && (st = sc_json_string(&m, &sum, err))))
        return st;
    char path[4096];
    const char *slash = strrchr(json_path, '/');
    if (!slash)
        snprintf(path, sizeof path, "%s", kname);
    else
        snprintf(path, sizeof path, "%.*s/%s", (int)(slash - json_path), json_path, kname);
    if ((st = sc_image_read(path, limits, 0, &p->kernel, err))) {
        if (st == SC_ERR_IO)
            sc_error_prefix(err, "%s: sources[%zu]: its kernel must lie beside it (move or copy a calibration's "
                            "JSON and kernel TIFFs together)", json_path, index);
        return st;
    }
    if (sum) {
        char got[32];
        snprintf(got, sizeof got, "fnv1a64:%016llx", kernel_checksum(&p->kernel));
        if (strcmp(got, sum))
            return sc_error_set(err, SC_ERR_INVALID, "%s: sources[%zu]: %s is not the kernel this calibration was "
                                "written with (checksum %s, recorded %s): another calibration's kernel, or the "
                                "JSON moved without its own", json_path, index, path, got, sum);
    }
    return SC_OK;
}

static sc_status load_source(const sc_json_field *f, const char *json_path, size_t index,
                             const sc_image_read_options *limits, sc_psf *p, sc_error *err)
{
    static const char *const keys[] = {"x", "y", "background_dn", "noise_dn", "dc_peak_dn",
        "dc_saturated", "saturated_pixels", "period_deg", "lobes", "r_min_px", "r_max_px",
        "angular_fwhm_deg", "lobe_snr", "kernel", "kernel_checksum", "kernel_cx", "kernel_cy",
        "sin_diffraction", "wavelength_nm", "cross_order_ratio", "second_order_ratio", "colour_from", "cross_order_snr", "second_order_snr",
        "first_order_ratio", "kernel_model_noise", NULL};
    static const char *const lobe_keys[] = {"angle_deg", "radius_px", "measured", NULL};
    sc_status st;
    sc_json_field m;
    if ((st = sc_json_check_object(f, keys, err)))
        return st;
    /* Each number and the range a calibration can hold: positions within the largest
     * image (2^20 px a side), levels within CALIB_MAX_DN. Add new fields here. */
    struct { const char *key; double *dst; double lo, hi; } nums[] = {
        {"x", &p->x, -CALIB_MAX_PX, CALIB_MAX_PX}, {"y", &p->y, -CALIB_MAX_PX, CALIB_MAX_PX},
        {"background_dn", &p->background_dn, -CALIB_MAX_DN, CALIB_MAX_DN},
        {"noise_dn", &p->noise_dn, 0, CALIB_MAX_DN},
        {"dc_peak_dn", &p->dc_peak_dn, -CALIB_MAX_DN, CALIB_MAX_DN}, {"period_deg", &p->period_deg, 1, 360},
        {"r_min_px", &p->r_min_px, 0, CALIB_MAX_PX}, {"r_max_px", &p->r_max_px, 0, CALIB_MAX_PX},
        {"angular_fwhm_deg", &p->angular_fwhm_deg, 0, 360}, {"lobe_snr", &p->lobe_snr, 0, 1e12},
        {"kernel_cx", &p->kernel_cx, -CALIB_MAX_PX, CALIB_MAX_PX},
        {"kernel_cy", &p->kernel_cy, -CALIB_MAX_PX, CALIB_MAX_PX}};
    for (size_t i = 0; i < sizeof nums / sizeof nums[0]; i++) {
        if ((st = sc_json_member(f, nums[i].key, 1, &m, err)) ||
            (st = sc_json_number_in(&m, nums[i].lo, 0, nums[i].hi, 0, nums[i].dst, err)))
            return st;
    }
    if (!(p->r_max_px > p->r_min_px))
        return sc_error_set(err, SC_ERR_INVALID, "%s: sources[%zu]: r_max_px must exceed r_min_px",
                            json_path, index);
    /* the colour fields came with issue 11: older files have none (0 = unknown) */
    struct { const char *key; double *dst; double hi; } colour[] = {
        {"sin_diffraction", &p->sin_diffraction, 1}, {"wavelength_nm", &p->wavelength_nm, 1e5},
        {"cross_order_ratio", &p->cross_order_ratio, 10}, {"second_order_ratio", &p->second_order_ratio, 10},
        {"first_order_ratio", &p->first_order_ratio, 1e6},
        {"cross_order_snr", &p->cross_order_snr, 1e12}, {"second_order_snr", &p->second_order_snr, 1e12},
        {"kernel_model_noise", &p->kernel_model_noise, 1}};
    for (size_t i = 0; i < sizeof colour / sizeof colour[0]; i++) {
        if ((st = sc_json_member(f, colour[i].key, 0, &m, err)))
            return st;
        if (m.node && (st = sc_json_number_in(&m, 0, 0, colour[i].hi, 0, colour[i].dst, err)))
            return st;
        /* the higher orders' levels came later still: present = looked for */
        if (m.node && colour[i].dst == &p->cross_order_snr)
            p->orders_looked |= 1;
        if (m.node && colour[i].dst == &p->second_order_snr)
            p->orders_looked |= 2;
    }
    if ((st = sc_json_member(f, "colour_from", 0, &m, err)))
        return st;
    if (m.node && (st = sc_json_enum(&m, colour_from_names, &p->colour_from, err)))
        return st;
    if ((st = sc_json_member(f, "dc_saturated", 1, &m, err)) || (st = sc_json_bool(&m, &p->dc_saturated, err)))
        return st;
    if ((st = sc_json_member(f, "saturated_pixels", 1, &m, err)) ||
        (st = sc_json_size(&m, (size_t)1 << 40, &p->saturated_pixels, err)))
        return st;
    size_t nl;
    if ((st = sc_json_member(f, "lobes", 1, &m, err)) || (st = sc_json_array(&m, &nl, err)))
        return st;
    /* Said here, before the lobes are read, in the geometry check's own words: the array
     * could hold SC_PSF_MAX_LOBES, but a double-axis grating has only four first orders. */
    if (nl == 0 || nl > SC_PSF_GRATING_LOBES)
        return sc_error_set(err, SC_ERR_UNSUPPORTED, "%s: sources[%zu]: %zu lobes: a double-axis grating has 1 to %d "
                            "first-order lobes (one per %g deg)", json_path, index, nl, SC_PSF_GRATING_LOBES,
                            SC_PSF_PERIOD_DEG);
    p->lobe_count = nl;
    size_t k = 0;
    const cJSON *node_k;
    cJSON_ArrayForEach(node_k, m.node) {
        sc_json_field l, v;
        sc_json_element(&m, k, node_k, &l);
        if ((st = sc_json_check_object(&l, lobe_keys, err)) ||
            (st = sc_json_member(&l, "angle_deg", 1, &v, err)) ||
            (st = sc_json_number_in(&v, -360, 0, 360, 0, &p->lobe_angle_deg[k], err)) ||
            (st = sc_json_member(&l, "radius_px", 1, &v, err)) ||
            (st = sc_json_number_in(&v, 0, 0, 1e6, 0, &p->lobe_radius_px[k], err)) ||
            (st = sc_json_member(&l, "measured", 1, &v, err)) ||
            (st = sc_json_bool(&v, &p->lobe_measured[k], err)))
            return st;
        k++;
    }
    char where[64];
    snprintf(where, sizeof where, "sources[%zu]", index);
    if ((st = sc_psf_check_geometry(p, where, err))) {
        sc_error_prefix(err, "%s", json_path);
        return st;
    }
    if ((st = load_kernel(f, json_path, index, limits, p, err)))
        return st;
    if (!(p->kernel_cx >= 0 && p->kernel_cy >= 0 && p->kernel_cx <= (double)p->kernel.width - 1 &&
          p->kernel_cy <= (double)p->kernel.height - 1))
        return sc_error_set(err, SC_ERR_INVALID, "%s: sources[%zu]: kernel centre lies outside its %zux%zu "
                            "kernel", json_path, index, p->kernel.width, p->kernel.height);
    return SC_OK;
}

/* The optional rig block: {"rpm": R, "exposure_s": E, "direction": "ccw"|"cw"}, each key
 * optional, within what flicker itself accepts (1e6 rpm, 10 s). */
static sc_status load_rig(const sc_json_field *root, sc_rig_defaults *rig, sc_error *err)
{
    static const char *const keys[] = {"rpm", "exposure_s", "direction", NULL};
    static const char *const dirs[] = {"ccw", "cw", NULL};
    sc_json_field b, d;
    sc_status st;
    memset(rig, 0, sizeof *rig);
    if ((st = sc_json_member(root, "rig", 0, &b, err)) || !b.node)
        return st;
    int k;
    if ((st = sc_json_check_object(&b, keys, err)) ||
        (st = sc_json_opt_number_in(&b, "rpm", 0, 1, 1e6, 0, &rig->rpm, err)) ||
        (st = sc_json_opt_number_in(&b, "exposure_s", 0, 1, 10, 0, &rig->exposure_s, err)) ||
        (st = sc_json_member(&b, "direction", 0, &d, err)))
        return st;
    if (d.node) {
        if ((st = sc_json_enum(&d, dirs, &k, err)))
            return st;
        rig->direction = k == 0 ? 1 : -1;
    }
    return SC_OK;
}

sc_status sc_calibration_load(const char *json_path, sc_calibration *cal, sc_error *err)
{
    return sc_calibration_load_limited(json_path, NULL, cal, err);
}

sc_status sc_calibration_load_limited(const char *json_path, const sc_image_read_options *limits,
                                      sc_calibration *cal, sc_error *err)
{
    /* A kernel is mono float: only the caller's size limits apply to it, not its channel. */
    sc_image_read_options kernel_limits;
    sc_image_read_options_init(&kernel_limits);
    if (limits) {
        kernel_limits.max_pixels = limits->max_pixels;
        kernel_limits.max_bytes = limits->max_bytes;
    }
    static const char *const keys[] = {"schema", "image_width", "image_height", "saturation_dn",
                                       "sources", "notes", "rig", NULL};
    memset(cal, 0, sizeof *cal);
    cJSON *root;
    sc_status st = sc_json_read_file(json_path, &root, err);
    if (st)
        return st;
    sc_json_field r, m;
    sc_json_root(&r, json_path, root);
    const char *schema;
    double v;
    size_t n = 0;
    if ((st = sc_json_check_object(&r, keys, err)) || (st = sc_json_member(&r, "schema", 1, &m, err)) ||
        (st = sc_json_string(&m, &schema, err)))
        goto fail;
    if (strcmp(schema, CALIB_SCHEMA) != 0) {
        st = sc_error_set(err, SC_ERR_FORMAT, "%s: schema: '%s' is not %s", json_path, schema, CALIB_SCHEMA);
        goto fail;
    }
    /* The top-level numbers and their ranges (0 = saturation unknown). */
    struct { const char *key; size_t *size; double *num; double lo, hi; } fields[] = {
        {"image_width", &cal->image_width, NULL, 1, (double)CALIB_MAX_SIDE},
        {"image_height", &cal->image_height, NULL, 1, (double)CALIB_MAX_SIDE},
        {"saturation_dn", NULL, &cal->saturation_dn, 0, CALIB_MAX_DN}};
    for (size_t i = 0; i < sizeof fields / sizeof fields[0]; i++) {
        if ((st = sc_json_member(&r, fields[i].key, 1, &m, err)) ||
            (st = sc_json_number_in(&m, fields[i].lo, 0, fields[i].hi, 0, &v, err)))
            goto fail;
        if (fields[i].size && v != floor(v)) {
            st = sc_error_set(err, SC_ERR_INVALID, "%s: %s: must be a whole number of pixels (got %.15g)",
                              json_path, fields[i].key, v);
            goto fail;
        }
        if (fields[i].size)
            *fields[i].size = (size_t)v;
        else
            *fields[i].num = v;
    }
    if ((st = load_rig(&r, &cal->rig, err)))
        goto fail;
    if ((st = sc_json_member(&r, "sources", 1, &m, err)) || (st = sc_json_array(&m, &n, err)))
        goto fail;
    if (n == 0) {
        st = sc_error_set(err, SC_ERR_NODATA, "%s: sources: empty", json_path);
        goto fail;
    }
    cal->psfs = calloc(n, sizeof *cal->psfs);
    if (!cal->psfs) {
        st = sc_error_set(err, SC_ERR_NOMEM, "%s: out of memory", json_path);
        goto fail;
    }
    size_t i = 0;
    const cJSON *node_i;
    cJSON_ArrayForEach(node_i, m.node) {
        sc_json_field s;
        sc_json_element(&m, i, node_i, &s);
        cal->count = i + 1;
        if ((st = load_source(&s, json_path, i, &kernel_limits, &cal->psfs[i], err)))
            goto fail;
        i++;
    }
    cJSON_Delete(root);
    /* What sc_calibrate refuses must not come back through a saved (or hand-edited)
     * file: its kernels and lobe widths are judged as the image's were. */
    if ((st = sc_calibration_check_stationary(cal, json_path, err)))
        goto fail_loaded;
    return SC_OK;
fail:
    cJSON_Delete(root);
fail_loaded:
    sc_calibration_free(cal);
    return st;
}

const sc_psf *sc_calibration_for(const sc_calibration *cal, double x, double y)
{
    const sc_psf *best = NULL;
    double bd = INFINITY;
    for (size_t i = 0; i < cal->count; i++) {
        double d = hypot(cal->psfs[i].x - x, cal->psfs[i].y - y);
        if (d < bd) {
            bd = d;
            best = &cal->psfs[i];
        }
    }
    return best;
}

void sc_calibration_free(sc_calibration *cal)
{
    if (cal->psfs)
        for (size_t i = 0; i < cal->count; i++)
            sc_image_free(&cal->psfs[i].kernel);
    free(cal->psfs);
    sc_notes_free(&cal->notes);
    memset(cal, 0, sizeof *cal);
}
