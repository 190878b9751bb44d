#include <spincam/fileio.h>

#include <errno.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

sc_status sc_atomic_begin(sc_atomic_file *f, const char *path, sc_error *err)
{
    memset(f, 0, sizeof *f);
    size_t n = strlen(path);
    f->path = strdup(path);
    f->tmp_path = malloc(n + 16);
    if (!f->path || !f->tmp_path) {
        free(f->path);
        free(f->tmp_path);
        memset(f, 0, sizeof *f);
        return sc_error_set(err, SC_ERR_NOMEM, "%s: out of memory", path);
    }
    /* Same directory as the destination, so rename() stays on one file system. */
    /* mkstemp's template: six 'X' after a ".tmp" suffix */
    snprintf(f->tmp_path, n + 16, "%s.tmp%s", path, "XX" "XX" "XX");
    int fd = mkstemp(f->tmp_path);
    if (fd < 0) {
        int e = errno;
        free(f->path);
        free(f->tmp_path);
        memset(f, 0, sizeof *f);
        return sc_error_set(err, SC_ERR_IO, "%s: cannot create output file: %s", path, strerror(e));
    }
    f->fp = fdopen(fd, "wb");
    if (!f->fp) {
        int e = errno;
        close(fd);
        unlink(f->tmp_path);
        free(f->path);
        free(f->tmp_path);
        memset(f, 0, sizeof *f);
        return sc_error_set(err, SC_ERR_IO, "%s: cannot open output file: %s", path, strerror(e));
    }
    return SC_OK;
}

sc_status sc_atomic_commit(sc_atomic_file *f, sc_error *err)
{
    if (!f->tmp_path)
        return sc_error_set(err, SC_ERR_IO, "output file was not opened");
    int failed = 0, e = 0;
    if (f->fp) {
        if (fflush(f->fp) != 0 || ferror(f->fp)) {
            failed = 1;
            e = errno;
        }
        if (fclose(f->fp) != 0 && !failed) {
            failed = 1;
            e = errno;
        }
        f->fp = NULL;
    }
    /* mkstemp gives 0600; outputs should get the usual umask-based mode. */
    mode_t mask = umask(0);
    umask(mask);
    if (!failed && chmod(f->tmp_path, 0666 & ~mask) != 0) {
        failed = 1;
        e = errno;
    }
    if (!failed && rename(f->tmp_path, f->path) != 0) {
        failed = 1;
        e = errno;
    }
    sc_status st = SC_OK;
    if (failed) {
        unlink(f->tmp_path);
        st = sc_error_set(err, SC_ERR_IO, "%s: cannot write output file: %s", f->path, strerror(e));
    }
    free(f->path);
    free(f->tmp_path);
    f->path = f->tmp_path = NULL;
    return st;
}

void sc_atomic_abort(sc_atomic_file *f)
{
    if (f->fp)
        fclose(f->fp);
    if (f->tmp_path)
        unlink(f->tmp_path);
    free(f->path);
    free(f->tmp_path);
    memset(f, 0, sizeof *f);
}

sc_status sc_atomic_write(const char *path, const void *data, size_t size, sc_error *err)
{
    sc_atomic_file f;
    sc_status st = sc_atomic_begin(&f, path, err);
    if (st)
        return st;
    if (size && fwrite(data, 1, size, f.fp) != size) {
        int e = errno;
        sc_atomic_abort(&f);
        return sc_error_set(err, SC_ERR_IO, "%s: cannot write output file: %s", path, strerror(e));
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
