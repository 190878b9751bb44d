/* A report that does not contradict itself. */
#include <spincam/consistency.h>

#include <math.h>
#include <stdio.h>

/* Below this modulation (a sine's Mod% from the excess spread) the light counts as
 * steady: the IEEE 1789 no-observable-effect limit at 90 Hz (0.0333 x 90 Hz), the lowest
 * limit that applies at or above 90 Hz. */
#define STEADY_MOD_PERCENT 3.0

int sc_report_light_steady(const sc_flicker_report *r)
{
    if (r->samples < 2 || !(r->mean > 0))
        return 0;
    double ss = 0;
    for (size_t i = 0; i < r->samples; i++)
        ss += (r->value[i] - r->mean) * (r->value[i] - r->mean);
    double var = ss / (double)(r->samples - 1), noise = r->noise_sigma * r->noise_sigma;
    double excess = var > noise ? sqrt(var - noise) : 0;
    return 100.0 * sqrt(2.0) * excess / r->mean < STEADY_MOD_PERCENT;
}

void sc_report_reconcile(sc_flicker_report *r)
{
    if (r->flicker_detected)
        return;
    if (r->unresolved_flicker) {
        /* The samples do vary beyond their noise: "no flicker" would contradict the note. */
        const char *why = "unresolved flicker: no fundamental below the resolvable limit (see the note)";
        if (!r->flicker_index.available)
            sc_metric_na(&r->flicker_index, "%s", why);
        if (!r->svm.available)
            sc_metric_na(&r->svm, "%s", why);
        if (!r->duty_cycle.available)
            sc_metric_na(&r->duty_cycle, "%s", why);
        if (r->ieee1789.verdict == SC_IEEE1789_NA && !r->saturated_pixels)
            snprintf(r->ieee1789.reason, sizeof r->ieee1789.reason, "%s", why);
        return;
    }
    /* "No flicker" and a percent flicker side by side contradict each other: without a
     * detected fundamental the samples' spread is their noise, not a modulation. */
    if (r->percent_flicker.available)
        sc_metric_na(&r->percent_flicker, "no flicker: nothing rises above the noise (the samples "
                     "spread %.3g %% about their mean)", r->percent_flicker.value);
    for (size_t b = 0; b < SC_JA10_BANDS; b++)
        if (r->ja10[b].available)
            sc_metric_na(&r->ja10[b], "no flicker: nothing rises above the noise");
}
