/* Round axes for the figures (see plot_axes.h). */
#include "plot_axes.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

/* The 1-2-5 step nearest span / target. */
static double nice_step(double span, int target)
{
    double raw = span / (target > 1 ? target : 1);
    double p = pow(10, floor(log10(raw)));
    double m = raw / p;
    return (m < 1.5 ? 1 : m < 3.5 ? 2 : m < 7.5 ? 5 : 10) * p;
}

void plot_axis_linear(double lo, double hi, int target, plot_axis *ax)
{
    memset(ax, 0, sizeof *ax);
    if (!isfinite(lo) || !isfinite(hi)) {
        lo = 0;
        hi = 1;
    }
    if (hi < lo) {
        double t = lo;
        lo = hi;
        hi = t;
    }
    if (hi - lo <= 1e-300 * (fabs(hi) + 1)) {
        lo -= 0.5 * (fabs(lo) > 0 ? fabs(lo) : 1);
        hi += 0.5 * (fabs(hi) > 0 ? fabs(hi) : 1);
    }
    double step = nice_step(hi - lo, target);
    while ((hi - lo) / step > PLOT_MAX_TICKS - 2)
        step *= 2;
    ax->step = step;
    ax->lo = floor(lo / step + 1e-9) * step;
    ax->hi = ceil(hi / step - 1e-9) * step;
    for (double v = ax->lo; v <= ax->hi + 1e-9 * step && ax->nticks < PLOT_MAX_TICKS; v += step)
        ax->ticks[ax->nticks++] = fabs(v) < 1e-9 * step ? 0 : v;
}

void plot_axis_log(double lo, double hi, plot_axis *ax)
{
    memset(ax, 0, sizeof *ax);
    ax->log = 1;
    if (!(lo > 0) || !isfinite(lo))
        lo = 1;
    if (!(hi > lo) || !isfinite(hi))
        hi = lo * 10;
    double d0 = floor(log10(lo) + 1e-9), d1 = ceil(log10(hi) - 1e-9);
    if (d1 <= d0)
        d1 = d0 + 1;
    ax->lo = pow(10, d0);
    ax->hi = pow(10, d1);
    int fine = d1 - d0 <= 3;
    for (double d = d0; d <= d1 && ax->nticks < PLOT_MAX_TICKS; d++) {
        double base = pow(10, d);
        ax->ticks[ax->nticks++] = base;
        if (fine && d < d1 && ax->nticks + 2 <= PLOT_MAX_TICKS) {
            ax->ticks[ax->nticks++] = 2 * base;
            ax->ticks[ax->nticks++] = 5 * base;
        }
    }
}

void plot_tick_label(const plot_axis *ax, double v, const char *unit, char *buf, size_t size)
{
    static const struct { double scale; const char *prefix; } si[] = {
        {1e9, "G"}, {1e6, "M"}, {1e3, "k"}, {1, ""}, {1e-3, "m"}, {1e-6, "\xc2\xb5"}, {1e-9, "n"}};
    /* Percent and bare numbers take no prefix. */
    int prefixed = unit && unit[0] && strcmp(unit, "%") != 0;
    double top = fmax(fabs(ax->lo), fabs(ax->hi));
    double scale = 1;
    const char *prefix = "";
    if (prefixed && !ax->log) {
        for (size_t i = 0; i < sizeof si / sizeof si[0]; i++)
            /* 0.5 ms reads better than 500 us; 143 kHz better than 0.143 MHz */
            if (top >= si[i].scale * 0.4999 || i + 1 == sizeof si / sizeof si[0]) {
                scale = si[i].scale;
                prefix = si[i].prefix;
                break;
            }
    } else if (prefixed) {
        /* Log axes: each label its own prefix (1 Hz, 10 Hz ... 1 kHz, 100 kHz). */
        for (size_t i = 0; i < sizeof si / sizeof si[0]; i++)
            if (fabs(v) >= si[i].scale * 0.999 || i + 1 == sizeof si / sizeof si[0]) {
                scale = si[i].scale;
                prefix = si[i].prefix;
                break;
            }
    }
    double x = v / scale;
    int digits = 0;
    if (!ax->log && ax->step > 0) {
        double s = ax->step / scale;
        while (digits < 9 && fabs(s * pow(10, digits) - round(s * pow(10, digits))) > 1e-6 * s * pow(10, digits))
            digits++;
    } else {
        while (digits < 9 && fabs(x * pow(10, digits) - round(x * pow(10, digits))) > 1e-9 * fabs(x) * pow(10, digits))
            digits++;
    }
    if (v == 0)
        snprintf(buf, size, "0");
    else if (!(unit && unit[0]))
        snprintf(buf, size, "%.*f%s", digits, x, unit && !strcmp(unit, "%") ? " %" : "");
    else
        snprintf(buf, size, "%.*f %s%s", digits, x, prefix, unit);
}

void plot_ieee_frequency_axis(double measured_hz, double sample_rate_hz, plot_axis *ax)
{
    double hi = 1e4;
    if (measured_hz > 0 && isfinite(measured_hz))
        hi = fmax(hi, 1.5 * measured_hz);
    if (sample_rate_hz > 0 && isfinite(sample_rate_hz))
        hi = fmax(hi, 0.5 * sample_rate_hz);
    plot_axis_log(1, hi, ax);
}

double plot_waveform_window_s(double fundamental_hz, double record_s, double periods)
{
    if (!(fundamental_hz > 0) || !isfinite(fundamental_hz) || !(record_s > 0))
        return record_s;
    double w = periods / fundamental_hz;
    return w < record_s ? w : record_s;
}

void plot_spectrum_frequency_axis(double resolvable_hz, double highest_harmonic_hz, double sample_rate_hz,
                                  plot_axis *ax)
{
    double nyq = sample_rate_hz > 0 ? 0.5 * sample_rate_hz : 1;
    double hi = 0;
    if (resolvable_hz > 0 && isfinite(resolvable_hz))
        hi = fmax(hi, 1.15 * resolvable_hz);
    if (highest_harmonic_hz > 0 && isfinite(highest_harmonic_hz))
        hi = fmax(hi, 1.15 * highest_harmonic_hz);
    if (!(hi > 0) || hi > nyq)
        hi = nyq;
    plot_axis_linear(0, hi, 5, ax);
    /* The rounded range may pass fs/2: there is no spectrum beyond it. */
    if (ax->hi > nyq * 1.0000001 && hi >= nyq) {
        ax->hi = nyq;
        while (ax->nticks && ax->ticks[ax->nticks - 1] > nyq * 1.0000001)
            ax->nticks--;
    }
}
