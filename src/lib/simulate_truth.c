/* Ground truth of a simulated frame: waveform samples and metrics, the rotation, where
 * each source and its lobes are, and for video scenes a truth video. */
#include "internal/simulate_render.h"

#include <spincam/fileio.h>
#include <spincam/json.h>

#include <math.h>
#include <spincam/capture.h>
#include <stdlib.h>
#include <string.h>

#define SC_TRUTH_SCHEMA "spincam-simulate-truth/1"
/* Samples per period for the flicker index; its error is at most 1 / this. */
#define SC_METRIC_SAMPLES 65536

void sc_waveform_metrics(const sc_waveform *w, double E, sc_wave_metrics *m)
{
    memset(m, 0, sizeof *m);
    m->fundamental_hz = sc_waveform_fundamental_hz(w);
    m->duty = w->kind == SC_WAVE_SQUARE ? w->duty : NAN;
    /* Whole periods when there are any, else the exposure. */
    double span = E;
    if (m->fundamental_hz > 0 && E * m->fundamental_hz >= 1)
        span = 1.0 / m->fundamental_hz;
    double sum = 0, above = 0, dt = span / SC_METRIC_SAMPLES;
    double *v = malloc(SC_METRIC_SAMPLES * sizeof *v);
    m->min = INFINITY;
    m->max = -INFINITY;
    for (int i = 0; i < SC_METRIC_SAMPLES; i++) {
        double x = sc_waveform_value(w, (i + 0.5) * dt);
        if (v)
            v[i] = x;
        sum += x;
    }
    m->mean = sum / SC_METRIC_SAMPLES;
    for (int i = 0; v && i < SC_METRIC_SAMPLES; i++) {
        if (v[i] > m->mean)
            above += v[i] - m->mean;
        m->min = fmin(m->min, v[i]);
        m->max = fmax(m->max, v[i]);
    }
    free(v);
    /* Closed forms where the waveform has them, so edges between samples do not count. */
    if (w->kind == SC_WAVE_SQUARE) {
        m->min = fmin(w->low, w->high);
        m->max = fmax(w->low, w->high);
        m->mean = w->low + (w->high - w->low) * w->duty;
        above = (w->high - m->mean) * w->duty * SC_METRIC_SAMPLES;
        sum = m->mean * SC_METRIC_SAMPLES;
    } else if (w->kind == SC_WAVE_SINE) {
        m->min = w->mean * (1 - w->depth);
        m->max = w->mean * (1 + w->depth);
    } else if (w->kind == SC_WAVE_MAINS) {
        m->min = w->floor;
        m->max = w->floor + w->amplitude;
    }
    m->percent_flicker = m->max + m->min > 0 ? 100 * (m->max - m->min) / (m->max + m->min) : 0;
    m->flicker_index = sum > 0 ? above / sum : 0;
}

static cJSON *waveform_json(const sc_waveform *w)
{
    static const char *const names[] = {"dc", "sine", "square", "mains", "table", "strobe", "sum"};
    cJSON *o = cJSON_CreateObject();
    cJSON_AddStringToObject(o, "type", names[w->kind]);
    switch (w->kind) {
    case SC_WAVE_DC:
        sc_json_add_number(o, "level", w->level);
        break;
    case SC_WAVE_SINE:
        sc_json_add_number(o, "mean", w->mean);
        sc_json_add_number(o, "depth", w->depth);
        sc_json_add_number(o, "frequency_hz", w->freq_hz);
        sc_json_add_number(o, "phase_cycles", w->phase_cycles);
        break;
    case SC_WAVE_SQUARE:
        sc_json_add_number(o, "frequency_hz", w->freq_hz);
        sc_json_add_number(o, "duty", w->duty);
        sc_json_add_number(o, "low", w->low);
        sc_json_add_number(o, "high", w->high);
        sc_json_add_number(o, "phase_cycles", w->phase_cycles);
        break;
    case SC_WAVE_MAINS:
        sc_json_add_number(o, "line_frequency_hz", w->freq_hz);
        sc_json_add_number(o, "amplitude", w->amplitude);
        sc_json_add_number(o, "floor", w->floor);
        sc_json_add_number(o, "phase_cycles", w->phase_cycles);
        break;
    case SC_WAVE_TABLE:
        cJSON_AddNumberToObject(o, "samples", (double)w->count);
        cJSON_AddBoolToObject(o, "periodic", w->periodic);
        break;
    case SC_WAVE_STROBE: {
        cJSON *fl = cJSON_AddArrayToObject(o, "flashes");
        for (size_t i = 0; i < w->count; i++) {
            double v[2] = {w->flash_start_s[i], w->flash_width_s[i]};
            cJSON_AddItemToArray(fl, cJSON_CreateDoubleArray(v, 2));
        }
        sc_json_add_number(o, "high", w->high);
        sc_json_add_number(o, "low", w->low);
        break;
    }
    case SC_WAVE_SUM: {
        cJSON *t = cJSON_AddArrayToObject(o, "terms");
        for (size_t i = 0; i < w->count; i++)
            cJSON_AddItemToArray(t, waveform_json(&w->terms[i]));
        break;
    }
    }
    return o;
}

static void add_metrics(cJSON *o, const sc_wave_metrics *m)
{
    sc_json_add_number(o, "fundamental_hz", m->fundamental_hz > 0 ? m->fundamental_hz : NAN);
    sc_json_add_number(o, "percent_flicker", m->percent_flicker);
    sc_json_add_number(o, "flicker_index", m->flicker_index);
    sc_json_add_number(o, "duty", m->duty);
    sc_json_add_number(o, "mean_level", m->mean);
    sc_json_add_number(o, "min_level", m->min);
    sc_json_add_number(o, "max_level", m->max);
}

/* Share of the order's arc (at its peak radius, over the sweep) that lies on the sensor. */
static double arc_on_sensor(const sc_scene *sc, double x, double y, double r, double a0, double a1)
{
    const int n = 2000;
    int in = 0;
    double W = (double)sc->sensor.width - 1, H = (double)sc->sensor.height - 1;
    for (int i = 0; i <= n; i++) {
        double a = (a0 + (a1 - a0) * i / n) * M_PI / 180;
        double px = x + r * cos(a), py = y - r * sin(a);
        in += px >= 0 && py >= 0 && px <= W && py <= H;
    }
    return (double)in / (n + 1);
}

static cJSON *source_json(const sc_scene *sc, size_t i, const sci_render_source *rs)
{
    static const char *const kinds[] = {"point", "disk", "sprite", "text"};
    const sc_source *s = &sc->sources[i];
    const sc_rotation *rot = &sc->rotation.schedule;
    double E = rot->exposure_s;
    cJSON *o = cJSON_CreateObject();
    cJSON_AddNumberToObject(o, "index", (double)i);
    if (s->name)
        cJSON_AddStringToObject(o, "name", s->name);
    cJSON_AddStringToObject(o, "type", kinds[s->kind]);
    double x = s->path.start[0], y = s->path.start[1];
    sc_json_add_number(o, "x", x);
    sc_json_add_number(o, "y", y);
    cJSON_AddBoolToObject(o, "moving", s->path.kind != SC_PATH_STATIC);
    cJSON_AddBoolToObject(o, "on_sensor", x >= -0.5 && y >= -0.5 && x <= (double)sc->sensor.width - 0.5 &&
                                              y <= (double)sc->sensor.height - 0.5);
    sc_json_add_number(o, "photons", s->photons);
    if (s->peak_lobe_e > 0)
        sc_json_add_number(o, "peak_lobe_electrons", s->peak_lobe_e);
    if (sc->optics.kind == SC_PSF_GRATING)
        sc_json_add_number(o, "spectrum_peak_nm", sc_light_spectrum_peak_nm(&s->spectrum));
    cJSON_AddItemToObject(o, "waveform", waveform_json(&s->waveform));
    sc_wave_metrics m;
    sc_waveform_metrics(&s->waveform, E, &m);
    add_metrics(o, &m);
    double electrons = s->photons * sc->sensor.quantum_efficiency * sc_waveform_integral(&s->waveform, 0, E) / E;
    sc_json_add_number(o, "electrons_before_grating", electrons);
    /* Orders and their arcs. */
    double th0 = sc_scene_angle_at(&sc->rotation, 0), th1 = sc_scene_angle_at(&sc->rotation, E);
    double first = NAN;
    cJSON *orders = cJSON_AddArrayToObject(o, "orders");
    cJSON *full = cJSON_AddArrayToObject(o, "first_orders_fully_on_sensor");
    for (size_t k = 0; k < rs->psf.order_count; k++) {
        const sc_order_info *oi = &rs->psf.orders[k];
        if (!(oi->efficiency > 0) || !isfinite(oi->radius_px))
            continue;
        cJSON *e = cJSON_CreateObject();
        int ord[2] = {oi->m, oi->n};
        cJSON_AddItemToObject(e, "order", cJSON_CreateIntArray(ord, 2));
        sc_json_add_number(e, "efficiency", oi->efficiency);
        sc_json_add_number(e, "radius_px", oi->radius_px);
        if (oi->radius_px > 0) {
            sc_json_add_number(e, "radius_range_px_lo", oi->r_lo_px);
            sc_json_add_number(e, "radius_range_px_hi", oi->r_hi_px);
            double a0 = oi->angle0_deg + th0, a1 = oi->angle0_deg + th1;
            double frac = arc_on_sensor(sc, x, y, oi->radius_px, a0, a1);
            sc_json_add_number(e, "display_angle_start_deg", a0);
            sc_json_add_number(e, "display_angle_end_deg", a1);
            sc_json_add_number(e, "arc_fraction_on_sensor", frac);
            int is_first = abs(oi->m) + abs(oi->n) == 1 || (sc->optics.kind == SC_PSF_STAR);
            if (is_first && !isfinite(first))
                first = oi->radius_px;
            if (is_first && frac == 1.0)
                cJSON_AddItemToArray(full, cJSON_Duplicate(e, 1));
        } else {
            double in = x >= 0 && y >= 0 && x <= (double)sc->sensor.width - 1 && y <= (double)sc->sensor.height - 1;
            sc_json_add_number(e, "arc_fraction_on_sensor", in);
        }
        cJSON_AddItemToArray(orders, e);
    }
    sc_json_add_number(o, "first_order_peak_radius_px", first);
    /* How the waveform lies on the arc: degrees and pixels (at the peak radius) per period. */
    double deg_s = sc_rotation_speed_deg_s(rot);
    double dpp = m.fundamental_hz > 0 ? deg_s / m.fundamental_hz : NAN;
    sc_json_add_number(o, "deg_per_period", dpp);
    sc_json_add_number(o, "px_per_period_at_peak_radius", first * dpp * M_PI / 180);
    sc_json_add_number(o, "periods_in_exposure", m.fundamental_hz > 0 ? E * m.fundamental_hz : NAN);
    /* The waveform on a fine grid: at least 32 samples per period of its bandwidth. */
    double bw = sc_waveform_bandwidth_hz(&s->waveform);
    double want = ceil(32 * E * bw) + 1;
    size_t n = want < 1001 ? 1001 : want > 100001 ? 100001 : (size_t)want;
    double *t = malloc(n * sizeof *t), *v = malloc(n * sizeof *v);
    if (t && v) {
        for (size_t j = 0; j < n; j++) {
            t[j] = E * (double)j / (double)(n - 1);
            v[j] = sc_waveform_value(&s->waveform, t[j]);
        }
        cJSON_AddItemToObject(o, "t_s", cJSON_CreateDoubleArray(t, (int)n));
        cJSON_AddItemToObject(o, "value", cJSON_CreateDoubleArray(v, (int)n));
    }
    free(t);
    free(v);
    return o;
}

static sc_status write_video(const sc_scene *sc, const sci_render_source *rs, size_t frames,
                             sc_atomic_file *out, const sc_simulate_options *opts, sc_error *err)
{
    size_t max_bytes = opts ? opts->max_memory_bytes : 0;
    size_t W = sc->sensor.width, H = sc->sensor.height, n = W * H;
    /* Written page by page: one page and its accumulator are held at a time (an output
     * that cannot seek, a FIFO or a device, also holds the compressed file). */
    double need = (double)n * (sizeof(float) + sizeof(double));
    if (max_bytes && need > (double)max_bytes)
        return sc_error_set(err, SC_ERR_LIMIT, "%s: a page of the truth video (%zux%zu) needs %.3g MiB, over "
                            "the memory limit of %.3g MiB (a smaller sensor, or --max-memory raises it)",
                            sc->path, W, H, need / 1048576.0, (double)max_bytes / 1048576.0);
    sc_image page = {0};
    double *acc = malloc(n * sizeof *acc);
    sc_status st = acc ? sc_image_alloc(&page, W, H, err)
                       : sc_error_set(err, SC_ERR_NOMEM, "out of memory for the truth video");
    sc_image_pages *writer = NULL;
    sc_image_write_options wo;
    sc_simulate_write_options(opts, &wo);
    if (st == SC_OK)
        st = sc_image_pages_begin(out, frames, (uint64_t)n * frames * sizeof(float), SC_SAMPLE_FLOAT32, &wo,
                                  &writer, err);
    double E = sc->rotation.schedule.exposure_s, dt = E / (double)frames;
    for (size_t p = 0; p < frames && st == SC_OK; p++) {
        memset(acc, 0, n * sizeof *acc);
        double t0 = (double)p * dt, tm = t0 + 0.5 * dt;
        for (size_t i = 0; i < sc->source_count; i++) {
            const sc_source *s = &sc->sources[i];
            double e = s->photons * sc->sensor.quantum_efficiency * sc_waveform_integral(&s->waveform, t0, t0 + dt) / E;
            double x, y;
            sc_path_position(&s->path, tm, &x, &y);
            if (e > 0)
                sci_render_object(acc, W, H, &rs[i], x, y, e);
        }
        for (size_t j = 0; j < n; j++)
            page.data[j] = (float)acc[j];
        st = sc_image_pages_add(writer, &page, err);
    }
    if (writer) {
        sc_error end_err;
        sc_status end = sc_image_pages_end(writer, st ? &end_err : err);
        st = st ? st : end;
    }
    sc_image_free(&page);
    free(acc);
    return st;
}

/* The truth's header: schema, conventions, the time model and the capture. */
static void add_header(cJSON *root, const sc_scene *sc, const sc_simulate_options *opts)
{
    const sc_rotation *rot = &sc->rotation.schedule;
    double E = rot->exposure_s;
    int model = opts && opts->time_model >= 0 ? opts->time_model : (int)sc->time_model;
    cJSON_AddStringToObject(root, "schema", SC_TRUTH_SCHEMA);
    cJSON_AddStringToObject(root, "scene", sc->path);
    cJSON_AddNumberToObject(root, "seed", opts ? (double)opts->seed : 1);
    cJSON_AddStringToObject(root, "conventions",
                            "(x, y) = (column, row), y down, pixel centres at integers; angles in degrees, "
                            "positive = counter-clockwise as displayed; order (m, n) at display angle "
                            "atan2(-n, m) + theta; t = 0 at the start of the exposure");
    cJSON_AddStringToObject(root, "brightness_unit",
                            "photons: sent by a source over the exposure at waveform level 1, before the grating");
    cJSON_AddStringToObject(root, "time_model", model == SC_TIME_DISCRETE ? "discrete" : "continuous");
    size_t steps = model == SC_TIME_DISCRETE ? (opts && opts->time_steps ? opts->time_steps : sc->time_steps)
                                             : sc_simulate_substeps(sc);
    cJSON_AddNumberToObject(root, "time_steps", (double)steps);
    sc_json_add_number(root, "rotation_per_step_deg", steps ? sc_rotation_sweep_deg(rot) / (double)steps : NAN);
    sc_json_add_number(root, "exposure_s", E);
    cJSON *cap = cJSON_AddObjectToObject(root, "capture");
    cJSON_AddStringToObject(cap, "architecture", sc_architecture_name(sc->capture.arch));
    sc_capture_gate g;
    if (sc->capture.arch != SC_ARCH_SPINNING_GRATING && sc_capture_gate_build(sc, &g, NULL) == SC_OK) {
        sc_json_add_number(cap, "row_time_s", sc->capture.row_time_s);
        cJSON_AddNumberToObject(cap, "steps", (double)g.steps);
        sc_json_add_number(cap, "step_s", g.step_s);
        cJSON_AddNumberToObject(cap, "window_steps", (double)g.window_steps);
        cJSON_AddNumberToObject(cap, "frame_rows", (double)g.rows_out);
        sc_capture_gate_free(&g);
    }
}

/* The rotation, the sensor and the optics as simulated. */
static void add_rig(cJSON *root, const sc_scene *sc)
{
    const sc_rotation *rot = &sc->rotation.schedule;
    double E = rot->exposure_s;
    sc_json_add_number(root, "rpm", rot->rpm);
    cJSON_AddStringToObject(root, "direction", rot->direction == SC_CCW ? "ccw" : "cw");
    sc_json_add_number(root, "start_angle_deg", sc_scene_angle_at(&sc->rotation, 0));
    sc_json_add_number(root, "end_angle_deg", sc_scene_angle_at(&sc->rotation, E));
    sc_json_add_number(root, "deg_per_s", sc_rotation_speed_deg_s(rot));
    sc_json_add_number(root, "sweep_deg", sc_rotation_sweep_deg(rot));
    sc_json_add_number(root, "speed_drift", rot->drift);
    sc_json_add_number(root, "wobble_amplitude_deg", sc->rotation.wobble_amplitude_deg);
    sc_json_add_number(root, "wobble_hz", sc->rotation.wobble_hz);
    cJSON_AddNumberToObject(root, "image_width", (double)sc->sensor.width);
    cJSON_AddNumberToObject(root, "image_height", (double)sc->sensor.height);
    sc_json_add_number(root, "pixel_pitch_um", sc->sensor.pixel_pitch_m * 1e6);
    sc_json_add_number(root, "blur_sigma_px", sc->optics.blur_sigma_px);
    if (sc->optics.kind == SC_PSF_GRATING) {
        sc_json_add_number(root, "focal_length_mm", sc->optics.focal_length_m * 1e3);
        sc_json_add_number(root, "grating_lines_per_mm", sc->optics.lines_per_mm);
    }
}

/* A video scene's truth video, beside the JSON (NAME.json -> NAME.video.tif), and its
 * entry in the JSON. */
static sc_status write_truth_video(const sc_scene *sc, const sc_simulate_options *opts, const char *json_path,
                                   sci_render_source *rs, cJSON *root, sc_atomic_file *video_out, sc_error *err)
{
    size_t frames = sc->video_frames;
    size_t len = strlen(json_path);
    char *video = malloc(len + 16);
    if (!video)
        return sc_error_set(err, SC_ERR_NOMEM, "out of memory");
    memcpy(video, json_path, len + 1);
    if (len > 5 && strcmp(video + len - 5, ".json") == 0)
        video[len - 5] = '\0';
    strcat(video, ".video.tif");
    sc_status st = sc_atomic_begin(video_out, video, SC_OUTPUT_BINARY, err);
    if (st == SC_OK)
        st = write_video(sc, rs, frames, video_out, opts, err);
    const char *base = strrchr(video, '/');
    cJSON *v = cJSON_AddObjectToObject(root, "video");
    cJSON_AddStringToObject(v, "file", base ? base + 1 : video);
    cJSON_AddNumberToObject(v, "frames", (double)frames);
    cJSON_AddStringToObject(v, "unit", "electrons per frame before the grating (page k covers [k, k+1) E / frames)");
    free(video);
    return st;
}

static sc_status truth_write_to(const sc_scene *sc, const sc_simulate_options *opts, const char *json_path,
                                sc_atomic_file *json_out, sc_atomic_file *video_out, sc_error *err)
{
    memset(json_out, 0, sizeof *json_out);
    memset(video_out, 0, sizeof *video_out);
    if (sc_scene_is_video(sc) && sc_output_is_stdout(json_path))
        return sc_error_set(err, SC_ERR_INVALID, "-: the truth of a video scene has its video beside its "
                            "JSON; give a file name");
    sci_render_source *rs = NULL;
    sc_status st = sci_render_sources_prepare(sc, &rs, err);
    if (st != SC_OK)
        return st;
    double E = sc->rotation.schedule.exposure_s;
    cJSON *root = cJSON_CreateObject();
    add_header(root, sc, opts);
    add_rig(root, sc);
    cJSON *arr = cJSON_AddArrayToObject(root, "sources");
    for (size_t i = 0; i < sc->source_count; i++)
        cJSON_AddItemToArray(arr, source_json(sc, i, &rs[i]));
    /* The first source's metrics at the top level, as the samples' truth files have them. */
    sc_wave_metrics m;
    sc_waveform_metrics(&sc->sources[0].waveform, E, &m);
    add_metrics(root, &m);
    double xy[2] = {sc->sources[0].path.start[0], sc->sources[0].path.start[1]};
    cJSON_AddItemToObject(root, "source_xy", cJSON_CreateDoubleArray(xy, 2));
    st = sc_atomic_begin(json_out, json_path, SC_OUTPUT_TEXT, err);
    if (st == SC_OK && sc_scene_is_video(sc))
        st = write_truth_video(sc, opts, json_path, rs, root, video_out, err);
    if (st == SC_OK)
        st = sc_json_write_to(json_out, root, err);
    if (st != SC_OK) {
        sc_atomic_abort(video_out);
        sc_atomic_abort(json_out);
    }
    cJSON_Delete(root);
    sci_render_sources_free(sc, rs);
    return st;
}

/* The truth reads photons: a scene whose brightness was not resolved is resolved on a
 * copy first. */
sc_status sc_simulate_truth_write_to(const sc_scene *sc, const sc_simulate_options *opts, const char *json_path,
                                     sc_atomic_file *json_out, sc_atomic_file *video_out, sc_error *err)
{
    memset(json_out, 0, sizeof *json_out);
    memset(video_out, 0, sizeof *video_out);
    sc_scene copy;
    sc_source *own;
    sc_status st = sci_scene_with_brightness(sc, &copy, &own, err);
    if (st)
        return st;
    st = truth_write_to(own ? &copy : sc, opts, json_path, json_out, video_out, err);
    free(own);
    return st;
}

sc_status sc_simulate_write_truth(const sc_scene *sc, const sc_simulate_options *opts, const char *json_path,
                                  sc_error *err)
{
    sc_atomic_file outs[2]; /* the video, then the JSON that names it */
    sc_status st = sc_simulate_truth_write_to(sc, opts, json_path, &outs[1], &outs[0], err);
    if (st != SC_OK)
        return st;
    return sc_atomic_commit_all(outs, 2, err);
}
