/* Output files (see spincam/fileio.h): stdout, in-place writes to non-regular files, and
 * temporaries renamed over regular files, listed for signal cleanup. */
#include <spincam/fileio.h>

#include <errno.h>
#include <fcntl.h>
#include <stdatomic.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

/* Symbolic links followed before giving up, as the kernel's own limit (ELOOP). */
#define MAX_LINK_HOPS 40

int sc_output_is_stdout(const char *path)
{
    return path && strcmp(path, "-") == 0;
}

const char *sc_atomic_name(const sc_atomic_file *f)
{
    return sc_output_is_stdout(f->path) ? "standard output" : f->path;
}

/* The file a path ends up naming: symbolic links followed one hop at a time (a relative
 * link is relative to its own directory), so a dangling link names the file to create.
 * *exists tells whether that file exists, with its lstat in *st. Returns a malloc'd path. */
static char *resolve_target(const char *path, struct stat *st, int *exists, sc_error *err)
{
    char *cur = strdup(path);
    if (!cur) {
        sc_error_set(err, SC_ERR_NOMEM, "%s: out of memory", path);
        return NULL;
    }
    for (int hop = 0; hop <= MAX_LINK_HOPS; hop++) {
        if (lstat(cur, st) != 0) {
            if (errno == ENOENT) {
                *exists = 0;
                return cur;
            }
            sc_error_set(err, SC_ERR_IO, "%s: cannot write output file: %s", path, strerror(errno));
            free(cur);
            return NULL;
        }
        if (!S_ISLNK(st->st_mode)) {
            *exists = 1;
            return cur;
        }
        size_t cap = (size_t)st->st_size + 2 > 256 ? (size_t)st->st_size + 2 : 256;
        char *link = malloc(cap);
        ssize_t n = link ? readlink(cur, link, cap - 1) : -1;
        if (n < 0 || (size_t)n >= cap - 1) {
            int e = link ? (n < 0 ? errno : ENAMETOOLONG) : ENOMEM;
            free(link);
            free(cur);
            sc_error_set(err, SC_ERR_IO, "%s: cannot follow the symbolic link: %s", path, strerror(e));
            return NULL;
        }
        link[n] = '\0';
        const char *slash = strrchr(cur, '/');
        char *next;
        if (link[0] == '/' || !slash) {
            next = link;
        } else {
            size_t dir = (size_t)(slash - cur) + 1;
            next = malloc(dir + (size_t)n + 1);
            if (next) {
                memcpy(next, cur, dir);
                memcpy(next + dir, link, (size_t)n + 1);
            }
            free(link);
        }
        free(cur);
        cur = next;
        if (!cur) {
            sc_error_set(err, SC_ERR_NOMEM, "%s: out of memory", path);
            return NULL;
        }
    }
    free(cur);
    sc_error_set(err, SC_ERR_IO, "%s: cannot write output file: %s", path, strerror(ELOOP));
    return NULL;
}

enum output_kind { KIND_STDOUT, KIND_IN_PLACE, KIND_REPLACE };

/* What path names, as the kernel's open() would follow it: standard output (also a path
 * that is the very file standard output writes, such as /dev/stdout), a non-regular file
 * written in place, or a regular file (or none yet) to replace: then *target is the file
 * at the end of its symbolic links (malloc'd). Directories and binary data for a terminal
 * are refused. */
static sc_status classify(const char *path, int flags, enum output_kind *kind, char **target, sc_error *err)
{
    *target = NULL;
    struct stat st, out;
    int is_stdout = sc_output_is_stdout(path);
    int exists = !is_stdout && stat(path, &st) == 0;
    if (!is_stdout && !exists && errno != ENOENT)
        return sc_error_set(err, SC_ERR_IO, "%s: cannot write output file: %s", path, strerror(errno));
    if (exists && S_ISDIR(st.st_mode))
        return sc_error_set(err, SC_ERR_IO, "%s: is a directory, not an output file", path);
    if (exists && fstat(STDOUT_FILENO, &out) == 0 && out.st_dev == st.st_dev && out.st_ino == st.st_ino)
        is_stdout = 1;
    if (is_stdout) {
        if ((flags & SC_OUTPUT_BINARY) && isatty(STDOUT_FILENO))
            return sc_error_set(err, SC_ERR_IO, "standard output is a terminal: refusing to write binary data "
                                "to it (redirect it to a file or a pipe)");
        *kind = KIND_STDOUT;
        return SC_OK;
    }
    if (exists && !S_ISREG(st.st_mode)) {
        *kind = KIND_IN_PLACE;
        return SC_OK;
    }
    struct stat lst;
    int found;
    *target = resolve_target(path, &lst, &found, err);
    if (!*target)
        return err ? err->status : SC_ERR_IO;
    /* The name reached by reading the links must be the file open() reaches (links of
     * /proc, such as /proc/self/fd/N, need not name it). */
    if (found != exists || (exists && (lst.st_dev != st.st_dev || lst.st_ino != st.st_ino))) {
        free(*target);
        *target = NULL;
        return sc_error_set(err, SC_ERR_IO, "%s: cannot tell which file its symbolic links name", path);
    }
    *kind = KIND_REPLACE;
    return SC_OK;
}

sc_status sc_atomic_check(const char *path, int flags, sc_error *err)
{
    enum output_kind kind;
    char *target;
    sc_status status = classify(path, flags, &kind, &target, err);
    if (!status && kind == KIND_REPLACE) {
        /* The temporary goes beside the target: its directory must be writable. */
        char *slash = strrchr(target, '/');
        if (slash)
            slash[1] = '\0';
        const char *dir = slash ? target : ".";
        if (access(dir, W_OK | X_OK) != 0)
            status = sc_error_set(err, SC_ERR_IO, "%s: cannot create output file: %s", path, strerror(errno));
    }
    free(target);
    return status;
}

/* Six characters from the pid, the clock and a counter: O_EXCL makes a collision a retry,
 * never a clobber, so the name needs to be unlikely, not secret. */
static void temporary_name(char *tmp, size_t size, const char *target)
{
    static atomic_uint counter;
    static const char digits[] = "abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789";
    struct timespec ts;
    clock_gettime(CLOCK_REALTIME, &ts);
    uint64_t v = (uint64_t)getpid() * 0x9E3779B97F4A7C15u ^ (uint64_t)ts.tv_nsec * 0xBF58476D1CE4E5B9u ^
                 ((uint64_t)atomic_fetch_add(&counter, 1) + 1) * 0x94D049BB133111EBu ^ (uint64_t)ts.tv_sec;
    char suffix[7];
    for (int i = 0; i < 6; i++, v /= 62)
        suffix[i] = digits[v % 62];
    suffix[6] = '\0';
    snprintf(tmp, size, "%s.tmp%s", target, suffix);
}

static void release(sc_atomic_file *f)
{
    /* A claimed slot's name is in use by a signal handler: leave it to the dying process. */
    if (f->pending && !sc_output_pending_forget(f->pending - 1))
        f->tmp_path = NULL;
    free(f->path);
    free(f->target);
    free(f->tmp_path);
    memset(f, 0, sizeof *f);
}

static sc_status begin_temporary(sc_atomic_file *f, sc_error *err)
{
    size_t size = strlen(f->target) + 16;
    f->tmp_path = malloc(size);
    if (!f->tmp_path)
        return sc_error_set(err, SC_ERR_NOMEM, "%s: out of memory", f->path);
    for (int attempt = 0; attempt < 100; attempt++) {
        temporary_name(f->tmp_path, size, f->target);
        /* Listed before it exists: a signal between open and the listing would leak it. */
        f->pending = sc_output_pending_add(f->tmp_path) + 1;
        if (!f->pending)
            return sc_error_set(err, SC_ERR_LIMIT, "%s: too many output files open at once", f->path);
        int fd = open(f->tmp_path, O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
        if (fd >= 0) {
            f->fp = fdopen(fd, "wb");
            if (f->fp)
                return SC_OK;
            int e = errno;
            close(fd);
            unlink(f->tmp_path);
            return sc_error_set(err, SC_ERR_IO, "%s: cannot open output file: %s", f->path, strerror(e));
        }
        int e = errno;
        sc_output_pending_forget(f->pending - 1);
        f->pending = 0;
        if (e != EEXIST)
            return sc_error_set(err, SC_ERR_IO, "%s: cannot create output file: %s", f->path, strerror(e));
    }
    return sc_error_set(err, SC_ERR_IO, "%s: cannot create output file: no free temporary name", f->path);
}

sc_status sc_atomic_begin(sc_atomic_file *f, const char *path, int flags, sc_error *err)
{
    memset(f, 0, sizeof *f);
    enum output_kind kind;
    sc_status status = classify(path, flags, &kind, &f->target, err);
    if (status)
        return status;
    f->path = strdup(path);
    if (!f->path) {
        release(f);
        return sc_error_set(err, SC_ERR_NOMEM, "out of memory");
    }
    if (kind == KIND_STDOUT) {
        f->fp = stdout;
        f->in_place = f->is_stdout = 1;
        return SC_OK;
    }
    if (kind == KIND_IN_PLACE) {
        /* A device, FIFO or socket is the destination itself: write into it. */
        int fd = open(path, O_WRONLY | O_NOCTTY | O_CLOEXEC);
        f->fp = fd >= 0 ? fdopen(fd, "wb") : NULL;
        if (!f->fp) {
            int e = errno;
            if (fd >= 0)
                close(fd);
            status = sc_error_set(err, SC_ERR_IO, "%s: cannot open output file: %s", path, strerror(e));
            release(f);
            return status;
        }
        f->in_place = 1;
        return SC_OK;
    }
    if ((status = begin_temporary(f, err)))
        release(f);
    return status;
}

sc_status sc_atomic_finish(sc_atomic_file *f, sc_error *err)
{
    if (!f->path)
        return sc_error_set(err, SC_ERR_IO, "output file was not opened");
    if (f->finished)
        return SC_OK;
    int failed = 0, e = 0;
    if (f->fp) {
        errno = 0;
        if (fflush(f->fp) != 0 || ferror(f->fp)) {
            failed = 1;
            e = errno ? errno : EIO;
        }
        if (!f->is_stdout) {
            errno = 0;
            if (fclose(f->fp) != 0 && !failed) {
                failed = 1;
                e = errno ? errno : EIO;
            }
        }
        f->fp = NULL;
    }
    if (failed) {
        sc_status st = sc_error_set(err, SC_ERR_IO, "%s: cannot write output file: %s", sc_atomic_name(f), strerror(e));
        sc_atomic_abort(f);
        return st;
    }
    f->finished = 1;
    return SC_OK;
}

/* Renames a finished temporary into place, then releases f. */
static sc_status rename_into_place(sc_atomic_file *f, sc_error *err)
{
    sc_status st = SC_OK;
    if (f->tmp_path && rename(f->tmp_path, f->target) != 0) {
        st = sc_error_set(err, SC_ERR_IO, "%s: cannot write output file: %s", f->path, strerror(errno));
        unlink(f->tmp_path);
    }
    release(f);
    return st;
}

sc_status sc_atomic_commit(sc_atomic_file *f, sc_error *err)
{
    sc_status st = sc_atomic_finish(f, err);
    if (st)
        return st;
    return rename_into_place(f, err);
}

sc_status sc_atomic_commit_all(sc_atomic_file *files, size_t n, sc_error *err)
{
    sc_status st = SC_OK;
    for (size_t i = 0; i < n && !st; i++)
        if (files[i].path)
            st = sc_atomic_finish(&files[i], err);
    if (st) {
        for (size_t i = 0; i < n; i++)
            sc_atomic_abort(&files[i]);
        return st;
    }
    size_t done = 0;
    for (size_t i = 0; i < n; i++) {
        if (!files[i].path)
            continue;
        if (!st) {
            st = rename_into_place(&files[i], err);
            done += !st;
        } else {
            sc_atomic_abort(&files[i]);
        }
    }
    if (st && done)
        sc_error_prefix(err, "%zu of %zu outputs were already replaced", done, n);
    return st;
}

void sc_atomic_abort(sc_atomic_file *f)
{
    if (f->fp && !f->is_stdout)
        fclose(f->fp);
    f->fp = NULL;
    if (f->tmp_path)
        unlink(f->tmp_path);
    release(f);
}

sc_status sc_atomic_write(const char *path, const void *data, size_t size, sc_error *err)
{
    sc_atomic_file f;
    sc_status st = sc_atomic_begin(&f, path, SC_OUTPUT_TEXT, err);
    if (st)
        return st;
    if (size && fwrite(data, 1, size, f.fp) != size) {
        int e = errno;
        st = sc_error_set(err, SC_ERR_IO, "%s: cannot write output file: %s", sc_atomic_name(&f), strerror(e));
        sc_atomic_abort(&f);
        return st;
    }
    return sc_atomic_commit(&f, err);
}

sc_status sc_file_read_all(const char *path, size_t max_bytes, char **data, size_t *size, sc_error *err)
{
    *data = NULL;
    if (size)
        *size = 0;
    FILE *fp = fopen(path, "rb");
    if (!fp)
        return sc_error_set(err, SC_ERR_IO, "%s: cannot open: %s", path, strerror(errno));
    size_t cap = 4096, len = 0;
    char *buf = malloc(cap);
    if (!buf) {
        fclose(fp);
        return sc_error_set(err, SC_ERR_NOMEM, "%s: out of memory", path);
    }
    for (;;) {
        if (len + 1 >= cap) {
            if (cap > max_bytes) {
                free(buf);
                fclose(fp);
                return sc_error_set(err, SC_ERR_LIMIT, "%s: file is larger than %zu bytes", path, max_bytes);
            }
            char *nb = realloc(buf, cap * 2);
            if (!nb) {
                free(buf);
                fclose(fp);
                return sc_error_set(err, SC_ERR_NOMEM, "%s: out of memory", path);
            }
            buf = nb;
            cap *= 2;
        }
        size_t got = fread(buf + len, 1, cap - 1 - len, fp);
        len += got;
        if (got == 0)
            break;
    }
    int bad = ferror(fp);
    fclose(fp);
    if (bad) {
        free(buf);
        return sc_error_set(err, SC_ERR_IO, "%s: read error", path);
    }
    if (len > max_bytes) {
        free(buf);
        return sc_error_set(err, SC_ERR_LIMIT, "%s: file is larger than %zu bytes", path, max_bytes);
    }
    buf[len] = '\0';
    *data = buf;
    if (size)
        *size = len;
    return SC_OK;
}
