/* PNG figures of flicker reports (cairo): per source a row of three panels: the
 * waveform, the spectrum relative to the mean, and the IEEE 1789 chart (log f vs Mod%)
 * with its two limit lines and the measured point. Written atomically. Without cairo at
 * configure time it returns SC_ERR_UNSUPPORTED with a message saying how to get it. */
#ifndef SPINCAM_CLI_PLOT_H
#define SPINCAM_CLI_PLOT_H

#include <spincam/report.h>

sc_status plot_flicker_png(const char *path, const sc_report_entry *entries, size_t n, sc_error *err);

#endif
