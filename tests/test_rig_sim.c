/* The firmware on a simulated Arduino (simavr), driven through libspincam's serial
 * module over a pty exactly like a real board, with the LED pin's edges measured in
 * CPU cycles: the waveform must be what STATUS reports, to the cycle. */
#include "rig_board.h"
#include "testutil.h"

#include <fcntl.h>
#include <math.h>
#include <poll.h>
#include <spincam/serial.h>
#include <termios.h>
#include <time.h>
#include <unistd.h>

#define F_CPU 16000000.0
#define MAX_EDGES 64

static rig_board board;

/* Edges of the LED pin in a fresh block; all must be made while the CPU sleeps. */
static int led_edges(rig_edge *led, int *complete)
{
    rig_edge all[MAX_EDGES];
    int n = rig_board_edges(&board, all, MAX_EDGES, 3.0, complete), m = 0;
    for (int i = 0; i < n; i++)
        if (all[i].pin == 1)
            led[m++] = all[i];
    return m;
}

/* Checks that every period and high time in the block is exactly what s says. */
static void check_waveform(const sc_serial_rig_state *s, const char *what)
{
    rig_edge e[MAX_EDGES];
    int complete;
    int n = led_edges(e, &complete);
    CHECK(complete && n >= 16, "%s: %d LED edges logged", what, n);
    int periods = 0, highs = 0, awake = 0;
    for (int i = 0; i + 1 < n; i++) {
        awake += !e[i].sleeping;
        if (e[i].level == e[i + 1].level)
            CHECK(0, "%s: two %s edges in a row", what, e[i].level ? "rising" : "falling");
        if (e[i].level == 1) {
            unsigned long long high = e[i + 1].cycle - e[i].cycle;
            CHECK(high == s->high_cycles, "%s: high for %llu cycles, STATUS says %lu", what, high, s->high_cycles);
            highs++;
        }
        if (i + 2 < n) {
            unsigned long long period = e[i + 2].cycle - e[i].cycle;
            CHECK(period == s->period_cycles, "%s: period %llu cycles, STATUS says %lu", what, period,
                  s->period_cycles);
            periods++;
        }
    }
    CHECK(awake == 0, "%s: %d edges made while the CPU was busy (their cycle is not exact)", what, awake);
    double measured = F_CPU / (double)(e[n - 1 - (n % 2 == 0)].cycle - e[0].cycle) * ((n - 1 - (n % 2 == 0)) / 2);
    fprintf(stderr, "%s: STATUS %.6f Hz duty %.6f (period %lu, high %lu cycles); edges: %d periods, %d highs, %.6f Hz\n",
            what, s->freq_hz, s->duty, s->period_cycles, s->high_cycles, periods, highs, measured);
    CHECK_NEAR(measured, s->freq_hz, 1e-9 * s->freq_hz, "frequency from the edges");
}

/* ---- the raw line, for what the rig module never sends ---- */

static int raw_open(const char *path)
{
    int fd = open(path, O_RDWR | O_NOCTTY);
    struct termios tio;
    if (fd >= 0 && tcgetattr(fd, &tio) == 0) {
        cfmakeraw(&tio);
        tcsetattr(fd, TCSANOW, &tio);
    }
    return fd;
}

static void raw_send(int fd, const char *s, size_t n)
{
    while (n) {
        ssize_t w = write(fd, s, n);
        if (w <= 0)
            return;
        s += w;
        n -= (size_t)w;
    }
}

/* What the board says until it has been quiet for quiet_ms: lines joined by '|'
 * (CR LF removed); returns the number of lines. */
static int raw_replies(int fd, char *out, size_t size, int quiet_ms)
{
    size_t n = 0;
    int lines = 0;
    out[0] = 0;
    for (;;) {
        struct pollfd p = {.fd = fd, .events = POLLIN};
        if (poll(&p, 1, quiet_ms) <= 0)
            break;
        char c;
        if (read(fd, &c, 1) != 1)
            break;
        if (c == '\r')
            continue;
        if (n + 2 >= size)
            break;
        if (c == '\n') {
            out[n++] = '|';
            lines++;
        } else {
            out[n++] = c;
        }
        out[n] = 0;
    }
    return lines;
}

/* The trigger pin's pulse (rise, fall) in a fresh edge block, and whether the LED rose
 * at the same cycle; 0 when found. */
static int trigger_pulse(unsigned long long *rise, unsigned long long *fall, int *with_led)
{
    rig_edge all[MAX_EDGES];
    int complete;
    int n = rig_board_edges(&board, all, MAX_EDGES, 4.0, &complete);
    *rise = *fall = 0;
    *with_led = 0;
    for (int i = 0; i < n; i++) {
        if (all[i].pin == 2 && all[i].level == 1 && !*rise)
            *rise = all[i].cycle;
        else if (all[i].pin == 2 && all[i].level == 0 && *rise && !*fall)
            *fall = all[i].cycle;
    }
    for (int i = 0; i < n; i++)
        if (all[i].pin == 1 && all[i].level == 1 && all[i].cycle == *rise)
            *with_led = 1;
    return *rise && *fall ? 0 : -1;
}

int main(int argc, char **argv)
{
    if (argc < 2) {
        fprintf(stderr, "usage: test_rig_sim FIRMWARE.elf\n");
        return 2;
    }
    if (rig_board_start(&board, argv[1], 40) != 0) {
        fprintf(stderr, "cannot start the simulated board\n");
        return 1;
    }
    sc_error err;
    sc_serial_rig_options opt = {.timeout_ms = 2000};
    sc_serial_rig *rig = NULL;
    sc_serial_rig_info info;
    CHECK(sc_serial_rig_open(board.link, &opt, &rig, &info, &err) == SC_OK, "open: %s", err.message);
    if (!rig) {
        rig_board_stop(&board);
        return test_report("test_rig_sim");
    }
    /* the bytes go through libserialport (tests/rig_ttyport.sh preloads the pty shim) */
    CHECK(strcmp(sc_serial_rig_driver(rig), "libserialport") == 0, "driver %s, want libserialport",
          sc_serial_rig_driver(rig));
    CHECK(info.protocol == 2 && info.f_cpu_hz == 16000000UL, "ID: '%s'", info.banner);
    CHECK(strcmp(info.mcu, "atmega328p") == 0, "ID mcu '%s'", info.mcu);

    /* state after reset: off, 1 kHz 50 % prepared */
    sc_serial_rig_state s;
    CHECK(sc_serial_rig_status(rig, &s, &err) == SC_OK, "STATUS: %s", err.message);
    CHECK(s.mode == SC_SERIAL_RIG_OFF && s.period_cycles == 16000 && s.high_cycles == 8000,
          "reset state: mode %d period %lu high %lu", s.mode, s.period_cycles, s.high_cycles);

    /* 96 kHz: not reachable, 16 MHz / 167 is the nearest */
    CHECK(sc_serial_rig_set(rig, 96000, 0.5, &s, &err) == SC_OK, "SET 96 kHz: %s", err.message);
    CHECK(sc_serial_rig_set_mode(rig, SC_SERIAL_RIG_SQUARE, 0, 0, &s, &err) == SC_OK, "MODE SQUARE: %s", err.message);
    CHECK(s.period_cycles == 167 && s.high_cycles == 84 && s.prescaler == 1, "96 kHz: period %lu high %lu /%u",
          s.period_cycles, s.high_cycles, s.prescaler);
    CHECK_NEAR(s.freq_hz, 95808.383233532934, 1e-6, "96 kHz achieved");
    check_waveform(&s, "96 kHz duty 0.5");

    /* 100 Hz needs the /8 prescaler; duty 0.25 */
    CHECK(sc_serial_rig_set(rig, 100, 0.25, &s, &err) == SC_OK, "SET 100 Hz: %s", err.message);
    CHECK(s.prescaler == 8 && s.period_cycles == 160000 && s.high_cycles == 40000, "100 Hz: /%u period %lu high %lu",
          s.prescaler, s.period_cycles, s.high_cycles);
    /* 100 Hz edges come 2.5 ms apart: 40 edges would take 0.2 s of board time; log 16 */
    check_waveform(&s, "100 Hz duty 0.25");

    /* a frequency with a duty that rounds: 12345.6 Hz at 0.1 */
    CHECK(sc_serial_rig_set(rig, 12345.6, 0.1, &s, &err) == SC_OK, "SET 12345.6 Hz: %s", err.message);
    CHECK(s.period_cycles == 1296 && s.high_cycles == 130, "12345.6 Hz: period %lu high %lu", s.period_cycles,
          s.high_cycles);
    check_waveform(&s, "12345.6 Hz duty 0.1");

    /* burst: 3 pulses every 10 periods at 10 kHz, trigger pulse with the first of each */
    CHECK(sc_serial_rig_set(rig, 10000, 0.3, &s, &err) == SC_OK, "SET 10 kHz: %s", err.message);
    CHECK(sc_serial_rig_set_mode(rig, SC_SERIAL_RIG_BURST, 3, 10, &s, &err) == SC_OK, "MODE BURST: %s", err.message);
    CHECK(s.mode == SC_SERIAL_RIG_BURST && s.burst_count == 3 && s.burst_every == 10, "burst state");
    {
        rig_edge all[MAX_EDGES];
        int complete;
        int n = rig_board_edges(&board, all, MAX_EDGES, 3.0, &complete);
        CHECK(complete && n == 40, "burst: %d edges", n);
        /* find a trigger rising edge: the LED rises at the same cycle */
        int t = -1;
        for (int i = 0; i < n && t < 0; i++)
            if (all[i].pin == 2 && all[i].level == 1)
                t = i;
        CHECK(t >= 0, "burst: no trigger pulse");
        if (t >= 0) {
            unsigned long long t0 = all[t].cycle;
            unsigned long long rises[8];
            int nr = 0, led_rise_at_t0 = 0, trig_fall_ok = 0;
            for (int i = 0; i < n; i++) {
                if (all[i].cycle < t0)
                    continue;
                if (all[i].pin == 1 && all[i].level == 1 && nr < 8)
                    rises[nr++] = all[i].cycle;
                if (all[i].pin == 1 && all[i].level == 1 && all[i].cycle == t0)
                    led_rise_at_t0 = 1;
                if (all[i].pin == 2 && all[i].level == 0 && all[i].cycle == t0 + s.high_cycles)
                    trig_fall_ok = 1;
                CHECK(all[i].sleeping, "burst: edge at %llu made while the CPU was busy", all[i].cycle);
            }
            CHECK(led_rise_at_t0, "burst: the trigger does not coincide with an LED pulse");
            CHECK(trig_fall_ok, "burst: the trigger pulse is not %lu cycles long", s.high_cycles);
            CHECK(nr >= 4, "burst: %d LED pulses after the trigger", nr);
            if (nr >= 4) {
                /* pulses 0,1,2 one period apart, then the next burst 10 periods after the first */
                CHECK(rises[1] - rises[0] == s.period_cycles && rises[2] - rises[1] == s.period_cycles,
                      "burst: pulses %llu, %llu cycles apart", rises[1] - rises[0], rises[2] - rises[1]);
                CHECK(rises[3] - rises[0] == 10 * s.period_cycles, "burst: bursts %llu cycles apart, want %lu",
                      rises[3] - rises[0], 10 * s.period_cycles);
            }
        }
    }

    /* OFF: no edge at all */
    CHECK(sc_serial_rig_set_mode(rig, SC_SERIAL_RIG_OFF, 0, 0, &s, &err) == SC_OK, "MODE OFF: %s", err.message);
    {
        rig_edge all[MAX_EDGES];
        int complete;
        int n = rig_board_edges(&board, all, MAX_EDGES, 0.3, &complete);
        CHECK(n == 0, "OFF: %d edges in 0.3 s", n);
    }

    /* refusals name the reason; the firmware names its range */
    char reply[SC_SERIAL_RIG_LINE_MAX];
    CHECK(sc_serial_rig_set(rig, 0.1, NAN, &s, &err) == SC_ERR_INVALID, "SET 0.1 Hz accepted");
    CHECK_CONTAINS(err.message, "frequency out of range: 0.238419..8000000 Hz");
    CHECK(sc_serial_rig_set(rig, 9e6, NAN, &s, &err) == SC_ERR_INVALID, "SET 9 MHz accepted");
    CHECK_CONTAINS(err.message, "0.238419..8000000 Hz");
    CHECK(sc_serial_rig_command(rig, "FLASH THE LEDS", reply, sizeof reply, &err) == SC_OK, "garbage: %s", err.message);
    CHECK_CONTAINS(reply, "ERR unknown command");
    CHECK(sc_serial_rig_command(rig, "SET FREQ abc", reply, sizeof reply, &err) == SC_OK, "bad number: %s",
          err.message);
    CHECK_CONTAINS(reply, "ERR FREQ needs a number");
    CHECK(sc_serial_rig_command(rig, "SET DUTY 1.5", reply, sizeof reply, &err) == SC_OK, "bad duty: %s", err.message);
    CHECK_CONTAINS(reply, "ERR duty out of range");
    CHECK(sc_serial_rig_command(rig, "\x01\x02 ID", reply, sizeof reply, &err) == SC_OK, "binary: %s", err.message);
    CHECK_CONTAINS(reply, "ERR unreadable bytes");
    /* after all that, the board still answers and the 1 kHz-default plan is untouched by refusals */
    CHECK(sc_serial_rig_status(rig, &s, &err) == SC_OK && s.mode == SC_SERIAL_RIG_OFF && s.period_cycles == 1600,
          "status after refusals: mode %d period %lu", s.mode, s.period_cycles);

    /* TRIGGER: the pulse on pin 10 rises with an LED period; by default it lasts the
     * LED's high time, TRIGGER 3 until the high time of the 3rd period ends. 20 Hz at
     * 0.25: the pulse cannot rise before the 37.5 ms low phase is over, time enough to
     * start the edge block after the reply. */
    CHECK(sc_serial_rig_set(rig, 20, 0.25, &s, &err) == SC_OK, "SET 20 Hz: %s", err.message);
    CHECK(sc_serial_rig_set_mode(rig, SC_SERIAL_RIG_SQUARE, 0, 0, &s, &err) == SC_OK, "MODE SQUARE: %s", err.message);
    CHECK(s.period_cycles == 800000 && s.high_cycles == 200000, "20 Hz: period %lu high %lu", s.period_cycles,
          s.high_cycles);
    {
        unsigned long long rise, fall;
        int with_led;
        CHECK(sc_serial_rig_trigger(rig, 1, &err) == SC_OK, "TRIGGER: %s", err.message);
        CHECK(trigger_pulse(&rise, &fall, &with_led) == 0, "TRIGGER: no pulse on pin 10");
        CHECK(with_led, "TRIGGER: the pulse does not rise with the LED");
        CHECK(fall - rise == 200000, "TRIGGER: pulse of %llu cycles, want the high time 200000", fall - rise);
        CHECK(sc_serial_rig_trigger(rig, 3, &err) == SC_OK, "TRIGGER 3: %s", err.message);
        CHECK(trigger_pulse(&rise, &fall, &with_led) == 0, "TRIGGER 3: no pulse on pin 10");
        CHECK(with_led, "TRIGGER 3: the pulse does not rise with the LED");
        /* the rise is the hardware's; the fall comes from the compare-match interrupt,
         * late by its entry (a few dozen cycles, never early) */
        CHECK(fall - rise >= 2 * 800000 + 200000 && fall - rise <= 2 * 800000 + 200000 + 100,
              "TRIGGER 3: pulse of %llu cycles, want 2 periods + high = 1800000 (+ up to 100)", fall - rise);
        fprintf(stderr, "trigger pulses: 200000 and %llu cycles\n", fall - rise);
        CHECK(sc_serial_rig_trigger(rig, 256, &err) == SC_ERR_INVALID, "TRIGGER 256 accepted");
        char answer[SC_SERIAL_RIG_LINE_MAX];
        CHECK(sc_serial_rig_command(rig, "TRIGGER 0", answer, sizeof answer, &err) == SC_OK, "TRIGGER 0: %s",
              err.message);
        CHECK_CONTAINS(answer, "ERR TRIGGER [periods 1..255]");
    }

    /* the line itself, raw: CR, LF and CR LF end a command (one reply each), a tag
     * comes back, an unreadable line is answered untagged, a receive overflow is
     * answered with an error line and the board reads the next command again */
    sc_serial_rig_close(rig);
    rig = NULL;
    {
        int fd = raw_open(board.link);
        CHECK(fd >= 0, "raw open of %s", board.link);
        char got[4096];
        raw_send(fd, "ID\r", 3);
        CHECK(raw_replies(fd, got, sizeof got, 200) == 1 && strcmp(got, "SPINCAM-RIG 2 atmega328p 16000000|") == 0,
              "CR: '%s'", got);
        raw_send(fd, "ID\r\n", 4);
        CHECK(raw_replies(fd, got, sizeof got, 200) == 1 && strcmp(got, "SPINCAM-RIG 2 atmega328p 16000000|") == 0,
              "CR LF: '%s'", got);
        raw_send(fd, "ID\n", 3);
        CHECK(raw_replies(fd, got, sizeof got, 200) == 1, "LF: '%s'", got);
        raw_send(fd, "status #4711\r\n", 14);
        CHECK(raw_replies(fd, got, sizeof got, 200) == 1 && strncmp(got, "OK MODE SQUARE ", 15) == 0 &&
                  strstr(got, " DONE 0 #4711|"),
              "tagged STATUS: '%s'", got);
        raw_send(fd, "\x01ID #7\n", 8);
        CHECK(raw_replies(fd, got, sizeof got, 200) == 1 &&
                  strcmp(got, "ERR unreadable bytes in command (wrong baud rate?)|") == 0,
              "unreadable, untagged: '%s'", got);
        /* 100 commands in one go: the board answers each with a 120-byte line, 12 times
         * longer than the command, so its 128-byte receive ring overflows */
        char burst[1200];
        size_t bl = 0;
        for (int i = 0; i < 100; i++)
            bl += (size_t)snprintf(burst + bl, sizeof burst - bl, "STATUS\n");
        raw_send(fd, burst, bl);
        int lines = raw_replies(fd, got, sizeof got, 500);
        CHECK(strstr(got, "ERR receive overflow: bytes were lost (send one command, then wait for its reply)|") != NULL,
              "no overflow error in %d replies", lines);
        CHECK(lines < 100, "%d replies to 100 commands after an overflow", lines);
        fprintf(stderr, "receive overflow: %d replies to 100 commands\n", lines);
        /* what is left of the lost lines ends at the host's line reset ("\n", as the rig
         * module sends before a retry); then the board reads commands again */
        raw_send(fd, "\n", 1);
        raw_replies(fd, got, sizeof got, 200);
        raw_send(fd, "ID #9\n", 6);
        CHECK(raw_replies(fd, got, sizeof got, 200) == 1 && strcmp(got, "SPINCAM-RIG 2 atmega328p 16000000 #9|") == 0,
              "after the overflow: '%s'", got);
        close(fd);
    }
    CHECK(sc_serial_rig_open(board.link, &opt, &rig, &info, &err) == SC_OK, "reopen: %s", err.message);
    if (!rig) {
        rig_board_stop(&board);
        return test_report("test_rig_sim");
    }

    /* a reset: the banner comes unasked, the state is the reset state again */
    CHECK(sc_serial_rig_set(rig, 5000, 0.5, &s, &err) == SC_OK, "SET 5 kHz: %s", err.message);
    rig_board_reset(&board);
    struct timespec ts = {0, 300 * 1000 * 1000};
    nanosleep(&ts, NULL);
    CHECK(sc_serial_rig_status(rig, &s, &err) == SC_OK, "STATUS after reset: %s", err.message);
    CHECK(sc_serial_rig_reset_seen(rig), "the reset banner was not noticed");
    CHECK(s.mode == SC_SERIAL_RIG_OFF && s.period_cycles == 16000, "after reset: mode %d period %lu", s.mode,
          s.period_cycles);

    sc_serial_rig_close(rig);
    rig_board_stop(&board);
    return test_report("test_rig_sim");
}
