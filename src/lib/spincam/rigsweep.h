/* The analysis of a temporal-resolution sweep of the LED rig (`spincam rig sweep`).
 *
 * Per step the rig is set to a commanded frequency, reports the frequency its timer
 * really makes (achieved), and a flicker report of the captured frame gives what the
 * camera measured. This module turns those into rows (relative error, within the
 * tolerance or not, amplitude response) and the sweep's report: the highest frequency
 * measured within tolerance and the amplitude response curve. Process spawning, files
 * and printing stay in the CLI.
 *
 * Which source of a flicker report is the LED: the first step takes the source with
 * the largest percent flicker (the rig's LED is the modulated light; a steady lamp or
 * a reflection flickers less), or the one nearest a position the caller gives; every
 * later step takes the source nearest the position chosen at the previous step, so the
 * sweep follows the LED and never jumps to another light. */
#ifndef SPINCAM_RIGSWEEP_H
#define SPINCAM_RIGSWEEP_H
#include <spincam/export.h>

#include <stddef.h>
#include <spincam/error.h>

#ifdef __cplusplus
extern "C" {
#endif

#define SC_RIGSWEEP_SCHEMA "spincam-rig-sweep/1"

/* One sweep step. Frequencies in Hz, positions in pixels (x column, y row); NaN where
 * nothing was measured. */
typedef struct sc_rigsweep_row {
    double commanded_hz;         /* what the sweep asked for */
    double achieved_hz;          /* what the rig's timer makes (its STATUS) */
    unsigned long period_cycles; /* CPU cycles per LED period */
    double duty;                 /* achieved duty, 0..1 */
    double measured_hz;          /* the chosen source's fundamental (NaN: no flicker found) */
    double percent_flicker;      /* its modulation, % */
    double source_x, source_y;   /* the chosen source's position */
    size_t sources;              /* how many sources the flicker report had */
    size_t source_index;         /* which of them was chosen */
    double amplitude;            /* percent_flicker / that of the first step with flicker */
    double rel_error;            /* measured / achieved - 1 */
    int within;                  /* |rel_error| <= tolerance */
} sc_rigsweep_row;

/* The running state of a sweep's analysis. */
typedef struct sc_rigsweep {
    double tolerance;         /* largest |measured / achieved - 1| that counts, e.g. 0.005 */
    double reference_percent; /* percent flicker of the first step with flicker (NaN before) */
    double track_x, track_y;  /* where the LED was last (NaN: not yet known) */
} sc_rigsweep;

/* The report of a sweep. */
typedef struct sc_rigsweep_summary {
    size_t steps;                   /* rows */
    size_t measured;                /* rows with a measured frequency */
    size_t within;                  /* rows within tolerance */
    double lowest_hz;               /* achieved (else commanded) frequency of the first row */
    double highest_within_hz;       /* highest achieved frequency measured within tolerance */
    double contiguous_within_hz;    /* highest below which every step was within tolerance */
    double amplitude_at_highest;    /* amplitude response at highest_within_hz */
} sc_rigsweep_summary;

/* One line of a sweep's CSV: a step measured, or failed with the reason (a step may
 * appear again after a failure, when a resumed sweep measures it; the last line of a
 * step counts). */
typedef struct sc_rigsweep_record {
    size_t step;           /* index in the sweep's plan (lowest frequency first) */
    int failed;            /* the step was not measured; reason says why */
    double commanded_duty; /* the plan: duty asked for */
    double clock_hz;       /* the board clock achieved_hz was computed with */
    double tolerance;      /* the plan: tolerance the step was scored with */
    sc_rigsweep_row row;
    char frame[4096];
    char reason[256];
} sc_rigsweep_record;

/* The CSV header line (no newline). Text fields are quoted (RFC 4180), numbers that are
 * not known are empty; the tolerance column is tolerance_percent (0.5 for 0.5 %). */
SC_API const char *sc_rigsweep_csv_header(void);
/* Which layout a sweep CSV's first line has: the current one, the older one whose
 * "tolerance" column holds a ratio (0.005 for 0.5 %; still read, converted), or none. */
typedef enum sc_rigsweep_csv_layout_kind {
    SC_RIGSWEEP_CSV_UNKNOWN,
    SC_RIGSWEEP_CSV_CURRENT,
    SC_RIGSWEEP_CSV_TOLERANCE_RATIO
} sc_rigsweep_csv_layout_kind;
SC_API sc_rigsweep_csv_layout_kind sc_rigsweep_csv_layout(const char *text, size_t len);
/* One record as a CSV line ending in "\n"; SC_ERR_LIMIT when size is too small. */
SC_API sc_status sc_rigsweep_csv_format(const sc_rigsweep_record *rec, char *buf, size_t size, sc_error *err);
/* Parses a sweep CSV of either layout (name for messages): the header, then every complete line
 * (a last line without its newline, as a crash in the middle of a write leaves, is not
 * taken; *complete is the length of the text up to it). *recs is freed with free(). */
SC_API sc_status sc_rigsweep_csv_parse(const char *text, size_t len, const char *name, sc_rigsweep_record **recs,
                                size_t *n, size_t *complete, sc_error *err);
/* Keeps the last record of each step, ordered by step; returns how many remain. */
SC_API size_t sc_rigsweep_records_latest(sc_rigsweep_record *recs, size_t n);
/* Largest |achieved / commanded - 1| the firmware's timer plan can leave for a period
 * of period_cycles: it takes the period nearest in frequency with the smallest
 * prescaler that reaches it. A larger gap means the rig is not doing what was asked
 * (it reset, or answered another command). */
SC_API double sc_rigsweep_plan_slack(double commanded_hz, unsigned long period_cycles);

/* tolerance in (0, 1); x, y: the LED's position if known, else NaN. */
SC_API sc_status sc_rigsweep_init(sc_rigsweep *sweep, double tolerance, double x, double y, sc_error *err);
/* A row for commanded_hz with everything measured set to NaN / 0. */
SC_API void sc_rigsweep_row_init(sc_rigsweep_row *row, double commanded_hz);
/* Takes the measurement of a step from a flicker report ("spincam-flicker/1" JSON text;
 * name is used in messages): chooses the source as the header says and fills
 * measured_hz, percent_flicker, source_*. A report without sources, or not a flicker
 * report, is SC_ERR_FORMAT. The row's achieved_hz must be set; the row is scored
 * (sc_rigsweep_score) and the tracked position moves to the chosen source. */
SC_API sc_status sc_rigsweep_take_flicker(sc_rigsweep *sweep, const char *json_text, const char *name,
                                   sc_rigsweep_row *row, sc_error *err);
/* From measured and achieved: rel_error, within, amplitude (the first step with
 * flicker becomes the amplitude reference). A step is within tolerance only when the
 * measured frequency is within it of the achieved one and the achieved one is what
 * the timer plan makes for the commanded one (sc_rigsweep_plan_slack; not checked
 * when period_cycles is 0). */
SC_API void sc_rigsweep_score(sc_rigsweep *sweep, sc_rigsweep_row *row);
/* Continues a sweep from the records of an interrupted one (latest per step, in step
 * order): the amplitude reference and the LED's tracked position. */
SC_API void sc_rigsweep_resume(sc_rigsweep *sweep, const sc_rigsweep_record *recs, size_t n);
/* The report of n rows, in sweep order (lowest frequency first). */
SC_API void sc_rigsweep_summarize(const sc_rigsweep_row *rows, size_t n, sc_rigsweep_summary *out);
/* The report as JSON text (schema SC_RIGSWEEP_SCHEMA; null for what is not known);
 * *text is freed by the caller with free(). */
SC_API sc_status sc_rigsweep_report_json(const sc_rigsweep_row *rows, size_t n, double tolerance, char **text,
                                  sc_error *err);
/* The same for the records of a sweep CSV (latest per step, in step order): each step
 * also has its step number, status ("ok" or "failed"), reason, frame and clock_hz. */
SC_API sc_status sc_rigsweep_report_json_records(const sc_rigsweep_record *recs, size_t n, double tolerance, char **text,
                                          sc_error *err);

#ifdef __cplusplus
}
#endif
#endif
