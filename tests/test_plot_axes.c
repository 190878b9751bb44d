/* The figures' axes (src/cli/plot_axes.c): ranges that hold what must be seen, round
 * 1-2-5 ticks, labels with units. Expected values are worked out by hand. */
#include "../src/cli/plot_axes.h"

#include <math.h>
#include <string.h>

#include "testutil.h"

static int is_125(double step)
{
    double m = step / pow(10, floor(log10(step) + 1e-12));
    return fabs(m - 1) < 1e-9 || fabs(m - 2) < 1e-9 || fabs(m - 5) < 1e-9;
}

static void label(const plot_axis *ax, double v, const char *unit, const char *want)
{
    char buf[64];
    plot_tick_label(ax, v, unit, buf, sizeof buf);
    CHECK(!strcmp(buf, want), "label of %g %s: '%s', want '%s'", v, unit, buf, want);
}

int main(void)
{
    plot_axis ax;
    /* The 0.478268 ms record: 0, 0.1, ..., 0.5 ms. */
    plot_axis_linear(0, 0.478268e-3, 5, &ax);
    CHECK_NEAR(ax.step, 1e-4, 1e-15, "step 0.1 ms");
    CHECK_NEAR(ax.hi, 5e-4, 1e-15, "range to 0.5 ms");
    CHECK(ax.nticks == 6, "6 ticks, got %zu", ax.nticks);
    label(&ax, 2e-4, "s", "0.2 ms");
    label(&ax, 0, "s", "0");
    /* 137598 DN: steps of 20000, labels without a unit stay plain numbers. */
    plot_axis_linear(0, 137598, 6, &ax);
    CHECK(is_125(ax.step) && ax.hi >= 137598 && ax.hi - 137598 < ax.step, "step %g hi %g", ax.step, ax.hi);
    CHECK_NEAR(ax.step, 20000, 0, "step 20000");
    label(&ax, 140000, "", "140000");
    /* Every step is 1, 2 or 5 times a power of ten, and the range covers the data. */
    for (double span = 0.0123; span < 1e7; span *= 3.7) {
        plot_axis_linear(-0.3 * span, span, 5, &ax);
        CHECK(is_125(ax.step) && ax.lo <= -0.3 * span && ax.hi >= span && ax.nticks >= 3 && ax.nticks <= 12,
              "span %g: step %g, %zu ticks", span, ax.step, ax.nticks);
    }
    /* Frequencies: 143.04 kHz on a kHz axis. */
    plot_axis_linear(0, 143040, 5, &ax);
    label(&ax, 100000, "Hz", "100 kHz");
    CHECK_NEAR(ax.ticks[1], 20000, 0, "20 kHz step");
    label(&ax, ax.ticks[1], "Hz", "20 kHz");

    /* IEEE 1789 axis: 96 kHz measured at 1.856 MS/s: to 1 MHz (fs/2 = 928 kHz); the
     * default fixture's point and fs/2 inside, not pinned at 10 kHz. */
    plot_ieee_frequency_axis(96000, 1.856e6, &ax);
    CHECK(ax.log && ax.lo == 1 && ax.hi == 1e6, "IEEE axis %g..%g", ax.lo, ax.hi);
    plot_ieee_frequency_axis(40000, 0, &ax);
    CHECK(ax.hi == 1e5 && ax.hi > 40000, "40 kHz: to %g", ax.hi);
    plot_ieee_frequency_axis(120, 2000, &ax);
    CHECK(ax.hi == 1e4, "slow flicker keeps the standard's 10 kHz, got %g", ax.hi);
    CHECK(ax.nticks == 5, "decades only over 4 decades: %zu", ax.nticks);
    label(&ax, 1000, "Hz", "1 kHz");
    label(&ax, 1, "Hz", "1 Hz");
    plot_axis_log(0.01, 100, &ax);
    label(&ax, 0.01, "%", "0.01 %");
    label(&ax, 100, "%", "100 %");
    plot_axis_log(100, 2e4, &ax);
    CHECK(ax.nticks == 10 && ax.ticks[1] == 200 && ax.ticks[2] == 500, "1-2-5 on a short log axis");

    /* Waveform window: 5 periods of 96 kHz = 52.08 us of a 0.95 ms record. */
    CHECK_NEAR(plot_waveform_window_s(96000, 0.95e-3, 5), 5 / 96000.0, 1e-15, "5 periods");
    CHECK_NEAR(plot_waveform_window_s(NAN, 0.95e-3, 5), 0.95e-3, 0, "no fundamental: whole record");
    CHECK_NEAR(plot_waveform_window_s(1000, 0.95e-3, 5), 0.95e-3, 0, "short record: whole record");

    /* Spectrum axis: the limit (408.9 kHz) inside with room, below fs/2 (928 kHz). */
    plot_spectrum_frequency_axis(408940, 9 * 96000, 1.856e6, &ax);
    CHECK(ax.hi == 928000 && ax.ticks[ax.nticks - 1] <= 928000, "spectrum stops at fs/2: %g", ax.hi);
    plot_spectrum_frequency_axis(408940, 96000, 1.856e6, &ax);
    CHECK(ax.hi >= 1.1 * 408940 && ax.hi < 928000, "limit inside the frame: to %g", ax.hi);
    CHECK(is_125(ax.step), "spectrum step %g", ax.step);
    return test_report("test_plot_axes");
}
