/* The flicker report with a resolvable limit already known (internal to libspincam). */
#ifndef SPINCAM_FLICKER_INTERNAL_H
#define SPINCAM_FLICKER_INTERNAL_H

#include <spincam/flicker.h>

/* sc_flicker_analyze, with the probed recovery's resolvable limit taken as limit_hz
 * instead of probed (a negative limit_hz: probed, as sc_flicker_analyze does). For a cut
 * of the same frame and source as a report already made (the start-angle spread): the
 * limit is the recovery's (kernel, weights, noise), which a cut shifts by a sample at most;
 * its own tv probes were a third of that analysis. */
sc_status sci_flicker_analyze_at_limit(sc_spectrum_context *ctx, const sc_signal *sig, const char *method,
                                       const sc_flicker_options *opts, double limit_hz,
                                       sc_flicker_report *out, sc_error *err);

#endif
