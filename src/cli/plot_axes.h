/* Axis ranges and ticks of the PNG figures, chosen without drawing anything (so a test
 * can check them): round 1-2-5 steps on linear axes, decades (with 2 and 5 between when
 * few) on log axes, labels with SI prefixes and units ("200 us", "96 kHz"). */
#ifndef SPINCAM_CLI_PLOT_AXES_H
#define SPINCAM_CLI_PLOT_AXES_H

#include <stddef.h>

#define PLOT_MAX_TICKS 32

typedef struct plot_axis {
    int log;                      /* 1: log10 axis (lo, hi and ticks are still values) */
    double lo, hi;                /* the axis range, in the data's units */
    size_t nticks;
    double ticks[PLOT_MAX_TICKS]; /* values, within [lo, hi], increasing */
    double step;                  /* linear axes: the tick step */
} plot_axis;

/* A linear axis covering [lo, hi] with about `target` ticks at a 1-2-5 step; the range is
 * widened to whole steps. lo == hi gets a unit-wide range around it. */
void plot_axis_linear(double lo, double hi, int target, plot_axis *ax);
/* A log axis from the decade at or below lo to the decade at or above hi (lo, hi > 0);
 * ticks at every decade, and at 2 and 5 times them when the axis spans at most 3 decades. */
void plot_axis_log(double lo, double hi, plot_axis *ax);
/* The label of tick value v of an axis in `unit` ("s", "Hz", "%", "" ...): an SI prefix
 * chosen from the axis' largest magnitude so that every label of the axis shares it, and
 * as few digits as the step needs ("0.2 ms", "96 kHz", "1e+05" never). */
void plot_tick_label(const plot_axis *ax, double v, const char *unit, char *buf, size_t size);

/* The IEEE 1789 chart's frequency axis: log, from 1 Hz to at least 10 kHz, the measured
 * frequency (x 1.5, so the point is inside) and fs/2 (NaN or <= 0: ignored). */
void plot_ieee_frequency_axis(double measured_hz, double sample_rate_hz, plot_axis *ax);
/* The zoomed waveform window: `periods` periods of the fundamental from the start, or the
 * whole record when there is no fundamental or the record is shorter. */
double plot_waveform_window_s(double fundamental_hz, double record_s, double periods);
/* The spectrum's frequency axis: from 0 to past the resolvable limit and the highest
 * marked harmonic (x 1.15, so neither sits on the frame), at most fs/2. */
void plot_spectrum_frequency_axis(double resolvable_hz, double highest_harmonic_hz, double sample_rate_hz,
                                  plot_axis *ax);

#endif
