/* A fault-injecting proxy between the host and the simulated board (tests/rig_sim):
 * the host opens the proxy's pty, the proxy forwards bytes both ways and, on the
 * commands a rule names, damages the line the way a bench does.
 *
 *   rig_proxy --board PTY --link PATH [--sim-pid PID] [--log FILE] [--boot S]
 *             [--fault CMD@N:ACTION]...
 *
 * CMD@N   the N-th host line (from 1) whose first word is CMD (SET, MODE, STATUS, ID,
 *         TRIGGER, or * for any line)
 * ACTION  junk       5 bytes that are not text, just before the board's reply
 *         noise      a line of text that answers nothing, just before the reply
 *         delay=MS   the reply, and everything after it, held back MS milliseconds
 *         junk-in    5 bytes that are not text inside the command, before its line end
 *         cut        the first byte of the reply lost (a line cut by an input flush)
 *         reset      the board resets (SIGUSR1 to --sim-pid) once its reply is through;
 *                    host bytes are held 300 ms so the next command meets the new boot
 *         reset-quiet  the same, and the boot banner is swallowed (a reset seen only in
 *                    the board's state)
 * --boot S  from the first host byte, for S seconds, host bytes are dropped and the
 *           board says nothing, then the board resets (an Uno in its bootloader after
 *           the port opened)
 * --log FILE  "H line" per host line, "B line" per board line, "F what" per fault
 *             (appended, so a test may empty it between runs).
 * Runs until SIGTERM. */
#include <errno.h>
#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <termios.h>
#include <time.h>
#include <unistd.h>

#define MAX_RULES 16
#define QUEUE 65536

enum action { JUNK, NOISE, DELAY, JUNK_IN, RESET, RESET_QUIET, CUT };

typedef struct rule {
    char cmd[16];
    long n;
    enum action action;
    long ms;
} rule;

typedef struct queue {
    unsigned char c[QUEUE];
    double t[QUEUE]; /* not before */
    size_t head, len;
} queue;

static volatile sig_atomic_t stop;
static queue to_host, to_board;
static FILE *log_file;

static void on_term(int sig)
{
    (void)sig;
    stop = 1;
}

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + ts.tv_nsec * 1e-9;
}

static void push(queue *q, unsigned char c, double t)
{
    if (q->len == QUEUE)
        return;
    size_t i = (q->head + q->len) % QUEUE;
    q->c[i] = c;
    q->t[i] = t;
    q->len++;
}

static void push_str(queue *q, const char *s, size_t n, double t)
{
    for (size_t i = 0; i < n; i++)
        push(q, (unsigned char)s[i], t);
}

static void flush_queue(queue *q, int fd)
{
    double t = now_s();
    while (q->len && q->t[q->head] <= t) {
        if (write(fd, &q->c[q->head], 1) != 1)
            return;
        q->head = (q->head + 1) % QUEUE;
        q->len--;
    }
}

static void logline(const char *tag, const char *line)
{
    if (log_file) {
        fprintf(log_file, "%s %s\n", tag, line);
        fflush(log_file);
    }
}

static int parse_rule(const char *text, rule *r)
{
    const char *at = strchr(text, '@'), *colon = strchr(text, ':');
    if (!at || !colon || colon < at || (size_t)(at - text) >= sizeof r->cmd)
        return -1;
    memcpy(r->cmd, text, (size_t)(at - text));
    r->cmd[at - text] = 0;
    r->n = atol(at + 1);
    const char *a = colon + 1;
    r->ms = 0;
    if (!strcmp(a, "junk"))
        r->action = JUNK;
    else if (!strcmp(a, "noise"))
        r->action = NOISE;
    else if (!strncmp(a, "delay=", 6))
        r->action = DELAY, r->ms = atol(a + 6);
    else if (!strcmp(a, "junk-in"))
        r->action = JUNK_IN;
    else if (!strcmp(a, "reset"))
        r->action = RESET;
    else if (!strcmp(a, "reset-quiet"))
        r->action = RESET_QUIET;
    else if (!strcmp(a, "cut"))
        r->action = CUT;
    else
        return -1;
    return r->n >= 1 ? 0 : -1;
}

static int open_raw(const char *path)
{
    int fd = open(path, O_RDWR | O_NOCTTY | O_NONBLOCK);
    if (fd < 0)
        return -1;
    struct termios tio;
    if (tcgetattr(fd, &tio) == 0) {
        cfmakeraw(&tio);
        tcsetattr(fd, TCSANOW, &tio);
    }
    return fd;
}

static const unsigned char junk[5] = {0xf0, 0x9f, 0x00, 0xfe, 0x81};

int main(int argc, char **argv)
{
    const char *board_path = NULL, *link_path = NULL, *log_path = NULL;
    pid_t sim = 0;
    double boot_s = 0;
    rule rules[MAX_RULES];
    int nrules = 0;
    for (int i = 1; i < argc; i++) {
        if (!strcmp(argv[i], "--board") && i + 1 < argc)
            board_path = argv[++i];
        else if (!strcmp(argv[i], "--link") && i + 1 < argc)
            link_path = argv[++i];
        else if (!strcmp(argv[i], "--log") && i + 1 < argc)
            log_path = argv[++i];
        else if (!strcmp(argv[i], "--sim-pid") && i + 1 < argc)
            sim = (pid_t)atol(argv[++i]);
        else if (!strcmp(argv[i], "--boot") && i + 1 < argc)
            boot_s = atof(argv[++i]);
        else if (!strcmp(argv[i], "--fault") && i + 1 < argc && nrules < MAX_RULES &&
                 parse_rule(argv[i + 1], &rules[nrules]) == 0)
            nrules++, i++;
        else {
            fprintf(stderr, "rig_proxy: bad argument '%s'\n", argv[i]);
            return 2;
        }
    }
    if (!board_path || !link_path) {
        fprintf(stderr, "usage: rig_proxy --board PTY --link PATH [--sim-pid PID] [--log FILE] [--boot S] [--fault CMD@N:ACTION]...\n");
        return 2;
    }
    if (log_path && !(log_file = fopen(log_path, "a")))
        return 1;
    int board = open_raw(board_path);
    if (board < 0) {
        fprintf(stderr, "rig_proxy: %s: %s\n", board_path, strerror(errno));
        return 1;
    }
    int m = posix_openpt(O_RDWR | O_NOCTTY);
    if (m < 0 || grantpt(m) || unlockpt(m))
        return 1;
    struct termios tio;
    tcgetattr(m, &tio);
    cfmakeraw(&tio);
    tcsetattr(m, TCSANOW, &tio);
    fcntl(m, F_SETFL, fcntl(m, F_GETFL) | O_NONBLOCK);
    int keep = open(ptsname(m), O_RDWR | O_NOCTTY);
    signal(SIGTERM, on_term);
    signal(SIGINT, on_term);
    /* what the board says before anyone listens (its first banner) is not for the host:
     * wait for that line (a loaded machine may take a while to start the simulation) */
    for (double end = now_s() + 5; now_s() < end;) {
        struct pollfd pb = {.fd = board, .events = POLLIN};
        char c;
        if (poll(&pb, 1, 50) > 0 && read(board, &c, 1) == 1 && c == '\n')
            break;
    }
    unlink(link_path);
    if (symlink(ptsname(m), link_path) != 0)
        return 1;

    long seen[MAX_RULES] = {0};
    char hline[512], bline[512];
    size_t hlen = 0, blen = 0;
    int before_reply[4] = {0, 0, 0, 0}; /* JUNK, NOISE, DELAY, CUT armed */
    long delay_ms = 0;
    double delay_until = 0, host_hold_until = 0;
    int reset_after_line = 0, swallow_line = 0, booting = 0;
    double boot_end = 0;
    unsigned noise_count = 0;
    while (!stop) {
        struct pollfd p[2] = {{.fd = m, .events = POLLIN}, {.fd = board, .events = POLLIN}};
        poll(p, 2, 5);
        double t = now_s();
        if (booting == 1 && t >= boot_end) {
            booting = 2;
            logline("F", "boot over: the board resets");
            if (sim > 0)
                kill(sim, SIGUSR1);
        }
        unsigned char buf[256];
        ssize_t n = read(m, buf, sizeof buf);
        for (ssize_t i = 0; i < n; i++) {
            unsigned char c = buf[i];
            if (boot_s > 0 && booting == 0) {
                booting = 1;
                boot_end = t + boot_s;
                logline("F", "booting: host bytes dropped");
            }
            if (booting == 1)
                continue;
            double when = t > host_hold_until ? t : host_hold_until;
            if (c == '\n' || c == '\r') {
                hline[hlen] = 0;
                if (hlen) {
                    logline("H", hline);
                    char word[16];
                    size_t k = 0;
                    while (k < hlen && k < sizeof word - 1 && hline[k] != ' ') {
                        word[k] = hline[k];
                        k++;
                    }
                    word[k] = 0;
                    for (int r = 0; r < nrules; r++) {
                        if (strcmp(rules[r].cmd, "*") && strcasecmp(rules[r].cmd, word))
                            continue;
                        if (++seen[r] != rules[r].n)
                            continue;
                        char what[600];
                        snprintf(what, sizeof what, "%s@%ld on '%s'", rules[r].cmd, rules[r].n, hline);
                        logline("F", what);
                        switch (rules[r].action) {
                        case JUNK: before_reply[0] = 1; break;
                        case NOISE: before_reply[1] = 1; break;
                        case DELAY: before_reply[2] = 1, delay_ms = rules[r].ms; break;
                        case JUNK_IN: push_str(&to_board, (const char *)junk, sizeof junk, when); break;
                        case RESET: reset_after_line = 1; break;
                        case RESET_QUIET: reset_after_line = 2; break;
                        case CUT: before_reply[3] = 1; break;
                        }
                    }
                }
                hlen = 0;
            } else if (hlen + 1 < sizeof hline) {
                hline[hlen++] = (char)c;
            }
            push(&to_board, c, when);
        }
        n = read(board, buf, sizeof buf);
        for (ssize_t i = 0; i < n; i++) {
            unsigned char c = buf[i];
            if (booting == 1)
                continue;
            if (swallow_line) {
                if (c == '\n') {
                    swallow_line = 0;
                    logline("F", "the boot banner swallowed");
                }
                continue;
            }
            if (before_reply[3]) {
                before_reply[3] = 0;
                continue;
            }
            if (before_reply[0]) {
                before_reply[0] = 0;
                push_str(&to_host, (const char *)junk, sizeof junk, t);
            }
            if (before_reply[1]) {
                before_reply[1] = 0;
                char noise[64];
                int k = snprintf(noise, sizeof noise, "~~ line noise %u ~~\r\n", ++noise_count);
                push_str(&to_host, noise, (size_t)k, t);
            }
            if (before_reply[2]) {
                before_reply[2] = 0;
                delay_until = t + delay_ms / 1000.0;
            }
            push(&to_host, c, t > delay_until ? t : delay_until);
            if (c == '\n') {
                bline[blen] = 0;
                logline("B", bline);
                blen = 0;
                if (reset_after_line) {
                    logline("F", reset_after_line == 2 ? "the board resets (banner swallowed)" : "the board resets");
                    if (reset_after_line == 2)
                        swallow_line = 1;
                    reset_after_line = 0;
                    if (sim > 0)
                        kill(sim, SIGUSR1);
                    host_hold_until = t + 0.3;
                }
            } else if (c != '\r' && blen + 1 < sizeof bline) {
                bline[blen++] = (char)c;
            }
        }
        flush_queue(&to_board, board);
        flush_queue(&to_host, m);
    }
    unlink(link_path);
    close(keep);
    close(m);
    close(board);
    if (log_file)
        fclose(log_file);
    return 0;
}
