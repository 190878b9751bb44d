/* Status codes and error reports of libspincam.
 *
 * Every fallible library call takes an `sc_error *err` (may be NULL) and returns an
 * sc_status; on failure it fills err->message with a complete sentence fragment that
 * names the file (when there is one) and what is wrong, e.g.
 *   "scene.json: sources[1].waveform.duty: must be in (0,1)".
 * The library never prints and never exits; the CLI prefixes "spincam SUBCOMMAND: ".
 *
 * sc_notes collects warnings and remarks a computation wants its caller to see
 * (ambiguous sweep, arc leaving the sensor...). The caller owns and frees them. */
#ifndef SPINCAM_ERROR_H
#define SPINCAM_ERROR_H
#include <spincam/export.h>

#include <stddef.h>

#ifdef __cplusplus
extern "C" {
#endif

typedef enum sc_status {
    SC_OK = 0,
    SC_ERR_IO,          /* cannot open, read, write or rename a file */
    SC_ERR_FORMAT,      /* the file is not what it should be (not a TIFF, bad JSON) */
    SC_ERR_INVALID,     /* a value is out of range or inconsistent */
    SC_ERR_NOMEM,       /* allocation failed */
    SC_ERR_LIMIT,       /* a documented size limit would be exceeded */
    SC_ERR_NODATA,      /* the data hold nothing to analyse (no source, no lobes) */
    SC_ERR_UNSUPPORTED, /* a valid input this build cannot handle */
    SC_ERR_NUMERIC      /* a computation could not give a finite answer */
} sc_status;

#define SC_ERROR_MESSAGE_MAX 1024

typedef struct sc_error {
    sc_status status;
    char message[SC_ERROR_MESSAGE_MAX];
} sc_error;

#if defined(__GNUC__)
#define SC_PRINTF(f, a) __attribute__((format(printf, f, a)))
#else
#define SC_PRINTF(f, a)
#endif

/* Fills err (if not NULL) and returns status, so callers can `return sc_error_set(...)`. */
SC_API sc_status sc_error_set(sc_error *err, sc_status status, const char *fmt, ...) SC_PRINTF(3, 4);
/* Prepends "prefix: " to an existing message (adds context such as a file name). */
SC_API void sc_error_prefix(sc_error *err, const char *fmt, ...) SC_PRINTF(2, 3);
SC_API void sc_error_clear(sc_error *err);
/* A short constant name for a status ("I/O error", "invalid value"...). */
SC_API const char *sc_status_string(sc_status status);

typedef struct sc_notes {
    size_t count;
    char **items; /* count strings, each malloc'd */
} sc_notes;

/* Appends a formatted note; returns SC_OK or SC_ERR_NOMEM. */
SC_API sc_status sc_notes_add(sc_notes *notes, const char *fmt, ...) SC_PRINTF(2, 3);
SC_API void sc_notes_free(sc_notes *notes);

#ifdef __cplusplus
}
#endif
#endif
