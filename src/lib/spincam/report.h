/* Writers of flicker reports: text for people, JSON (schema "spincam-flicker/1") and CSV
 * for programs. Files are written atomically (temporary file + rename); the text writer
 * writes to a stream the caller owns. Entries are borrowed, nothing is freed here. */
#ifndef SPINCAM_REPORT_H
#define SPINCAM_REPORT_H

#include <stdio.h>
#include <cjson/cJSON.h>
#include <spincam/error.h>
#include <spincam/flicker.h>

#ifdef __cplusplus
extern "C" {
#endif

#define SC_REPORT_SCHEMA "spincam-flicker/1"

/* One analysed source of one frame. */
typedef struct sc_report_entry {
    const char *frame;                /* frame file name */
    size_t source;                    /* index of the source in that frame */
    const sc_flicker_report *report;
} sc_report_entry;

/* The full text report of one source. */
sc_status sc_report_text(FILE *fp, const sc_report_entry *e, sc_error *err);
/* A one-line-per-source summary table (frame, source, position, f, Mod%, FI, verdict). */
sc_status sc_report_summary(FILE *fp, const sc_report_entry *entries, size_t n, sc_error *err);
/* The JSON object of one source (caller frees with cJSON_Delete). NULL on no memory. */
cJSON *sc_report_json_source(const sc_report_entry *e);
/* {"schema": SC_REPORT_SCHEMA, "sources": [...]} written atomically. */
sc_status sc_report_write_json(const char *path, const sc_report_entry *entries, size_t n,
                               sc_error *err);
/* CSV, one row per point, header "frame,source,series,index,x,y":
 *   series "signal":   x = t_s (seconds from exposure start), y = sample value;
 *   series "spectrum": x = frequency_hz, y = Hann amplitude relative to the mean. */
sc_status sc_report_write_csv(const char *path, const sc_report_entry *entries, size_t n,
                              sc_error *err);

#ifdef __cplusplus
}
#endif
#endif
