/* The analyser: one object that turns frames into flicker reports.
 *
 * Created once from a calibration and the capture's settings (rotation, method or
 * accuracy preset, limits), it analyses any number of frames, one call per frame, with
 * every check the spincam program makes: the sweep long enough to recover a signal, a
 * calibration whose sources the image border cuts off, the choice of sources (the
 * calibration's, re-centroided on the frame, or found in the frame alone), a kernel of
 * another colour scaled to the lobe radius the frame shows, the lobes' saturation, the
 * time-base uncertainty and an optional reference source of known frequency.
 *
 *     sc_analyser_options o;
 *     sc_analyser_options_init(&o);
 *     o.rotation.rpm = 15000; o.rotation.exposure_s = 0.95e-3; o.rotation.direction = SC_CCW;
 *     sc_analyser *an;
 *     if (sc_analyser_new(&cal, &o, &an, &err)) ...
 *     sc_frame_reports fr;
 *     sc_status st = sc_analyser_run(an, &frame, "frame.tif", &fr, &err);
 *     ... fr.reports[0 .. fr.count) ...
 *     sc_frame_reports_free(&fr);
 *     sc_analyser_free(an);
 *
 * The analyser keeps what does not depend on the frame (FFTW plans, the options, the
 * checked calibration) for every frame it analyses. sc_analyser_run may be called from
 * several threads at once on the same analyser. */
#ifndef SPINCAM_ANALYSER_H
#define SPINCAM_ANALYSER_H
#include <spincam/export.h>

#include <stddef.h>
#include <spincam/error.h>
#include <spincam/flicker.h>
#include <spincam/image.h>
#include <spincam/psf.h>
#include <spincam/rotation.h>
#include <spincam/solve1d.h>

#ifdef __cplusplus
extern "C" {
#endif

/* Presets of the recovery (analysis/accuracy-time.md): tv with
 *   fast:     512 samples, 30 iterations (tolerance 1e-4), 1/4-1/3 of the time;
 *   balanced: one sample per pixel of arc, 100 iterations (1e-5): the default;
 *   best:     one sample per pixel of arc, 1000 iterations (1e-7), ~2x the time. */
typedef enum sc_accuracy { SC_ACCURACY_BALANCED = 0, SC_ACCURACY_FAST, SC_ACCURACY_BEST } sc_accuracy;

/* "fast" / "balanced" / "best". */
SC_API const char *sc_accuracy_name(sc_accuracy a);
SC_API sc_status sc_accuracy_parse(const char *text, sc_accuracy *out, sc_error *err);

typedef struct sc_analyser_options {
    sc_rotation rotation;       /* rpm, exposure_s, direction; start_angle_deg when given */
    int start_angle_given;      /* 0 (default): the start angle is estimated from the lit arc */
    sc_accuracy accuracy;       /* default SC_ACCURACY_BALANCED */
    int method_given;           /* 1: method wins over the preset's (tv) */
    sc_method method;
    size_t samples;             /* signal samples over the exposure; 0: the preset's */
    const sc_point *sources;    /* analyse these sources (copied; NULL: the calibration's, */
    size_t source_count;        /* re-centroided on each frame) */
    int find_sources;           /* 1: find the sources in each frame alone */
    double rpm_uncertainty;     /* relative 1-sigma (default SC_RPM_UNCERTAINTY_DEFAULT) */
    double exposure_uncertainty;/* relative 1-sigma (default SC_EXPOSURE_UNCERTAINTY_DEFAULT) */
    int reference_given;        /* 1: the source nearest reference (within 5 px) flickers at */
    sc_point reference;         /* reference_hz: every frame's time base is calibrated on it */
    double reference_hz;
    size_t max_memory_bytes;    /* refuse a recovery whose working arrays need more; 0 = no limit */
    const char *calibration_name; /* names the calibration in messages (may be NULL) */
} sc_analyser_options;

SC_API void sc_analyser_options_init(sc_analyser_options *opts);

typedef struct sc_analyser sc_analyser;

/* A source of the frame that could not be analysed. */
typedef struct sc_source_failure {
    size_t source;              /* its index among the frame's sources */
    double x, y;
    sc_error error;             /* names the frame and the source */
} sc_source_failure;

/* What one frame gave. Free with sc_frame_reports_free. */
typedef struct sc_frame_reports {
    size_t count;               /* sources analysed */
    sc_flicker_report *reports;
    size_t *source;             /* the index of each report's source among the frame's */
    size_t failure_count;       /* sources that could not be analysed (the others were) */
    sc_source_failure *failures;
    sc_notes notes;             /* about the frame: calibrated sources not seen, candidates
                                   rejected by the search (each names the frame) */
} sc_frame_reports;

SC_API void sc_frame_reports_free(sc_frame_reports *fr);

/* Refuses a rotation whose sweep moves the calibration's lobes by fewer than 8 pixels
 * (options that cannot describe a spinning-grating capture). sc_analyser_new checks it
 * too; a program may call it first to tell a usage mistake from bad data. */
SC_API sc_status sc_analyser_check_sweep(const sc_calibration *cal, const sc_rotation *rotation, sc_error *err);

/* Checks the options and the calibration and makes the analyser. cal is borrowed: it must
 * outlive the analyser and stay unchanged. Refuses a calibration whose every source is cut
 * off by the image border; a single cut-off source is a note (sc_analyser_notes). */
SC_API sc_status sc_analyser_new(const sc_calibration *cal, const sc_analyser_options *opts, sc_analyser **out,
                          sc_error *err);
/* Notes made while creating the analyser (each names the calibration). */
SC_API const sc_notes *sc_analyser_notes(const sc_analyser *an);
/* The recovery options the analyser uses (the preset applied). */
SC_API const sc_recover_options *sc_analyser_recover_options(const sc_analyser *an);

/* Analyses every source of one frame; name names it in messages (may be NULL). SC_OK when
 * the frame could be analysed, even if some sources failed (out->failures) or none was
 * found (out->count 0). An error means the frame as a whole could not be: no sources could
 * be chosen, out of memory, or the reference source is missing or refused. out must always
 * be freed with sc_frame_reports_free; on error it holds what came before the error (notes,
 * failures), no reports. */
SC_API sc_status sc_analyser_run(sc_analyser *an, const sc_image *frame, const char *name, sc_frame_reports *out,
                          sc_error *err);
SC_API void sc_analyser_free(sc_analyser *an);

#ifdef __cplusplus
}
#endif
#endif
