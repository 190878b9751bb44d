/* The --plot figure of spincam flicker, drawn with cairo. */
/* M_PI is X/Open. */
#define _XOPEN_SOURCE 700
#include "plot.h"
#include "png_out.h"
#include "config.h"

#ifndef HAVE_CAIRO

sc_status plot_flicker_png(const char *path, const sc_report_entry *entries, size_t n, sc_error *err)
{
    (void)entries;
    (void)n;
    return sc_error_set(err, SC_ERR_UNSUPPORTED,
                        "%s: spincam was built without cairo: install libcairo2-dev and configure "
                        "again to get plots", path);
}

#else

#include <cairo.h>
#include <math.h>
#include <spincam/fileio.h>
#include <stdio.h>

enum { PANEL_W = 520, PANEL_H = 380, MARGIN_L = 70, MARGIN_R = 20, MARGIN_T = 34, MARGIN_B = 50 };

/* A plotting box in device units with its data ranges (log10 values on log axes). */
typedef struct axes {
    double x0, y0, w, h;
    double xmin, xmax, ymin, ymax;
    int xlog, ylog;
} axes;

static double px(const axes *a, double x)
{
    double v = a->xlog ? log10(x) : x;
    return a->x0 + (v - a->xmin) / (a->xmax - a->xmin) * a->w;
}

static double py(const axes *a, double y)
{
    double v = a->ylog ? log10(y) : y;
    return a->y0 + a->h - (v - a->ymin) / (a->ymax - a->ymin) * a->h;
}

static void text(cairo_t *cr, double x, double y, const char *s, double align)
{
    cairo_text_extents_t ext;
    cairo_text_extents(cr, s, &ext);
    cairo_move_to(cr, x - align * ext.width, y);
    cairo_show_text(cr, s);
}

static void tick_label(char *buf, size_t size, double v, int logaxis)
{
    snprintf(buf, size, "%g", logaxis ? pow(10, v) : v);
}

/* Frame, title, axis labels and ticks (decades on log axes, 5 steps on linear ones). */
static void draw_axes(cairo_t *cr, const axes *a, const char *title, const char *xl, const char *yl)
{
    char buf[48];
    cairo_set_source_rgb(cr, 0, 0, 0);
    cairo_set_line_width(cr, 1);
    cairo_rectangle(cr, a->x0, a->y0, a->w, a->h);
    cairo_stroke(cr);
    cairo_set_font_size(cr, 14);
    text(cr, a->x0 + a->w / 2, a->y0 - 12, title, 0.5);
    cairo_set_font_size(cr, 11);
    text(cr, a->x0 + a->w / 2, a->y0 + a->h + 38, xl, 0.5);
    cairo_save(cr);
    cairo_move_to(cr, a->x0 - 55, a->y0 + a->h / 2);
    cairo_rotate(cr, -M_PI / 2);
    cairo_text_extents_t ext;
    cairo_text_extents(cr, yl, &ext);
    cairo_rel_move_to(cr, -ext.width / 2, 0);
    cairo_show_text(cr, yl);
    cairo_restore(cr);
    for (int axis = 0; axis < 2; axis++) {
        double lo = axis ? a->ymin : a->xmin, hi = axis ? a->ymax : a->xmax;
        int logaxis = axis ? a->ylog : a->xlog;
        double step = logaxis ? 1 : (hi - lo) / 5;
        double start = logaxis ? ceil(lo - 1e-9) : lo;
        for (double v = start; v <= hi + 1e-9 * fabs(hi - lo) && step > 0; v += step) {
            double u = (v - lo) / (hi - lo);
            tick_label(buf, sizeof buf, v, logaxis);
            if (axis == 0) {
                double x = a->x0 + u * a->w;
                cairo_move_to(cr, x, a->y0 + a->h);
                cairo_line_to(cr, x, a->y0 + a->h - 5);
                text(cr, x, a->y0 + a->h + 16, buf, 0.5);
            } else {
                double y = a->y0 + a->h - u * a->h;
                cairo_move_to(cr, a->x0, y);
                cairo_line_to(cr, a->x0 + 5, y);
                text(cr, a->x0 - 6, y + 4, buf, 1.0);
            }
        }
        cairo_stroke(cr);
    }
}

static axes panel(int col, int row)
{
    axes a = {0};
    a.x0 = col * PANEL_W + MARGIN_L;
    a.y0 = row * PANEL_H + MARGIN_T;
    a.w = PANEL_W - MARGIN_L - MARGIN_R;
    a.h = PANEL_H - MARGIN_T - MARGIN_B;
    return a;
}

static void waveform(cairo_t *cr, const sc_flicker_report *r, int row)
{
    axes a = panel(0, row);
    a.xmin = 0;
    a.xmax = r->t_s[r->samples - 1] * 1e3;
    a.ymin = r->min < 0 ? r->min : 0;
    a.ymax = r->max > a.ymin ? r->max * 1.05 : a.ymin + 1;
    if (!(a.xmax > a.xmin))
        a.xmax = a.xmin + 1;
    draw_axes(cr, &a, "recovered waveform", "time (ms)", "signal (DN per sample)");
    cairo_set_source_rgb(cr, 0.1, 0.3, 0.8);
    cairo_set_line_width(cr, 1.2);
    for (size_t i = 0; i < r->samples; i++) {
        double x = px(&a, r->t_s[i] * 1e3), y = py(&a, r->value[i]);
        if (i == 0)
            cairo_move_to(cr, x, y);
        else
            cairo_line_to(cr, x, y);
    }
    cairo_stroke(cr);
}

static void spectrum(cairo_t *cr, const sc_flicker_report *r, int row)
{
    axes a = panel(1, row);
    a.xmin = 0;
    a.xmax = (double)(r->spectrum_bins - 1) * r->spectrum_bin_hz / 1e3;
    a.ylog = 1;
    double peak = 1e-6;
    for (size_t k = 1; k < r->spectrum_bins; k++)
        peak = r->spectrum_relative[k] > peak ? r->spectrum_relative[k] : peak;
    a.ymax = ceil(log10(peak) + 0.01);
    a.ymin = a.ymax - 5;
    draw_axes(cr, &a, "spectrum (Hann)", "frequency (kHz)", "amplitude / mean");
    cairo_save(cr);
    cairo_rectangle(cr, a.x0, a.y0, a.w, a.h);
    cairo_clip(cr);
    cairo_set_source_rgb(cr, 0.1, 0.3, 0.8);
    cairo_set_line_width(cr, 1);
    for (size_t k = 1; k < r->spectrum_bins; k++) {
        double v = r->spectrum_relative[k] > pow(10, a.ymin) ? r->spectrum_relative[k] : pow(10, a.ymin);
        double x = px(&a, (double)k * r->spectrum_bin_hz / 1e3), y = py(&a, v);
        if (k == 1)
            cairo_move_to(cr, x, y);
        else
            cairo_line_to(cr, x, y);
    }
    cairo_stroke(cr);
    /* The resolvable limit as a dashed line. */
    double dash = 4;
    cairo_set_dash(cr, &dash, 1, 0);
    cairo_set_source_rgb(cr, 0.8, 0.2, 0.1);
    double xr = px(&a, r->resolvable_hz / 1e3);
    cairo_move_to(cr, xr, a.y0);
    cairo_line_to(cr, xr, a.y0 + a.h);
    cairo_stroke(cr);
    cairo_restore(cr);
    cairo_set_source_rgb(cr, 0.8, 0.2, 0.1);
    text(cr, a.x0 + a.w - 4, a.y0 + 14, "dashed: resolvable limit", 1.0);
}

/* The IEEE 1789 limit of Mod% at f for the low-risk (which = 0) or no-effect line. */
static double ieee_limit(double f, int which)
{
    if (f < 90)
        return which ? 0.01 * f : 0.025 * f;
    return which ? 0.0333 * f : 0.08 * f;
}

static void ieee_chart(cairo_t *cr, const sc_flicker_report *r, int row)
{
    axes a = panel(2, row);
    a.xlog = a.ylog = 1;
    a.xmin = 0;
    a.xmax = 4;  /* 1 Hz .. 10 kHz */
    a.ymin = -2; /* 0.01 % .. 100 % */
    a.ymax = 2;
    draw_axes(cr, &a, "IEEE 1789-2015", "flicker frequency (Hz)", "percent flicker (%)");
    cairo_save(cr);
    cairo_rectangle(cr, a.x0, a.y0, a.w, a.h);
    cairo_clip(cr);
    const double end[2] = {1250, 3000};
    for (int which = 0; which < 2; which++) {
        cairo_set_source_rgb(cr, which ? 0.1 : 0.85, which ? 0.6 : 0.45, 0.1);
        cairo_set_line_width(cr, 2);
        for (int i = 0; i <= 200; i++) {
            double f = pow(10, log10(1.0) + (log10(end[which]) - 0.0) * i / 200.0);
            double x = px(&a, f), y = py(&a, ieee_limit(f, which));
            if (i == 0)
                cairo_move_to(cr, x, y);
            else
                cairo_line_to(cr, x, y);
        }
        /* No limit above the end frequency: the line rises off the chart. */
        cairo_line_to(cr, px(&a, end[which]), a.y0);
        cairo_stroke(cr);
    }
    int have_point = r->flicker_detected && r->percent_flicker.available;
    if (have_point) {
        double f = r->fundamental.frequency_hz, m = r->percent_flicker.value;
        f = f < 1 ? 1 : f > 1e4 ? 1e4 : f;
        m = m < 0.01 ? 0.01 : m;
        cairo_set_source_rgb(cr, 0.8, 0, 0);
        cairo_arc(cr, px(&a, f), py(&a, m), 6, 0, 2 * M_PI);
        cairo_fill(cr);
    }
    cairo_restore(cr);
    cairo_set_font_size(cr, 11);
    cairo_set_source_rgb(cr, 0.85, 0.45, 0.1);
    text(cr, a.x0 + 8, a.y0 + 16, "low-risk limit", 0);
    cairo_set_source_rgb(cr, 0.1, 0.6, 0.1);
    text(cr, a.x0 + 8, a.y0 + 30, "no-observable-effect limit", 0);
    cairo_set_source_rgb(cr, 0.8, 0, 0);
    char buf[96];
    if (have_point)
        snprintf(buf, sizeof buf, "measured: %.4g Hz, %.3g %%: %s", r->fundamental.frequency_hz,
                 r->percent_flicker.value, sc_ieee1789_name(r->ieee1789.verdict));
    else
        snprintf(buf, sizeof buf, "no flicker detected");
    text(cr, a.x0 + 8, a.y0 + 44, buf, 0);
}

sc_status plot_flicker_png(const char *path, const sc_report_entry *entries, size_t n, sc_error *err)
{
    if (n == 0)
        return sc_error_set(err, SC_ERR_NODATA, "%s: nothing to plot", path);
    if (n > 64)
        return sc_error_set(err, SC_ERR_LIMIT, "%s: at most 64 sources per plot (got %zu)", path, n);
    cairo_surface_t *surf = cairo_image_surface_create(CAIRO_FORMAT_RGB24, 3 * PANEL_W, (int)n * PANEL_H);
    if (cairo_surface_status(surf) != CAIRO_STATUS_SUCCESS) {
        cairo_surface_destroy(surf);
        return sc_error_set(err, SC_ERR_NOMEM, "%s: cannot create the plot image", path);
    }
    cairo_t *cr = cairo_create(surf);
    cairo_set_source_rgb(cr, 1, 1, 1);
    cairo_paint(cr);
    cairo_select_font_face(cr, "sans-serif", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_NORMAL);
    for (size_t i = 0; i < n; i++) {
        const sc_flicker_report *r = entries[i].report;
        waveform(cr, r, (int)i);
        spectrum(cr, r, (int)i);
        ieee_chart(cr, r, (int)i);
        char label[160];
        snprintf(label, sizeof label, "%s source %zu (%.1f, %.1f)", entries[i].frame ? entries[i].frame : "",
                 entries[i].source, r->x, r->y);
        cairo_set_source_rgb(cr, 0.3, 0.3, 0.3);
        cairo_set_font_size(cr, 11);
        text(cr, 6, (double)i * PANEL_H + 14, label, 0);
    }
    cairo_destroy(cr);
    sc_status st = cli_png_write(surf, path, err);
    cairo_surface_destroy(surf);
    return st;
}

#endif
