/* spincam reconstruct outputs: the video TIFF, the colour-coded time image, the JSON log. */
#include "cmd_reconstruct.h"
#include "png_out.h"

#include <config.h>

#include <cjson/cJSON.h>
#include <math.h>
#include <stdio.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include <spincam/fileio.h>
#include <spincam/image.h>
#include <spincam/json.h>

#ifdef HAVE_CAIRO
#include <cairo.h>
#endif

/* Each page's time bin and grating angle, "key=value" words a script can split. */
#define RECON_DESC_LEN 200

sc_status recon_write_video(sc_atomic_file *out, const sc_solve2d_result *r, const recon_info *in,
                            const double *angles_deg, sc_tiff_compression compression, sc_error *err)
{
    sc_image *pages = calloc(r->frames, sizeof *pages);
    char *text = calloc(r->frames, RECON_DESC_LEN);
    const char **desc = calloc(r->frames, sizeof *desc);
    if (!pages || !text || !desc) {
        free(pages), free(text), free(desc);
        return sc_error_set(err, SC_ERR_NOMEM, "out of memory");
    }
    double dt = in->exposure_s / (double)r->frames;
    for (size_t k = 0; k < r->frames; k++) {
        pages[k] = (sc_image){r->width, r->height, r->video + k * r->width * r->height, 32, 1};
        desc[k] = text + k * RECON_DESC_LEN;
        snprintf(text + k * RECON_DESC_LEN, RECON_DESC_LEN,
                 "spincam frame=%zu frames=%zu t_start_s=%.9g t_end_s=%.9g t_centre_s=%.9g "
                 "grating_angle_deg=%.4f",
                 k, r->frames, (double)k * dt, (double)(k + 1) * dt, ((double)k + 0.5) * dt,
                 angles_deg[k]);
    }
    sc_image_write_options wo;
    sc_image_write_options_init(&wo);
    wo.compression = compression;
    wo.predictor = SC_TIFF_PREDICTOR_NONE; /* the float predictor needs a codec many readers lack */
    wo.descriptions = desc;
    sc_status st = sc_image_write_to(out, pages, r->frames, SC_SAMPLE_FLOAT32, &wo, err);
    free(pages), free(text), free(desc);
    return st;
}

#ifdef HAVE_CAIRO
/* Hue from red (first frame) through green to blue (last), as in the paper's figures. */
static void time_colour(double u, double rgb[3])
{
    double h = 4.0 * u; /* 0..4 over red, yellow, green, cyan, blue */
    double r = h < 1 ? 1 : (h < 2 ? 2 - h : 0);
    double g = h < 1 ? h : (h < 3 ? 1 : 4 - h);
    double b = h < 2 ? 0 : (h < 3 ? h - 2 : 1);
    rgb[0] = r, rgb[1] = g, rgb[2] = b;
}
#endif

sc_status recon_write_time_image(sc_atomic_file *out, const sc_solve2d_result *r, sc_error *err)
{
    const char *path = out->path;
#ifdef HAVE_CAIRO
    size_t w = r->width, h = r->height, s = w * h;
    double *acc = calloc(3 * s, sizeof(double));
    if (!acc) return sc_error_set(err, SC_ERR_NOMEM, "out of memory");
    double peak = 0;
    for (size_t k = 0; k < r->frames; k++) {
        double rgb[3];
        time_colour(r->frames > 1 ? (double)k / (double)(r->frames - 1) : 0, rgb);
        const float *f = r->video + k * s;
        for (size_t i = 0; i < s; i++)
            for (int c = 0; c < 3; c++) acc[3 * i + c] += rgb[c] * f[i];
    }
    for (size_t i = 0; i < 3 * s; i++) peak = fmax(peak, acc[i]);
    /* The image, and below it the legend: the colour of each moment of the exposure. */
    enum { LEGEND_H = 46, LEGEND_MIN_W = 280 };
    size_t fig_w = w > LEGEND_MIN_W ? w : LEGEND_MIN_W;
    cairo_surface_t *surf = cairo_image_surface_create(CAIRO_FORMAT_RGB24, (int)fig_w, (int)(h + LEGEND_H));
    if (cairo_surface_status(surf) != CAIRO_STATUS_SUCCESS) {
        free(acc);
        cairo_surface_destroy(surf);
        return sc_error_set(err, SC_ERR_NOMEM, "%s: cannot make a %zux%zu image", path, w, h);
    }
    {
        cairo_t *cr = cairo_create(surf);
        cairo_set_source_rgb(cr, 1, 1, 1);
        cairo_paint(cr);
        double x0 = 10, x1 = (double)fig_w - 10, y0 = (double)h + 8;
        for (int i = 0; i < 256; i++) {
            double rgb[3];
            time_colour(i / 255.0, rgb);
            cairo_set_source_rgb(cr, rgb[0], rgb[1], rgb[2]);
            cairo_rectangle(cr, x0 + (x1 - x0) * i / 256.0, y0, (x1 - x0) / 256.0 + 0.5, 12);
            cairo_fill(cr);
        }
        cairo_set_source_rgb(cr, 0, 0, 0);
        cairo_set_font_size(cr, 11);
        char label[64];
        cairo_move_to(cr, x0, y0 + 27);
        cairo_show_text(cr, "frame 0 (exposure start)");
        snprintf(label, sizeof label, "frame %zu (end)", r->frames ? r->frames - 1 : 0);
        cairo_text_extents_t ext;
        cairo_text_extents(cr, label, &ext);
        cairo_move_to(cr, x1 - ext.width, y0 + 27);
        cairo_show_text(cr, label);
        cairo_destroy(cr);
    }
    cairo_surface_flush(surf);
    unsigned char *px = cairo_image_surface_get_data(surf);
    int stride = cairo_image_surface_get_stride(surf);
    for (size_t y = 0; y < h; y++) {
        uint32_t *row = (uint32_t *)(void *)(px + (size_t)stride * y);
        for (size_t x = 0; x < w; x++) {
            uint32_t v = 0;
            for (int c = 0; c < 3; c++) {
                double a = peak > 0 ? acc[3 * (y * w + x) + c] / peak : 0;
                unsigned q = (unsigned)lround(255.0 * sqrt(fmin(fmax(a, 0), 1))); /* gamma for faint light */
                v |= (uint32_t)q << (16 - 8 * c);
            }
            row[x] = v;
        }
    }
    cairo_surface_mark_dirty(surf);
    free(acc);
    sc_status st = cli_png_write_to(surf, out, err);
    cairo_surface_destroy(surf);
    return st;
#else
    (void)r;
    return sc_error_set(err, SC_ERR_UNSUPPORTED,
                        "%s: rebuilt without cairo, no time image: install libcairo2-dev and "
                        "configure again", path);
#endif
}

sc_status recon_write_log(sc_atomic_file *out, const recon_info *in, const sc_solve2d_params *p,
                          const sc_psfdict *dict, const sc_solve2d_result *r, sc_error *err)
{
    cJSON *root = cJSON_CreateObject();
    cJSON_AddStringToObject(root, "schema", "spincam-reconstruct-log/1");
    cJSON_AddStringToObject(root, "frame", in->frame_path);
    if (in->psf_path) cJSON_AddStringToObject(root, "psf", in->psf_path);
    if (in->calib_path) cJSON_AddStringToObject(root, "calib", in->calib_path);
    cJSON_AddStringToObject(root, "solver", sc_solver_name(p->solver));
    cJSON_AddNumberToObject(root, "width", (double)r->width);
    cJSON_AddNumberToObject(root, "height", (double)r->height);
    cJSON_AddNumberToObject(root, "frames", (double)r->frames);
    cJSON_AddNumberToObject(root, "downsample", (double)in->downsample);
    cJSON_AddNumberToObject(root, "exposure_s", in->exposure_s);
    cJSON_AddNumberToObject(root, "rpm", in->rpm);
    cJSON_AddStringToObject(root, "direction", in->direction > 0 ? "ccw" : "cw");
    cJSON_AddNumberToObject(root, "sweep_deg", in->sweep_deg);
    cJSON_AddNumberToObject(root, "start_angle_deg", in->start_angle_deg);
    cJSON_AddBoolToObject(root, "start_angle_searched", in->start_angle_searched);
    if (in->start_angle_searched) {
        cJSON_AddNumberToObject(root, "start_angle_confidence", in->start_confidence);
        cJSON_AddNumberToObject(root, "start_angle_uncertainty_deg", in->start_uncertainty_deg);
    }
    cJSON_AddNumberToObject(root, "frame_rate_hz", (double)r->frames / in->exposure_s);
    cJSON_AddNumberToObject(root, "psf_radius_px", (double)dict->radius);
    cJSON *lam = cJSON_AddObjectToObject(root, "lambdas");
    cJSON_AddStringToObject(lam, "scale", p->scale_free ? "relative" : "raw");
    cJSON_AddNumberToObject(lam, "l1", p->lambda_l1);
    cJSON_AddNumberToObject(lam, "tv_x", p->lambda_x);
    cJSON_AddNumberToObject(lam, "tv_y", p->lambda_y);
    cJSON_AddNumberToObject(lam, "tv_t", p->lambda_t);
    cJSON_AddNumberToObject(root, "frame_scale_dn", r->frame_scale);
    cJSON *app = cJSON_AddObjectToObject(root, "lambdas_applied");
    cJSON_AddNumberToObject(app, "l1", r->lambda_l1);
    cJSON_AddNumberToObject(app, "tv_x", r->lambda_x);
    cJSON_AddNumberToObject(app, "tv_y", r->lambda_y);
    cJSON_AddNumberToObject(app, "tv_t", r->lambda_t);
    cJSON_AddNumberToObject(root, "iterations", (double)r->iterations);
    cJSON_AddStringToObject(root, "stop_reason", r->stop_reason ? r->stop_reason : "iterations");
    cJSON_AddNumberToObject(root, "objective", r->objective);
    cJSON_AddNumberToObject(root, "data_term", r->data_term);
    cJSON_AddNumberToObject(root, "residual_rms_dn", r->residual_rms);
    cJSON_AddNumberToObject(root, "seconds", r->seconds);
    cJSON_AddNumberToObject(root, "lipschitz", r->lipschitz);
    if (p->solver == SC_SOLVER_ADMM) cJSON_AddNumberToObject(root, "rho", r->rho);
    cJSON_AddNumberToObject(root, "temporal_spread", r->temporal_spread);
    cJSON_AddNumberToObject(root, "threads", (double)p->threads);
    cJSON_AddNumberToObject(root, "memory_estimate_bytes", (double)r->memory_bytes);
    cJSON_AddNumberToObject(root, "peak_rss_bytes", 1024.0 * (double)in->peak_rss_kib);
    cJSON *tr = cJSON_AddArrayToObject(root, "trace");
    for (size_t i = 0; i < r->trace_count; i++) {
        cJSON *e = cJSON_CreateObject();
        cJSON_AddNumberToObject(e, "iteration", (double)r->trace[i].iteration);
        cJSON_AddNumberToObject(e, "objective", r->trace[i].objective);
        cJSON_AddNumberToObject(e, "residual_rms_dn", r->trace[i].residual_rms);
        cJSON_AddNumberToObject(e, "seconds", r->trace[i].seconds);
        cJSON_AddItemToArray(tr, e);
    }
    cJSON *notes = cJSON_AddArrayToObject(root, "notes");
    for (size_t i = 0; i < r->notes.count; i++) cJSON_AddItemToArray(notes, cJSON_CreateString(r->notes.items[i]));
    sc_status st = sc_json_write_to(out, root, err);
    cJSON_Delete(root);
    return st;
}
