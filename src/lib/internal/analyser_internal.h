/* Internal: the analyser's per-frame checks (analyser_checks.c) and its state. */
#ifndef SPINCAM_ANALYSER_INTERNAL_H
#define SPINCAM_ANALYSER_INTERNAL_H

#include <pthread.h>
#include <spincam/analyser.h>
#include <spincam/spectrum.h>

#include "solve1d_kernels.h"

/* What one run works with and the next run on the same thread of work reuses: the
 * spectrum context (FFTW plans per length) and the calibration's kernel rows and spectra
 * (they depend on the calibration and the options only). */
typedef struct analyser_slot {
    sc_spectrum_context *ctx;
    sci_kernel_cache kernels;
} analyser_slot;

struct sc_analyser {
    const sc_calibration *cal;     /* borrowed */
    sc_analyser_options opts;      /* opts.sources points at sources below */
    sc_point *sources;             /* copied from the options */
    sc_recover_options recover;    /* the preset applied */
    sc_flicker_options flicker;
    char *calibration_name;        /* copied; "" when none */
    sc_notes notes;
    /* Slots not in use by a run: a run takes one (or makes one when none is free) and
     * puts it back, so plans and kernel rows are reused across frames and threads never
     * share one. */
    pthread_mutex_t pool_lock;
    analyser_slot **pool;
    size_t pool_count, pool_cap;
};

/* Notes about cut-off sources of the calibration; SC_ERR_INVALID when all are cut off. */
sc_status analyser_check_calibration(const sc_calibration *cal, const char *name, sc_notes *notes,
                                     sc_error *err);
/* The frame's clipping level: a plateau of >= 3 pixels at exactly the maximum of an
 * integer image; 0 = none. */
double analyser_saturation_level(const sc_image *frame);
/* Pixels at the clipping level in the band of radii the recovery reads around (x, y),
 * leaving out other sources' DC spots. */
size_t analyser_saturated_lobe_pixels(const sc_image *frame, double level, const sc_calibration *cal,
                                      double x, double y, const sc_point *others, size_t n_others);

/* Borrows a slot from the pool (a new one when none is free) and gives it back; both
 * thread-safe. */
sc_status analyser_slot_take(sc_analyser *an, analyser_slot **slot, sc_error *err);
void analyser_slot_give(sc_analyser *an, analyser_slot *slot);

/* What an unfound start's repeated analyses need: the source's own recovery inputs. */
typedef struct sci_start_spread_in {
    sc_spectrum_context *ctx;
    const sc_image *frame;
    const sc_calibration *cal;         /* the one the source was recovered with */
    sc_point at;
    const sc_rotation *rotation;
    const sc_recover_options *recover;
    sci_kernel_cache *kernels;         /* may be NULL */
    const sc_flicker_options *flicker;
    const char *method;
} sci_start_spread_in;
/* The start angle could not be found (report->start_search, not given): the source
 * recovered and analysed again at each alternative cut, the spread of its fundamental,
 * percent flicker, flicker index and SVM across them into report->start_search, and a
 * note saying so (analyser_start.c). A cut that fails is left out. */
void sci_analyser_start_spread(const sci_start_spread_in *in, sc_flicker_report *report);

#endif
