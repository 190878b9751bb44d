/* Input consistency checks: refusing inputs that do not add up, with both facts named.
 *
 * Every check returns SC_OK or an error (SC_ERR_INVALID: the inputs contradict each other;
 * SC_ERR_NODATA: nothing to analyse where the caller points) whose message names what was
 * given, what the data show, and what to do. sc_calibrate, sc_sources_find,
 * sc_recover_signal and sc_flicker_analyze call them, so every library caller gets them;
 * they are public so that a program building its own pipeline can call them too. The
 * tolerances and their physical reasons are stated at each function (and in
 * spincam-flicker(1), spincam-calibrate(1)). */
#ifndef SPINCAM_CONSISTENCY_H
#define SPINCAM_CONSISTENCY_H
#include <spincam/export.h>

#include <stddef.h>
#include <spincam/error.h>
#include <spincam/flicker.h>
#include <spincam/image.h>
#include <spincam/psf.h>
#include <spincam/rotation.h>

#ifdef __cplusplus
extern "C" {
#endif

/* How a calibrated lobe looks along its arc (measured on the kernel, at the lobe's peak
 * radius over +-44 deg, and across it radially). */
typedef struct sc_lobe_shape {
    double radial_fwhm_px;    /* radial width at half maximum */
    double lit_arc_px;        /* length of arc above half the ring's maximum */
    size_t lit_runs;          /* separate stretches of the ring above that half maximum */
    double lit_arc_deg;       /* the same in degrees */
    double stationary_max_px; /* the most lit arc a stationary lobe can have (see below) */
    int judged;               /* 0: too faint or off the kernel to judge */
} sc_lobe_shape;

/* Measures the first measured lobe of p. A stationary lobe is the lens image of the point
 * source moved by diffraction: dispersion stretches it radially only, so along the arc it
 * is no longer than across it (lens blur is round; 3x allows an astigmatic blur), plus
 * 4 px for the half-maximum crossings on a sampled image. A lobe of a frame taken while
 * the grating spun is an arc of sweep x radius, dashed where the light flickers: its lit
 * length above half maximum exceeds stationary_max_px = 3 (3 radial_fwhm + 4) px.
 * Lobes below 20 x noise are not judged (noise would cross their half maximum). */
SC_API void sc_lobe_shape_measure(const sc_psf *p, sc_lobe_shape *out);
/* SC_ERR_INVALID when any source of cal has lobes that are arcs, not spots: "NAME looks
 * like a frame taken while the grating spun". */
SC_API sc_status sc_calibration_check_stationary(const sc_calibration *cal, const char *name, sc_error *err);

/* The frame must be as large as the calibration image (same sensor, same region of
 * interest, same binning): positions and lobe radii are only comparable then. A
 * calibration image of one source no larger than the frame (a crop of the sensor, as
 * DESIGN.md allows) passes: its PSF serves every source. Unknown calibration size (0,
 * older calibration files) passes. */
SC_API sc_status sc_calibration_check_frame_size(const sc_calibration *cal, const sc_image *frame,
                                          sc_error *err);

/* The frame's lobe radius (peak of its radial profile about the source) must match the
 * calibration's within tol_px, else "other lens or other colour". r_frame_px <= 0 means no
 * lobe ring was seen in the search band. */
SC_API sc_status sc_lobe_radius_check(double r_cal_px, double r_frame_px, double tol_px, sc_error *err);
/* The radius tolerance: half the calibrated lobe's radial width at half maximum, plus
 * 1.5 px (the profile's 1 px bins and its peak interpolation): a lobe moved by more than
 * that puts the kernel's rows off the frame's. At least 2 px. */
SC_API double sc_lobe_radius_tolerance_px(const sc_psf *p);

/* How far a point given by hand may be from its DC spot (and still be that source):
 * a quarter of the inner lobe radius, within 2..8 px. */
SC_API double sc_source_snap_radius(const sc_psf *psf);

/* The DC spot at or near (x, y): the brightest pixel within the snap radius
 * (min(8 px, r_min / 4): a few pixels, far inside the lobes) must rise 30 sigma above the
 * background (the source finder's threshold); (x, y) moves to its centroid (with a note
 * saying from where to where when it moves by more than 1 px). Nothing there:
 * SC_ERR_NODATA naming the point, the brightest pixel near it and the nearest source the
 * finder sees. The calibration used is sc_calibration_for(cal, x, y). */
SC_API sc_status sc_source_snap(const sc_image *frame, const sc_calibration *cal, double background,
                         double sigma, double *x, double *y, sc_notes *notes, sc_error *err);

/* What the frame shows about one source's lobes. */
typedef struct sc_arc_facts {
    double radius_px;         /* peak of the frame's lobe ring (0: none seen) */
    double lit_arc_deg;       /* extent of the lit arc on the period circle */
    int fills_period;         /* no dark gap: the arcs cover the whole period */
    double longest_dark_deg;  /* longest dark run inside the lit arc (off phases) */
    double step_deg;          /* angular step of the measurement */
} sc_arc_facts;

/* Measures the ring radius and the lit arc of the source at (x, y) of the frame. */
SC_API sc_status sc_arc_facts_measure(const sc_image *frame, const sc_psf *psf, double x, double y,
                               double background, double sigma, sc_arc_facts *out, sc_error *err);

/* The source-level checks in order: lobe radius, then sweep consistency: with P the PSF
 * period, S = 6 rpm exposure the nominal sweep, A the lit arc, W the calibrated lobe's
 * angular FWHM and d the step, each arc end is known to W/2 + d, so
 *   tol = W + 2 d, plus 3 % of S for a motor off its nominal speed;
 *   A <= 3 W + 2 d while S is larger: the lobes are stationary (a calibration image);
 *   S > P: refused (arcs overlapping themselves), naming the largest exposure that fits;
 *   A > S + tol: refused (the arcs are longer than the options allow);
 *   A < S - tol - 2 x (longest off phase inside the arc) without start_given: refused
 *   (a light lit throughout draws the whole sweep; one that flickers may be off at each
 *   end for at most one of its off phases). */
SC_API sc_status sc_frame_check_source(const sc_image *frame, const sc_psf *psf, double x, double y,
                                const sc_rotation *rot, int start_given, double background,
                                double sigma, sc_error *err);

/* The checks for a caller that uses the whole frame (spincam reconstruct): the frame's
 * size against the calibration image's (when it holds several sources: one source's PSF
 * serves a frame of any size), then sc_frame_check_source on every point source
 * the frame shows (sc_sources_select: the calibration's sources seen in the frame, else
 * the DC spots with a star of arcs the frame alone shows). A frame showing no point
 * source (an extended scene) passes: there is nothing to compare. The first failure is
 * returned, prefixed with the source's position. */
SC_API sc_status sc_frame_check(const sc_image *frame, const sc_calibration *cal, const sc_rotation *rot,
                         int start_given, sc_error *err);

/* A light steady within what one frame can tell: its samples' excess spread over their
 * noise, read as a sine's modulation (sqrt(2) excess std / mean), is below 3 % (the
 * IEEE 1789 no-observable-effect limit at 90 Hz, the lowest that applies at or above
 * 90 Hz, and well above what a steady lamp's calibration mismatch gives). Such a light
 * gets no "unresolved flicker" alarm. */
SC_API int sc_report_light_steady(const sc_flicker_report *r);
/* Makes the report's statements agree: with no flicker detected, percent flicker and the
 * JA10 bands are "n/a: no flicker" (their values would be the noise's spread). */
SC_API void sc_report_reconcile(sc_flicker_report *r);

#ifdef __cplusplus
}
#endif
#endif
