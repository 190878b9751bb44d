/* The spincam-rig firmware's line protocol (spincam-rig(1)) on a serial port. */
#include <spincam/serial.h>

#include "rig_protocol.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <time.h>

struct sc_serial_rig {
    sc_serial_port *port;
    sc_serial_rig_options opt;
    unsigned long f_cpu_hz;
    int reset_seen;
    int tagged;             /* the firmware tags its replies (protocol 2): commands carry "#n" */
    unsigned long last_tag; /* the tag of the last command sent, 1..99999 */
    sc_serial_rig_stats stats;
};

static const char *const mode_names[] = {"OFF", "ON", "SQUARE", "BURST"};

const char *sc_serial_rig_mode_name(sc_serial_rig_mode mode)
{
    return (unsigned)mode < 4 ? mode_names[mode] : "?";
}

static int is_banner(const char *line)
{
    return strncmp(line, RIG_BANNER_PREFIX " ", strlen(RIG_BANNER_PREFIX) + 1) == 0;
}

/* A whole decimal number: digits only (no sign, fraction, exponent or blanks), at most
 * max. The rig prints its counters with put_uint, so anything else is not the protocol;
 * checking before converting keeps huge or fractional text from being truncated. */
static int parse_count(const char *text, unsigned long long max, unsigned long long *out)
{
    unsigned long long v = 0;
    if (!*text)
        return 0;
    for (const char *c = text; *c; c++) {
        if (*c < '0' || *c > '9')
            return 0;
        unsigned d = (unsigned)(*c - '0');
        if (v > (max - d) / 10)
            return 0;
        v = v * 10 + d;
    }
    *out = v;
    return 1;
}

sc_status sc_serial_rig_parse_banner(const char *line, sc_serial_rig_info *info, sc_error *err)
{
    sc_serial_rig_info tmp;
    memset(&tmp, 0, sizeof tmp);
    char copy[SC_SERIAL_RIG_LINE_MAX];
    snprintf(copy, sizeof copy, "%s", line);
    char *save = NULL;
    char *name = strtok_r(copy, " ", &save);
    char *proto = strtok_r(NULL, " ", &save);
    char *mcu = strtok_r(NULL, " ", &save);
    char *clock = strtok_r(NULL, " ", &save);
    unsigned long long protocol, f_cpu;
    if (!name || strcmp(name, RIG_BANNER_PREFIX) != 0 || !proto || !mcu || !clock || strtok_r(NULL, " ", &save) ||
        strlen(mcu) >= sizeof tmp.mcu || !parse_count(proto, 1000000, &protocol) ||
        !parse_count(clock, 1000000000000ULL, &f_cpu))
        return sc_error_set(err, SC_ERR_FORMAT, "not a spincam rig: it answered '%.80s' to ID", line);
    if (protocol != RIG_PROTOCOL_VERSION)
        return sc_error_set(err, SC_ERR_UNSUPPORTED,
                            "the rig speaks protocol %llu, this spincam speaks %d: flash the firmware of this spincam",
                            protocol, RIG_PROTOCOL_VERSION);
    if (f_cpu < 1000000ULL || f_cpu > 100000000ULL)
        return sc_error_set(err, SC_ERR_FORMAT, "the rig reports a CPU clock of %llu Hz (expected 1 to 100 MHz)",
                            f_cpu);
    tmp.protocol = (int)protocol;
    tmp.f_cpu_hz = (unsigned long)f_cpu;
    snprintf(tmp.mcu, sizeof tmp.mcu, "%s", mcu);
    snprintf(tmp.banner, sizeof tmp.banner, "%s", line);
    if (info)
        *info = tmp;
    return SC_OK;
}

static int key_is(const char *a, const char *b)
{
    return strcasecmp(a, b) == 0;
}

sc_status sc_serial_rig_parse_state(const char *line, unsigned long f_cpu_hz, sc_serial_rig_state *state,
                                    sc_error *err)
{
    sc_serial_rig_state s;
    memset(&s, 0, sizeof s);
    char copy[SC_SERIAL_RIG_LINE_MAX];
    snprintf(copy, sizeof copy, "%s", line);
    char *save = NULL;
    char *w = strtok_r(copy, " ", &save);
    if (!w || strcmp(w, "OK") != 0)
        return sc_error_set(err, SC_ERR_FORMAT, "expected a state line 'OK MODE ...', got '%.80s'", line);
    unsigned seen = 0;
    while ((w = strtok_r(NULL, " ", &save))) {
        char *v = strtok_r(NULL, " ", &save);
        if (!v)
            return sc_error_set(err, SC_ERR_FORMAT, "state line: '%s' has no value in '%.80s'", w, line);
        if (key_is(w, "MODE")) {
            int m = -1;
            for (int i = 0; i < 4; i++)
                if (strcmp(v, mode_names[i]) == 0)
                    m = i;
            if (m < 0)
                return sc_error_set(err, SC_ERR_FORMAT, "state line: unknown mode '%s'", v);
            s.mode = (sc_serial_rig_mode)m;
            seen |= 1;
            continue;
        }
        /* The fields and what the firmware (a 16-bit timer, prescaler 1..1024) can hold:
         * each is range-checked as text before it is converted. */
        unsigned long long count = 0;
        if (key_is(w, "FREQ") || key_is(w, "DUTY")) {
            char *end = NULL;
            double x = strtod(v, &end);
            int duty = key_is(w, "DUTY");
            if (*end || !isfinite(x) || x < 0 || x > (duty ? 1.0 : 1e9))
                return sc_error_set(err, SC_ERR_FORMAT, "state line: %s '%s' is not a number in [0, %s]", w, v,
                                    duty ? "1" : "1e9");
            if (duty)
                s.reported_duty = x, seen |= 4;
            else
                s.reported_freq_hz = x, seen |= 2;
            continue;
        }
        static const struct { const char *key; unsigned long long max; unsigned bit; } counts[] = {
            {"PRESCALER", 1024, 8}, {"TOP", 65535, 16}, {"OCR", 65535, 32},
            {"PERIOD", 1024ULL * 65536, 64}, {"HIGH", 1024ULL * 65536, 128},
            {"BURST", 65535, 0}, {"EVERY", 65535, 0}, {"DONE", 1, 0}};
        size_t k = 0;
        while (k < sizeof counts / sizeof counts[0] && !key_is(w, counts[k].key))
            k++;
        if (k == sizeof counts / sizeof counts[0])
            continue; /* other keys: a newer firmware may add fields; ignore them */
        if (!parse_count(v, counts[k].max, &count))
            return sc_error_set(err, SC_ERR_FORMAT, "state line: %s '%s' is not a whole number in [0, %llu]", w, v,
                                counts[k].max);
        seen |= counts[k].bit;
        switch (k) {
        case 0: s.prescaler = (unsigned)count; break;
        case 1: s.top = (unsigned)count; break;
        case 2: s.ocr = (unsigned)count; break;
        case 3: s.period_cycles = (unsigned long)count; break;
        case 4: s.high_cycles = (unsigned long)count; break;
        case 5: s.burst_count = (unsigned)count; break;
        case 6: s.burst_every = (unsigned)count; break;
        default: s.burst_done = count != 0; break;
        }
    }
    if (seen != 255)
        return sc_error_set(err, SC_ERR_FORMAT, "state line lacks MODE, FREQ, DUTY, PRESCALER, TOP, OCR, PERIOD or HIGH: '%.80s'",
                            line);
    if (s.prescaler == 0 || s.period_cycles != (unsigned long)s.prescaler * (s.top + 1UL) ||
        s.high_cycles != (unsigned long)s.prescaler * (s.ocr + 1UL) || s.high_cycles >= s.period_cycles)
        return sc_error_set(err, SC_ERR_FORMAT, "state line is inconsistent (PERIOD != PRESCALER*(TOP+1) or HIGH != PRESCALER*(OCR+1)): '%.80s'",
                            line);
    s.freq_hz = (double)f_cpu_hz / (double)s.period_cycles;
    s.duty = (double)s.high_cycles / (double)s.period_cycles;
    if (fabs(s.freq_hz - s.reported_freq_hz) > 1e-6 + 1e-9 * s.freq_hz || fabs(s.duty - s.reported_duty) > 1e-6)
        return sc_error_set(err, SC_ERR_FORMAT, "state line: FREQ %.6f / DUTY %.6f disagree with the timer (%.6f Hz, %.6f)",
                            s.reported_freq_hz, s.reported_duty, s.freq_hz, s.duty);
    if (state)
        *state = s;
    return SC_OK;
}

/* Splits a trailing " #n" tag off line (in place); returns n, or 0 for an untagged line. */
static unsigned long split_tag(char *line)
{
    char *hash = strrchr(line, '#');
    if (!hash || hash == line || hash[-1] != ' ' || !hash[1] || strlen(hash + 1) > RIG_TAG_DIGITS_MAX)
        return 0;
    unsigned long n = 0;
    for (const char *p = hash + 1; *p; p++) {
        if (*p < '0' || *p > '9')
            return 0;
        n = n * 10 + (unsigned long)(*p - '0');
    }
    hash[-1] = 0;
    return n;
}

/* How one try of an exchange ended, besides a reply. */
enum { TRY_REPLY, TRY_SILENT, TRY_GARBLED, TRY_UNREAD, TRY_LOST, TRY_NOISE };

/* Untagged: the first line that is not an unasked banner is the reply (what an old
 * firmware, or a raw command, gets). Tagged: the reply is the line carrying `tag`;
 * a line with another tag is a late reply to an earlier command and is dropped, an
 * untagged banner marks a reset, an untagged ERR says the board could not read a
 * line (ours, garbled on the way), any other line is noise and is dropped. */
static int read_reply(sc_serial_rig *rig, unsigned long tag, int want_banner, char *reply, size_t size,
                      sc_error *err)
{
    unsigned budget = rig->opt.timeout_ms;
    for (int lines = 0; lines < 16; lines++) {
        struct timespec t0, t1;
        clock_gettime(CLOCK_MONOTONIC, &t0);
        sc_status st = sc_serial_port_read_line(rig->port, reply, size, budget, err);
        clock_gettime(CLOCK_MONOTONIC, &t1);
        unsigned used = (unsigned)((t1.tv_sec - t0.tv_sec) * 1000 + (t1.tv_nsec - t0.tv_nsec) / 1000000);
        budget = used < budget ? budget - used : 1;
        if (st == SC_ERR_FORMAT)
            return TRY_GARBLED;
        if (st != SC_OK)
            return sc_serial_port_lost(rig->port) ? TRY_LOST : TRY_SILENT;
        if (!reply[0])
            continue;
        unsigned long got = split_tag(reply);
        if (!tag) {
            if (is_banner(reply) && !want_banner) {
                rig->reset_seen = 1;
                continue;
            }
            return TRY_REPLY;
        }
        if (got == tag)
            return TRY_REPLY;
        if (got) {
            rig->stats.stale++;
        } else if (is_banner(reply)) {
            rig->reset_seen = 1;
        } else if (strncmp(reply, "ERR", 3) == 0) {
            sc_error_set(err, SC_ERR_FORMAT, "%s: the rig could not read the command: %s",
                         sc_serial_port_name(rig->port), reply[3] ? reply + 4 : "no reason given");
            return TRY_UNREAD;
        } else {
            rig->stats.noise++;
        }
    }
    sc_error_set(err, SC_ERR_FORMAT, "%s: the device keeps sending lines that answer nothing",
                 sc_serial_port_name(rig->port));
    return TRY_NOISE;
}

/* Ends any partial line the board holds (a "\n": it answers untagged if it held
 * bytes), then drops what is in flight. Late replies that still come are told apart
 * by their tags. */
static void resync(sc_serial_rig *rig)
{
    sc_serial_port_write_line(rig->port, "", rig->opt.timeout_ms, NULL);
    sc_serial_port_discard(rig->port, 50, rig->opt.timeout_ms);
}

/* One command, one reply: tried up to opt.attempts times; before each retry the line
 * is resynchronised. A garbled reply or a command the board could not read is retried
 * like a silent one; only a port that is gone ends at once. */
static sc_status exchange_tagged(sc_serial_rig *rig, const char *line, int tagged, int want_banner, char *reply,
                                 size_t size, sc_error *err)
{
    int how = TRY_SILENT;
    unsigned attempt;
    for (attempt = 0; attempt < rig->opt.attempts; attempt++) {
        if (attempt > 0) {
            rig->stats.retries++;
            resync(rig);
        }
        char out[SC_SERIAL_RIG_LINE_MAX + 16];
        unsigned long tag = 0;
        if (tagged) {
            rig->last_tag = rig->last_tag % 99999 + 1;
            tag = rig->last_tag;
            snprintf(out, sizeof out, "%s #%lu", line, tag);
        } else {
            snprintf(out, sizeof out, "%s", line);
        }
        sc_status st = sc_serial_port_write_line(rig->port, out, rig->opt.timeout_ms, err);
        if (st != SC_OK) {
            sc_error_prefix(err, "'%s'", line);
            return st;
        }
        how = read_reply(rig, tag, want_banner, reply, size, err);
        if (how == TRY_REPLY)
            return SC_OK;
        if (how == TRY_LOST)
            break;
        if (how == TRY_GARBLED)
            rig->stats.garbled++;
        else if (how == TRY_SILENT)
            rig->stats.timeouts++;
        if (!tagged && how == TRY_GARBLED) {
            /* without tags nothing tells a retry's reply from this one: stop here */
            sc_serial_port_discard(rig->port, 50, 500);
            attempt++;
            break;
        }
    }
    if (how != TRY_LOST && attempt > 1)
        sc_error_prefix(err, "'%s': no usable reply in %u tries; last", line, attempt);
    else
        sc_error_prefix(err, "'%s'", line);
    return how == TRY_SILENT || how == TRY_LOST ? SC_ERR_IO : SC_ERR_FORMAT;
}

static sc_status exchange(sc_serial_rig *rig, const char *line, int want_banner, char *reply, size_t size,
                          sc_error *err)
{
    return exchange_tagged(rig, line, rig->tagged, want_banner, reply, size, err);
}

sc_status sc_serial_rig_command(sc_serial_rig *rig, const char *line, char *reply, size_t size, sc_error *err)
{
    return exchange_tagged(rig, line, 0, !strcasecmp(line, "ID"), reply, size, err);
}

static sc_status refused(sc_serial_rig *rig, const char *cmd, const char *reply, sc_error *err)
{
    if (strncmp(reply, "ERR", 3) == 0)
        return sc_error_set(err, SC_ERR_INVALID, "%s: the rig refused '%s': %s", sc_serial_port_name(rig->port),
                            cmd, reply[3] ? reply + 4 : "no reason given");
    return SC_OK;
}

static sc_status state_command(sc_serial_rig *rig, const char *cmd, sc_serial_rig_state *state, sc_error *err)
{
    char reply[SC_SERIAL_RIG_LINE_MAX];
    sc_status st = exchange(rig, cmd, 0, reply, sizeof reply, err);
    if (st != SC_OK)
        return st;
    if ((st = refused(rig, cmd, reply, err)) != SC_OK)
        return st;
    st = sc_serial_rig_parse_state(reply, rig->f_cpu_hz, state, err);
    if (st != SC_OK)
        sc_error_prefix(err, "%s: '%s'", sc_serial_port_name(rig->port), cmd);
    return st;
}

sc_status sc_serial_rig_identify(sc_serial_rig *rig, sc_serial_rig_info *info, sc_error *err)
{
    char reply[SC_SERIAL_RIG_LINE_MAX];
    sc_status st = exchange(rig, "ID", 1, reply, sizeof reply, err);
    if (st != SC_OK)
        return st;
    sc_serial_rig_info tmp;
    if ((st = sc_serial_rig_parse_banner(reply, &tmp, err)) != SC_OK) {
        sc_error_prefix(err, "%s", sc_serial_port_name(rig->port));
        return st;
    }
    rig->f_cpu_hz = tmp.f_cpu_hz;
    if (info)
        *info = tmp;
    return SC_OK;
}

sc_status sc_serial_rig_open(const char *path, const sc_serial_rig_options *opt, sc_serial_rig **out,
                             sc_serial_rig_info *info, sc_error *err)
{
    *out = NULL;
    sc_serial_rig *rig = calloc(1, sizeof *rig);
    if (!rig)
        return sc_error_set(err, SC_ERR_NOMEM, "out of memory opening %s", path);
    if (opt)
        rig->opt = *opt;
    if (!rig->opt.baud)
        rig->opt.baud = SC_SERIAL_RIG_BAUD;
    if (!rig->opt.timeout_ms)
        rig->opt.timeout_ms = 1000;
    if (!rig->opt.boot_ms)
        rig->opt.boot_ms = SC_SERIAL_RIG_BOOT_MS;
    if (!rig->opt.attempts)
        rig->opt.attempts = 3;
    sc_status st = sc_serial_port_open(path, rig->opt.baud, &rig->port, err);
    if (st != SC_OK) {
        free(rig);
        return st;
    }
    /* A real Uno reboots when the port opens and answers nothing for ~1.6 s, then
     * prints its banner; a board that does not reboot answers ID at once. Ask
     * (untagged: any firmware version answers) with the reply patience until the boot
     * wait, which does not depend on that patience, is over. */
    sc_serial_rig_options saved = rig->opt;
    unsigned boot_tries = 1 + (rig->opt.boot_ms + rig->opt.timeout_ms - 1) / rig->opt.timeout_ms;
    rig->opt.attempts = boot_tries > rig->opt.attempts ? boot_tries : rig->opt.attempts;
    st = sc_serial_rig_identify(rig, info, err);
    if (st == SC_ERR_FORMAT) {
        /* a banner cut in two by the input flush at open, or a noise line: ask once
         * more before calling the device something else */
        resync(rig);
        rig->opt.attempts = saved.attempts;
        st = sc_serial_rig_identify(rig, info, err);
    }
    rig->opt = saved;
    if (st == SC_OK) {
        /* one tagged ID: every banner before its reply (the boot banner, answers to
         * the IDs sent while booting) is behind us, so a later banner is a reset */
        char reply[SC_SERIAL_RIG_LINE_MAX];
        rig->tagged = 1;
        st = exchange(rig, "ID", 1, reply, sizeof reply, err);
    }
    if (st != SC_OK) {
        sc_serial_rig_close(rig);
        return st;
    }
    rig->reset_seen = 0;
    memset(&rig->stats, 0, sizeof rig->stats);
    *out = rig;
    return SC_OK;
}

void sc_serial_rig_close(sc_serial_rig *rig)
{
    if (!rig)
        return;
    sc_serial_port_close(rig->port);
    free(rig);
}

sc_status sc_serial_rig_set(sc_serial_rig *rig, double freq_hz, double duty, sc_serial_rig_state *state,
                            sc_error *err)
{
    char cmd[96] = "SET";
    size_t n = 3;
    if (!isnan(freq_hz)) {
        if (!isfinite(freq_hz) || freq_hz <= 0 || freq_hz >= 1e8)
            return sc_error_set(err, SC_ERR_INVALID, "frequency %g Hz: must be positive and below 100 MHz", freq_hz);
        n += (size_t)snprintf(cmd + n, sizeof cmd - n, " FREQ %.6f", freq_hz);
    }
    if (!isnan(duty)) {
        if (!isfinite(duty) || duty <= 0 || duty >= 1)
            return sc_error_set(err, SC_ERR_INVALID, "duty %g: must be in (0,1)", duty);
        snprintf(cmd + n, sizeof cmd - n, " DUTY %.6f", duty);
    }
    return state_command(rig, cmd, state, err);
}

sc_status sc_serial_rig_set_mode(sc_serial_rig *rig, sc_serial_rig_mode mode, unsigned count, unsigned every,
                             sc_serial_rig_state *state, sc_error *err)
{
    char cmd[64];
    if (mode == SC_SERIAL_RIG_BURST) {
        if (every)
            snprintf(cmd, sizeof cmd, "MODE BURST %u %u", count, every);
        else
            snprintf(cmd, sizeof cmd, "MODE BURST %u", count);
    } else {
        snprintf(cmd, sizeof cmd, "MODE %s", sc_serial_rig_mode_name(mode));
    }
    return state_command(rig, cmd, state, err);
}

sc_status sc_serial_rig_status(sc_serial_rig *rig, sc_serial_rig_state *state, sc_error *err)
{
    return state_command(rig, "STATUS", state, err);
}

sc_status sc_serial_rig_trigger(sc_serial_rig *rig, unsigned periods, sc_error *err)
{
    char reply[SC_SERIAL_RIG_LINE_MAX], cmd[32] = "TRIGGER";
    if (periods > 255)
        return sc_error_set(err, SC_ERR_INVALID, "trigger pulse of %u periods: at most 255", periods);
    if (periods > 1)
        snprintf(cmd, sizeof cmd, "TRIGGER %u", periods);
    sc_status st = exchange(rig, cmd, 0, reply, sizeof reply, err);
    if (st != SC_OK)
        return st;
    if ((st = refused(rig, cmd, reply, err)) != SC_OK)
        return st;
    if (strcmp(reply, "OK TRIGGER") != 0)
        return sc_error_set(err, SC_ERR_FORMAT, "%s: 'TRIGGER': unexpected reply '%.80s'",
                            sc_serial_port_name(rig->port), reply);
    return SC_OK;
}

void sc_serial_rig_get_stats(const sc_serial_rig *rig, sc_serial_rig_stats *stats)
{
    *stats = rig->stats;
}

unsigned long sc_serial_rig_f_cpu(const sc_serial_rig *rig)
{
    return rig->f_cpu_hz;
}

int sc_serial_rig_lost(const sc_serial_rig *rig)
{
    return sc_serial_port_lost(rig->port);
}

int sc_serial_rig_reset_seen(sc_serial_rig *rig)
{
    int r = rig->reset_seen;
    rig->reset_seen = 0;
    return r;
}

const char *sc_serial_rig_driver(const sc_serial_rig *rig)
{
    return sc_serial_port_driver(rig->port);
}
