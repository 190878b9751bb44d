/* What libserialport 0.1.1 does with a pseudo-terminal, asserted exactly.
 *
 *   test_serial_pty bare      without tests/ttyport_preload.c: libserialport refuses a
 *                             pty, at the two places the preload library answers
 *   test_serial_pty preload   under LD_PRELOAD of it: sp_open and libserialport's reads
 *                             and writes work on the pty, bytes both ways
 *
 * If a later libserialport or kernel accepts ptys, the bare checks fail: then the
 * termios fallback in src/lib/serial_port.c and the preload library can go. */
#include <errno.h>
#include <fcntl.h>
#include <libserialport.h>
#include <poll.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/ioctl.h>
#include <sys/stat.h>
#include <termios.h>
#include <unistd.h>

#include "testutil.h"

static char *last_message(void)
{
    static char copy[256];
    char *msg = sp_last_error_message();
    snprintf(copy, sizeof copy, "%s", msg ? msg : "");
    sp_free_error_message(msg);
    return copy;
}

/* Reads from the master what the slave sent, waiting up to timeout_ms. */
static ssize_t master_read(int master, char *buf, size_t size, int timeout_ms)
{
    struct pollfd pfd = {.fd = master, .events = POLLIN};
    if (poll(&pfd, 1, timeout_ms) <= 0)
        return -1;
    return read(master, buf, size);
}

static void bare(const char *slave)
{
    /* 1. the port lookup: ptys have no /sys/class/tty entry */
    struct sp_port *port = NULL;
    enum sp_return r = sp_get_port_by_name(slave, &port);
    CHECK(r == SP_ERR_ARG, "sp_get_port_by_name(%s) = %d, want SP_ERR_ARG (-1)", slave, (int)r);
    if (r == SP_OK)
        sp_free_port(port);

    /* 2. sp_open: the kernel's pty has no modem-control lines, libserialport's
     * get_config requires them. The ioctl itself: */
    int fd = open(slave, O_RDWR | O_NOCTTY);
    CHECK(fd >= 0, "open %s: %s", slave, strerror(errno));
    int bits = 0;
    errno = 0;
    int ir = ioctl(fd, TIOCMGET, &bits);
    int ie = errno;
    CHECK(ir == -1 && ie == ENOTTY, "TIOCMGET on %s: %d (%s), want -1 ENOTTY", slave, ir, strerror(ie));
    close(fd);

    /* A device node of the pty's major:minor made elsewhere (for a private /dev that
     * libserialport would accept) is no way round: the kernel refuses to open a pty
     * slave outside its devpts instance (EIO), and where it does open, it is the same
     * pty driver (ENOTTY). Making a node needs CAP_MKNOD; without it this check cannot
     * be made and says so. */
    struct stat st;
    char node[] = "/tmp/spincam-ptynode.XXXXXX";
    int nfd = mkstemp(node);
    if (nfd >= 0) {
        close(nfd);
        unlink(node);
    }
    if (nfd >= 0 && stat(slave, &st) == 0 && mknod(node, S_IFCHR | 0600, st.st_rdev) == 0) {
        fd = open(node, O_RDWR | O_NOCTTY);
        int oe = errno;
        errno = 0;
        ir = fd >= 0 ? ioctl(fd, TIOCMGET, &bits) : -1;
        ie = errno;
        CHECK((fd < 0 && oe == EIO) || (fd >= 0 && ir == -1 && ie == ENOTTY),
              "a node of %s: open %s, TIOCMGET %d (%s); want open EIO or TIOCMGET ENOTTY", slave,
              fd < 0 ? strerror(oe) : "ok", ir, strerror(ie));
        if (fd >= 0)
            close(fd);
        unlink(node);
    } else {
        fprintf(stderr, "note: cannot make a device node here (%s): the node check was not made\n", strerror(errno));
    }

    /* and through libserialport, with the lookup passed: 0.1.1 strips "/dev/" and looks
     * the rest up under /sys/class/tty/ without canonicalising, so a name climbing out
     * of /dev to a symlink (which lstat and readlink accept) reaches sp_open. */
    char dir[] = "/tmp/spincam-pty.XXXXXX";
    CHECK(mkdtemp(dir) != NULL, "mkdtemp: %s", strerror(errno));
    char link[128], name[192];
    snprintf(link, sizeof link, "%s/tty", dir);
    CHECK(symlink(slave, link) == 0, "symlink: %s", strerror(errno));
    snprintf(name, sizeof name, "/dev/../../..%s", link);
    r = sp_get_port_by_name(name, &port);
    CHECK(r == SP_OK, "sp_get_port_by_name(%s) = %d: %s", name, (int)r, last_message());
    if (r == SP_OK) {
        r = sp_open(port, SP_MODE_READ_WRITE);
        int code = sp_last_error_code();
        CHECK(r == SP_ERR_FAIL, "sp_open on a pty = %d, want SP_ERR_FAIL (-2)", (int)r);
        CHECK(code == ENOTTY, "sp_open's error %d (%s), want ENOTTY from TIOCMGET", code, strerror(code));
        if (r == SP_OK)
            sp_close(port);
        sp_free_port(port);
    }
    unlink(link);
    rmdir(dir);
}

static void preload(const char *slave, int master)
{
    struct sp_port *port = NULL;
    enum sp_return r = sp_get_port_by_name(slave, &port);
    CHECK(r == SP_OK, "sp_get_port_by_name(%s) = %d: %s", slave, (int)r, last_message());
    if (r != SP_OK)
        return;
    CHECK(sp_get_port_transport(port) == SP_TRANSPORT_NATIVE, "transport %d", (int)sp_get_port_transport(port));
    r = sp_open(port, SP_MODE_READ_WRITE);
    CHECK(r == SP_OK, "sp_open = %d: %s", (int)r, last_message());
    if (r != SP_OK) {
        sp_free_port(port);
        return;
    }
    CHECK(sp_set_baudrate(port, 115200) == SP_OK, "baud: %s", last_message());
    CHECK(sp_set_bits(port, 8) == SP_OK && sp_set_parity(port, SP_PARITY_NONE) == SP_OK &&
              sp_set_stopbits(port, 1) == SP_OK && sp_set_flowcontrol(port, SP_FLOWCONTROL_NONE) == SP_OK,
          "8N1: %s", last_message());
    int baud = 0;
    struct sp_port_config *cfg = NULL;
    if (sp_new_config(&cfg) == SP_OK && sp_get_config(port, cfg) == SP_OK)
        sp_get_config_baudrate(cfg, &baud);
    sp_free_config(cfg);
    CHECK(baud == 115200, "the pty's termios speed reads back as %d", baud);

    /* host -> device */
    CHECK(sp_blocking_write(port, "ID\n", 3, 1000) == 3, "sp_blocking_write: %s", last_message());
    char got[16] = {0};
    ssize_t n = master_read(master, got, sizeof got - 1, 1000);
    CHECK(n == 3 && memcmp(got, "ID\n", 3) == 0, "the device got %zd bytes '%.*s'", n, (int)(n > 0 ? n : 0), got);

    /* device -> host: nothing yet, then a line */
    char buf[32] = {0};
    CHECK(sp_nonblocking_read(port, buf, sizeof buf) == 0, "sp_nonblocking_read with nothing sent");
    CHECK(sp_blocking_read(port, buf, 4, 50) == 0, "sp_blocking_read times out with nothing sent");
    CHECK(write(master, "SPINCAM-RIG 1\n", 14) == 14, "master write");
    int got_n = sp_blocking_read(port, buf, 14, 1000);
    CHECK(got_n == 14 && memcmp(buf, "SPINCAM-RIG 1\n", 14) == 0, "sp_blocking_read: %d bytes '%.*s'", got_n,
          got_n > 0 ? got_n : 0, buf);
    CHECK(write(master, "OK\n", 3) == 3, "master write");
    CHECK(sp_input_waiting(port) >= 0, "sp_input_waiting: %s", last_message());
    int nb = 0;
    for (int i = 0; i < 100 && nb < 3; i++) {
        int k = sp_nonblocking_read(port, buf + nb, sizeof buf - (size_t)nb);
        CHECK(k >= 0, "sp_nonblocking_read: %s", last_message());
        if (k < 0)
            break;
        nb += k;
        if (nb < 3)
            usleep(10000);
    }
    CHECK(nb == 3 && memcmp(buf, "OK\n", 3) == 0, "sp_nonblocking_read: %d bytes", nb);
    CHECK(sp_close(port) == SP_OK, "sp_close: %s", last_message());
    sp_free_port(port);
}

int main(int argc, char **argv)
{
    if (argc != 2 || (strcmp(argv[1], "bare") != 0 && strcmp(argv[1], "preload") != 0)) {
        fprintf(stderr, "usage: test_serial_pty bare|preload\n");
        return 2;
    }
    int master = posix_openpt(O_RDWR | O_NOCTTY);
    CHECK(master >= 0 && grantpt(master) == 0 && unlockpt(master) == 0, "posix_openpt: %s", strerror(errno));
    if (master < 0)
        return test_report("test_serial_pty");
    char slave[64];
    snprintf(slave, sizeof slave, "%s", ptsname(master));
    /* raw master side, so the bytes pass unchanged */
    struct termios tio;
    if (tcgetattr(master, &tio) == 0) {
        cfmakeraw(&tio);
        tcsetattr(master, TCSANOW, &tio);
    }
    if (strcmp(argv[1], "bare") == 0)
        bare(slave);
    else
        preload(slave, master);
    close(master);
    return test_report(argv[1][0] == 'b' ? "test_serial_pty bare" : "test_serial_pty preload");
}
