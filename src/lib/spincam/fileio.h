/* Atomic output files: everything spincam writes goes to a temporary file in the
 * destination's directory and is renamed over the destination only when complete,
 * so a crash or an error never leaves a half-written output. */
#ifndef SPINCAM_FILEIO_H
#define SPINCAM_FILEIO_H

#include <stdio.h>
#include <spincam/error.h>

typedef struct sc_atomic_file {
    char *path;     /* final destination (owned copy) */
    char *tmp_path; /* temporary file beside it (owned) */
    FILE *fp;       /* open for writing in binary mode */
} sc_atomic_file;

/* Creates the temporary file. On failure nothing is left on disk. */
sc_status sc_atomic_begin(sc_atomic_file *f, const char *path, sc_error *err);
/* Flushes, closes and renames onto the destination; on failure removes the temporary. */
sc_status sc_atomic_commit(sc_atomic_file *f, sc_error *err);
/* Closes and removes the temporary; safe on a file already committed or aborted. */
void sc_atomic_abort(sc_atomic_file *f);

/* Writes a whole buffer atomically. */
sc_status sc_atomic_write(const char *path, const void *data, size_t size, sc_error *err);
/* Reads a whole (text) file into a malloc'd NUL-terminated buffer; refuses files over max_bytes. */
sc_status sc_file_read_all(const char *path, size_t max_bytes, char **data, size_t *size, sc_error *err);

#endif
