/* A fake serial device on a pty for the rig's bad cases:
 *   rig_fake --link PATH (--junk | --silent | --text)
 * --junk answers every line with bytes that are not text (what a device at another
 * baud rate looks like), --silent never answers, --text answers a line of text that
 * is not the rig protocol. Runs until SIGTERM. */
#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <termios.h>
#include <unistd.h>

static volatile sig_atomic_t stop;

static void on_term(int sig)
{
    (void)sig;
    stop = 1;
}

int main(int argc, char **argv)
{
    const char *link_path = NULL, *mode = NULL;
    for (int i = 1; i < argc; i++) {
        if (strcmp(argv[i], "--link") == 0 && i + 1 < argc)
            link_path = argv[++i];
        else
            mode = argv[i];
    }
    if (!link_path || !mode) {
        fprintf(stderr, "usage: rig_fake --link PATH (--junk | --silent | --text)\n");
        return 2;
    }
    int m = posix_openpt(O_RDWR | O_NOCTTY);
    if (m < 0 || grantpt(m) || unlockpt(m))
        return 1;
    struct termios tio;
    tcgetattr(m, &tio);
    cfmakeraw(&tio);
    tcsetattr(m, TCSANOW, &tio);
    int keep = open(ptsname(m), O_RDWR | O_NOCTTY);
    signal(SIGTERM, on_term);
    unlink(link_path);
    if (symlink(ptsname(m), link_path) != 0)
        return 1;
    static const unsigned char junk[] = {0xf0, 0x0f, 0x80, 0xfe, 0x13, 0xe0, 0x99, '\n', 0xc3, 0xff, '\n'};
    while (!stop) {
        struct pollfd p = {.fd = m, .events = POLLIN};
        if (poll(&p, 1, 100) <= 0)
            continue;
        char buf[256];
        ssize_t n = read(m, buf, sizeof buf);
        for (ssize_t i = 0; i < n; i++) {
            if (buf[i] != '\n')
                continue;
            if (strcmp(mode, "--junk") == 0 && write(m, junk, sizeof junk) < 0)
                stop = 1;
            else if (strcmp(mode, "--text") == 0 && write(m, "HELLO FROM A MODEM\r\n", 20) < 0)
                stop = 1;
        }
    }
    unlink(link_path);
    close(keep);
    return 0;
}
