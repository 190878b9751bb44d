/* The README's "How it works" figure: the frame (log-scaled grey, cropped around the lit
 * arc) with the lobe arcs the recovery read marked, and the recovered waveform beside it.
 * Usage: how_it_works FRAME.tif PSF.tif EXPOSURE_S RPM ccw|cw OUT.png */
#include "config.h"

#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <spincam/psf.h>
#include <spincam/solve1d.h>

#ifndef HAVE_CAIRO
int main(void)
{
    fprintf(stderr, "how_it_works: built without cairo (install libcairo2-dev and configure again)\n");
    return 1;
}
#else
#include <cairo.h>

enum { IMG = 560, PLOT_W = 560, MARGIN = 50, H = IMG + 2 * MARGIN };
/* The waveform panel shows this many periods of the fundamental (or the whole record). */
#define SHOW_S 0.1e-3

static void fail(const sc_error *err)
{
    fprintf(stderr, "how_it_works: %s\n", err->message);
    exit(1);
}

/* Display angle a (deg, ccw as displayed) at radius r about (x, y). */
static void arc_point(double x, double y, double r, double a_deg, double *px, double *py)
{
    *px = x + r * cos(a_deg * M_PI / 180);
    *py = y - r * sin(a_deg * M_PI / 180);
}

int main(int argc, char **argv)
{
    if (argc != 7) {
        fprintf(stderr, "usage: how_it_works FRAME.tif PSF.tif EXPOSURE_S RPM ccw|cw OUT.png\n");
        return 2;
    }
    sc_error err;
    sc_image frame, psfimg;
    if (sc_image_read(argv[1], NULL, 0, &frame, &err) || sc_image_read(argv[2], NULL, 0, &psfimg, &err))
        fail(&err);
    sc_calibration cal;
    if (sc_calibrate(&psfimg, NULL, argv[2], NULL, &cal, &err))
        fail(&err);
    sc_point *pts;
    size_t np;
    if (sc_sources_find(&frame, &cal, &pts, &np, &err))
        fail(&err);
    sc_rotation rot = {atof(argv[4]), atof(argv[3]), strcmp(argv[5], "cw") == 0 ? SC_CW : SC_CCW, 0, 0};
    sc_recover_options o;
    sc_recover_options_init(&o);
    sc_signal sig;
    if (sc_recover_signal(&frame, &cal, pts[0].x, pts[0].y, &rot, &o, &sig, &err))
        fail(&err);
    const sc_psf *psf = sc_calibration_for(&cal, sig.x, sig.y);
    double dir = rot.direction == SC_CW ? -1 : 1;

    /* Crop: the source and every on-sensor point of the lobe arcs, padded. */
    double x0 = sig.x, x1 = sig.x, y0 = sig.y, y1 = sig.y;
    for (size_t k = 0; k < psf->lobe_count; k++)
        for (int s = 0; s <= 64; s++) {
            double a = psf->lobe_angle_deg[k] + sig.start_angle_deg + dir * sig.sweep_deg * s / 64.0, px, py;
            arc_point(sig.x, sig.y, psf->r_max_px, a, &px, &py);
            if (px < 0 || py < 0 || px >= (double)frame.width || py >= (double)frame.height)
                continue;
            x0 = fmin(x0, px), x1 = fmax(x1, px), y0 = fmin(y0, py), y1 = fmax(y1, py);
        }
    double pad = 40;
    x0 = fmax(0, x0 - pad), y0 = fmax(0, y0 - pad);
    x1 = fmin((double)frame.width - 1, x1 + pad), y1 = fmin((double)frame.height - 1, y1 + pad);
    double side = fmax(x1 - x0, y1 - y0) + 1, scale = IMG / side;

    /* Log-scaled grey, each display pixel the brightest frame pixel it covers (so the
     * one-pixel-wide arc survives the reduction). */
    double bg = psf->background_dn, top = 0;
    for (size_t i = 0; i < frame.width * frame.height; i++)
        top = fmax(top, frame.data[i] - bg);
    double noise = fmax(psf->noise_dn, 1);
    cairo_surface_t *gray = cairo_image_surface_create(CAIRO_FORMAT_RGB24, IMG, IMG);
    unsigned char *pix = cairo_image_surface_get_data(gray);
    int stride = cairo_image_surface_get_stride(gray);
    cairo_surface_flush(gray);
    for (int v = 0; v < IMG; v++)
        for (int u = 0; u < IMG; u++) {
            double best = 0;
            for (double fy = y0 + v / scale; fy < y0 + (v + 1) / scale; fy++)
                for (double fx = x0 + u / scale; fx < x0 + (u + 1) / scale; fx++)
                    if (fx < (double)frame.width && fy < (double)frame.height)
                        best = fmax(best, frame.data[(size_t)fy * frame.width + (size_t)fx] - bg);
            double g = log1p(best / noise) / log1p(top / noise);
            unsigned char c = (unsigned char)lrint(255 * fmin(1, fmax(0, g)));
            uint32_t *p = (uint32_t *)(pix + (size_t)v * (size_t)stride) + u;
            *p = (uint32_t)c << 16 | (uint32_t)c << 8 | c;
        }
    cairo_surface_mark_dirty(gray);

    cairo_surface_t *surf = cairo_image_surface_create(CAIRO_FORMAT_RGB24, IMG + PLOT_W + 3 * MARGIN, H);
    cairo_t *cr = cairo_create(surf);
    cairo_set_source_rgb(cr, 1, 1, 1);
    cairo_paint(cr);
    cairo_set_source_surface(cr, gray, MARGIN, MARGIN);
    cairo_paint(cr);
    cairo_set_source_rgb(cr, 0, 0, 0);
    cairo_set_font_size(cr, 14);
    cairo_move_to(cr, MARGIN, MARGIN - 14);
    cairo_show_text(cr, "the frame (log grey), lobe arcs read by the recovery");

    /* The arcs: lobe peak radius, from the start angle over the sweep; the start marked. */
    cairo_rectangle(cr, MARGIN, MARGIN, IMG, IMG);
    cairo_clip(cr);
    cairo_new_path(cr);
    cairo_set_source_rgba(cr, 1.0, 0.35, 0.1, 0.85);
    cairo_set_line_width(cr, 2);
    for (size_t k = 0; k < psf->lobe_count; k++) {
        double r = psf->lobe_radius_px[k];
        for (int s = 0; s <= 256; s++) {
            double a = psf->lobe_angle_deg[k] + sig.start_angle_deg + dir * sig.sweep_deg * s / 256.0, px, py;
            arc_point(sig.x, sig.y, r, a, &px, &py);
            double u = MARGIN + (px - x0) * scale, v = MARGIN + (py - y0) * scale;
            if (s)
                cairo_line_to(cr, u, v);
            else
                cairo_move_to(cr, u, v);
        }
        cairo_stroke(cr);
    }
    cairo_arc(cr, MARGIN + (sig.x - x0) * scale, MARGIN + (sig.y - y0) * scale, 8, 0, 2 * M_PI);
    cairo_stroke(cr);
    cairo_reset_clip(cr);
    cairo_set_font_size(cr, 12);
    cairo_set_source_rgb(cr, 0, 0, 0);
    char text[160];
    snprintf(text, sizeof text, "source (%.0f, %.0f); t = 0 at %.1f deg, sweep %.1f deg in %.2f ms",
             sig.x, sig.y, sig.start_angle_deg, sig.sweep_deg, 1e3 * rot.exposure_s);
    cairo_move_to(cr, MARGIN, MARGIN + IMG + 20);
    cairo_show_text(cr, text);

    /* The waveform: the first SHOW_S of the recovered signal. */
    double ox = 2 * MARGIN + IMG + 20, ow = PLOT_W - 20, oy = MARGIN, oh = IMG;
    size_t shown = 0;
    double vmax = 0;
    for (size_t i = 0; i < sig.n && sig.t_s[i] <= sig.t_s[0] + SHOW_S; i++, shown++)
        vmax = fmax(vmax, sig.value[i]);
    vmax = vmax > 0 ? 1.1 * vmax : 1;
    cairo_set_line_width(cr, 1);
    cairo_rectangle(cr, ox, oy, ow, oh);
    cairo_stroke(cr);
    cairo_set_font_size(cr, 14);
    cairo_move_to(cr, ox, oy - 14);
    snprintf(text, sizeof text, "recovered waveform (%s, %zu samples, %.3g MS/s), first %.2f ms",
             sc_method_name(o.method), sig.n, 1e-6 * sig.sample_rate_hz, 1e3 * SHOW_S);
    cairo_show_text(cr, text);
    cairo_set_font_size(cr, 11);
    for (int k = 0; k <= 5; k++) {
        double tt = SHOW_S * k / 5, u = ox + ow * k / 5;
        cairo_move_to(cr, u, oy + oh);
        cairo_line_to(cr, u, oy + oh + 5);
        cairo_stroke(cr);
        snprintf(text, sizeof text, "%.0f us", 1e6 * tt);
        cairo_move_to(cr, u - 12, oy + oh + 18);
        cairo_show_text(cr, text);
    }
    cairo_move_to(cr, ox + ow / 2 - 70, oy + oh + 34);
    cairo_show_text(cr, "time from exposure start");
    cairo_save(cr);
    cairo_move_to(cr, ox - 12, oy + oh / 2 + 60);
    cairo_rotate(cr, -M_PI / 2);
    cairo_show_text(cr, "light (arbitrary units, 0 at bottom)");
    cairo_restore(cr);
    cairo_set_source_rgb(cr, 0.0, 0.35, 0.75);
    cairo_set_line_width(cr, 1.5);
    for (size_t i = 0; i < shown; i++) {
        double u = ox + ow * (sig.t_s[i] - sig.t_s[0]) / SHOW_S, v = oy + oh * (1 - sig.value[i] / vmax);
        if (i)
            cairo_line_to(cr, u, v);
        else
            cairo_move_to(cr, u, v);
    }
    cairo_stroke(cr);
    cairo_destroy(cr);
    int rc = 0;
    if (cairo_surface_write_to_png(surf, argv[6]) != CAIRO_STATUS_SUCCESS) {
        fprintf(stderr, "how_it_works: %s: cannot write the PNG\n", argv[6]);
        rc = 1;
    }
    cairo_surface_destroy(surf);
    cairo_surface_destroy(gray);
    sc_signal_free(&sig);
    free(pts);
    sc_calibration_free(&cal);
    sc_image_free(&frame);
    sc_image_free(&psfimg);
    return rc;
}
#endif
