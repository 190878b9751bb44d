/* Scene files: the top level, optics, rotation, sensor and calibration exposure. */
#include "internal/scene_parse.h"


#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

sc_status sci_scene_fail(sc_error *err, const sc_json_field *f, const char *fmt, ...)
{
    char msg[SC_ERROR_MESSAGE_MAX];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    return sc_error_set(err, SC_ERR_INVALID, "%s: %s: %s", f->file, f->path[0] ? f->path : "(top level)", msg);
}

sc_status sci_scene_opt_int(const sc_json_field *obj, const char *key, long lo, long hi, long *out,
                           sc_error *err)
{
    sc_json_field f;
    SC_TRY(sc_json_member(obj, key, 0, &f, err));
    if (!f.node)
        return SC_OK;
    double v;
    SC_TRY(sc_json_number(&f, &v, err));
    if (v != floor(v) || v < (double)lo || v > (double)hi)
        return sci_scene_fail(err, &f, "must be an integer in [%ld, %ld]", lo, hi);
    *out = (long)v;
    return SC_OK;
}

char *sci_scene_join_path(const char *dir, const char *name)
{
    size_t nd = dir ? strlen(dir) : 0, nn = strlen(name);
    char *p = malloc(nd + nn + 2);
    if (!p)
        return NULL;
    if (nd == 0 || name[0] == '/')
        memcpy(p, name, nn + 1);
    else
        snprintf(p, nd + nn + 2, "%s/%s", dir, name);
    return p;
}

/* ---- sensor ---- */

sc_status sc_sensor_preset(const char *name, sc_sensor *s, sc_error *err)
{
    if (strcmp(name, "canon-5d3-iso800") == 0) {
        /* Canon EOS 5D Mark III at ISO 800: 5760 x 3840 (the 22.3 MP full-frame sensor),
         * 6.25 um pixels, 14-bit raw, black level 2048 DN. At ISO 800 published sensor
         * measurements give about 0.75 e-/DN, read noise about 4 e- and a raw clip near
         * 16383 DN, i.e. a usable full well of about (16383 - 2048) x 0.75 = 10750 e-. */
        s->width = 5760;
        s->height = 3840;
        s->pixel_pitch_m = 6.25e-6;
        s->bit_depth = 14;
        s->gain_e_per_dn = 0.75;
        s->full_well_e = 10750;
        s->read_noise_e = 4.0;
        s->dark_offset_dn = 2048;
        s->quantum_efficiency = 0.5;
    } else if (strcmp(name, "mv-2056x1542") == 0) {
        /* A 3.2 MP global-shutter machine-vision camera (IMX252 class), 12-bit mode, as in
         * the sample captures: 2.5 e-/DN, 2.5 e- read noise, black level 20 DN. */
        s->width = 2056;
        s->height = 1542;
        s->pixel_pitch_m = 3.45e-6;
        s->bit_depth = 12;
        s->gain_e_per_dn = 2.5;
        s->full_well_e = (4095 - 20) * 2.5;
        s->read_noise_e = 2.5;
        s->dark_offset_dn = 20;
        s->quantum_efficiency = 0.7;
    } else {
        return sc_error_set(err, SC_ERR_INVALID, "unknown sensor preset '%s' (expected canon-5d3-iso800 or mv-2056x1542)", name);
    }
    return SC_OK;
}

static sc_status parse_effects(const sc_json_field *f, unsigned *effects, sc_error *err)
{
    static const char *const names[] = {"shot_noise", "read_noise", "dark_offset", "quantisation",
                                        "saturation", "all", NULL};
    size_t n;
    SC_TRY(sc_json_array(f, &n, err));
    size_t i = 0;
    const cJSON *node_i;
    cJSON_ArrayForEach(node_i, f->node) {
        sc_json_field e;
        int k;
        sc_json_element(f, i, node_i, &e);
        SC_TRY(sc_json_enum(&e, names, &k, err));
        *effects |= k == 5 ? 0x1fu : 1u << k;
        i++;
    }
    return SC_OK;
}

static sc_status parse_sensor(const sc_json_field *obj, sc_sensor *s, sc_error *err)
{
    static const char *const keys[] = {"preset", "width", "height", "pixel_pitch", "bit_depth",
                                       "gain_e_per_dn", "full_well_e", "read_noise_e", "dark_offset_dn",
                                       "quantum_efficiency", "effects", NULL};
    SC_TRY(sc_json_check_object(obj, keys, err));
    sc_json_field f;
    s->gain_e_per_dn = 1;
    s->quantum_efficiency = 1;
    s->bit_depth = 16;
    SC_TRY(sc_json_member(obj, "preset", 0, &f, err));
    if (f.node) {
        const char *name;
        SC_TRY(sc_json_string(&f, &name, err));
        if (sc_sensor_preset(name, s, err) != SC_OK)
            return sci_scene_fail(err, &f, "unknown preset '%s' (expected canon-5d3-iso800 or mv-2056x1542)", name);
    }
    long w = (long)s->width, h = (long)s->height, bits = s->bit_depth;
    SC_TRY(sci_scene_opt_int(obj, "width", 1, 100000, &w, err));
    SC_TRY(sci_scene_opt_int(obj, "height", 1, 100000, &h, err));
    if (w == 0 || h == 0)
        return sci_scene_fail(err, obj, "width and height are required without a preset");
    if ((double)w * (double)h > (double)SC_IMAGE_DEFAULT_MAX_PIXELS)
        return sci_scene_fail(err, obj, "width x height exceeds %zu pixels", (size_t)SC_IMAGE_DEFAULT_MAX_PIXELS);
    s->width = (size_t)w;
    s->height = (size_t)h;
    SC_TRY(sci_scene_opt_int(obj, "bit_depth", 1, 16, &bits, err));
    s->bit_depth = (int)bits;
    if (s->pixel_pitch_m == 0)
        s->pixel_pitch_m = 3.45e-6;
    SC_TRY(sc_json_opt_quantity(obj, "pixel_pitch", SC_UNIT_LENGTH, SC_POSITIVE, &s->pixel_pitch_m, err));
    SC_TRY(sc_json_opt_number_in(obj, "gain_e_per_dn", 0, 1, 1e9, 0, &s->gain_e_per_dn, err));
    SC_TRY(sc_json_opt_number_in(obj, "full_well_e", 0, 1, 1e15, 0, &s->full_well_e, err));
    SC_TRY(sc_json_opt_number_in(obj, "read_noise_e", 0, 0, 1e9, 0, &s->read_noise_e, err));
    SC_TRY(sc_json_opt_number_in(obj, "dark_offset_dn", 0, 0, 65535, 0, &s->dark_offset_dn, err));
    SC_TRY(sc_json_opt_number_in(obj, "quantum_efficiency", 0, 1, 1, 0, &s->quantum_efficiency, err));
    SC_TRY(sc_json_member(obj, "effects", 0, &f, err));
    if (f.node)
        SC_TRY(parse_effects(&f, &s->effects, err));
    if ((s->effects & SC_EFFECT_SATURATION) && !(s->full_well_e > 0))
        return sci_scene_fail(err, obj, "the saturation effect needs full_well_e (or a preset)");
    return SC_OK;
}

/* ---- optics ---- */

static sc_status parse_optics(const sc_json_field *obj, const char *dir, sc_optics *o, sc_error *err)
{
    static const char *const kinds[] = {"grating", "measured", "point", "line", "star", NULL};
    static const char *const keys[][12] = {
        {"psf", "lines_per_mm", "focal_length", "order_efficiency", "max_order", "blur_sigma_px", NULL},
        {"psf", "file", "threshold", "centre", "efficiency", "blur_sigma_px", NULL},
        {"psf", "efficiency", "blur_sigma_px", NULL},
        {"psf", "length_px", "efficiency", "blur_sigma_px", NULL},
        {"psf", "lobes", "radius_px", "width_px", "dc_fraction", "angle_offset_deg", "efficiency",
         "blur_sigma_px", NULL}};
    sc_json_field f;
    int kind;
    SC_TRY(sc_json_member(obj, "psf", 1, &f, err));
    SC_TRY(sc_json_enum(&f, kinds, &kind, err));
    o->kind = (sc_psf_kind)kind;
    SC_TRY(sc_json_check_object(obj, keys[kind], err));
    o->efficiency = 1;
    SC_TRY(sc_json_opt_number_in(obj, "efficiency", 0, 1, 1, 0, &o->efficiency, err));
    SC_TRY(sc_json_opt_number_in(obj, "blur_sigma_px", 0, 0, 100, 0, &o->blur_sigma_px, err));
    switch (o->kind) {
    case SC_PSF_GRATING: {
        SC_TRY(sc_json_member(obj, "lines_per_mm", 1, &f, err));
        SC_TRY(sc_json_number_in(&f, 0, 1, 1e5, 0, &o->lines_per_mm, err));
        SC_TRY(sc_json_member(obj, "focal_length", 1, &f, err));
        SC_TRY(sc_json_quantity(&f, SC_UNIT_LENGTH, SC_POSITIVE, &o->focal_length_m, err));
        /* Default efficiencies of a cheap double-axis sheet: a bright DC and weak orders. */
        o->eff_count = 3;
        o->eff[0] = 0.25;
        o->eff[1] = 0.12;
        o->eff[2] = 0.03;
        SC_TRY(sc_json_member(obj, "order_efficiency", 0, &f, err));
        if (f.node) {
            size_t n;
            SC_TRY(sc_json_array(&f, &n, err));
            if (n < 1 || n > SC_SCENE_MAX_ORDER_EFF)
                return sci_scene_fail(err, &f, "must hold 1 to %d numbers (|order| 0, 1, ...)", SC_SCENE_MAX_ORDER_EFF);
            size_t i = 0;
            const cJSON *node_i;
            cJSON_ArrayForEach(node_i, f.node) {
                sc_json_field e;
                sc_json_element(&f, i, node_i, &e);
                SC_TRY(sc_json_number_in(&e, 0, 0, 1, 0, &o->eff[i], err));
                i++;
            }
            o->eff_count = n;
        }
        long mo = 2;
        SC_TRY(sci_scene_opt_int(obj, "max_order", 0, SC_SCENE_MAX_ORDER_EFF - 1, &mo, err));
        o->max_order = (int)mo;
        if ((size_t)o->max_order >= o->eff_count)
            o->max_order = (int)o->eff_count - 1;
        break;
    }
    case SC_PSF_MEASURED: {
        const char *name;
        SC_TRY(sc_json_member(obj, "file", 1, &f, err));
        SC_TRY(sc_json_string(&f, &name, err));
        o->psf_path = sci_scene_join_path(dir, name);
        if (!o->psf_path)
            return sc_error_set(err, SC_ERR_NOMEM, "out of memory");
        o->threshold = 0.001;
        SC_TRY(sc_json_opt_number_in(obj, "threshold", 0, 0, 1, 1, &o->threshold, err));
        o->centre[0] = o->centre[1] = NAN;
        SC_TRY(sc_json_member(obj, "centre", 0, &f, err));
        if (f.node)
            SC_TRY(sc_json_numbers(&f, 2, o->centre, err));
        break;
    }
    case SC_PSF_POINT:
        break;
    case SC_PSF_LINE:
        SC_TRY(sc_json_member(obj, "length_px", 1, &f, err));
        SC_TRY(sc_json_number_in(&f, 0, 1, 1e5, 0, &o->length_px, err));
        break;
    case SC_PSF_STAR: {
        long lobes = 4;
        SC_TRY(sci_scene_opt_int(obj, "lobes", 1, 64, &lobes, err));
        o->lobes = (int)lobes;
        SC_TRY(sc_json_member(obj, "radius_px", 1, &f, err));
        SC_TRY(sc_json_number_in(&f, 0, 1, 1e5, 0, &o->radius_px, err));
        o->width_px = 1.0;
        SC_TRY(sc_json_opt_number_in(obj, "width_px", 0, 1, 1e3, 0, &o->width_px, err));
        o->dc_fraction = 0.5;
        SC_TRY(sc_json_opt_number_in(obj, "dc_fraction", 0, 0, 1, 0, &o->dc_fraction, err));
        SC_TRY(sc_json_opt_number_in(obj, "angle_offset_deg", -360, 0, 360, 0, &o->angle_offset_deg, err));
        break;
    }
    }
    return SC_OK;
}

/* ---- rotation ---- */

static sc_status parse_rotation(const sc_json_field *obj, sc_scene_rotation *r, sc_error *err)
{
    static const char *const keys[] = {"rpm", "exposure", "direction", "start_angle", "drift", "wobble", NULL};
    static const char *const wkeys[] = {"amplitude", "frequency", "phase", NULL};
    static const char *const dirs[] = {"ccw", "cw", NULL};
    sc_json_field f;
    SC_TRY(sc_json_check_object(obj, keys, err));
    SC_TRY(sc_json_member(obj, "rpm", 1, &f, err));
    SC_TRY(sc_json_quantity(&f, SC_UNIT_SPEED, SC_ANY_SIGN, &r->schedule.rpm, err));
    if (!(r->schedule.rpm > 0))
        return sci_scene_fail(err, &f, "must be positive (the turning sense is 'direction')");
    if (r->schedule.rpm > SC_SCENE_MAX_RPM)
        return sci_scene_fail(err, &f, "%.6g rpm is beyond any motor (at most %.0f rpm)", r->schedule.rpm,
                             SC_SCENE_MAX_RPM);
    SC_TRY(sc_json_member(obj, "exposure", 1, &f, err));
    SC_TRY(sc_json_quantity(&f, SC_UNIT_TIME, SC_ANY_SIGN, &r->schedule.exposure_s, err));
    if (!(r->schedule.exposure_s > 0))
        return sci_scene_fail(err, &f, "must be a positive time");
    /* The renderer's work grows with the sweep; ten turns is far past the PSF's period. */
    double sweep = r->schedule.rpm * 6.0 * r->schedule.exposure_s;
    if (sweep > SC_SCENE_MAX_SWEEP_DEG)
        return sci_scene_fail(err, &f, "the sweep (rpm x 6 x exposure = %.6g deg) exceeds %.0f deg (ten turns)",
                             sweep, SC_SCENE_MAX_SWEEP_DEG);
    r->schedule.direction = SC_CCW;
    SC_TRY(sc_json_member(obj, "direction", 0, &f, err));
    if (f.node) {
        int k;
        SC_TRY(sc_json_enum(&f, dirs, &k, err));
        r->schedule.direction = k == 0 ? SC_CCW : SC_CW;
    }
    SC_TRY(sc_json_opt_quantity(obj, "start_angle", SC_UNIT_ANGLE, SC_ANY_SIGN, &r->schedule.start_angle_deg, err));
    SC_TRY(sc_json_opt_number_in(obj, "drift", -0.5, 1, 0.5, 1, &r->schedule.drift, err));
    SC_TRY(sc_json_member(obj, "wobble", 0, &f, err));
    if (f.node) {
        sc_json_field g;
        SC_TRY(sc_json_check_object(&f, wkeys, err));
        SC_TRY(sc_json_member(&f, "amplitude", 1, &g, err));
        SC_TRY(sc_json_quantity(&g, SC_UNIT_ANGLE, SC_NONNEGATIVE, &r->wobble_amplitude_deg, err));
        SC_TRY(sc_json_member(&f, "frequency", 1, &g, err));
        SC_TRY(sc_json_quantity(&g, SC_UNIT_FREQUENCY, SC_POSITIVE, &r->wobble_hz, err));
        SC_TRY(sc_json_opt_quantity(&f, "phase", SC_UNIT_ANGLE, SC_ANY_SIGN, &r->wobble_phase_deg, err));
    }
    return SC_OK;
}

static sc_status parse_calibration(const sc_json_field *obj, sc_calibration_spec *c, sc_error *err)
{
    static const char *const keys[] = {"frames_averaged", "scale", "peak_fraction", "lobe_peak_fraction", NULL};
    static const char *const modes[] = {"scale", "peak_fraction", "lobe_peak_fraction"};
    SC_TRY(sc_json_check_object(obj, keys, err));
    long n = 1;
    SC_TRY(sci_scene_opt_int(obj, "frames_averaged", 1, 4096, &n, err));
    c->frames_averaged = (size_t)n;
    int seen = 0;
    for (int k = 0; k < 3; k++) {
        sc_json_field f;
        SC_TRY(sc_json_member(obj, modes[k], 0, &f, err));
        if (!f.node)
            continue;
        if (seen++)
            return sci_scene_fail(err, obj, "give only one of scale, peak_fraction, lobe_peak_fraction");
        c->exposure = (sc_calib_exposure)k;
        if (k == 0)
            SC_TRY(sc_json_number_in(&f, 0, 1, 1e12, 0, &c->value, err));
        else
            SC_TRY(sc_json_number_in(&f, 0, 1, 1, 0, &c->value, err));
    }
    return SC_OK;
}

static sc_status parse_scene(const sc_json_field *root, const char *dir, sc_scene *s, sc_error *err)
{
    static const char *const keys[] = {"schema", "comment", "optics", "rotation", "time_model", "time_steps",
                                       "sources", "sensor", "background_e", "calibration", "substep_px",
                                       "video_frames", "capture", NULL};
    static const char *const models[] = {"continuous", "discrete", NULL};
    sc_json_field f;
    SC_TRY(sc_json_check_object(root, keys, err));
    SC_TRY(sc_json_member(root, "sensor", 1, &f, err));
    SC_TRY(parse_sensor(&f, &s->sensor, err));
    SC_TRY(sc_json_member(root, "optics", 1, &f, err));
    SC_TRY(parse_optics(&f, dir, &s->optics, err));
    SC_TRY(sc_json_member(root, "rotation", 1, &f, err));
    SC_TRY(parse_rotation(&f, &s->rotation, err));
    SC_TRY(sc_json_member(root, "time_model", 0, &f, err));
    if (f.node) {
        int k;
        SC_TRY(sc_json_enum(&f, models, &k, err));
        s->time_model = (sc_time_model)k;
    }
    long steps = 0;
    SC_TRY(sci_scene_opt_int(root, "time_steps", 1, 1000000, &steps, err));
    if (s->time_model == SC_TIME_DISCRETE && steps == 0)
        return sci_scene_fail(err, root, "time_model \"discrete\" needs time_steps (N_E)");
    s->time_steps = (size_t)steps;
    SC_TRY(sc_json_opt_number_in(root, "background_e", 0, 0, 1e12, 0, &s->background_e, err));
    s->substep_px = 0.5;
    SC_TRY(sc_json_opt_number_in(root, "substep_px", 0.001, 0, 10, 0, &s->substep_px, err));
    long frames = s->time_steps ? (long)s->time_steps : 16;
    SC_TRY(sci_scene_opt_int(root, "video_frames", 1, 100000, &frames, err));
    s->video_frames = (size_t)frames;
    s->calibration.exposure = SC_CALIB_SCALE;
    s->calibration.value = 1;
    s->calibration.frames_averaged = 1;
    SC_TRY(sc_json_member(root, "calibration", 0, &f, err));
    if (f.node)
        SC_TRY(parse_calibration(&f, &s->calibration, err));
    SC_TRY(sc_json_member(root, "sources", 1, &f, err));
    SC_TRY(sci_scene_parse_sources(&f, dir, s, err));
    SC_TRY(sc_json_member(root, "capture", 0, &f, err));
    if (f.node)
        SC_TRY(sci_scene_parse_capture(&f, dir, s, err));
    if (s->calibration.exposure != SC_CALIB_SCALE && !(s->sensor.full_well_e > 0))
        return sci_scene_fail(err, root, "calibration: a peak fraction needs the sensor's full_well_e");
    return SC_OK;
}

sc_status sc_scene_load(const char *path, sc_scene *s, sc_notes *notes, sc_error *err)
{
    return sc_scene_load_limited(path, NULL, s, notes, err);
}

sc_status sc_scene_load_limited(const char *path, const sc_image_read_options *limits, sc_scene *s,
                                sc_notes *notes, sc_error *err)
{
    memset(s, 0, sizeof *s);
    /* a sprite or a PSF image is read as luminance: only the size limits are the caller's */
    sc_image_read_options_init(&s->image_limits);
    if (limits) {
        s->image_limits.max_pixels = limits->max_pixels;
        s->image_limits.max_bytes = limits->max_bytes;
    }
    cJSON *root = NULL;
    SC_TRY(sc_json_read_file(path, &root, err));
    s->path = strdup(path);
    char *dir = strdup(path);
    if (!s->path || !dir) {
        free(dir);
        cJSON_Delete(root);
        sc_scene_free(s);
        return sc_error_set(err, SC_ERR_NOMEM, "out of memory");
    }
    char *slash = strrchr(dir, '/');
    if (slash)
        *slash = '\0';
    else
        dir[0] = '\0';
    sc_json_field top;
    sc_json_root(&top, path, root);
    sc_status st = parse_scene(&top, dir, s, err);
    free(dir);
    cJSON_Delete(root);
    if (st != SC_OK) {
        sc_scene_free(s);
        return st;
    }
    /* The double-axis PSF repeats every 90 deg (a star every 360/lobes): a longer sweep
     * makes the encoding ambiguous. */
    double period = s->optics.kind == SC_PSF_GRATING ? 90.0
                    : s->optics.kind == SC_PSF_STAR   ? 360.0 / s->optics.lobes
                                                      : 360.0;
    double sweep = sc_rotation_sweep_deg(&s->rotation.schedule);
    if (notes && sweep > period && s->capture.arch == SC_ARCH_SPINNING_GRATING)
        sc_notes_add(notes, "%s: the sweep (%.4g deg) exceeds the PSF's %.4g deg period: the frame's time encoding is ambiguous",
                     path, sweep, period);
    return SC_OK;
}

void sc_scene_free(sc_scene *s)
{
    if (!s)
        return;
    for (size_t i = 0; i < s->source_count; i++) {
        sc_source *src = &s->sources[i];
        sc_waveform_free(&src->waveform);
        free(src->spectrum.nm);
        free(src->spectrum.values);
        sc_image_free(&src->sprite);
        free(src->text);
        free(src->name);
    }
    free(s->sources);
    free(s->optics.psf_path);
    free(s->capture.diffuser_path);
    free(s->path);
    memset(s, 0, sizeof *s);
}

double sc_scene_angle_at(const sc_scene_rotation *r, double t)
{
    double a = sc_rotation_angle_at(&r->schedule, t);
    if (r->wobble_amplitude_deg > 0)
        a += r->wobble_amplitude_deg * sin(2 * M_PI * r->wobble_hz * t + r->wobble_phase_deg * M_PI / 180);
    return a;
}

int sc_scene_is_video(const sc_scene *s)
{
    for (size_t i = 0; i < s->source_count; i++)
        if (s->sources[i].kind != SC_SRC_POINT || s->sources[i].path.kind != SC_PATH_STATIC)
            return 1;
    return 0;
}
