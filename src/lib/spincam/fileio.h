/* Output files: what a path names decides how spincam writes it.
 *
 *  - "-" is standard output, and so is a path naming the file standard output already
 *    writes (/dev/stdout). Binary outputs (SC_OUTPUT_BINARY: TIFF, PNG) are refused when
 *    standard output is a terminal.
 *  - A regular file, or a path that does not exist yet, gets a temporary file in the same
 *    directory that is renamed over it only when complete, so an error or a signal never
 *    leaves a half-written output. A symbolic link is followed (hop by hop, dangling links
 *    included): its final target is replaced and the link stays a link.
 *  - A device node, FIFO or other non-regular file is opened and written in place: no
 *    temporary, no rename, the node stays what it is.
 *  - A directory is refused.
 * Write errors (a full disk, a closed pipe, /dev/full) are reported at commit, naming the
 * path ("standard output" for "-").
 *
 * The temporary is created with mode 0666 and the process umask applies, as for any new
 * file; no call here changes process-wide state. Pending temporaries are listed in a
 * registry that a program's SIGINT/SIGTERM handler empties with sc_output_remove_pending().
 *
 * Ownership: sc_atomic_begin fills an sc_atomic_file that commit or abort releases. */
#ifndef SPINCAM_FILEIO_H
#define SPINCAM_FILEIO_H
#include <spincam/export.h>

#include <stdio.h>
#include <spincam/error.h>

#ifdef __cplusplus
extern "C" {
#endif

/* Flags of sc_atomic_begin / sc_atomic_check. */
enum { SC_OUTPUT_TEXT = 0, SC_OUTPUT_BINARY = 1 };

typedef struct sc_atomic_file {
    char *path;     /* as given, for messages (owned) */
    char *target;   /* the file that ends up written: symlinks followed (owned) */
    char *tmp_path; /* temporary beside target (owned); NULL when written in place */
    FILE *fp;       /* open for writing in binary mode; stdout for "-" */
    int in_place;   /* stdout or a non-regular file: fp writes the destination itself */
    int is_stdout;
    int finished;   /* flushed and closed, waiting for its rename */
    int pending;    /* 1 + slot in the signal registry; 0 when none (a zeroed struct is empty) */
} sc_atomic_file;

/* True for "-", the name of standard output. */
SC_API int sc_output_is_stdout(const char *path);
/* The output's name for messages: its path, or "standard output" for "-". */
SC_API const char *sc_atomic_name(const sc_atomic_file *f);
/* Refuses what sc_atomic_begin would refuse (a directory, a missing parent, binary data to
 * a terminal) without creating anything: lets a program fail before a long computation. */
SC_API sc_status sc_atomic_check(const char *path, int flags, sc_error *err);
/* Opens the output (see above). On failure nothing is left on disk. */
SC_API sc_status sc_atomic_begin(sc_atomic_file *f, const char *path, int flags, sc_error *err);
/* Flushes and closes without renaming: a temporary stays ready for sc_atomic_commit.
 * On failure the output is aborted. */
SC_API sc_status sc_atomic_finish(sc_atomic_file *f, sc_error *err);
/* Finishes (if not yet) and renames the temporary onto the destination; on failure
 * removes the temporary. Always releases f. */
SC_API sc_status sc_atomic_commit(sc_atomic_file *f, sc_error *err);
/* One transaction over n outputs: every one is finished before the first rename, and
 * they are renamed in array order (put the file that refers to the others, the JSON,
 * last); entries never begun (zeroed) are skipped. If one fails before the renames, none
 * is replaced. Always releases all of them. */
SC_API sc_status sc_atomic_commit_all(sc_atomic_file *files, size_t n, sc_error *err);
/* Closes and removes the temporary; safe on a file already committed or aborted. Output
 * written in place cannot be taken back. */
SC_API void sc_atomic_abort(sc_atomic_file *f);

/* Removes every temporary output not yet renamed. Async-signal-safe: for a SIGINT/SIGTERM
 * handler, which should then re-raise the signal with its default action. */
SC_API void sc_output_remove_pending(void);
/* Lists a temporary of the caller's own (path is not copied: it must stay valid until
 * forgotten) for sc_output_remove_pending. Returns a slot, or -1 when the list is full. */
SC_API int sc_output_pending_add(const char *path);
/* Takes a slot off the list (-1: nothing). Returns 0 when a signal handler has claimed it
 * meanwhile: the path is then in use and must not be freed. */
SC_API int sc_output_pending_forget(int slot);

/* Writes a whole (text) buffer through sc_atomic_begin/commit. */
SC_API sc_status sc_atomic_write(const char *path, const void *data, size_t size, sc_error *err);
/* Reads a whole (text) file into a malloc'd NUL-terminated buffer; refuses files over max_bytes. */
SC_API sc_status sc_file_read_all(const char *path, size_t max_bytes, char **data, size_t *size, sc_error *err);

#ifdef __cplusplus
}
#endif
#endif
