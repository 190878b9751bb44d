/* A simulated Arduino Uno for the rig tests: runs the firmware ELF in simavr, bridges
 * UART0 to a pseudo-terminal (so a host program opens it exactly like a USB serial
 * port), paces simulated time to real time and logs the LED (PB1) and trigger (PB2)
 * pin edges in CPU cycles.
 *
 *   rig_sim FIRMWARE.elf --link PATH [--edges FILE] [--block N] [--speed X]
 *
 * --link PATH   a symlink to the pty slave, created once the board runs (removed at exit)
 * --edges FILE  edge log: the k-th SIGUSR2 (counted from 1) logs the next N pin edges:
 *                 "B k CYCLE"                      block k starts at CYCLE
 *                 "E k CYCLE PIN VALUE SLEEPING"   an edge (PIN 1 = LED, 2 = trigger)
 *                 "X k"                            block k is complete
 *               An edge made in a simulation step that began with the CPU asleep has
 *               SLEEPING = 1; its CYCLE is then the timer event's cycle + 1 (simavr's
 *               sleep step), the same offset for every such edge, so differences are
 *               exact. An edge made after an instruction ran is late by up to that
 *               instruction's length.
 * --speed X     simulated seconds per real second (default 1: a real board's pace)
 * SIGUSR1 resets the AVR (as a DTR pulse would); SIGUSR2 starts an edge block;
 * SIGTERM/SIGINT end it. */
#include <errno.h>
#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <termios.h>
#include <time.h>
#include <unistd.h>

#include <simavr/avr_ioport.h>
#include <simavr/avr_uart.h>
#include <simavr/sim_avr.h>
#include <simavr/sim_elf.h>

#define F_CPU 16000000.0
/* 10 bits (start, 8 data, stop) at 117647 baud, the firmware's real rate */
#define CYCLES_PER_BYTE 1360
#define OUT_MAX 4096

static volatile sig_atomic_t stop_requested, reset_requested, block_requested;

typedef struct bridge {
    avr_t *avr;
    int master;
    avr_irq_t *uart_in;
    FILE *edges;
    long block;            /* edges still to log in the current block */
    long block_size;
    long blocks;           /* edge blocks started so far (SIGUSR2 count) */
    int asleep;            /* the CPU slept at the start of this avr_run step, so no
                              instruction delayed the timer events it processes */
    unsigned char out[OUT_MAX];
    size_t out_len;
    avr_cycle_count_t next_rx;
} bridge;

static void on_signal(int sig)
{
    if (sig == SIGUSR1)
        reset_requested = 1;
    else if (sig == SIGUSR2)
        block_requested++;
    else
        stop_requested = 1;
}

static void uart_out(struct avr_irq_t *irq, uint32_t value, void *param)
{
    (void)irq;
    bridge *b = param;
    if (b->out_len < OUT_MAX)
        b->out[b->out_len++] = (unsigned char)value;
}

typedef struct pin_watch {
    bridge *b;
    unsigned pin;
} pin_watch;

static void pin_edge(struct avr_irq_t *irq, uint32_t value, void *param)
{
    const pin_watch *w = param;
    bridge *b = w->b;
    if (!b->edges || b->block <= 0 || (irq->value != 0) == (value != 0))
        return;
    fprintf(b->edges, "E %ld %llu %u %u %d\n", b->blocks, (unsigned long long)b->avr->cycle, w->pin,
            value ? 1u : 0u, b->asleep);
    if (--b->block == 0) {
        fprintf(b->edges, "X %ld\n", b->blocks);
        fflush(b->edges);
    }
}

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + ts.tv_nsec * 1e-9;
}

static void flush_out(bridge *b)
{
    size_t done = 0;
    while (done < b->out_len) {
        ssize_t n = write(b->master, b->out + done, b->out_len - done);
        if (n <= 0)
            break; /* nobody reads the pty: a real UART would drop the bytes too */
        done += (size_t)n;
    }
    b->out_len = 0;
}

/* Delivers at most one host byte per byte time, as the wire would. */
static void feed_in(bridge *b)
{
    if (b->avr->cycle < b->next_rx)
        return;
    unsigned char c;
    ssize_t n = read(b->master, &c, 1);
    if (n != 1)
        return;
    avr_raise_irq(b->uart_in, c);
    b->next_rx = b->avr->cycle + CYCLES_PER_BYTE;
}

static void start_block(bridge *b)
{
    if (!b->edges)
        return;
    if (b->block > 0)
        fprintf(b->edges, "X %ld\n", b->blocks); /* the previous block ends short */
    b->blocks++;
    fprintf(b->edges, "B %ld %llu\n", b->blocks, (unsigned long long)b->avr->cycle);
    fflush(b->edges);
    b->block = b->block_size;
}

int main(int argc, char **argv)
{
    const char *elf = NULL, *link_path = NULL, *edges_path = NULL;
    double speed = 1.0;
    long block_size = 64;
    for (int i = 1; i < argc; i++) {
        if (strcmp(argv[i], "--link") == 0 && i + 1 < argc)
            link_path = argv[++i];
        else if (strcmp(argv[i], "--edges") == 0 && i + 1 < argc)
            edges_path = argv[++i];
        else if (strcmp(argv[i], "--block") == 0 && i + 1 < argc)
            block_size = atol(argv[++i]);
        else if (strcmp(argv[i], "--speed") == 0 && i + 1 < argc)
            speed = atof(argv[++i]);
        else if (argv[i][0] != '-' && !elf)
            elf = argv[i];
        else {
            fprintf(stderr, "usage: rig_sim FIRMWARE.elf --link PATH [--edges FILE] [--block N] [--speed X]\n");
            return 2;
        }
    }
    if (!elf || !link_path || speed <= 0 || block_size < 1) {
        fprintf(stderr, "usage: rig_sim FIRMWARE.elf --link PATH [--edges FILE] [--block N] [--speed X]\n");
        return 2;
    }

    elf_firmware_t fw;
    memset(&fw, 0, sizeof fw);
    if (elf_read_firmware(elf, &fw) != 0) {
        fprintf(stderr, "rig_sim: %s: cannot read the firmware ELF\n", elf);
        return 1;
    }
    avr_t *avr = avr_make_mcu_by_name("atmega328p");
    if (!avr) {
        fprintf(stderr, "rig_sim: this simavr has no atmega328p\n");
        return 1;
    }
    avr_init(avr);
    avr->log = LOG_NONE;
    fw.frequency = (uint32_t)F_CPU;
    avr_load_firmware(avr, &fw);

    bridge b;
    memset(&b, 0, sizeof b);
    b.avr = avr;
    b.block_size = block_size;
    b.master = posix_openpt(O_RDWR | O_NOCTTY);
    if (b.master < 0 || grantpt(b.master) != 0 || unlockpt(b.master) != 0) {
        fprintf(stderr, "rig_sim: cannot create a pseudo-terminal: %s\n", strerror(errno));
        return 1;
    }
    struct termios tio;
    if (tcgetattr(b.master, &tio) == 0) {
        cfmakeraw(&tio);
        tcsetattr(b.master, TCSANOW, &tio);
    }
    fcntl(b.master, F_SETFL, fcntl(b.master, F_GETFL) | O_NONBLOCK);
    const char *slave = ptsname(b.master);
    if (edges_path) {
        b.edges = fopen(edges_path, "w");
        if (!b.edges) {
            fprintf(stderr, "rig_sim: %s: %s\n", edges_path, strerror(errno));
            return 1;
        }
    }

    b.uart_in = avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_INPUT);
    avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUTPUT), uart_out, &b);
    pin_watch led = {&b, 1}, trigger = {&b, 2};
    avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_IOPORT_GETIRQ('B'), 1), pin_edge, &led);
    avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_IOPORT_GETIRQ('B'), 2), pin_edge, &trigger);

    struct sigaction sa;
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = on_signal;
    sigaction(SIGTERM, &sa, NULL);
    sigaction(SIGINT, &sa, NULL);
    sigaction(SIGUSR1, &sa, NULL);
    sigaction(SIGUSR2, &sa, NULL);
    sigaction(SIGHUP, &sa, NULL);

    /* Keep one slave descriptor open so the master never sees a hang-up while the
     * host closes and reopens the port between commands. */
    int keep = open(slave, O_RDWR | O_NOCTTY);
    unlink(link_path);
    if (symlink(slave, link_path) != 0) {
        fprintf(stderr, "rig_sim: %s: %s\n", link_path, strerror(errno));
        return 1;
    }
    double t0 = now_s();
    avr_cycle_count_t c0 = avr->cycle;
    int rc = 0;
    while (!stop_requested) {
        if (reset_requested) {
            reset_requested = 0;
            avr_reset(avr);
            c0 = avr->cycle;
            t0 = now_s();
        }
        while (block_requested > 0) {
            block_requested--;
            start_block(&b);
        }
        /* run 100 us of AVR time, then serve the pty */
        avr_cycle_count_t until = avr->cycle + 1600;
        while (avr->cycle < until) {
            b.asleep = avr->state == cpu_Sleeping;
            int state = avr_run(avr);
            if (state == cpu_Done || state == cpu_Crashed) {
                fprintf(stderr, "rig_sim: the AVR stopped (state %d) at cycle %llu\n", state,
                        (unsigned long long)avr->cycle);
                rc = 1;
                stop_requested = 1;
                break;
            }
        }
        flush_out(&b);
        feed_in(&b);
        double ahead = (double)(avr->cycle - c0) / F_CPU / speed - (now_s() - t0);
        if (ahead > 0.002) {
            struct pollfd p = {.fd = b.master, .events = POLLIN};
            poll(&p, 1, (int)(ahead * 1000));
        }
    }
    if (b.edges)
        fclose(b.edges);
    unlink(link_path);
    close(keep);
    close(b.master);
    return rc;
}
