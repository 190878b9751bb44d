/* Writers of flicker reports: text for people, JSON (schema "spincam-flicker/2") and CSV
 * for programs. Files are written atomically (temporary file + rename); the text writer
 * writes to a stream the caller owns. Entries and the run are borrowed, nothing is freed
 * here.
 *
 * Units, one convention for every machine-readable output of spincam (flicker and rig):
 * a key holding a percentage says so ("percent_flicker", "duty_cycle_percent",
 * "tolerance_percent"); every other ratio (flicker_index, usable_fraction,
 * relative_amplitude, amplitude_response) is a plain ratio, 1 meaning 100 %. Other
 * units are in the key (_hz, _s, _deg, _px, _bytes). The metrics table (CSV) and the
 * text summary use the JSON key names as their column names. */
#ifndef SPINCAM_REPORT_H
#define SPINCAM_REPORT_H
#include <spincam/export.h>

#include <stdio.h>
#include <cjson/cJSON.h>
#include <spincam/error.h>
#include <spincam/analyser.h>
#include <spincam/flicker.h>

#ifdef __cplusplus
extern "C" {
#endif

#define SC_REPORT_SCHEMA "spincam-flicker/2"

/* Where a setting of the run came from: "option" (the command line), "calibration" (the
 * calibration JSON's rig block), "exif" (the frame's EXIF ExposureTime), "default". */
#define SC_ORIGIN_OPTION "option"
#define SC_ORIGIN_CALIBRATION "calibration"
#define SC_ORIGIN_EXIF "exif"
#define SC_ORIGIN_DEFAULT "default"

/* What a report rests on besides the frame: the program, the rig settings and where
 * each came from, the calibration file and its SHA-256, and every option in effect.
 * Strings are borrowed (static or the caller's) except the two arrays. */
typedef struct sc_report_run {
    const char *command;              /* "flicker" */
    const char *version;              /* spincam's version */
    char timestamp_utc[32];           /* "2026-12-15T16:20:00Z" (sc_report_run_stamp) */
    double rpm;
    const char *rpm_origin;           /* SC_ORIGIN_* */
    int direction;                    /* +1 ccw, -1 cw (sc_direction) */
    const char *direction_origin;
    double exposure_s;                /* the first frame's; per frame in each source */
    const char *exposure_origin;
    const char *calibration_file;     /* the --calib JSON or the --psf image */
    const char *calibration_kind;     /* "calibration json" or "psf image" */
    char calibration_sha256[65];      /* "" when not computed */
    const char *method;               /* direct, wiener, tv */
    const char *accuracy;             /* fast, balanced, best */
    size_t samples;                   /* requested; 0 = auto */
    size_t max_iterations;
    double tolerance;                 /* the tv solver's relative-change stop */
    int start_angle_given;
    double start_angle_deg;
    double rpm_uncertainty, exposure_uncertainty; /* relative 1 sigma (ratios) */
    int reference_given;
    double reference_x, reference_y, reference_hz;
    int find_sources;
    size_t sources_given;             /* --source positions */
    const sc_point *sources;
    const char *channel;              /* luminance, red, green, blue */
    size_t max_pixels, max_memory_bytes;
} sc_report_run;

/* Fills run from an analyser's settings: command and version as given, the rotation
 * (rpm, direction, exposure), method, preset, samples, iterations, tolerance, start angle,
 * uncertainties, reference, sources; origins "option", the time stamped now. recover
 * (may be NULL) is what the analyser resolved (sc_analyser_recover_options). The caller
 * adds the origins, the calibration file and the image options. */
SC_API void sc_report_run_init(sc_report_run *run, const char *command, const char *version,
                        const sc_analyser_options *opts, const sc_recover_options *recover);
/* Fills run->timestamp_utc with the current time, or SOURCE_DATE_EPOCH when set (for
 * reproducible reports). */
SC_API void sc_report_run_stamp(sc_report_run *run);

/* One source of one frame: analysed (report), or refused (report NULL, refused says why
 * and x, y where it is; the text, JSON and CSV reports carry it, the series and the plot
 * skip it). */
typedef struct sc_report_entry {
    const char *frame;                /* frame file name */
    size_t source;                    /* index of the source in that frame */
    const sc_flicker_report *report;
    const char *exposure_origin;      /* SC_ORIGIN_* of report->exposure_s (NULL: not said) */
    const char *refused;              /* report NULL: why the source could not be analysed */
    double x, y;                      /* report NULL: the source's position */
} sc_report_entry;

/* The text report's header: program, time, rig settings with their origins, calibration. */
SC_API sc_status sc_report_text_run(FILE *fp, const sc_report_run *run, sc_error *err);
/* The full text report of one source. */
SC_API sc_status sc_report_text(FILE *fp, const sc_report_entry *e, sc_error *err);
/* A one-line-per-source summary table; its columns are JSON keys: frame, source, x, y,
 * fundamental_hz, percent_flicker, flicker_index, ieee1789. */
SC_API sc_status sc_report_summary(FILE *fp, const sc_report_entry *entries, size_t n, sc_error *err);
/* The JSON object of one source (caller frees with cJSON_Delete). NULL on no memory. */
SC_API cJSON *sc_report_json_source(const sc_report_entry *e);
/* The "run" object (run may not be NULL; caller frees with cJSON_Delete). */
SC_API cJSON *sc_report_json_run(const sc_report_run *run);
/* {"schema": SC_REPORT_SCHEMA, "run": {...}, "sources": [...]} written atomically; run
 * may be NULL (no "run" object: a report of signals that came from no frame). */
SC_API sc_status sc_report_write_json(const char *path, const sc_report_run *run,
                               const sc_report_entry *entries, size_t n, sc_error *err);
/* The metrics table (CSV, RFC 4180), one row per source and frame; the header is the
 * JSON keys of the columns (sc_report_csv_columns); an n/a metric is an empty cell. */
SC_API sc_status sc_report_write_csv(const char *path, const sc_report_entry *entries, size_t n,
                              sc_error *err);
/* The metrics table's column names, NULL-terminated (each a key of the JSON source). */
const char *const *sc_report_csv_columns(void);
/* The series (CSV), one row per point, header "frame,source,series,index,x,y":
 *   series "signal":   x = t_s (seconds from exposure start), y = sample value;
 *   series "impulse":  x = time offset (s), y = the recovery's impulse response;
 *   series "spectrum": x = frequency_hz, y = Hann amplitude relative to the mean. */
SC_API sc_status sc_report_write_series(const char *path, const sc_report_entry *entries, size_t n,
                                 sc_error *err);

#ifdef __cplusplus
}
#endif
#endif
