/* LD_PRELOAD for the rig tests: presents the kernel's pseudo-terminals to libserialport
 * as the serial ports they stand in for, so the tests drive the simulated board through
 * libserialport's own sp_open / sp_blocking_read / sp_blocking_write / sp_nonblocking_read.
 *
 * libserialport 0.1.1 refuses a pty twice (tests/test_serial_pty.c asserts both):
 *  1. sp_get_port_by_name -> get_port_details: /sys/class/tty/pts/N does not exist
 *     (ptys have no sysfs entry): SP_ERR_ARG "Device not found".
 *  2. sp_open -> get_config: ioctl(TIOCMGET) is ENOTTY, because the kernel's pty driver
 *     has no modem-control lines: SP_ERR_FAIL "TIOCMGET ioctl failed".
 * This kernel offers no other tty pair (no n_gsm, USB gadget, CUSE or modules), so this
 * library answers exactly those two things and nothing else:
 *  - lstat/readlink of /sys/class/tty/pts/N, for an existing pty slave N, see a symlink
 *    to a virtual tty device (a "native" port);
 *  - TIOCMGET / TIOCMSET / TIOCMBIS / TIOCMBIC on a pty slave that the kernel refuses
 *    keep DTR and RTS per descriptor and report CTS, DSR and CD asserted, as a USB
 *    CDC-ACM Arduino does.
 * Every other call (open, termios, select, read, write, flush) reaches the kernel pty.
 * With SPINCAM_TTYPORT_SYSFS_ONLY set, only the lookup is answered (a libserialport
 * that finds ptys but still refuses them at TIOCMGET). */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <errno.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/ioctl.h>
#include <sys/stat.h>
#include <sys/sysmacros.h>
#include <unistd.h>

#define SYS_PTS "/sys/class/tty/pts/"
#define MAX_FDS 1024

/* Unix98 pty slaves: majors 136..143 (UNIX98_PTY_SLAVE_MAJOR + 0..7). */
static int is_pty_slave(dev_t rdev)
{
    return major(rdev) >= 136 && major(rdev) <= 143;
}

static int fd_is_pty_slave(int fd)
{
    struct stat st;
    return fstat(fd, &st) == 0 && S_ISCHR(st.st_mode) && is_pty_slave(st.st_rdev);
}

/* "/sys/class/tty/pts/N" with /dev/pts/N an existing pty slave: its N, else -1. */
static long pts_number(const char *path)
{
    if (strncmp(path, SYS_PTS, strlen(SYS_PTS)) != 0)
        return -1;
    const char *num = path + strlen(SYS_PTS);
    char *end;
    long n = strtol(num, &end, 10);
    if (end == num || *end || n < 0)
        return -1;
    char dev[64];
    snprintf(dev, sizeof dev, "/dev/pts/%ld", n);
    struct stat st;
    if (stat(dev, &st) != 0 || !S_ISCHR(st.st_mode) || !is_pty_slave(st.st_rdev))
        return -1;
    return n;
}

static void fake_link_stat(struct stat *st)
{
    memset(st, 0, sizeof *st);
    st->st_mode = S_IFLNK | 0777;
    st->st_nlink = 1;
}

int __lxstat(int ver, const char *path, struct stat *st);
int __lxstat(int ver, const char *path, struct stat *st)
{
    if (pts_number(path) >= 0) {
        fake_link_stat(st);
        return 0;
    }
    int (*next)(int, const char *, struct stat *) = (int (*)(int, const char *, struct stat *))dlsym(RTLD_NEXT, "__lxstat");
    if (!next) {
        errno = ENOSYS;
        return -1;
    }
    return next(ver, path, st);
}

int lstat(const char *restrict path, struct stat *restrict st)
{
    if (pts_number(path) >= 0) {
        fake_link_stat(st);
        return 0;
    }
    int (*next)(const char *, struct stat *) = (int (*)(const char *, struct stat *))dlsym(RTLD_NEXT, "lstat");
    if (!next) {
        errno = ENOSYS;
        return -1;
    }
    return next(path, st);
}

ssize_t readlink(const char *restrict path, char *restrict buf, size_t size)
{
    long n = pts_number(path);
    if (n >= 0) {
        char target[64];
        int len = snprintf(target, sizeof target, "../../devices/virtual/tty/pts%ld", n);
        size_t copy = (size_t)len < size ? (size_t)len : size;
        memcpy(buf, target, copy); /* readlink does not terminate */
        return (ssize_t)copy;
    }
    ssize_t (*next)(const char *, char *, size_t) = (ssize_t(*)(const char *, char *, size_t))dlsym(RTLD_NEXT, "readlink");
    if (!next) {
        errno = ENOSYS;
        return -1;
    }
    return next(path, buf, size);
}

/* DTR and RTS as last set on each descriptor; unset ones start asserted (an opened
 * port raises them). Indexed by fd; a reused fd starts over at its first TIOCMSET. */
static int lines_out[MAX_FDS];
static unsigned char lines_known[MAX_FDS];

static int modem_ioctl(int fd, unsigned long request, int *arg)
{
    if (fd < 0 || fd >= MAX_FDS || !arg) {
        errno = ENOTTY;
        return -1;
    }
    if (!lines_known[fd]) {
        lines_out[fd] = TIOCM_DTR | TIOCM_RTS;
        lines_known[fd] = 1;
    }
    const int outputs = TIOCM_DTR | TIOCM_RTS;
    switch (request) {
    case TIOCMGET:
        *arg = lines_out[fd] | TIOCM_CTS | TIOCM_DSR | TIOCM_CD;
        return 0;
    case TIOCMSET:
        lines_out[fd] = *arg & outputs;
        return 0;
    case TIOCMBIS:
        lines_out[fd] |= *arg & outputs;
        return 0;
    default: /* TIOCMBIC */
        lines_out[fd] &= ~(*arg & outputs);
        return 0;
    }
}

int ioctl(int fd, unsigned long request, ...)
{
    va_list ap;
    va_start(ap, request);
    void *arg = va_arg(ap, void *);
    va_end(ap);
    int (*next)(int, unsigned long, ...) = (int (*)(int, unsigned long, ...))dlsym(RTLD_NEXT, "ioctl");
    if (!next) {
        errno = ENOSYS;
        return -1;
    }
    int r = next(fd, request, arg);
    int is_modem = request == TIOCMGET || request == TIOCMSET || request == TIOCMBIS || request == TIOCMBIC;
    if (r < 0 && errno == ENOTTY && is_modem && fd_is_pty_slave(fd) && !getenv("SPINCAM_TTYPORT_SYSFS_ONLY"))
        return modem_ioctl(fd, request, arg);
    return r;
}
