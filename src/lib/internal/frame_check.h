/* The frame check of one source among several (internal; consistency_sweep.c). */
#ifndef SPINCAM_FRAME_CHECK_H
#define SPINCAM_FRAME_CHECK_H

#include <spincam/consistency.h>
#include <spincam/solve1d.h>

/* sc_frame_check_source with the frame's other sources (others, n_others, each with the
 * calibration cal at its position; the one at (x, y) is skipped) left out of the ring and
 * the lit arc where they would pose as this source's light: their DC spots, and their
 * orders swept over the whole period (the recovery's masks, other_light.c). cal NULL or
 * no others: sc_frame_check_source. */
sc_status sci_frame_check_source_among(const sc_image *frame, const sc_psf *psf, double x, double y,
                                       const sc_rotation *rot, int start_given, double background, double sigma,
                                       const sc_calibration *cal, const sc_point *others, size_t n_others,
                                       sc_error *err);

#endif
