/* Serial ports on libserialport, line by line, every read and write with a deadline.
 *
 * libserialport 0.1.1 (Debian bookworm) refuses pseudo-terminals twice: its lookup
 * wants a /sys/class/tty entry (ptys have none) and sp_open wants the modem-control
 * ioctl TIOCMGET (the kernel's pty driver has none). tests/test_serial_pty.c asserts
 * both. Virtual ports (socat, simavr) are ptys, so a port that libserialport refuses
 * and that is a pty is driven through termios directly; everything above the byte
 * level is the same code. The tests run the simulated board through libserialport
 * (tests/ttyport_preload.c answers those two questions for ptys) and check that it
 * was libserialport that carried the bytes (sc_serial_port_driver). */
/* realpath, cfmakeraw, flock */
#define _DEFAULT_SOURCE
#include <spincam/serial.h>

#include <errno.h>
#include <fcntl.h>
#include <libserialport.h>
#include <poll.h>
#include <termios.h>
#include <unistd.h>
#include <stdlib.h>
#include <string.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <time.h>

#define RX_BUFFER 512

struct sc_serial_port {
    struct sp_port *sp; /* libserialport's port, or NULL for a pty */
    int pty_fd;         /* the pty when sp is NULL, else -1 */
    char *name;
    unsigned char rx[RX_BUFFER]; /* bytes read but not yet returned */
    size_t rx_len;
    int lost;                    /* a read or write failed: the device is gone */
};

static double now_ms(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec * 1e3 + ts.tv_nsec * 1e-6;
}

static char *dup_or_empty(const char *s)
{
    const char *src = s ? s : "";
    char *d = malloc(strlen(src) + 1);
    if (d)
        strcpy(d, src);
    return d;
}

sc_status sc_serial_port_list(sc_serial_port_info **ports, size_t *count, sc_error *err)
{
    struct sp_port **list = NULL;
    *ports = NULL;
    *count = 0;
    enum sp_return r = sp_list_ports(&list);
    if (r != SP_OK) {
        char *msg = sp_last_error_message();
        sc_status st = sc_error_set(err, SC_ERR_IO, "cannot list serial ports: %s", msg ? msg : "unknown error");
        sp_free_error_message(msg);
        return st;
    }
    size_t n = 0;
    while (list[n])
        n++;
    sc_serial_port_info *out = calloc(n ? n : 1, sizeof *out);
    if (!out) {
        sp_free_port_list(list);
        return sc_error_set(err, SC_ERR_NOMEM, "out of memory listing serial ports");
    }
    for (size_t i = 0; i < n; i++) {
        out[i].name = dup_or_empty(sp_get_port_name(list[i]));
        out[i].description = dup_or_empty(sp_get_port_description(list[i]));
        if (!out[i].name || !out[i].description) {
            sc_serial_port_list_free(out, i + 1);
            sp_free_port_list(list);
            return sc_error_set(err, SC_ERR_NOMEM, "out of memory listing serial ports");
        }
    }
    sp_free_port_list(list);
    *ports = out;
    *count = n;
    return SC_OK;
}

void sc_serial_port_list_free(sc_serial_port_info *ports, size_t count)
{
    if (!ports)
        return;
    for (size_t i = 0; i < count; i++) {
        free(ports[i].name);
        free(ports[i].description);
    }
    free(ports);
}

static sc_status sp_fail(sc_error *err, const char *path, const char *what)
{
    char *msg = sp_last_error_message();
    sc_status st = sc_error_set(err, SC_ERR_IO, "%s: %s: %s", path, what, msg ? msg : "unknown error");
    sp_free_error_message(msg);
    return st;
}

static int is_pty_path(const char *path)
{
    char real[4096];
    return realpath(path, real) && strncmp(real, "/dev/pts/", 9) == 0;
}

static speed_t termios_speed(int baud)
{
    static const struct {
        int baud;
        speed_t speed;
    } table[] = {{9600, B9600}, {19200, B19200}, {38400, B38400}, {57600, B57600}, {115200, B115200},
                 {230400, B230400}, {460800, B460800}, {500000, B500000}, {921600, B921600}, {1000000, B1000000}};
    for (size_t i = 0; i < sizeof table / sizeof table[0]; i++)
        if (table[i].baud == baud)
            return table[i].speed;
    return B0;
}

/* Keeps DTR up when the port closes (no HUPCL). An Uno resets on DTR's rising edge
 * through its auto-reset capacitor: with DTR kept up, only the first open after the
 * board is plugged in resets it, and the LED keeps running between commands and while
 * a sweep leaves the port to its capture command. */
static void keep_dtr_on_close(int fd)
{
    struct termios tio;
    if (fd >= 0 && tcgetattr(fd, &tio) == 0 && (tio.c_cflag & HUPCL)) {
        tio.c_cflag &= ~(tcflag_t)HUPCL;
        tcsetattr(fd, TCSANOW, &tio);
    }
}

static sc_status open_pty(sc_serial_port *p, const char *path, int baud, sc_error *err)
{
    if (!is_pty_path(path))
        return sc_error_set(err, SC_ERR_IO, "%s: not a serial port", path);
    p->pty_fd = open(path, O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
    if (p->pty_fd < 0)
        return sc_error_set(err, SC_ERR_IO, "%s: cannot open: %s", path, strerror(errno));
    if (flock(p->pty_fd, LOCK_EX | LOCK_NB) != 0)
        return sc_error_set(err, SC_ERR_IO, "%s: the port is busy (another spincam has it open)", path);
    struct termios tio;
    if (tcgetattr(p->pty_fd, &tio) != 0)
        return sc_error_set(err, SC_ERR_IO, "%s: not a terminal: %s", path, strerror(errno));
    cfmakeraw(&tio);
    tio.c_cflag |= CLOCAL | CREAD;
    tio.c_cflag &= ~(tcflag_t)HUPCL; /* see keep_dtr_on_close */
    speed_t sp = termios_speed(baud);
    if (sp != B0) {
        cfsetispeed(&tio, sp);
        cfsetospeed(&tio, sp);
    }
    if (tcsetattr(p->pty_fd, TCSANOW, &tio) != 0)
        return sc_error_set(err, SC_ERR_IO, "%s: cannot configure the port: %s", path, strerror(errno));
    tcflush(p->pty_fd, TCIFLUSH);
    return SC_OK;
}

/* The pty route for a port libserialport cannot take: *out = p on success, else p closed. */
static sc_status open_pty_or_close(sc_serial_port *p, const char *path, int baud, sc_serial_port **out,
                                   sc_error *err)
{
    sc_status st = open_pty(p, path, baud, err);
    if (st != SC_OK)
        sc_serial_port_close(p);
    else
        *out = p;
    return st;
}

sc_status sc_serial_port_open(const char *path, int baud, sc_serial_port **out, sc_error *err)
{
    *out = NULL;
    struct stat stbuf;
    if (stat(path, &stbuf) != 0)
        return sc_error_set(err, SC_ERR_IO, "%s: no such serial port (is the Arduino plugged in? 'spincam rig list' shows the ports)",
                            path);
    if (baud <= 0)
        return sc_error_set(err, SC_ERR_INVALID, "%s: baud rate %d: must be positive", path, baud);
    sc_serial_port *p = calloc(1, sizeof *p);
    if (!p || !(p->name = dup_or_empty(path))) {
        free(p);
        return sc_error_set(err, SC_ERR_NOMEM, "out of memory opening %s", path);
    }
    p->pty_fd = -1;
    /* 0.1.1 derives the sysfs name from the path as given: a symlink such as
     * /dev/serial/by-id/usb-Arduino... must be resolved first (later versions do it). */
    char real[4096];
    const char *sp_name = realpath(path, real) ? real : path;
    if (sp_get_port_by_name(sp_name, &p->sp) != SP_OK) {
        p->sp = NULL;
        return open_pty_or_close(p, path, baud, out, err);
    }
    if (sp_open(p->sp, SP_MODE_READ_WRITE) != SP_OK) {
        int e = errno;
        if (e == ENOTTY && is_pty_path(path)) {
            /* found (a libserialport that knows ptys) but refused at TIOCMGET */
            sp_free_port(p->sp);
            p->sp = NULL;
            return open_pty_or_close(p, path, baud, out, err);
        }
        sc_status st = (e == EBUSY || e == EACCES)
                           ? sc_error_set(err, SC_ERR_IO, "%s: cannot open: %s", path,
                                          e == EBUSY ? "the port is busy (another program has it open)"
                                                     : "permission denied (is the user in group 'dialout'?)")
                           : sp_fail(err, path, "cannot open");
        sp_free_port(p->sp);
        p->sp = NULL;
        sc_serial_port_close(p);
        return st;
    }
    int fd = -1;
    if (sp_get_port_handle(p->sp, &fd) == SP_OK && fd >= 0 && flock(fd, LOCK_EX | LOCK_NB) != 0) {
        sc_serial_port_close(p);
        return sc_error_set(err, SC_ERR_IO, "%s: the port is busy (another spincam has it open)", path);
    }
    if (sp_set_baudrate(p->sp, baud) != SP_OK || sp_set_bits(p->sp, 8) != SP_OK ||
        sp_set_parity(p->sp, SP_PARITY_NONE) != SP_OK || sp_set_stopbits(p->sp, 1) != SP_OK ||
        sp_set_flowcontrol(p->sp, SP_FLOWCONTROL_NONE) != SP_OK) {
        sc_status st = sp_fail(err, path, "cannot configure the port");
        sc_serial_port_close(p);
        return st;
    }
    if (fd >= 0)
        keep_dtr_on_close(fd);
    sp_flush(p->sp, SP_BUF_INPUT);
    *out = p;
    return SC_OK;
}

void sc_serial_port_close(sc_serial_port *port)
{
    if (!port)
        return;
    if (port->sp) {
        sp_close(port->sp);
        sp_free_port(port->sp);
    }
    if (port->pty_fd >= 0)
        close(port->pty_fd);
    free(port->name);
    free(port);
}

const char *sc_serial_port_name(const sc_serial_port *port)
{
    return port->name;
}

const char *sc_serial_port_driver(const sc_serial_port *port)
{
    return port->sp ? "libserialport" : "termios";
}

sc_status sc_serial_port_write_line(sc_serial_port *port, const char *line, unsigned timeout_ms, sc_error *err)
{
    size_t n = strlen(line);
    char buf[SC_SERIAL_RIG_LINE_MAX + 2];
    if (n > SC_SERIAL_RIG_LINE_MAX)
        return sc_error_set(err, SC_ERR_LIMIT, "%s: command longer than %d characters", port->name,
                            SC_SERIAL_RIG_LINE_MAX);
    memcpy(buf, line, n);
    buf[n++] = '\n';
    int r;
    if (port->sp) {
        r = sp_blocking_write(port->sp, buf, n, timeout_ms ? timeout_ms : 1);
        if (r < 0) {
            port->lost = 1;
            return sp_fail(err, port->name, "write failed (device unplugged?)");
        }
    } else {
        double deadline = now_ms() + timeout_ms;
        size_t done = 0;
        while (done < n) {
            struct pollfd pfd = {.fd = port->pty_fd, .events = POLLOUT};
            double left = deadline - now_ms();
            if (left < 1 || poll(&pfd, 1, (int)left) <= 0)
                break;
            ssize_t w = write(port->pty_fd, buf + done, n - done);
            if (w < 0 && errno != EAGAIN && errno != EINTR) {
                port->lost = 1;
                return sc_error_set(err, SC_ERR_IO, "%s: write failed (device unplugged?): %s", port->name,
                                    strerror(errno));
            }
            if (w > 0)
                done += (size_t)w;
        }
        r = (int)done;
    }
    if ((size_t)r != n)
        return sc_error_set(err, SC_ERR_IO, "%s: write did not complete within %u ms", port->name, timeout_ms);
    return SC_OK;
}

/* Reads what is available (waiting at most until deadline) into the buffer.
 * Returns 1 when bytes came, 0 on timeout, -1 on error. */
static int fill(sc_serial_port *port, double deadline)
{
    double left = deadline - now_ms();
    if (left < 1)
        return 0;
    if (port->rx_len >= RX_BUFFER)
        return 1;
    int r;
    if (port->sp) {
        /* wait for one byte, then take whatever else has arrived */
        unsigned wait = (unsigned)(left + 0.5);
        r = sp_blocking_read(port->sp, port->rx + port->rx_len, 1, wait ? wait : 1);
        if (r < 0)
            return -1;
        if (r > 0 && port->rx_len + 1 < RX_BUFFER) {
            int more = sp_nonblocking_read(port->sp, port->rx + port->rx_len + 1, RX_BUFFER - port->rx_len - 1);
            if (more < 0)
                return -1;
            r += more;
        }
    } else {
        struct pollfd pfd = {.fd = port->pty_fd, .events = POLLIN};
        int pr = poll(&pfd, 1, (int)(left + 0.5));
        if (pr < 0)
            return errno == EINTR ? 0 : -1;
        if (pr == 0)
            return 0;
        if (pfd.revents & (POLLERR | POLLNVAL))
            return -1;
        ssize_t got = read(port->pty_fd, port->rx + port->rx_len, RX_BUFFER - port->rx_len);
        if (got < 0)
            return (errno == EAGAIN || errno == EINTR) ? 0 : -1;
        if (got == 0 && (pfd.revents & POLLHUP))
            return -1;
        r = (int)got;
    }
    port->rx_len += (size_t)r;
    return r > 0;
}

sc_status sc_serial_port_read_line(sc_serial_port *port, char *buf, size_t size, unsigned timeout_ms,
                                   sc_error *err)
{
    double deadline = now_ms() + timeout_ms;
    size_t len = 0;
    int bad = 0, too_long = 0;
    for (;;) {
        for (size_t i = 0; i < port->rx_len; i++) {
            unsigned char c = port->rx[i];
            if (c == '\n') {
                memmove(port->rx, port->rx + i + 1, port->rx_len - i - 1);
                port->rx_len -= i + 1;
                buf[len] = 0;
                if (bad)
                    return sc_error_set(err, SC_ERR_FORMAT,
                                        "%s: the device answered unreadable bytes (wrong --baud? the rig runs at %d)",
                                        port->name, SC_SERIAL_RIG_BAUD);
                if (too_long)
                    return sc_error_set(err, SC_ERR_FORMAT, "%s: the device answered a line longer than %zu bytes",
                                        port->name, size - 1);
                return SC_OK;
            }
            if (c == '\r')
                continue;
            if (c < 0x20 || c > 0x7e)
                bad = 1;
            else if (len + 1 < size)
                buf[len++] = (char)c;
            else
                too_long = 1;
        }
        port->rx_len = 0;
        int r = fill(port, deadline);
        if (r < 0) {
            port->lost = 1;
            return sc_error_set(err, SC_ERR_IO, "%s: read failed (device unplugged?)", port->name);
        }
        if (r == 0) {
            buf[len] = 0;
            if (bad || too_long)
                return sc_error_set(err, SC_ERR_FORMAT,
                                    "%s: the device answers garbage, not lines of text (wrong --baud? the rig runs at %d)",
                                    port->name, SC_SERIAL_RIG_BAUD);
            return sc_error_set(err, SC_ERR_IO, "%s: no reply within %u ms%s", port->name, timeout_ms,
                                len ? " (an unfinished line came)" : "");
        }
    }
}

void sc_serial_port_discard(sc_serial_port *port, unsigned quiet_ms, unsigned max_ms)
{
    double end = now_ms() + max_ms;
    port->rx_len = 0;
    for (;;) {
        double quiet_end = now_ms() + quiet_ms;
        double until = quiet_end < end ? quiet_end : end;
        int r = fill(port, until);
        port->rx_len = 0;
        if (r <= 0 || now_ms() >= end)
            return;
    }
}

int sc_serial_port_lost(const sc_serial_port *port)
{
    return port->lost;
}
