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
#include <string.h>

#include "plot_axes.h"

/* Per source a header line and four panels: the waveform over a few periods, the whole
 * record, the spectrum, the IEEE 1789 chart. */
enum { PANEL_W = 480, PANEL_H = 380, HEADER_H = 26, MARGIN_L = 72, MARGIN_R = 18, MARGIN_T = 30,
       MARGIN_B = 50, PANELS = 4 };
#define ROW_H (HEADER_H + PANEL_H)

/* A plotting box in device units with its two axes. */
typedef struct axes {
    double x0, y0, w, h;
    plot_axis x, y;
} axes;

static double frac(const plot_axis *ax, double v)
{
    if (ax->log)
        return (log10(v) - log10(ax->lo)) / (log10(ax->hi) - log10(ax->lo));
    return (v - ax->lo) / (ax->hi - ax->lo);
}

static double px(const axes *a, double x) { return a->x0 + frac(&a->x, x) * a->w; }
static double py(const axes *a, double y) { return a->y0 + a->h - frac(&a->y, y) * a->h; }

static void text(cairo_t *cr, double x, double y, const char *s, double align)
{
    cairo_text_extents_t ext;
    cairo_text_extents(cr, s, &ext);
    cairo_move_to(cr, x - align * ext.width, y);
    cairo_show_text(cr, s);
}

/* Frame, title, axis labels and the round ticks the axes chose, with their units. */
static void draw_axes(cairo_t *cr, const axes *a, const char *title, const char *xl, const char *xunit,
                      const char *yl, const char *yunit)
{
    char buf[48];
    cairo_set_source_rgb(cr, 0, 0, 0);
    cairo_set_line_width(cr, 1);
    cairo_rectangle(cr, a->x0, a->y0, a->w, a->h);
    cairo_stroke(cr);
    cairo_set_font_size(cr, 13);
    text(cr, a->x0 + a->w / 2, a->y0 - 9, title, 0.5);
    cairo_set_font_size(cr, 11);
    text(cr, a->x0 + a->w / 2, a->y0 + a->h + 38, xl, 0.5);
    cairo_save(cr);
    cairo_move_to(cr, a->x0 - 58, a->y0 + a->h / 2);
    cairo_rotate(cr, -M_PI / 2);
    cairo_text_extents_t ext;
    cairo_text_extents(cr, yl, &ext);
    cairo_rel_move_to(cr, -ext.width / 2, 0);
    cairo_show_text(cr, yl);
    cairo_restore(cr);
    cairo_set_font_size(cr, 10);
    for (size_t i = 0; i < a->x.nticks; i++) {
        double x = px(a, a->x.ticks[i]);
        cairo_move_to(cr, x, a->y0 + a->h);
        cairo_line_to(cr, x, a->y0 + a->h - 5);
        plot_tick_label(&a->x, a->x.ticks[i], xunit, buf, sizeof buf);
        /* on log axes only decades are labelled, the 2 and 5 ticks stay short marks */
        double m = a->x.ticks[i] / pow(10, floor(log10(a->x.ticks[i]) + 1e-9));
        if (!a->x.log || fabs(m - 1) < 1e-6)
            text(cr, x, a->y0 + a->h + 15, buf, 0.5);
    }
    for (size_t i = 0; i < a->y.nticks; i++) {
        double y = py(a, a->y.ticks[i]);
        cairo_move_to(cr, a->x0, y);
        cairo_line_to(cr, a->x0 + 5, y);
        plot_tick_label(&a->y, a->y.ticks[i], yunit, buf, sizeof buf);
        double m = a->y.ticks[i] / pow(10, floor(log10(fabs(a->y.ticks[i]) + 1e-300) + 1e-9));
        if (!a->y.log || fabs(m - 1) < 1e-6)
            text(cr, a->x0 - 5, y + 4, buf, 1.0);
    }
    cairo_stroke(cr);
}

static axes panel(int col, int row)
{
    axes a;
    memset(&a, 0, sizeof a);
    a.x0 = col * PANEL_W + MARGIN_L;
    a.y0 = row * ROW_H + HEADER_H + MARGIN_T;
    a.w = PANEL_W - MARGIN_L - MARGIN_R;
    a.h = PANEL_H - MARGIN_T - MARGIN_B;
    return a;
}

static void clip_to(cairo_t *cr, const axes *a)
{
    cairo_save(cr);
    cairo_rectangle(cr, a->x0, a->y0, a->w, a->h);
    cairo_clip(cr);
}

/* The waveform from t = 0 to t_end (s): a few periods, or the whole record. */
static void waveform(cairo_t *cr, const sc_flicker_report *r, int col, int row, double t_end, const char *title)
{
    axes a = panel(col, row);
    double ymin = r->min < 0 ? r->min : 0, ymax = r->max > ymin ? r->max * 1.05 : ymin + 1;
    plot_axis_linear(0, t_end > 0 ? t_end : 1e-3, 5, &a.x);
    plot_axis_linear(ymin, ymax, 5, &a.y);
    draw_axes(cr, &a, title, "time from exposure start", "s", "signal (DN per sample)", "");
    clip_to(cr, &a);
    cairo_set_source_rgb(cr, 0.1, 0.3, 0.8);
    cairo_set_line_width(cr, 1.2);
    int started = 0;
    for (size_t i = 0; i < r->samples; i++) {
        if (r->t_s[i] > a.x.hi)
            break;
        double x = px(&a, r->t_s[i]), y = py(&a, r->value[i]);
        if (!started)
            cairo_move_to(cr, x, y);
        else
            cairo_line_to(cr, x, y);
        started = 1;
    }
    cairo_stroke(cr);
    cairo_restore(cr);
}

static void spectrum(cairo_t *cr, const sc_flicker_report *r, int col, int row)
{
    axes a = panel(col, row);
    double top_harmonic = 0;
    const sc_fundamental *f = &r->fundamental;
    for (size_t h = 0; r->flicker_detected && h < f->harmonic_count; h++)
        if (f->harmonics[h].significant)
            top_harmonic = fmax(top_harmonic, f->harmonics[h].frequency_hz);
    plot_spectrum_frequency_axis(r->resolvable_hz, top_harmonic, r->sample_rate_hz, &a.x);
    double peak = 1e-6;
    for (size_t k = 1; k < r->spectrum_bins; k++)
        peak = r->spectrum_relative[k] > peak ? r->spectrum_relative[k] : peak;
    plot_axis_log(peak * 1e-5, peak * 5, &a.y); /* room above the peak for its marker */
    draw_axes(cr, &a, "spectrum (Hann)", "frequency", "Hz", "amplitude / mean", "");
    clip_to(cr, &a);
    cairo_set_source_rgb(cr, 0.1, 0.3, 0.8);
    cairo_set_line_width(cr, 1);
    for (size_t k = 1; k < r->spectrum_bins; k++) {
        double fk = (double)k * r->spectrum_bin_hz;
        double v = fmax(r->spectrum_relative[k], a.y.lo);
        if (fk > a.x.hi)
            break;
        if (k == 1)
            cairo_move_to(cr, px(&a, fk), py(&a, v));
        else
            cairo_line_to(cr, px(&a, fk), py(&a, v));
    }
    cairo_stroke(cr);
    /* The resolvable limit: shaded beyond, a dashed line on it (never on the frame). */
    double xr = px(&a, r->resolvable_hz);
    cairo_set_source_rgba(cr, 0.8, 0.2, 0.1, 0.08);
    cairo_rectangle(cr, xr, a.y0, a.x0 + a.w - xr, a.h);
    cairo_fill(cr);
    double dash = 4;
    cairo_set_dash(cr, &dash, 1, 0);
    cairo_set_source_rgb(cr, 0.8, 0.2, 0.1);
    cairo_set_line_width(cr, 1.5);
    cairo_move_to(cr, xr, a.y0);
    cairo_line_to(cr, xr, a.y0 + a.h);
    cairo_stroke(cr);
    cairo_set_dash(cr, NULL, 0, 0);
    /* The harmonics the fit found: a marker and the order above each. */
    cairo_set_font_size(cr, 10);
    for (size_t h = 0; r->flicker_detected && h < f->harmonic_count; h++) {
        const sc_harmonic *hh = &f->harmonics[h];
        if (!hh->significant || hh->frequency_hz > a.x.hi || !(hh->relative_amplitude > 0))
            continue;
        double x = px(&a, hh->frequency_hz), y = py(&a, fmax(hh->relative_amplitude, a.y.lo));
        cairo_set_source_rgb(cr, 0.85, 0.45, 0.0);
        cairo_move_to(cr, x, y - 4);
        cairo_line_to(cr, x - 4, y - 11);
        cairo_line_to(cr, x + 4, y - 11);
        cairo_close_path(cr);
        cairo_fill(cr);
        char buf[16];
        snprintf(buf, sizeof buf, "%u", hh->order);
        text(cr, x, y - 14, buf, 0.5);
    }
    cairo_restore(cr);
    char buf[96];
    cairo_set_source_rgb(cr, 0.8, 0.2, 0.1);
    cairo_set_font_size(cr, 10);
    snprintf(buf, sizeof buf, "resolvable limit %.4g kHz", r->resolvable_hz / 1e3);
    /* Beside the limit line, in the shaded part when it has room. */
    int right = xr < a.x0 + 0.62 * a.w;
    text(cr, right ? xr + 5 : xr - 5, a.y0 + 14, buf, right ? 0.0 : 1.0);
    cairo_set_source_rgb(cr, 0.85, 0.45, 0.0);
    text(cr, a.x0 + a.w - 5, a.y0 + a.h - 8, "triangles: harmonics (order)", 1.0);
}

/* The IEEE 1789 limits of Mod% at f: no observable effect (which = 1) and low risk (0);
 * INFINITY where the standard sets no limit. */
static double ieee_limit(double f, int which)
{
    if (f < 90)
        return which ? 0.01 * f : 0.025 * f;
    if (which)
        return f <= 3000 ? 0.0333 * f : INFINITY;
    return f <= 1250 ? 0.08 * f : INFINITY;
}

/* The region between two limit curves (lower, upper: -1 = the axis' bottom, 2 = its top). */
static void ieee_region(cairo_t *cr, const axes *a, int lower, int upper)
{
    const int n = 400;
    for (int i = 0; i <= n; i++) {
        double f = a->x.lo * pow(a->x.hi / a->x.lo, (double)i / n);
        double v = upper == 2 ? a->y.hi : fmin(ieee_limit(f, upper), a->y.hi);
        double y = py(a, fmax(v, a->y.lo));
        if (i == 0)
            cairo_move_to(cr, px(a, f), y);
        else
            cairo_line_to(cr, px(a, f), y);
    }
    for (int i = n; i >= 0; i--) {
        double f = a->x.lo * pow(a->x.hi / a->x.lo, (double)i / n);
        double v = lower == -1 ? a->y.lo : fmin(ieee_limit(f, lower), a->y.hi);
        cairo_line_to(cr, px(a, f), py(a, fmax(v, a->y.lo)));
    }
    cairo_close_path(cr);
    cairo_fill(cr);
}

static void ieee_chart(cairo_t *cr, const sc_flicker_report *r, int col, int row)
{
    axes a = panel(col, row);
    int have_point = r->flicker_detected && r->percent_flicker.available;
    plot_ieee_frequency_axis(have_point ? r->fundamental.frequency_hz : NAN, r->sample_rate_hz, &a.x);
    plot_axis_log(0.01, 100, &a.y);
    clip_to(cr, &a);
    cairo_set_source_rgb(cr, 0.86, 0.95, 0.86); /* no observable effect */
    ieee_region(cr, &a, -1, 1);
    cairo_set_source_rgb(cr, 1.0, 0.96, 0.80); /* low risk */
    ieee_region(cr, &a, 1, 0);
    cairo_set_source_rgb(cr, 0.99, 0.86, 0.86); /* high risk */
    ieee_region(cr, &a, 0, 2);
    cairo_restore(cr);
    draw_axes(cr, &a, "IEEE 1789-2015", "flicker frequency", "Hz", "percent flicker", "%");
    cairo_set_font_size(cr, 10);
    cairo_set_source_rgb(cr, 0.6, 0.1, 0.1);
    text(cr, a.x0 + 6, a.y0 + 14, "high risk", 0);
    cairo_set_source_rgb(cr, 0.55, 0.45, 0.0);
    text(cr, px(&a, 300), py(&a, 0.0333 * 300 * 1.35), "low risk", 0);
    cairo_set_source_rgb(cr, 0.1, 0.45, 0.1);
    text(cr, a.x0 + a.w - 6, a.y0 + a.h - 8, "no observable effect", 1.0);
    if (have_point) {
        double f = r->fundamental.frequency_hz, m = fmin(fmax(r->percent_flicker.value, a.y.lo), a.y.hi);
        double x = px(&a, f), y = py(&a, m);
        cairo_set_source_rgb(cr, 0, 0, 0);
        cairo_arc(cr, x, y, 5, 0, 2 * M_PI);
        cairo_fill(cr);
        char buf[96];
        snprintf(buf, sizeof buf, "%.4g kHz, %.3g %%: %s", f / 1e3, r->percent_flicker.value,
                 sc_ieee1789_name(r->ieee1789.verdict));
        cairo_set_font_size(cr, 11);
        /* the label on the side with room, below the top band */
        double align = x > a.x0 + a.w / 2 ? 1.0 : 0.0;
        text(cr, x + (align ? -9 : 9), y < a.y0 + 40 ? y + 18 : y - 9, buf, align);
    } else {
        cairo_set_source_rgb(cr, 0, 0, 0);
        text(cr, a.x0 + a.w / 2, a.y0 + a.h / 2, "no flicker detected", 0.5);
    }
}

sc_status plot_flicker_png(const char *path, const sc_report_entry *entries, size_t n, sc_error *err)
{
    if (n == 0)
        return sc_error_set(err, SC_ERR_NODATA, "%s: nothing to plot", path);
    if (n > 64)
        return sc_error_set(err, SC_ERR_LIMIT, "%s: at most 64 sources per plot (got %zu)", path, n);
    cairo_surface_t *surf = cairo_image_surface_create(CAIRO_FORMAT_RGB24, PANELS * PANEL_W, (int)n * ROW_H);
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
        double f0 = r->flicker_detected ? r->fundamental.frequency_hz : NAN;
        double window = plot_waveform_window_s(f0, r->record_s, 5);
        char title[64];
        if (window < r->record_s)
            snprintf(title, sizeof title, "waveform: first 5 periods");
        else
            snprintf(title, sizeof title, "waveform");
        waveform(cr, r, 0, (int)i, window, title);
        waveform(cr, r, 1, (int)i, r->record_s, "whole record");
        spectrum(cr, r, 2, (int)i);
        ieee_chart(cr, r, 3, (int)i);
        char label[256];
        snprintf(label, sizeof label, "%s, source %zu at (%.1f, %.1f): %s", entries[i].frame ? entries[i].frame : "",
                 entries[i].source, r->x, r->y, r->verdict ? r->verdict : "");
        cairo_set_source_rgb(cr, 0.15, 0.15, 0.15);
        cairo_set_font_size(cr, 13);
        text(cr, 8, (double)i * ROW_H + 18, label, 0);
        cairo_set_source_rgb(cr, 0.8, 0.8, 0.8);
        cairo_move_to(cr, 0, (double)i * ROW_H + HEADER_H - 0.5);
        cairo_line_to(cr, PANELS * PANEL_W, (double)i * ROW_H + HEADER_H - 0.5);
        cairo_stroke(cr);
    }
    cairo_destroy(cr);
    sc_status st = cli_png_write(surf, path, err);
    cairo_surface_destroy(surf);
    return st;
}

#endif
