/* The row-gated render (rolling shutter, ROI): each row of the frame integrates the light
 * of its own time window (spincam/capture.h), through the architecture's stationary PSF.
 *
 * Static scenes: each source is placed once (PSF at angle 0, lens blur) and each row takes
 * its row of that image times the waveform's exact integral over the row's window: exact
 * in time. Moving scenes: every gate step is cut into sub-steps (no source moves more than
 * substep_px, 8 per period of the fastest waveform), each lit sub-step rendered and added
 * to the rows whose window holds it. */
#include "internal/simulate_render.h"

#include <math.h>
#include <spincam/capture.h>
#include <stdlib.h>
#include <string.h>

/* A moving scene's sub-steps are capped so a mistaken scene cannot run for hours. */
#define SC_GATED_MAX_SUBSTEPS ((size_t)200000)

static double source_speed(const sc_path *p)
{
    if (p->kind == SC_PATH_LINEAR || p->kind == SC_PATH_BOUNCE)
        return hypot(p->velocity[0], p->velocity[1]);
    if (p->kind == SC_PATH_CIRCLE)
        return 2 * M_PI * p->radius_px / p->period_s;
    return 0;
}

/* acc (rows_out x W) += weight(m) x img row src_row[m], weight = electrons per unit image of
 * source s over row m's window [a, b). */
static void add_static(const sc_scene *sc, const sc_capture_gate *g, const sc_source *s, const double *img,
                       double *acc)
{
    double E = sc->rotation.schedule.exposure_s, k = s->photons * sc->sensor.quantum_efficiency / E;
    size_t W = g->width;
    for (size_t m = 0; m < g->rows_out; m++) {
        double a = (double)g->first_step[m] * g->step_s, b = a + (double)g->window_steps * g->step_s;
        double e = k * sc_waveform_integral(&s->waveform, a, b);
        if (!(e > 0))
            continue;
        const double *src = img + g->src_row[m] * W;
        double *dst = acc + m * W;
        for (size_t x = 0; x < W; x++)
            dst[x] += e * src[x];
    }
}

static sc_status render_static(const sc_scene *sc, const sc_capture_gate *g, const sci_render_source *rs,
                               double *acc, sc_render_info *info, sc_error *err)
{
    size_t W = sc->sensor.width, H = sc->sensor.height;
    double *img = malloc(W * H * sizeof *img);
    if (!img)
        return sc_error_set(err, SC_ERR_NOMEM, "out of memory");
    sc_status st = SC_OK;
    for (size_t i = 0; i < sc->source_count && st == SC_OK; i++) {
        const sc_source *s = &sc->sources[i];
        memset(img, 0, W * H * sizeof *img);
        info->splats += sci_render_place(img, W, H, &rs[i], s->path.start[0], s->path.start[1], 0.0, 1.0);
        if (sc->optics.blur_sigma_px > 0)
            st = sci_render_blur(img, W, H, sc->optics.blur_sigma_px, err);
        if (st == SC_OK)
            add_static(sc, g, s, img, acc);
    }
    info->substeps = g->steps;
    info->lit_substeps = g->steps;
    free(img);
    return st;
}

static sc_status render_moving(const sc_scene *sc, const sc_capture_gate *g, const sci_render_source *rs,
                               double *acc, sc_render_info *info, sc_error *err)
{
    size_t W = sc->sensor.width, H = sc->sensor.height;
    double need = 1, dt_step = g->step_s, E = sc->rotation.schedule.exposure_s;
    for (size_t i = 0; i < sc->source_count; i++) {
        const sc_source *s = &sc->sources[i];
        need = fmax(need, source_speed(&s->path) * dt_step / sc->substep_px);
        need = fmax(need, 8 * dt_step * sc_waveform_bandwidth_hz(&s->waveform));
    }
    size_t sub = (size_t)ceil(need);
    if ((double)sub * (double)g->steps > (double)SC_GATED_MAX_SUBSTEPS)
        return sc_error_set(err, SC_ERR_LIMIT, "%s: the moving scene needs %zu x %zu sub-steps, over %zu", sc->path,
                            g->steps, sub, SC_GATED_MAX_SUBSTEPS);
    double *img = malloc(W * H * sizeof *img);
    if (!img)
        return sc_error_set(err, SC_ERR_NOMEM, "out of memory");
    sc_status st = SC_OK;
    double qe = sc->sensor.quantum_efficiency, dt = dt_step / (double)sub;
    for (size_t k = 0; k < g->steps && st == SC_OK; k++)
        for (size_t j = 0; j < sub && st == SC_OK; j++) {
            double t0 = ((double)k * (double)sub + (double)j) * dt, t1 = t0 + dt, tm = 0.5 * (t0 + t1);
            int lit = 0;
            for (size_t i = 0; i < sc->source_count; i++) {
                const sc_source *s = &sc->sources[i];
                double e = s->photons * qe * sc_waveform_integral(&s->waveform, t0, t1) / E;
                if (!(e > 0))
                    continue;
                if (!lit)
                    memset(img, 0, W * H * sizeof *img);
                double x, y;
                sc_path_position(&s->path, tm, &x, &y);
                info->splats += sci_render_place(img, W, H, &rs[i], x, y, 0.0, e);
                lit = 1;
            }
            if (!lit)
                continue;
            info->lit_substeps++;
            if (sc->optics.blur_sigma_px > 0)
                st = sci_render_blur(img, W, H, sc->optics.blur_sigma_px, err);
            for (size_t m = 0; m < g->rows_out && st == SC_OK; m++) {
                if (k < g->first_step[m] || k >= g->first_step[m] + g->window_steps)
                    continue;
                const double *src = img + g->src_row[m] * W;
                double *dst = acc + m * W;
                for (size_t x = 0; x < W; x++)
                    dst[x] += src[x];
            }
        }
    info->substeps = g->steps * sub;
    free(img);
    return st;
}

sc_status sci_simulate_gated_frame(const sc_scene *sc, const sc_simulate_options *opts, sc_image *out,
                                  sc_render_info *info, sc_notes *notes, sc_error *err)
{
    (void)notes;
    memset(out, 0, sizeof *out);
    sc_capture_gate g;
    sc_status st = sc_capture_gate_build(sc, &g, err);
    if (st != SC_OK)
        return st;
    size_t n = g.rows_out * g.width;
    double need = (double)n * (sizeof(double) + sizeof(float)) + (double)sc->sensor.width * (double)sc->sensor.height * sizeof(double);
    if (opts->max_memory_bytes && need > (double)opts->max_memory_bytes) {
        sc_capture_gate_free(&g);
        return sc_error_set(err, SC_ERR_LIMIT, "%s: rendering the %zux%zu frame needs %.3g MiB, over the memory "
                            "limit of %.3g MiB (--max-memory raises it)", sc->path, g.width, g.rows_out,
                            need / 1048576.0, (double)opts->max_memory_bytes / 1048576.0);
    }
    sci_render_source *rs = NULL;
    double *acc = calloc(n, sizeof *acc);
    gsl_rng *rng = NULL;
    if (!acc) {
        st = sc_error_set(err, SC_ERR_NOMEM, "out of memory for a %zux%zu frame", g.width, g.rows_out);
        goto done;
    }
    if ((st = sci_render_sources_prepare(sc, &rs, err)) != SC_OK)
        goto done;
    st = sc_scene_is_video(sc) ? render_moving(sc, &g, rs, acc, info, err) : render_static(sc, &g, rs, acc, info, err);
    if (st != SC_OK)
        goto done;
    /* background: electrons per pixel over E, each row gets its window's share */
    double E = sc->rotation.schedule.exposure_s, share = (double)g.window_steps * g.step_s / E;
    if (sc->background_e > 0)
        for (size_t i = 0; i < n; i++)
            acc[i] += sc->background_e * share;
    info->energy_e = 0;
    for (size_t i = 0; i < n; i++)
        info->energy_e += acc[i];
    info->is_uint16 = (sc->sensor.effects & SC_EFFECT_QUANTISATION) != 0;
    if ((st = sc_image_alloc(out, g.width, g.rows_out, err)) != SC_OK)
        goto done;
    rng = gsl_rng_alloc(gsl_rng_mt19937);
    if (!rng) {
        st = sc_error_set(err, SC_ERR_NOMEM, "out of memory");
        goto done;
    }
    gsl_rng_set(rng, opts->seed);
    sci_render_apply_sensor(&sc->sensor, acc, out->data, n, 1, rng);
done:
    if (st != SC_OK)
        sc_image_free(out);
    gsl_rng_free(rng);
    free(acc);
    sci_render_sources_free(sc, rs);
    sc_capture_gate_free(&g);
    return st;
}
