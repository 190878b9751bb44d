/* Scene files: sources, their spectra, waveforms and paths. */
#include "internal/scene_parse.h"
#include "internal/scene_text.h"

#include <gsl/gsl_interp.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

/* ---- waveforms ---- */

static sc_status parse_number_list(const sc_json_field *f, size_t min_count, double **out, size_t *count,
                                   sc_error *err)
{
    size_t n;
    SC_TRY(sc_json_array(f, &n, err));
    if (n < min_count)
        return sci_scene_fail(err, f, "needs at least %zu numbers", min_count);
    *out = malloc(n * sizeof **out);
    if (!*out)
        return sc_error_set(err, SC_ERR_NOMEM, "out of memory");
    *count = n;
    size_t i = 0;
    const cJSON *node_i;
    cJSON_ArrayForEach(node_i, f->node) {
        sc_json_field e;
        sc_json_element(f, i, node_i, &e);
        SC_TRY(sc_json_number(&e, &(*out)[i], err));
        i++;
    }
    return SC_OK;
}

static sc_status parse_table_wave(const sc_json_field *obj, sc_waveform *w, sc_error *err)
{
    static const char *const interps[] = {"linear", "steffen", "cubic", NULL};
    sc_json_field f;
    size_t nt, nv;
    SC_TRY(sc_json_member(obj, "t_s", 1, &f, err));
    SC_TRY(parse_number_list(&f, 2, &w->t_s, &nt, err));
    for (size_t i = 1; i < nt; i++)
        if (!(w->t_s[i] > w->t_s[i - 1]))
            return sci_scene_fail(err, &f, "times must increase strictly (element %zu)", i);
    SC_TRY(sc_json_member(obj, "values", 1, &f, err));
    SC_TRY(parse_number_list(&f, 2, &w->values, &nv, err));
    if (nv != nt)
        return sci_scene_fail(err, &f, "has %zu values for %zu times", nv, nt);
    for (size_t i = 0; i < nv; i++)
        if (!(w->values[i] >= 0))
            return sci_scene_fail(err, &f, "brightness must be >= 0 (element %zu)", i);
    w->count = nt;
    int k = 0;
    SC_TRY(sc_json_member(obj, "interpolation", 0, &f, err));
    if (f.node)
        SC_TRY(sc_json_enum(&f, interps, &k, err));
    w->interp = (sc_interp_kind)k;
    SC_TRY(sc_json_opt_bool(obj, "periodic", &w->periodic, err));
    /* Linear and Steffen interpolants never undershoot, so L stays >= 0; a natural cubic
     * may, and is accepted only when it does not on a fine check grid. */
    const gsl_interp_type *type = k == 0 ? gsl_interp_linear : k == 1 ? gsl_interp_steffen : gsl_interp_cspline;
    if (nt < gsl_interp_type_min_size(type))
        return sci_scene_fail(err, obj, "needs at least %u samples for this interpolation", gsl_interp_type_min_size(type));
    gsl_interp *in = gsl_interp_alloc(type, nt);
    if (!in)
        return sc_error_set(err, SC_ERR_NOMEM, "out of memory");
    w->interp_state = in;
    gsl_interp_init(in, w->t_s, w->values, nt);
    if (k == 2) {
        for (size_t i = 0; i + 1 < nt; i++)
            for (int j = 1; j < 16; j++) {
                double t = w->t_s[i] + (w->t_s[i + 1] - w->t_s[i]) * j / 16.0;
                if (gsl_interp_eval(in, w->t_s, w->values, t, NULL) < 0)
                    return sci_scene_fail(err, obj, "the cubic interpolant goes below 0 near t = %g s: use \"steffen\"", t);
            }
    }
    return SC_OK;
}

static sc_status parse_strobe(const sc_json_field *obj, sc_waveform *w, sc_error *err)
{
    sc_json_field f;
    size_t n;
    SC_TRY(sc_json_member(obj, "flashes", 1, &f, err));
    SC_TRY(sc_json_array(&f, &n, err));
    w->flash_start_s = malloc((n ? n : 1) * sizeof(double));
    w->flash_width_s = malloc((n ? n : 1) * sizeof(double));
    if (!w->flash_start_s || !w->flash_width_s)
        return sc_error_set(err, SC_ERR_NOMEM, "out of memory");
    w->count = n;
    size_t i = 0;
    const cJSON *node_i;
    cJSON_ArrayForEach(node_i, f.node) {
        sc_json_field e;
        double v[2];
        sc_json_element(&f, i, node_i, &e);
        SC_TRY(sc_json_numbers(&e, 2, v, err));
        if (!(v[1] > 0))
            return sci_scene_fail(err, &e, "a flash is [start_s, width_s] with width > 0");
        w->flash_start_s[i] = v[0];
        w->flash_width_s[i] = v[1];
        i++;
    }
    w->high = 1;
    SC_TRY(sc_json_opt_number_in(obj, "high", 0, 0, 1e12, 0, &w->high, err));
    SC_TRY(sc_json_opt_number_in(obj, "low", 0, 0, 1e12, 0, &w->low, err));
    return SC_OK;
}

sc_status sci_scene_parse_waveform(const sc_json_field *obj, sc_waveform *w, sc_error *err)
{
    static const char *const kinds[] = {"dc", "sine", "square", "mains", "table", "strobe", "sum", "pwm", NULL};
    static const char *const keys[][8] = {
        {"type", "level", NULL},
        {"type", "mean", "depth", "frequency", "phase_cycles", NULL},
        {"type", "frequency", "duty", "low", "high", "phase_cycles", NULL},
        {"type", "line_frequency", "amplitude", "floor", "phase_cycles", NULL},
        {"type", "t_s", "values", "interpolation", "periodic", NULL},
        {"type", "flashes", "high", "low", NULL},
        {"type", "terms", NULL},
        {"type", "frequency", "duty", "low", "high", "phase_cycles", NULL}};
    sc_json_field f;
    int kind;
    memset(w, 0, sizeof *w);
    SC_TRY(sc_json_member(obj, "type", 1, &f, err));
    SC_TRY(sc_json_enum(&f, kinds, &kind, err));
    SC_TRY(sc_json_check_object(obj, keys[kind], err));
    if (kind == 7)
        kind = SC_WAVE_SQUARE; /* "pwm" is a square wave with a duty */
    w->kind = (sc_wave_kind)kind;
    SC_TRY(sc_json_opt_number_in(obj, "phase_cycles", -1e9, 0, 1e9, 0, &w->phase_cycles, err));
    switch (w->kind) {
    case SC_WAVE_DC:
        w->level = 1;
        SC_TRY(sc_json_opt_number_in(obj, "level", 0, 0, 1e12, 0, &w->level, err));
        break;
    case SC_WAVE_SINE:
        w->mean = 1;
        SC_TRY(sc_json_opt_number_in(obj, "mean", 0, 0, 1e12, 0, &w->mean, err));
        SC_TRY(sc_json_member(obj, "depth", 1, &f, err));
        SC_TRY(sc_json_number_in(&f, 0, 0, 1, 0, &w->depth, err));
        SC_TRY(sc_json_member(obj, "frequency", 1, &f, err));
        SC_TRY(sc_json_quantity(&f, SC_UNIT_FREQUENCY, SC_POSITIVE, &w->freq_hz, err));
        break;
    case SC_WAVE_SQUARE:
        SC_TRY(sc_json_member(obj, "frequency", 1, &f, err));
        SC_TRY(sc_json_quantity(&f, SC_UNIT_FREQUENCY, SC_POSITIVE, &w->freq_hz, err));
        w->duty = 0.5;
        SC_TRY(sc_json_opt_number_in(obj, "duty", 0, 1, 1, 1, &w->duty, err));
        w->high = 1;
        SC_TRY(sc_json_opt_number_in(obj, "high", 0, 0, 1e12, 0, &w->high, err));
        SC_TRY(sc_json_opt_number_in(obj, "low", 0, 0, 1e12, 0, &w->low, err));
        break;
    case SC_WAVE_MAINS:
        w->freq_hz = 60;
        SC_TRY(sc_json_opt_quantity(obj, "line_frequency", SC_UNIT_FREQUENCY, SC_POSITIVE, &w->freq_hz, err));
        w->amplitude = 1;
        SC_TRY(sc_json_opt_number_in(obj, "amplitude", 0, 0, 1e12, 0, &w->amplitude, err));
        SC_TRY(sc_json_opt_number_in(obj, "floor", 0, 0, 1e12, 0, &w->floor, err));
        break;
    case SC_WAVE_TABLE:
        SC_TRY(parse_table_wave(obj, w, err));
        break;
    case SC_WAVE_STROBE:
        SC_TRY(parse_strobe(obj, w, err));
        break;
    case SC_WAVE_SUM: {
        size_t n;
        SC_TRY(sc_json_member(obj, "terms", 1, &f, err));
        SC_TRY(sc_json_array(&f, &n, err));
        if (n == 0)
            return sci_scene_fail(err, &f, "needs at least one term");
        w->terms = calloc(n, sizeof *w->terms);
        if (!w->terms)
            return sc_error_set(err, SC_ERR_NOMEM, "out of memory");
        w->count = n;
        size_t i = 0;
        const cJSON *node_i;
        cJSON_ArrayForEach(node_i, f.node) {
            sc_json_field e;
            sc_json_element(&f, i, node_i, &e);
            SC_TRY(sci_scene_parse_waveform(&e, &w->terms[i], err));
            i++;
        }
        break;
    }
    }
    return SC_OK;
}

/* ---- spectra ---- */

static sc_status spectrum_preset(const sc_json_field *f, const char *name, sc_light_spectrum *s, sc_error *err)
{
    s->kind = SC_SPEC_NARROWBAND;
    if (strcmp(name, "red") == 0) {
        s->centre_nm = 625;
        s->fwhm_nm = 20;
    } else if (strcmp(name, "green") == 0) {
        s->centre_nm = 525;
        s->fwhm_nm = 30;
    } else if (strcmp(name, "amber") == 0) {
        s->centre_nm = 590;
        s->fwhm_nm = 15;
    } else if (strcmp(name, "blue") == 0) {
        s->centre_nm = 465;
        s->fwhm_nm = 22;
    } else if (strcmp(name, "white") == 0) {
        s->kind = SC_SPEC_WHITE_LED;
        s->centre_nm = 450;
        s->fwhm_nm = 20;
        s->phosphor_nm = 560;
        s->phosphor_fwhm_nm = 110;
        s->phosphor_ratio = 2.5;
    } else {
        return sci_scene_fail(err, f, "unknown spectrum '%s' (expected red, amber, green, blue, white or an object)", name);
    }
    return SC_OK;
}

static sc_status parse_spectrum(const sc_json_field *f, sc_light_spectrum *s, sc_error *err)
{
    static const char *const kinds[] = {"narrowband", "white_led", "table", NULL};
    static const char *const keys[][8] = {
        {"type", "centre_nm", "fwhm_nm", NULL},
        {"type", "blue_nm", "blue_fwhm_nm", "phosphor_nm", "phosphor_fwhm_nm", "phosphor_ratio", NULL},
        {"type", "nm", "values", NULL}};
    if (cJSON_IsString(f->node)) {
        const char *name;
        SC_TRY(sc_json_string(f, &name, err));
        return spectrum_preset(f, name, s, err);
    }
    sc_json_field g;
    int kind;
    SC_TRY(sc_json_member(f, "type", 1, &g, err));
    SC_TRY(sc_json_enum(&g, kinds, &kind, err));
    SC_TRY(sc_json_check_object(f, keys[kind], err));
    s->kind = (sc_light_spectrum_kind)kind;
    if (kind == SC_SPEC_NARROWBAND) {
        SC_TRY(sc_json_member(f, "centre_nm", 1, &g, err));
        SC_TRY(sc_json_number_in(&g, 100, 0, 3000, 0, &s->centre_nm, err));
        s->fwhm_nm = 20;
        SC_TRY(sc_json_opt_number_in(f, "fwhm_nm", 0, 1, 1000, 0, &s->fwhm_nm, err));
    } else if (kind == SC_SPEC_WHITE_LED) {
        SC_TRY(spectrum_preset(f, "white", s, err));
        SC_TRY(sc_json_opt_number_in(f, "blue_nm", 100, 0, 3000, 0, &s->centre_nm, err));
        SC_TRY(sc_json_opt_number_in(f, "blue_fwhm_nm", 0, 1, 1000, 0, &s->fwhm_nm, err));
        SC_TRY(sc_json_opt_number_in(f, "phosphor_nm", 100, 0, 3000, 0, &s->phosphor_nm, err));
        SC_TRY(sc_json_opt_number_in(f, "phosphor_fwhm_nm", 0, 1, 1000, 0, &s->phosphor_fwhm_nm, err));
        SC_TRY(sc_json_opt_number_in(f, "phosphor_ratio", 0, 0, 1e3, 0, &s->phosphor_ratio, err));
    } else {
        size_t nn, nv;
        SC_TRY(sc_json_member(f, "nm", 1, &g, err));
        SC_TRY(parse_number_list(&g, 2, &s->nm, &nn, err));
        for (size_t i = 1; i < nn; i++)
            if (!(s->nm[i] > s->nm[i - 1]) || s->nm[0] < 100)
                return sci_scene_fail(err, &g, "wavelengths must be >= 100 nm and increase strictly");
        SC_TRY(sc_json_member(f, "values", 1, &g, err));
        SC_TRY(parse_number_list(&g, 2, &s->values, &nv, err));
        if (nv != nn)
            return sci_scene_fail(err, &g, "has %zu values for %zu wavelengths", nv, nn);
        double sum = 0;
        for (size_t i = 0; i < nv; i++) {
            if (!(s->values[i] >= 0))
                return sci_scene_fail(err, &g, "spectral power must be >= 0 (element %zu)", i);
            sum += s->values[i];
        }
        if (!(sum > 0))
            return sci_scene_fail(err, &g, "the spectrum holds no power");
        s->count = nn;
    }
    return SC_OK;
}

/* ---- paths ---- */

static sc_status parse_path(const sc_json_field *f, sc_path *p, sc_error *err)
{
    static const char *const kinds[] = {"static", "linear", "bounce", "circle", NULL};
    static const char *const keys[][8] = {{"type", "start", NULL},
                                          {"type", "start", "velocity_px_s", NULL},
                                          {"type", "start", "velocity_px_s", "box", NULL},
                                          {"type", "centre", "radius_px", "period_s", "phase_deg", NULL}};
    sc_json_field g;
    int kind;
    SC_TRY(sc_json_member(f, "type", 1, &g, err));
    SC_TRY(sc_json_enum(&g, kinds, &kind, err));
    SC_TRY(sc_json_check_object(f, keys[kind], err));
    p->kind = (sc_path_kind)kind;
    if (kind == SC_PATH_CIRCLE) {
        SC_TRY(sc_json_member(f, "centre", 1, &g, err));
        SC_TRY(sc_json_numbers(&g, 2, p->centre, err));
        SC_TRY(sc_json_member(f, "radius_px", 1, &g, err));
        SC_TRY(sc_json_number_in(&g, 0, 0, 1e6, 0, &p->radius_px, err));
        SC_TRY(sc_json_member(f, "period_s", 1, &g, err));
        SC_TRY(sc_json_quantity(&g, SC_UNIT_TIME, SC_POSITIVE, &p->period_s, err));
        SC_TRY(sc_json_opt_number_in(f, "phase_deg", -1e6, 0, 1e6, 0, &p->phase_deg, err));
        sc_path_position(p, 0, &p->start[0], &p->start[1]);
        return SC_OK;
    }
    SC_TRY(sc_json_member(f, "start", 1, &g, err));
    SC_TRY(sc_json_numbers(&g, 2, p->start, err));
    if (kind >= SC_PATH_LINEAR) {
        SC_TRY(sc_json_member(f, "velocity_px_s", 1, &g, err));
        SC_TRY(sc_json_numbers(&g, 2, p->velocity, err));
    }
    if (kind == SC_PATH_BOUNCE) {
        SC_TRY(sc_json_member(f, "box", 1, &g, err));
        SC_TRY(sc_json_numbers(&g, 4, p->box, err));
        if (!(p->box[2] > p->box[0] && p->box[3] > p->box[1]))
            return sci_scene_fail(err, &g, "must be [x0, y0, x1, y1] with x1 > x0 and y1 > y0");
        if (p->start[0] < p->box[0] || p->start[0] > p->box[2] || p->start[1] < p->box[1] || p->start[1] > p->box[3])
            return sci_scene_fail(err, &g, "the start position lies outside the box");
    }
    return SC_OK;
}

/* Reflects u into [lo, hi] as a ball bouncing between two walls. */
static double bounce(double u, double lo, double hi)
{
    double w = hi - lo, v = fmod(u - lo, 2 * w);
    if (v < 0)
        v += 2 * w;
    return lo + (v <= w ? v : 2 * w - v);
}

void sc_path_position(const sc_path *p, double t, double *x, double *y)
{
    switch (p->kind) {
    case SC_PATH_STATIC:
        *x = p->start[0];
        *y = p->start[1];
        return;
    case SC_PATH_LINEAR:
        *x = p->start[0] + p->velocity[0] * t;
        *y = p->start[1] + p->velocity[1] * t;
        return;
    case SC_PATH_BOUNCE:
        *x = bounce(p->start[0] + p->velocity[0] * t, p->box[0], p->box[2]);
        *y = bounce(p->start[1] + p->velocity[1] * t, p->box[1], p->box[3]);
        return;
    case SC_PATH_CIRCLE: {
        /* Counter-clockwise as displayed: y decreases as the display angle grows. */
        double a = (p->phase_deg + 360.0 * t / p->period_s) * M_PI / 180;
        *x = p->centre[0] + p->radius_px * cos(a);
        *y = p->centre[1] - p->radius_px * sin(a);
        return;
    }
    }
}

/* ---- sources ---- */

/* A sprite's image, read relative to the scene file's folder; a black one is refused. */
static sc_status parse_sprite(const sc_json_field *g, const char *dir, const sc_image_read_options *limits,
                              sc_source *src, sc_error *err)
{
    const char *name;
    if (src->kind != SC_SRC_SPRITE)
        return sci_scene_fail(err, g, "only a sprite has an image");
    SC_TRY(sc_json_string(g, &name, err));
    char *file = sci_scene_join_path(dir, name);
    if (!file)
        return sc_error_set(err, SC_ERR_NOMEM, "out of memory");
    sc_status st = sc_image_read(file, limits, 0, &src->sprite, err);
    free(file);
    if (st != SC_OK)
        return st;
    double sum = 0;
    for (size_t i = 0; i < src->sprite.width * src->sprite.height; i++)
        sum += src->sprite.data[i];
    if (!(sum > 0))
        return sci_scene_fail(err, g, "the sprite image is black");
    return SC_OK;
}

/* A text source's text: 1 to 256 characters the built-in font has, not all spaces. */
static sc_status parse_text(const sc_json_field *g, sc_source *src, sc_error *err)
{
    const char *text;
    char bad = 0;
    if (src->kind != SC_SRC_TEXT)
        return sci_scene_fail(err, g, "only a text source has a text");
    SC_TRY(sc_json_string(g, &text, err));
    if (!text[0] || strlen(text) > 256)
        return sci_scene_fail(err, g, "must hold 1 to 256 characters");
    if (strspn(text, " ") == strlen(text))
        return sci_scene_fail(err, g, "holds no visible character");
    if (!sci_text_supported(text, &bad))
        return sci_scene_fail(err, g, "the built-in font has no '%c' (letters, digits, space, - . +)", bad);
    if (!(src->text = strdup(text)))
        return sc_error_set(err, SC_ERR_NOMEM, "out of memory");
    return SC_OK;
}

static sc_status parse_source(const sc_json_field *f, const char *dir, const sc_image_read_options *limits,
                              sc_source *src, sc_error *err)
{
    static const char *const kinds[] = {"point", "disk", "sprite", "text", NULL};
    static const char *const keys[] = {"type", "name", "position", "path", "photons", "spectrum", "waveform",
                                       "radius_px", "image", "text", "dot_px", "peak_lobe_electrons", NULL};
    sc_json_field g;
    SC_TRY(sc_json_check_object(f, keys, err));
    int kind = 0;
    SC_TRY(sc_json_member(f, "type", 0, &g, err));
    if (g.node)
        SC_TRY(sc_json_enum(&g, kinds, &kind, err));
    src->kind = (sc_source_kind)kind;
    SC_TRY(sc_json_member(f, "name", 0, &g, err));
    if (g.node) {
        const char *name;
        SC_TRY(sc_json_string(&g, &name, err));
        if (!(src->name = strdup(name)))
            return sc_error_set(err, SC_ERR_NOMEM, "out of memory");
    }
    sc_json_field pos, path;
    SC_TRY(sc_json_member(f, "position", 0, &pos, err));
    SC_TRY(sc_json_member(f, "path", 0, &path, err));
    if (!!pos.node == !!path.node)
        return sci_scene_fail(err, f, "give either position [x, y] or a path");
    if (pos.node) {
        src->path.kind = SC_PATH_STATIC;
        SC_TRY(sc_json_numbers(&pos, 2, src->path.start, err));
    } else {
        SC_TRY(parse_path(&path, &src->path, err));
    }
    sc_json_field peak;
    SC_TRY(sc_json_member(f, "photons", 0, &g, err));
    SC_TRY(sc_json_member(f, "peak_lobe_electrons", 0, &peak, err));
    if (!!g.node == !!peak.node)
        return sci_scene_fail(err, f, "give either photons or peak_lobe_electrons");
    if (g.node)
        SC_TRY(sc_json_number_in(&g, 0, 0, 1e18, 0, &src->photons, err));
    else
        SC_TRY(sc_json_number_in(&peak, 0, 1, 1e15, 0, &src->peak_lobe_e, err));
    SC_TRY(sc_json_member(f, "spectrum", 0, &g, err));
    if (g.node)
        SC_TRY(parse_spectrum(&g, &src->spectrum, err));
    else
        SC_TRY(spectrum_preset(f, "red", &src->spectrum, err));
    SC_TRY(sc_json_member(f, "waveform", 0, &g, err));
    if (g.node) {
        SC_TRY(sci_scene_parse_waveform(&g, &src->waveform, err));
    } else {
        src->waveform.kind = SC_WAVE_DC;
        src->waveform.level = 1;
    }
    SC_TRY(sc_json_member(f, "radius_px", src->kind == SC_SRC_DISK, &g, err));
    if (g.node) {
        if (src->kind != SC_SRC_DISK)
            return sci_scene_fail(err, &g, "only a disk has a radius");
        SC_TRY(sc_json_number_in(&g, 0, 1, 1e4, 0, &src->radius_px, err));
    }
    SC_TRY(sc_json_member(f, "image", src->kind == SC_SRC_SPRITE, &g, err));
    if (g.node)
        SC_TRY(parse_sprite(&g, dir, limits, src, err));
    SC_TRY(sc_json_member(f, "text", src->kind == SC_SRC_TEXT, &g, err));
    if (g.node)
        SC_TRY(parse_text(&g, src, err));
    src->dot_px = 2;
    SC_TRY(sc_json_member(f, "dot_px", 0, &g, err));
    if (g.node) {
        if (src->kind != SC_SRC_TEXT)
            return sci_scene_fail(err, &g, "only a text source has dot_px");
        SC_TRY(sc_json_number_in(&g, 0, 1, 100, 0, &src->dot_px, err));
    }
    return SC_OK;
}

sc_status sci_scene_parse_sources(const sc_json_field *arr, const char *dir, sc_scene *scene, sc_error *err)
{
    size_t n;
    SC_TRY(sc_json_array(arr, &n, err));
    if (n == 0)
        return sci_scene_fail(err, arr, "the scene needs at least one source");
    scene->sources = calloc(n, sizeof *scene->sources);
    if (!scene->sources)
        return sc_error_set(err, SC_ERR_NOMEM, "out of memory");
    scene->source_count = n;
    size_t i = 0;
    const cJSON *node_i;
    cJSON_ArrayForEach(node_i, arr->node) {
        sc_json_field e;
        sc_json_element(arr, i, node_i, &e);
        SC_TRY(parse_source(&e, dir, &scene->image_limits, &scene->sources[i], err));
        i++;
    }
    return SC_OK;
}
