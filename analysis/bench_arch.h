/* Shared by bench_architectures.c (the experiments) and bench_arch_plot.c (the figures). */
#ifndef BENCH_ARCH_H
#define BENCH_ARCH_H

#include <stddef.h>

/* One plotted series: y against x (log-log), NaN = failed, drawn at the top. */
typedef struct arch_series {
    const char *label;
    size_t n;
    const double *x, *y;
} arch_series;

/* Log-log line plot of several series into a PNG (returns 0, or -1 without cairo). */
int arch_plot_lines(const char *png, const char *title, const char *xlabel, const char *ylabel,
                    const arch_series *s, size_t count, double ymin, double ymax);
/* Horizontal bars: one group per label, `per` bars per group (values, log scale when log). */
int arch_plot_bars(const char *png, const char *title, const char *const *labels, size_t count,
                   const double *values, size_t per, const char *const *bar_names, int log, double vmin,
                   double vmax);

#endif
