/* The simulator side of the accuracy tests (see acc1d.h): scene -> frame, calibration
 * image, calibration and sources found, and the truth of each source. Kept apart from
 * acc1d_flicker.c because spincam/scene.h and spincam/spectrum.h both define sc_light_spectrum. */
#include "acc1d.h"

#include <spincam/scene.h>
#include <spincam/simulate.h>

struct acc_run {
    acc_facts facts;
    sc_scene scene;
    sc_image frame, calib_image;
    sc_calibration cal;
    sc_point *points;
    size_t point_count;
};

/* The image as `spincam simulate` writes it and sc_image_read reads it back: a quantised
 * render is a uint16 TIFF (16 bits per sample), else float32. */
static void mark_as_read(sc_image *im, const sc_render_info *info)
{
    im->bits_per_sample = info->is_uint16 ? 16 : 32;
    im->is_float = !info->is_uint16;
}

int acc_sim_prepare(const char *rel_path, unsigned long seed, acc_run **out, char *msg, size_t msg_size)
{
    *out = NULL;
    acc_run *r = calloc(1, sizeof *r);
    if (!r) {
        snprintf(msg, msg_size, "out of memory");
        return -1;
    }
    const char *base = strrchr(rel_path, '/');
    snprintf(r->facts.name, sizeof r->facts.name, "%s", base ? base + 1 : rel_path);
    const char *top = getenv("top_srcdir");
    char path[4096];
    snprintf(path, sizeof path, "%s/%s", top && *top ? top : ".", rel_path);
    sc_error err = {0};
    sc_simulate_options so;
    sc_simulate_options_init(&so);
    so.seed = seed;
    const char *stage = "scene did not load";
    sc_status st = sc_scene_load(path, &r->scene, NULL, &err);
    if (!st)
        st = sc_simulate_resolve_brightness(&r->scene, &err); /* rendered twice below */
    sc_render_info info;
    if (!st) {
        stage = "frame";
        st = sc_simulate_frame(&r->scene, &so, &r->frame, &info, NULL, &err);
        mark_as_read(&r->frame, &info);
    }
    if (!st) {
        stage = "calibration image";
        so.seed = seed + 1000; /* an independent exposure */
        st = sc_simulate_calibration(&r->scene, &so, &r->calib_image, &info, &err);
        mark_as_read(&r->calib_image, &info);
    }
    if (!st) {
        stage = "sc_calibrate";
        st = sc_calibrate(&r->calib_image, NULL, r->facts.name, NULL, &r->cal, &err);
    }
    if (st) {
        snprintf(msg, msg_size, "%s: %s: %s", r->facts.name, stage, err.message);
        *out = r;
        return -1;
    }
    if (sc_sources_find(&r->frame, &r->cal, &r->points, &r->point_count, &err)) {
        snprintf(msg, msg_size, "%s: sc_sources_find: %s", r->facts.name, err.message);
        r->points = NULL;
        r->point_count = 0;
    } else {
        msg[0] = 0;
    }
    const sc_sensor *s = &r->scene.sensor;
    acc_facts *f = &r->facts;
    f->width = r->frame.width;
    f->height = r->frame.height;
    f->bit_depth = s->bit_depth;
    f->shot_noise = (s->effects & SC_EFFECT_SHOT_NOISE) != 0;
    f->read_noise = (s->effects & SC_EFFECT_READ_NOISE) != 0;
    f->quantised = (s->effects & SC_EFFECT_QUANTISATION) != 0;
    f->any_effect = s->effects != 0;
    f->continuous = r->scene.time_model == SC_TIME_CONTINUOUS;
    f->frames_averaged = r->scene.calibration.frames_averaged;
    /* sc_simulate_calibration's info leaves peak_lobe_e 0: take the level the scene asks for */
    f->calib_lobe_peak_dn = r->scene.calibration.exposure == SC_CALIB_LOBE_FRACTION
                                ? r->scene.calibration.value * s->full_well_e / s->gain_e_per_dn
                                : NAN;
    f->clip_dn = s->dark_offset_dn + s->full_well_e / s->gain_e_per_dn;
    f->source_count = r->scene.source_count;
    f->truth_rotation = r->scene.rotation.schedule;
    f->user_rotation = f->truth_rotation;
    f->user_rotation.drift = 0; /* the motor's drift is unknown to the user */
    *out = r;
    return msg[0] ? -1 : 0;
}

const acc_facts *acc_sim_facts(const acc_run *r) { return &r->facts; }
const sc_image *acc_sim_frame(const acc_run *r) { return &r->frame; }
const sc_image *acc_sim_calibration_image(const acc_run *r) { return &r->calib_image; }
const sc_calibration *acc_sim_calibration(const acc_run *r) { return &r->cal; }

sc_status acc_sim_recover_with(const acc_run *r, const sc_psf *psf, double x, double y, sc_signal *s,
                               sc_error *err)
{
    sc_calibration c = r->cal;
    c.count = 1;
    c.psfs = (sc_psf *)psf;
    return sc_recover_signal(&r->frame, &c, x, y, &r->facts.user_rotation, NULL, s, err);
}

const sc_point *acc_sim_points(const acc_run *r, size_t *count)
{
    *count = r->point_count;
    return r->points;
}

void acc_sim_truth(const acc_run *r, size_t index, acc_truth *t)
{
    const sc_source *src = &r->scene.sources[index];
    sc_path_position(&src->path, 0.0, &t->x, &t->y);
    sc_wave_metrics m;
    sc_waveform_metrics(&src->waveform, r->scene.rotation.schedule.exposure_s, &m);
    t->fundamental_hz = m.fundamental_hz;
    t->percent_flicker = m.percent_flicker;
    t->flicker_index = m.flicker_index;
    t->duty = m.duty;
    t->wavelength_nm = sc_light_spectrum_peak_nm(&src->spectrum);
}

double acc_sim_nrmse(const acc_run *r, size_t index, const sc_signal *s)
{
    const sc_waveform *w = &r->scene.sources[index].waveform;
    double dt = 1.0 / s->sample_rate_hz, vu = 0, uu = 0, us = 0;
    double *u = malloc(s->n * sizeof *u);
    if (!u || s->n == 0) {
        free(u);
        return NAN;
    }
    for (size_t i = 0; i < s->n; i++) {
        u[i] = sc_waveform_integral(w, s->t_s[i] - dt / 2, s->t_s[i] + dt / 2) / dt;
        vu += s->value[i] * u[i];
        uu += u[i] * u[i];
        us += u[i];
    }
    double g = vu / uu, e2 = 0;
    for (size_t i = 0; i < s->n; i++)
        e2 += (s->value[i] - g * u[i]) * (s->value[i] - g * u[i]);
    free(u);
    return sqrt(e2 / (double)s->n) / (g * us / (double)s->n);
}

int acc_sim_select_sources(acc_run *r, int frame_only, char *msg, size_t msg_size)
{
    sc_source_options o;
    sc_source_options_init(&o);
    o.frame_only = frame_only;
    free(r->points);
    r->points = NULL;
    r->point_count = 0;
    sc_notes notes = {0};
    sc_error err;
    int rc = 0;
    if (sc_sources_select(&r->frame, &r->cal, &o, &r->points, &r->point_count, &notes, &err)) {
        snprintf(msg, msg_size, "%s: sc_sources_select: %s", r->facts.name, err.message);
        rc = -1;
    } else {
        snprintf(msg, msg_size, "%s", notes.count ? notes.items[0] : "");
    }
    sc_notes_free(&notes);
    return rc;
}

void acc_sim_free(acc_run *r)
{
    if (!r)
        return;
    free(r->points);
    sc_calibration_free(&r->cal);
    sc_image_free(&r->frame);
    sc_image_free(&r->calib_image);
    sc_scene_free(&r->scene);
    free(r);
}
