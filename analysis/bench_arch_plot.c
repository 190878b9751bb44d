/* Figures of bench_architectures with cairo (log-log lines, bars). */
#include <config.h>

#include "bench_arch.h"

#include <math.h>
#include <stdio.h>

#ifdef HAVE_CAIRO
#include <cairo.h>

static const double colours[][3] = {{0.80, 0.10, 0.10}, {0.10, 0.35, 0.85}, {0.10, 0.60, 0.20},
                                    {0.85, 0.55, 0.00}, {0.55, 0.20, 0.70}, {0.30, 0.30, 0.30},
                                    {0.00, 0.65, 0.70}, {0.70, 0.40, 0.30}};

int arch_plot_lines(const char *png, const char *title, const char *xlabel, const char *ylabel,
                    const arch_series *s, size_t count, double ymin, double ymax)
{
    int w = 760, h = 480, l = 70, r = 190, t = 36, b = 50;
    double xmin = INFINITY, xmax = -INFINITY;
    for (size_t i = 0; i < count; i++)
        for (size_t j = 0; j < s[i].n; j++) {
            xmin = fmin(xmin, s[i].x[j]);
            xmax = fmax(xmax, s[i].x[j]);
        }
    double lx0 = floor(log10(xmin)), lx1 = ceil(log10(xmax)), ly0 = log10(ymin), ly1 = log10(ymax);
    cairo_surface_t *sf = cairo_image_surface_create(CAIRO_FORMAT_RGB24, w, h);
    cairo_t *cr = cairo_create(sf);
    cairo_set_source_rgb(cr, 1, 1, 1);
    cairo_paint(cr);
#define PX(v) (l + (log10(v) - lx0) / (lx1 - lx0) * (w - l - r))
#define PY(v) (h - b - (log10(fmin(fmax(v, ymin), ymax)) - ly0) / (ly1 - ly0) * (h - t - b))
    cairo_set_source_rgb(cr, 0, 0, 0);
    cairo_set_line_width(cr, 1);
    cairo_rectangle(cr, l, t, w - l - r, h - t - b);
    cairo_stroke(cr);
    cairo_set_font_size(cr, 12);
    char lab[64];
    for (double e = lx0; e <= lx1; e++) {
        snprintf(lab, sizeof lab, "1e%g", e);
        cairo_move_to(cr, PX(pow(10, e)) - 10, h - b + 16);
        cairo_show_text(cr, lab);
    }
    for (double e = ceil(ly0); e <= ly1; e++) {
        snprintf(lab, sizeof lab, "1e%g", e);
        cairo_move_to(cr, 22, PY(pow(10, e)) + 4);
        cairo_show_text(cr, lab);
        cairo_set_source_rgb(cr, 0.85, 0.85, 0.85);
        cairo_move_to(cr, l, PY(pow(10, e)));
        cairo_line_to(cr, w - r, PY(pow(10, e)));
        cairo_stroke(cr);
        cairo_set_source_rgb(cr, 0, 0, 0);
    }
    cairo_move_to(cr, l + 120, h - 12);
    cairo_show_text(cr, xlabel);
    cairo_move_to(cr, l, 22);
    cairo_show_text(cr, title);
    cairo_save(cr);
    cairo_move_to(cr, 14, h / 2 + 60);
    cairo_rotate(cr, -M_PI / 2);
    cairo_show_text(cr, ylabel);
    cairo_restore(cr);
    for (size_t i = 0; i < count; i++) {
        const double *c = colours[i % 8];
        cairo_set_source_rgb(cr, c[0], c[1], c[2]);
        cairo_set_line_width(cr, 2);
        int first = 1;
        for (size_t j = 0; j < s[i].n; j++) {
            double y = isfinite(s[i].y[j]) ? s[i].y[j] : ymax;
            if (first) cairo_move_to(cr, PX(s[i].x[j]), PY(y));
            else cairo_line_to(cr, PX(s[i].x[j]), PY(y));
            first = 0;
        }
        cairo_stroke(cr);
        for (size_t j = 0; j < s[i].n; j++) {
            double y = isfinite(s[i].y[j]) ? s[i].y[j] : ymax;
            cairo_arc(cr, PX(s[i].x[j]), PY(y), 3, 0, 2 * M_PI);
            cairo_fill(cr);
        }
        cairo_move_to(cr, w - r + 10, t + 16 + 18 * (double)i);
        cairo_show_text(cr, s[i].label);
    }
#undef PX
#undef PY
    cairo_destroy(cr);
    int rc = cairo_surface_write_to_png(sf, png) == CAIRO_STATUS_SUCCESS ? 0 : -1;
    cairo_surface_destroy(sf);
    return rc;
}

int arch_plot_bars(const char *png, const char *title, const char *const *labels, size_t count,
                   const double *values, size_t per, const char *const *bar_names, int log, double vmin,
                   double vmax)
{
    int w = 760, l = 200, r = 60, t = 50, bh = 14, gap = 10;
    int h = t + (int)count * ((int)per * bh + gap) + 40;
    cairo_surface_t *sf = cairo_image_surface_create(CAIRO_FORMAT_RGB24, w, h);
    cairo_t *cr = cairo_create(sf);
    cairo_set_source_rgb(cr, 1, 1, 1);
    cairo_paint(cr);
    cairo_set_source_rgb(cr, 0, 0, 0);
    cairo_set_font_size(cr, 12);
    cairo_move_to(cr, 10, 20);
    cairo_show_text(cr, title);
    for (size_t j = 0; j < per; j++) {
        const double *c = colours[j % 8];
        cairo_set_source_rgb(cr, c[0], c[1], c[2]);
        cairo_rectangle(cr, l + 160.0 * (double)j, 28, 10, 10);
        cairo_fill(cr);
        cairo_set_source_rgb(cr, 0, 0, 0);
        cairo_move_to(cr, l + 160.0 * (double)j + 14, 37);
        cairo_show_text(cr, bar_names[j]);
    }
#define BX(v) (l + (log ? (log10(fmax(v, vmin)) - log10(vmin)) / (log10(vmax) - log10(vmin)) \
                        : (fmax(v, vmin) - vmin) / (vmax - vmin)) * (w - l - r))
    for (size_t i = 0; i < count; i++) {
        double y0 = t + (double)i * ((double)per * bh + gap);
        cairo_set_source_rgb(cr, 0, 0, 0);
        cairo_move_to(cr, 10, y0 + per * bh / 2.0 + 4);
        cairo_show_text(cr, labels[i]);
        for (size_t j = 0; j < per; j++) {
            double v = values[i * per + j];
            const double *c = colours[j % 8];
            cairo_set_source_rgb(cr, c[0], c[1], c[2]);
            double x1 = isfinite(v) ? BX(v) : l;
            cairo_rectangle(cr, l, y0 + (double)j * bh, x1 - l, bh - 2);
            cairo_fill(cr);
            char lab[48];
            if (isfinite(v)) snprintf(lab, sizeof lab, log ? "%.3g" : "%.3g", v);
            else snprintf(lab, sizeof lab, "none");
            cairo_set_source_rgb(cr, 0, 0, 0);
            cairo_move_to(cr, x1 + 4, y0 + (double)j * bh + bh - 4);
            cairo_show_text(cr, lab);
        }
    }
#undef BX
    cairo_destroy(cr);
    int rc = cairo_surface_write_to_png(sf, png) == CAIRO_STATUS_SUCCESS ? 0 : -1;
    cairo_surface_destroy(sf);
    return rc;
}
#else
int arch_plot_lines(const char *png, const char *title, const char *xlabel, const char *ylabel,
                    const arch_series *s, size_t count, double ymin, double ymax)
{
    (void)png, (void)title, (void)xlabel, (void)ylabel, (void)s, (void)count, (void)ymin, (void)ymax;
    return -1;
}
int arch_plot_bars(const char *png, const char *title, const char *const *labels, size_t count,
                   const double *values, size_t per, const char *const *bar_names, int log, double vmin,
                   double vmax)
{
    (void)png, (void)title, (void)labels, (void)count, (void)values, (void)per, (void)bar_names, (void)log;
    (void)vmin, (void)vmax;
    return -1;
}
#endif
