/* PNG plot of a rig sweep (cairo): measured against achieved frequency on log axes,
 * with the tolerance band, and the amplitude response below. */
#include "cmd_rig_sweep.h"
#include "png_out.h"
#include "plot_axes.h"
#include "config.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>

#ifdef HAVE_CAIRO
#include <cairo.h>
#include <spincam/fileio.h>

enum { W = 840, H = 600, M = 80 };

typedef struct axes {
    double x0, y0, w, h;      /* panel in pixels */
    double lx0, lx1, ly0, ly1; /* data range (log10 for x; log10 or linear for y) */
} axes;

static double px(const axes *a, double lx)
{
    return a->x0 + (lx - a->lx0) / (a->lx1 - a->lx0) * a->w;
}

static double py(const axes *a, double ly)
{
    return a->y0 + a->h - (ly - a->ly0) / (a->ly1 - a->ly0) * a->h;
}

/* Ticks and labels on the y axis: ylog axes carry log10 values, the labels are values. */
static void y_ticks(cairo_t *cr, const axes *a, int ylog, const char *unit, const char *name)
{
    plot_axis ax;
    if (ylog)
        plot_axis_log(pow(10, a->ly0), pow(10, a->ly1), &ax);
    else
        plot_axis_linear(a->ly0, a->ly1, 5, &ax);
    char label[48];
    for (size_t i = 0; i < ax.nticks; i++) {
        double v = ax.ticks[i], ly = ylog ? log10(v) : v;
        if (ly < a->ly0 - 1e-9 || ly > a->ly1 + 1e-9)
            continue;
        double y = py(a, ly);
        cairo_move_to(cr, a->x0 - 5, y);
        cairo_line_to(cr, a->x0, y);
        cairo_stroke(cr);
        double m = v / pow(10, floor(log10(fabs(v) + 1e-300) + 1e-9));
        if (ylog && fabs(m - 1) > 1e-6)
            continue; /* log axes: decades labelled */
        plot_tick_label(&ax, v, unit, label, sizeof label);
        cairo_text_extents_t ext;
        cairo_text_extents(cr, label, &ext);
        cairo_move_to(cr, a->x0 - 8 - ext.width, y + 4);
        cairo_show_text(cr, label);
    }
    cairo_save(cr);
    cairo_move_to(cr, 14, a->y0 + a->h / 2);
    cairo_rotate(cr, -M_PI / 2);
    cairo_text_extents_t ext;
    cairo_text_extents(cr, name, &ext);
    cairo_rel_move_to(cr, -ext.width / 2, 0);
    cairo_show_text(cr, name);
    cairo_restore(cr);
}

static void frame(cairo_t *cr, const axes *a, const char *title)
{
    cairo_set_source_rgb(cr, 0, 0, 0);
    cairo_set_line_width(cr, 1);
    cairo_rectangle(cr, a->x0, a->y0, a->w, a->h);
    cairo_stroke(cr);
    cairo_move_to(cr, a->x0, a->y0 - 8);
    cairo_show_text(cr, title);
    for (double d = ceil(a->lx0); d <= a->lx1; d++) {
        char label[32];
        plot_axis xa;
        plot_axis_log(pow(10, a->lx0), pow(10, a->lx1), &xa);
        plot_tick_label(&xa, pow(10, d), "Hz", label, sizeof label);
        cairo_move_to(cr, px(a, d), a->y0 + a->h);
        cairo_line_to(cr, px(a, d), a->y0 + a->h + 5);
        cairo_stroke(cr);
        cairo_move_to(cr, px(a, d) - 15, a->y0 + a->h + 18);
        cairo_show_text(cr, label);
    }
}

sc_status sweep_plot(const sc_rigsweep_record *recs, size_t n, double tolerance, const char *png_path, sc_error *err)
{
    sc_rigsweep_row *rows = calloc(n ? n : 1, sizeof *rows);
    if (!rows)
        return sc_error_set(err, SC_ERR_NOMEM, "%s: out of memory", png_path);
    for (size_t i = 0; i < n; i++)
        rows[i] = recs[i].row;
    double lo = INFINITY, hi = -INFINITY, amax = 1.2;
    for (size_t i = 0; i < n; i++) {
        if (!(rows[i].achieved_hz > 0))
            continue; /* a failed step may have no achieved frequency */
        lo = fmin(lo, rows[i].achieved_hz);
        hi = fmax(hi, rows[i].achieved_hz);
        if (isfinite(rows[i].measured_hz)) {
            lo = fmin(lo, rows[i].measured_hz);
            hi = fmax(hi, rows[i].measured_hz);
        }
        if (isfinite(rows[i].amplitude))
            amax = fmax(amax, rows[i].amplitude * 1.1);
    }
    if (!(lo > 0) || !isfinite(hi)) {
        free(rows);
        return sc_error_set(err, SC_ERR_NODATA, "%s: nothing to plot (no step has an achieved frequency)", png_path);
    }
    double l0 = floor(log10(lo) - 0.05), l1 = ceil(log10(hi) + 0.05);
    cairo_surface_t *surf = cairo_image_surface_create(CAIRO_FORMAT_RGB24, W, H);
    cairo_t *cr = cairo_create(surf);
    cairo_set_source_rgb(cr, 1, 1, 1);
    cairo_paint(cr);
    cairo_set_font_size(cr, 12);
    axes top = {M, 40, W - 2 * M, 300, l0, l1, l0, l1};
    axes bottom = {M, 400, W - 2 * M, 150, l0, l1, 0, amax};
    frame(cr, &top, "measured vs achieved frequency (grey: tolerance band)");
    frame(cr, &bottom, "amplitude response (relative to the lowest step)");
    y_ticks(cr, &top, 1, "Hz", "measured frequency");
    y_ticks(cr, &bottom, 0, "", "amplitude response");
    cairo_set_source_rgba(cr, 0.5, 0.5, 0.5, 0.5);
    cairo_set_line_width(cr, 4);
    cairo_move_to(cr, px(&top, l0), py(&top, l0 + log10(1 + tolerance)));
    cairo_line_to(cr, px(&top, l1), py(&top, l1 + log10(1 + tolerance)));
    cairo_stroke(cr);
    for (size_t i = 0; i < n; i++) {
        if (!(rows[i].achieved_hz > 0))
            continue;
        double lx = log10(rows[i].achieved_hz);
        if (isfinite(rows[i].measured_hz) && rows[i].measured_hz > 0) {
            if (rows[i].within)
                cairo_set_source_rgb(cr, 0, 0.5, 0);
            else
                cairo_set_source_rgb(cr, 0.8, 0, 0);
            cairo_arc(cr, px(&top, lx), py(&top, log10(rows[i].measured_hz)), 4, 0, 6.283185307179586);
            cairo_fill(cr);
        }
        if (isfinite(rows[i].amplitude)) {
            cairo_set_source_rgb(cr, 0, 0, 0.7);
            cairo_arc(cr, px(&bottom, lx), py(&bottom, rows[i].amplitude), 3, 0, 6.283185307179586);
            cairo_fill(cr);
        }
    }
    cairo_destroy(cr);
    free(rows);
    sc_status st = cli_png_write(surf, png_path, err);
    cairo_surface_destroy(surf);
    return st;
}
#else
sc_status sweep_plot(const sc_rigsweep_record *recs, size_t n, double tolerance, const char *png_path, sc_error *err)
{
    (void)recs, (void)n, (void)tolerance;
    return sc_error_set(err, SC_ERR_UNSUPPORTED,
                        "%s: this spincam was built without cairo: install libcairo2-dev and configure again for plots",
                        png_path);
}
#endif
