/* The analysis side of the accuracy tests (see acc1d.h): sc_flicker_analyze on a
 * recovered signal, its answers copied into a plain acc_analysis. */
#include "acc1d.h"

#include <spincam/flicker.h>

static double metric(const sc_metric *m, char *reason, size_t size)
{
    snprintf(reason, size, "%s", m->available ? "" : m->reason);
    return m->available ? m->value : NAN;
}

int acc_analyze(const sc_signal *sig, double exposure_s, acc_analysis *out, char *msg, size_t msg_size)
{
    memset(out, 0, sizeof *out);
    sc_flicker_options fo;
    sc_flicker_options_init(&fo);
    fo.exposure_s = exposure_s;
    sc_flicker_report r;
    sc_error err = {0};
    if (sc_flicker_analyze(NULL, sig, "tv", &fo, &r, &err)) {
        snprintf(msg, msg_size, "sc_flicker_analyze: %s", err.message);
        return -1;
    }
    out->detected = r.flicker_detected;
    out->f0 = r.fundamental.frequency_hz;
    out->percent = metric(&r.percent_flicker, out->percent_reason, sizeof out->percent_reason);
    out->index = metric(&r.flicker_index, out->index_reason, sizeof out->index_reason);
    out->duty = metric(&r.duty_cycle, out->duty_reason, sizeof out->duty_reason);
    out->verdict = sc_ieee1789_name(r.ieee1789.verdict);
    out->robust_low = r.robust_low;
    out->robust_high = r.robust_high;
    out->min = r.min;
    out->mean = r.mean;
    out->max = r.max;
    out->resolvable_hz = r.resolvable_hz;
    for (size_t i = 0; i < r.notes.count && out->note_count < ACC_MAX_NOTES; i++)
        snprintf(out->notes[out->note_count++], sizeof out->notes[0], "%s", r.notes.items[i]);
    sc_flicker_report_free(&r);
    msg[0] = 0;
    return 0;
}
