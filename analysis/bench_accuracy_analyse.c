/* bench_accuracy: the flicker analysis of a recovered signal (see bench_accuracy.h). */
#include "bench_accuracy.h"

#include <math.h>
#include <stdio.h>

#include <spincam/flicker.h>

void *bench_analysis_new(void)
{
    sc_spectrum_context *ctx;
    sc_error err;
    return sc_spectrum_context_new(&ctx, &err) ? NULL : ctx;
}

void bench_analysis_free(void *state)
{
    sc_spectrum_context_free(state);
}

int bench_analyse(void *state, const sc_signal *sig, double exposure_s, bench_outcome *out)
{
    sc_flicker_options fo;
    sc_flicker_options_init(&fo);
    fo.exposure_s = exposure_s;
    sc_flicker_report rep;
    sc_error err;
    if (sc_flicker_analyze(state, sig, NULL, &fo, &rep, &err)) {
        fprintf(stderr, "bench_accuracy: %s\n", err.message);
        return -1;
    }
    out->detected = rep.flicker_detected;
    out->frequency_hz = rep.flicker_detected ? rep.fundamental.frequency_hz : NAN;
    out->percent_available = rep.percent_flicker.available;
    out->percent_flicker = rep.percent_flicker.value;
    sc_flicker_report_free(&rep);
    return 0;
}
