/* Output files at the library level: the pending-temporary registry a signal handler
 * empties, transactions of several outputs (all or nothing), links and non-regular files.
 * Everything happens in a private mktemp -d folder. */
#include <spincam/fileio.h>

#include <dirent.h>
#include <sys/stat.h>
#include <sys/sysmacros.h>
#include <unistd.h>

#include "testutil.h"

static char dir[64];

static void path_in(char *buf, size_t size, const char *name)
{
    snprintf(buf, size, "%s/%s", dir, name);
}

/* Entries of the folder whose names contain ".tmp". */
static int temporaries(void)
{
    int n = 0;
    DIR *d = opendir(dir);
    for (struct dirent *e; d && (e = readdir(d));)
        n += strstr(e->d_name, ".tmp") != NULL;
    if (d)
        closedir(d);
    return n;
}

static int file_is(const char *path, const char *text)
{
    char buf[256] = {0};
    FILE *fp = fopen(path, "rb");
    if (!fp)
        return 0;
    size_t n = fread(buf, 1, sizeof buf - 1, fp);
    fclose(fp);
    return n == strlen(text) && memcmp(buf, text, n) == 0;
}

static void put(sc_atomic_file *f, const char *text)
{
    fputs(text, f->fp);
}

int main(void)
{
    snprintf(dir, sizeof dir, "%s/spincam-fileio.XXXXXX", getenv("TMPDIR") ? getenv("TMPDIR") : "/tmp");
    if (!mkdtemp(dir)) {
        perror("mkdtemp");
        return 1;
    }
    sc_error err;
    char a[128], b[128], c[128];
    path_in(a, sizeof a, "a.tif");
    path_in(b, sizeof b, "b.json");
    path_in(c, sizeof c, "c.txt");

    /* What a signal handler does: every pending temporary is removed, nothing else. */
    sc_atomic_file fa, fb;
    CHECK(sc_atomic_begin(&fa, a, SC_OUTPUT_BINARY, &err) == SC_OK, "%s", err.message);
    CHECK(sc_atomic_begin(&fb, b, SC_OUTPUT_TEXT, &err) == SC_OK, "%s", err.message);
    put(&fa, "frame");
    CHECK(temporaries() == 2, "two outputs begun: %d temporaries", temporaries());
    sc_output_remove_pending();
    CHECK(temporaries() == 0, "after the handler's call: %d temporaries", temporaries());
    CHECK(access(a, F_OK) != 0 && access(b, F_OK) != 0, "the handler created a destination");
    /* (A real handler then ends the process; here the outputs are only released.) */
    sc_atomic_abort(&fa);
    sc_atomic_abort(&fb);

    /* A transaction that succeeds: both files, no temporary; the registry was emptied. */
    sc_atomic_file outs[3];
    memset(outs, 0, sizeof outs);
    CHECK(sc_atomic_begin(&outs[0], a, SC_OUTPUT_BINARY, &err) == SC_OK, "%s", err.message);
    CHECK(sc_atomic_begin(&outs[2], b, SC_OUTPUT_TEXT, &err) == SC_OK, "%s", err.message);
    put(&outs[0], "frame 1");
    put(&outs[2], "json 1");
    /* outs[1] was never begun: commit_all skips it. */
    CHECK(sc_atomic_commit_all(outs, 3, &err) == SC_OK, "%s", err.message);
    CHECK(file_is(a, "frame 1") && file_is(b, "json 1"), "the transaction's files");
    CHECK(temporaries() == 0, "after a commit: %d temporaries", temporaries());
    sc_output_remove_pending(); /* nothing pending: must not touch the committed files */
    CHECK(file_is(a, "frame 1") && file_is(b, "json 1"), "remove_pending touched committed files");

    /* A transaction whose second output fails to write (a full device, when mknod works):
     * neither destination is replaced, no temporary is left. */
    char full[128];
    path_in(full, sizeof full, "full");
    if (mknod(full, S_IFCHR | 0666, makedev(1, 7)) == 0) {
        memset(outs, 0, sizeof outs);
        CHECK(sc_atomic_begin(&outs[0], a, SC_OUTPUT_BINARY, &err) == SC_OK, "%s", err.message);
        CHECK(sc_atomic_begin(&outs[1], full, SC_OUTPUT_BINARY, &err) == SC_OK, "%s", err.message);
        CHECK(sc_atomic_begin(&outs[2], b, SC_OUTPUT_TEXT, &err) == SC_OK, "%s", err.message);
        put(&outs[0], "frame 2");
        put(&outs[1], "data for a full device");
        put(&outs[2], "json 2");
        CHECK(sc_atomic_commit_all(outs, 3, &err) == SC_ERR_IO, "a full device committed");
        CHECK_CONTAINS(err.message, "full: cannot write output file");
        CHECK(file_is(a, "frame 1") && file_is(b, "json 1"), "a failed transaction replaced a file");
        CHECK(temporaries() == 0, "after a failed transaction: %d temporaries", temporaries());
        struct stat st;
        CHECK(stat(full, &st) == 0 && S_ISCHR(st.st_mode), "the device node was replaced");
        unlink(full);
    } else {
        fprintf(stderr, "mknod not permitted: the full-device transaction is not tested\n");
    }

    /* Begin refuses a directory; abort of a zeroed or released output is harmless. */
    sc_atomic_file fd;
    CHECK(sc_atomic_begin(&fd, dir, SC_OUTPUT_TEXT, &err) == SC_ERR_IO, "a directory was accepted");
    CHECK_CONTAINS(err.message, "is a directory");
    sc_atomic_abort(&fd);
    sc_atomic_file zero;
    memset(&zero, 0, sizeof zero);
    sc_atomic_abort(&zero);

    /* A relative symbolic link into a subfolder: the target is replaced, the link stays. */
    char sub[128], link[128], target[128];
    path_in(sub, sizeof sub, "sub");
    path_in(link, sizeof link, "link.txt");
    path_in(target, sizeof target, "sub/target.txt");
    CHECK(mkdir(sub, 0777) == 0 && symlink("sub/target.txt", link) == 0, "test setup: link");
    CHECK(sc_atomic_write(link, "through the link", 16, &err) == SC_OK, "%s", err.message);
    struct stat lst;
    CHECK(lstat(link, &lst) == 0 && S_ISLNK(lst.st_mode), "the link was replaced");
    CHECK(file_is(target, "through the link"), "the link's target did not get the data");
    CHECK(sc_atomic_write(c, "plain", 5, &err) == SC_OK && file_is(c, "plain"), "plain file: %s", err.message);
    CHECK(temporaries() == 0, "at the end: %d temporaries", temporaries());

    unlink(a);
    unlink(b);
    unlink(c);
    unlink(link);
    unlink(target);
    rmdir(sub);
    rmdir(dir);
    return test_report("test_fileio");
}
