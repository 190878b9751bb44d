/* The forward model: time sub-steps, the sensor, the frame and the calibration image. */
#include "internal/simulate_render.h"

#include <gsl/gsl_randist.h>
#include <gsl/gsl_rng.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

/* Sub-steps of a continuous render are capped so a mistaken scene cannot run for hours. */
#define SC_MAX_SUBSTEPS ((size_t)20000000)
/* Sub-steps per period of the waveform's highest frequency. */
#define SC_SUBSTEPS_PER_PERIOD 8

void sc_simulate_options_init(sc_simulate_options *o)
{
    o->seed = 1;
    o->time_model = -1;
    o->time_steps = 0;
    o->max_memory_bytes = 0;
    o->progress = NULL;
    o->progress_data = NULL;
    o->compression = SC_TIFF_DEFLATE;
}

void sc_simulate_write_options(const sc_simulate_options *opts, sc_image_write_options *wo)
{
    sc_image_write_options_init(wo);
    wo->compression = opts ? opts->compression : SC_TIFF_DEFLATE;
    wo->predictor = SC_TIFF_PREDICTOR_INTEGER;
}

static sc_status object_points(const sc_source *src, sci_render_source *rs, sc_error *err)
{
    if (src->kind == SC_SRC_TEXT) {
        sc_status st = sci_text_points(src->text, src->dot_px, &rs->points, &rs->point_count, err);
        for (size_t i = 0; st == SC_OK && i < rs->point_count; i++)
            rs->points[3 * i + 2] = (float)(1.0 / (double)rs->point_count);
        return st;
    }
    size_t cap = 1;
    if (src->kind == SC_SRC_DISK) {
        double h = fmin(1.0, src->radius_px / 4);
        long k = (long)ceil(src->radius_px / h);
        cap = (size_t)((2 * k + 1) * (2 * k + 1));
    } else if (src->kind == SC_SRC_SPRITE) {
        cap = src->sprite.width * src->sprite.height;
    }
    rs->points = malloc(3 * cap * sizeof *rs->points);
    if (!rs->points)
        return sc_error_set(err, SC_ERR_NOMEM, "out of memory");
    size_t n = 0;
    double sum = 0;
    if (src->kind == SC_SRC_POINT) {
        rs->points[0] = rs->points[1] = 0;
        rs->points[2] = 1;
        n = 1;
        sum = 1;
    } else if (src->kind == SC_SRC_DISK) {
        /* Lit points on a lattice of at most 1 px spacing, centred on the path position. */
        double h = fmin(1.0, src->radius_px / 4), R = src->radius_px;
        long k = (long)ceil(R / h);
        for (long j = -k; j <= k; j++)
            for (long i = -k; i <= k; i++)
                if (hypot(i * h, j * h) <= R) {
                    rs->points[3 * n] = (float)(i * h);
                    rs->points[3 * n + 1] = (float)(j * h);
                    rs->points[3 * n + 2] = 1;
                    n++;
                    sum += 1;
                }
    } else {
        const sc_image *im = &src->sprite;
        double cx = 0.5 * ((double)im->width - 1), cy = 0.5 * ((double)im->height - 1);
        for (size_t i = 0; i < im->width * im->height; i++)
            if (im->data[i] > 0) {
                rs->points[3 * n] = (float)((double)(i % im->width) - cx);
                rs->points[3 * n + 1] = (float)((double)(i / im->width) - cy);
                rs->points[3 * n + 2] = im->data[i];
                sum += im->data[i];
                n++;
            }
    }
    for (size_t i = 0; i < n; i++)
        rs->points[3 * i + 2] = (float)(rs->points[3 * i + 2] / sum);
    rs->point_count = n;
    return SC_OK;
}

sc_status sci_render_sources_prepare(const sc_scene *sc, sci_render_source **out, sc_error *err)
{
    sci_render_source *rs = calloc(sc->source_count, sizeof *rs);
    if (!rs)
        return sc_error_set(err, SC_ERR_NOMEM, "out of memory");
    for (size_t i = 0; i < sc->source_count; i++) {
        sc_status st = sc_simulate_psf_samples(sc, i, &rs[i].psf, err);
        if (st == SC_OK)
            st = object_points(&sc->sources[i], &rs[i], err);
        rs[i].blurred = sc->optics.blur_sigma_px > 0;
        if (st == SC_OK && rs[i].blurred) {
            rs[i].splat_weights = malloc(6 * (SC_SPLAT_PHASES + 1) * sizeof *rs[i].splat_weights);
            if (!rs[i].splat_weights)
                st = sc_error_set(err, SC_ERR_NOMEM, "out of memory");
            for (size_t k = 0; st == SC_OK && k <= SC_SPLAT_PHASES; k++)
                sci_splat_weights((double)k / SC_SPLAT_PHASES, rs[i].splat_weights + 6 * k);
        }
        if (st != SC_OK) {
            sci_render_sources_free(sc, rs);
            return st;
        }
    }
    *out = rs;
    return SC_OK;
}

void sci_render_sources_free(const sc_scene *sc, sci_render_source *rs)
{
    if (!rs)
        return;
    for (size_t i = 0; i < sc->source_count; i++) {
        sc_psf_samples_free(&rs[i].psf);
        free(rs[i].points);
        free(rs[i].splat_weights);
    }
    free(rs);
}

static double path_speed(const sc_path *p)
{
    switch (p->kind) {
    case SC_PATH_STATIC:
        return 0;
    case SC_PATH_LINEAR:
    case SC_PATH_BOUNCE:
        return hypot(p->velocity[0], p->velocity[1]);
    case SC_PATH_CIRCLE:
        return 2 * M_PI * p->radius_px / p->period_s;
    }
    return 0;
}

static size_t substeps_for(const sc_scene *sc, const sci_render_source *rs)
{
    const sc_scene_rotation *r = &sc->rotation;
    double E = r->schedule.exposure_s;
    /* Largest angular speed (rad/s): the motor at its fastest plus the wobble's peak rate. */
    double w = sc_rotation_speed_deg_s(&r->schedule) * (1 + fmax(0, r->schedule.drift));
    w += 2 * M_PI * r->wobble_hz * r->wobble_amplitude_deg;
    w *= M_PI / 180;
    double need = 1;
    for (size_t i = 0; i < sc->source_count; i++) {
        const sc_source *s = &sc->sources[i];
        double rmax = rs ? rs[i].psf.r_max_px : 0;
        need = fmax(need, w * E * rmax / sc->substep_px);
        need = fmax(need, path_speed(&s->path) * E / sc->substep_px);
        need = fmax(need, SC_SUBSTEPS_PER_PERIOD * E * sc_waveform_bandwidth_hz(&s->waveform));
    }
    need = ceil(need);
    return need > (double)SC_MAX_SUBSTEPS ? SC_MAX_SUBSTEPS + 1 : (size_t)need;
}

size_t sc_simulate_substeps(const sc_scene *sc)
{
    sci_render_source *rs = NULL;
    if (sci_render_sources_prepare(sc, &rs, NULL) != SC_OK)
        return 0;
    size_t n = substeps_for(sc, rs);
    sci_render_sources_free(sc, rs);
    return n;
}

/* The sensor: electrons in acc -> the values written (DN, or electrons / gain). With
 * frames > 1 it gives the average of that many exposures, drawn directly: a sum of N
 * Poisson counts of mean e is a Poisson count of mean N e, and N read noises add to a
 * Gaussian of sigma sqrt(N) sigma_read; saturation and quantisation act on the average. */
void sci_render_apply_sensor(const sc_sensor *s, const double *acc, float *out, size_t n, size_t frames, gsl_rng *rng)
{
    unsigned fx = s->effects;
    double dn_max = ldexp(1.0, s->bit_depth) - 1, N = (double)frames;
    double read_sigma = s->read_noise_e / sqrt(N);
    for (size_t i = 0; i < n; i++) {
        double e = acc[i];
        if ((fx & SC_EFFECT_SHOT_NOISE) && e > 0) {
            /* Poisson counts; beyond 1e8 electrons the Gaussian limit is exact to 1e-4. */
            double mu = N * e;
            e = (mu < 1e8 ? (double)gsl_ran_poisson(rng, mu) : mu + sqrt(mu) * gsl_ran_ugaussian(rng)) / N;
        }
        if (fx & SC_EFFECT_READ_NOISE)
            e += gsl_ran_gaussian_ziggurat(rng, read_sigma);
        if ((fx & SC_EFFECT_SATURATION) && e > s->full_well_e)
            e = s->full_well_e;
        double v = e / s->gain_e_per_dn;
        if (fx & SC_EFFECT_DARK_OFFSET)
            v += s->dark_offset_dn;
        if (fx & SC_EFFECT_QUANTISATION)
            v = fmin(fmax(nearbyint(v), 0), dn_max);
        out[i] = (float)v;
    }
}

static sc_status check_sources(const sc_scene *sc, const sci_render_source *rs, sc_notes *notes, sc_error *err)
{
    double W = (double)sc->sensor.width, H = (double)sc->sensor.height;
    for (size_t i = 0; i < sc->source_count; i++) {
        const sc_source *s = &sc->sources[i];
        if (s->path.kind != SC_PATH_STATIC)
            continue;
        double x = s->path.start[0], y = s->path.start[1];
        if (x >= -0.5 && y >= -0.5 && x <= W - 0.5 && y <= H - 0.5)
            continue;
        if (rs[i].psf.total <= 0)
            return sc_error_set(err, SC_ERR_INVALID,
                                "%s: sources[%zu]: at (%g, %g) it is off the %gx%g sensor and none of its PSF reaches it",
                                sc->path, i, x, y, W, H);
        if (notes)
            sc_notes_add(notes, "sources[%zu] at (%g, %g) is off the sensor; only its lobes land on it", i, x, y);
    }
    return SC_OK;
}

/* The render holds a double accumulator and the float frame: refused over the limit. */
static sc_status alloc_acc(const sc_scene *sc, size_t max_bytes, double **acc, sc_error *err)
{
    double need = (double)sc->sensor.width * (double)sc->sensor.height * (sizeof **acc + sizeof(float));
    *acc = NULL;
    if (max_bytes && need > (double)max_bytes)
        return sc_error_set(err, SC_ERR_LIMIT, "%s: rendering the %zux%zu frame needs %.3g MiB, over the memory "
                            "limit of %.3g MiB (--max-memory raises it)", sc->path, sc->sensor.width,
                            sc->sensor.height, need / 1048576.0, (double)max_bytes / 1048576.0);
    *acc = calloc(sc->sensor.width * sc->sensor.height, sizeof **acc);
    return *acc ? SC_OK : sc_error_set(err, SC_ERR_NOMEM, "out of memory for a %zux%zu frame", sc->sensor.width, sc->sensor.height);
}

/* Brightest value of acc farther than `guard` px from every source (all of it if guard 0). */
double sci_render_peak_outside(const sc_scene *sc, const double *acc, double guard)
{
    double best = 0;
    size_t W = sc->sensor.width, H = sc->sensor.height;
    for (size_t y = 0; y < H; y++)
        for (size_t x = 0; x < W; x++) {
            double v = acc[y * W + x];
            if (v <= best)
                continue;
            int near = 0;
            for (size_t i = 0; i < sc->source_count && guard > 0 && !near; i++)
                near = hypot((double)x - sc->sources[i].path.start[0], (double)y - sc->sources[i].path.start[1]) < guard;
            if (!near)
                best = v;
        }
    return best;
}

/* The DC spot's radius excluded when the calibration is exposed on its lobes. */
#define SC_CALIB_DC_GUARD_PX 12.0

/* Blur, background, then the sensor into out. */
static sc_status finish(const sc_scene *sc, double *acc, gsl_rng *rng, sc_image *out, sc_render_info *info,
                        sc_error *err)
{
    size_t n = sc->sensor.width * sc->sensor.height;
    if (sc->optics.blur_sigma_px > 0) {
        sc_status st = sci_render_blur(acc, sc->sensor.width, sc->sensor.height, sc->optics.blur_sigma_px, err);
        if (st != SC_OK)
            return st;
    }
    if (sc->background_e > 0)
        for (size_t i = 0; i < n; i++)
            acc[i] += sc->background_e;
    double energy = 0;
    for (size_t i = 0; i < n; i++)
        energy += acc[i];
    if (info) {
        info->energy_e = energy;
        info->peak_lobe_e = sci_render_peak_outside(sc, acc, SC_CALIB_DC_GUARD_PX);
        info->is_uint16 = (sc->sensor.effects & SC_EFFECT_QUANTISATION) != 0;
    }
    sci_render_apply_sensor(&sc->sensor, acc, out->data, n, 1, rng);
    return SC_OK;
}

static sc_status simulate_frame(const sc_scene *sc, const sc_simulate_options *opts, sc_image *out,
                                sc_render_info *info, sc_notes *notes, sc_error *err)
{
    sc_simulate_options defaults;
    if (!opts) {
        sc_simulate_options_init(&defaults);
        opts = &defaults;
    }
    sc_render_info local;
    if (!info)
        info = &local;
    memset(info, 0, sizeof *info);
    if (sc->capture.arch != SC_ARCH_SPINNING_GRATING)
        return sci_simulate_gated_frame(sc, opts, out, info, notes, err); /* opts set above */
    sci_render_source *rs = NULL;
    sc_status st = sci_render_sources_prepare(sc, &rs, err);
    if (st != SC_OK)
        return st;
    double *acc = NULL;
    gsl_rng *rng = NULL;
    memset(out, 0, sizeof *out);
    if ((st = check_sources(sc, rs, notes, err)) != SC_OK || (st = alloc_acc(sc, opts->max_memory_bytes, &acc, err)) != SC_OK)
        goto done;
    int model = opts->time_model >= 0 ? opts->time_model : (int)sc->time_model;
    size_t N;
    if (model == SC_TIME_DISCRETE) {
        N = opts->time_steps ? opts->time_steps : sc->time_steps;
        if (N == 0) {
            st = sc_error_set(err, SC_ERR_INVALID, "%s: the discrete time model needs time_steps", sc->path);
            goto done;
        }
    } else {
        N = substeps_for(sc, rs);
        if (N > SC_MAX_SUBSTEPS) {
            st = sc_error_set(err, SC_ERR_LIMIT, "%s: the scene needs more than %zu time sub-steps (exposure too long for the PSF size or the waveform)",
                              sc->path, SC_MAX_SUBSTEPS);
            goto done;
        }
    }
    double E = sc->rotation.schedule.exposure_s, dt = E / (double)N;
    double qe = sc->sensor.quantum_efficiency;
    for (size_t k = 0; k < N; k++) {
        double t0 = (double)k * dt, t1 = (double)(k + 1) * dt, tm = 0.5 * (t0 + t1);
        double theta = sc_scene_angle_at(&sc->rotation, tm);
        int lit = 0;
        for (size_t i = 0; i < sc->source_count; i++) {
            const sc_source *s = &sc->sources[i];
            /* Box average over the sub-step (continuous) or the step-centre value (discrete). */
            double L = model == SC_TIME_DISCRETE ? sc_waveform_value(&s->waveform, tm) * dt
                                                 : sc_waveform_integral(&s->waveform, t0, t1);
            double e = s->photons * qe * L / E;
            if (!(e > 0))
                continue;
            double x, y;
            sc_path_position(&s->path, tm, &x, &y);
            info->splats += sci_render_place(acc, sc->sensor.width, sc->sensor.height, &rs[i], x, y, theta, e);
            lit = 1;
        }
        info->lit_substeps += (size_t)lit;
        if (opts->progress && ((k + 1) % (N / 100 + 1) == 0 || k + 1 == N))
            opts->progress(opts->progress_data, k + 1, N);
    }
    info->substeps = N;
    if ((st = sc_image_alloc(out, sc->sensor.width, sc->sensor.height, err)) != SC_OK)
        goto done;
    rng = gsl_rng_alloc(gsl_rng_mt19937);
    if (!rng) {
        st = sc_error_set(err, SC_ERR_NOMEM, "out of memory");
        goto done;
    }
    gsl_rng_set(rng, opts->seed);
    st = finish(sc, acc, rng, out, info, err);
done:
    if (st != SC_OK)
        sc_image_free(out);
    gsl_rng_free(rng);
    free(acc);
    sci_render_sources_free(sc, rs);
    return st;
}

static sc_status simulate_calibration(const sc_scene *sc, const sc_simulate_options *opts, sc_image *out,
                                      sc_render_info *info, sc_error *err)
{
    sc_simulate_options defaults;
    if (!opts) {
        sc_simulate_options_init(&defaults);
        opts = &defaults;
    }
    sc_render_info local;
    if (!info)
        info = &local;
    memset(info, 0, sizeof *info);
    memset(out, 0, sizeof *out);
    sci_render_source *rs = NULL;
    sc_status st = sci_render_sources_prepare(sc, &rs, err);
    if (st != SC_OK)
        return st;
    size_t n = sc->sensor.width * sc->sensor.height;
    double *acc = NULL;
    gsl_rng *rng = NULL;
    if ((st = alloc_acc(sc, opts->max_memory_bytes, &acc, err)) != SC_OK)
        goto done;
    double E = sc->rotation.schedule.exposure_s;
    for (size_t i = 0; i < sc->source_count; i++) {
        const sc_source *s = &sc->sources[i];
        double e = s->photons * sc->sensor.quantum_efficiency * sc_waveform_integral(&s->waveform, 0, E) / E;
        if (e > 0)
            info->splats += sci_render_place(acc, sc->sensor.width, sc->sensor.height, &rs[i], s->path.start[0],
                                            s->path.start[1], 0.0, e);
    }
    if (sc->optics.blur_sigma_px > 0 &&
        (st = sci_render_blur(acc, sc->sensor.width, sc->sensor.height, sc->optics.blur_sigma_px, err)) != SC_OK)
        goto done;
    double scale = sc->calibration.value;
    if (sc->calibration.exposure != SC_CALIB_SCALE) {
        double peak = sci_render_peak_outside(sc, acc, sc->calibration.exposure == SC_CALIB_LOBE_FRACTION ? SC_CALIB_DC_GUARD_PX : 0);
        if (!(peak > 0)) {
            st = sc_error_set(err, SC_ERR_NODATA, "%s: the calibration image would be black", sc->path);
            goto done;
        }
        scale = sc->calibration.value * sc->sensor.full_well_e / peak;
    }
    for (size_t i = 0; i < n; i++)
        acc[i] *= scale;
    if (sc->background_e > 0)
        for (size_t i = 0; i < n; i++)
            acc[i] += sc->background_e;
    if ((st = sc_image_alloc(out, sc->sensor.width, sc->sensor.height, err)) != SC_OK)
        goto done;
    rng = gsl_rng_alloc(gsl_rng_mt19937);
    if (!rng) {
        st = sc_error_set(err, SC_ERR_NOMEM, "out of memory");
        goto done;
    }
    /* A stream of its own, so the calibration's noise is independent of the frame's. */
    gsl_rng_set(rng, opts->seed ^ 0x9e3779b9UL);
    sci_render_apply_sensor(&sc->sensor, acc, out->data, n, sc->calibration.frames_averaged, rng);
    int quantised = (sc->sensor.effects & SC_EFFECT_QUANTISATION) != 0;
    info->substeps = 1;
    info->lit_substeps = 1;
    info->is_uint16 = quantised;
    info->energy_e = 0;
    for (size_t i = 0; i < n; i++)
        info->energy_e += acc[i];
done:
    if (st != SC_OK)
        sc_image_free(out);
    gsl_rng_free(rng);
    free(acc);
    sci_render_sources_free(sc, rs);
    return st;
}

/* The renders read photons: a scene whose brightness was not resolved is resolved on a
 * copy first. */
sc_status sc_simulate_frame(const sc_scene *sc, const sc_simulate_options *opts, sc_image *out,
                            sc_render_info *info, sc_notes *notes, sc_error *err)
{
    sc_scene copy;
    sc_source *own;
    sc_status st = sci_scene_with_brightness(sc, &copy, &own, err);
    if (st)
        return st;
    st = simulate_frame(own ? &copy : sc, opts, out, info, notes, err);
    free(own);
    return st;
}

sc_status sc_simulate_calibration(const sc_scene *sc, const sc_simulate_options *opts, sc_image *out,
                                  sc_render_info *info, sc_error *err)
{
    sc_scene copy;
    sc_source *own;
    sc_status st = sci_scene_with_brightness(sc, &copy, &own, err);
    if (st)
        return st;
    st = simulate_calibration(own ? &copy : sc, opts, out, info, err);
    free(own);
    return st;
}
