/* One step of the rig sweep (see cmd_rig_sweep_step.h). */
#include "cli.h"
#include "cmd_rig_sweep_step.h"
#include "rig_child.h"

#include <dirent.h>
#include <errno.h>
#include <limits.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include <spincam/fileio.h>

#define CMD "rig sweep"

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + ts.tv_nsec * 1e-9;
}

/* Appends text to out as one single-quoted shell word. */
static int shell_word(const char *text, char *out, size_t size, size_t *n)
{
    if (*n + 1 >= size)
        return -1;
    out[(*n)++] = '\'';
    for (const char *p = text; *p; p++) {
        const char *piece = *p == '\'' ? "'\\''" : NULL;
        size_t l = piece ? 4 : 1;
        if (*n + l + 1 >= size)
            return -1;
        if (piece)
            memcpy(out + *n, piece, l);
        else
            out[*n] = *p;
        *n += l;
    }
    if (*n + 1 >= size)
        return -1;
    out[(*n)++] = '\'';
    return 0;
}

/* Copies template into out with {freq} {achieved} {duty} {period} {step} {out} replaced
 * by single-quoted shell words (a frame path with a space or a quote stays one word). */
static int expand(const char *tmpl, const sc_rigsweep_row *row, size_t step, const char *frame, char *out, size_t size)
{
    size_t n = 0;
    for (const char *p = tmpl; *p;) {
        char val[PATH_MAX + 32];
        const char *close = *p == '{' ? strchr(p, '}') : NULL;
        size_t klen = close ? (size_t)(close - p - 1) : 0;
        val[0] = 0;
        int known = 1;
        if (close && klen == 4 && !strncmp(p + 1, "freq", 4))
            snprintf(val, sizeof val, "%.6f", row->commanded_hz);
        else if (close && klen == 8 && !strncmp(p + 1, "achieved", 8))
            snprintf(val, sizeof val, "%.6f", row->achieved_hz);
        else if (close && klen == 4 && !strncmp(p + 1, "duty", 4))
            snprintf(val, sizeof val, "%.6f", row->duty);
        else if (close && klen == 6 && !strncmp(p + 1, "period", 6))
            snprintf(val, sizeof val, "%lu", row->period_cycles);
        else if (close && klen == 4 && !strncmp(p + 1, "step", 4))
            snprintf(val, sizeof val, "%zu", step);
        else if (close && klen == 3 && !strncmp(p + 1, "out", 3))
            snprintf(val, sizeof val, "%s", frame);
        else
            known = 0;
        if (known) {
            if (shell_word(val, out, size, &n) != 0)
                return -1;
            p = close + 1;
        } else {
            if (n + 1 >= size)
                return -1;
            out[n++] = *p++;
        }
    }
    out[n] = 0;
    return 0;
}

/* Newest *.tif / *.tiff in dir modified after `after` (0 if none), into path. */
static double newest_tiff(const char *dir, double after, char *path, size_t size)
{
    DIR *d = opendir(dir);
    if (!d)
        return -1;
    double best = 0;
    struct dirent *e;
    while ((e = readdir(d))) {
        size_t l = strlen(e->d_name);
        if (!((l > 4 && !strcasecmp(e->d_name + l - 4, ".tif")) || (l > 5 && !strcasecmp(e->d_name + l - 5, ".tiff"))))
            continue;
        char full[PATH_MAX];
        snprintf(full, sizeof full, "%s/%s", dir, e->d_name);
        struct stat st;
        if (stat(full, &st) != 0 || !S_ISREG(st.st_mode))
            continue;
        double t = st.st_mtim.tv_sec + st.st_mtim.tv_nsec * 1e-9;
        if (t > after && t > best) {
            best = t;
            snprintf(path, size, "%s", full);
        }
    }
    closedir(d);
    return best;
}


/* Waits for a TIFF newer than `since` whose size has stopped changing. */
static int watch_frame(const sweep_opts *o, double since, char *frame, size_t size, char *why, size_t why_size)
{
    double end = now_s() + o->step_timeout_s;
    off_t last = -1;
    while (now_s() < end && !rig_sweep_signal) {
        double t = newest_tiff(o->watch, since, frame, size);
        if (t < 0) {
            snprintf(why, why_size, "%s: cannot read the directory: %s", o->watch, strerror(errno));
            return -1;
        }
        struct stat st;
        if (t > 0 && stat(frame, &st) == 0) {
            if (st.st_size > 0 && st.st_size == last)
                return 0;
            last = st.st_size;
        }
        struct timespec ts = {0, 100 * 1000 * 1000};
        nanosleep(&ts, NULL);
    }
    if (rig_sweep_signal)
        snprintf(why, why_size, "interrupted");
    else
        snprintf(why, why_size, "%s: no new TIFF within %g s", o->watch, o->step_timeout_s);
    return -1;
}

/* Runs `spincam flicker` on frame and takes the LED's numbers from its report (which
 * source is the LED: spincam/rigsweep.h). */
static int analyse(const sweep_opts *o, const char *self, const char *frame, const char *json_tmp,
                   sc_rigsweep *sweep, sc_rigsweep_row *row, char *why, size_t why_size)
{
    /* execv wants char *const[]: the strings are copied into one writable buffer */
    static char buf[8 * PATH_MAX];
    const char *args[20];
    int n = 0;
    args[n++] = self;
    args[n++] = "flicker";
    args[n++] = frame;
    args[n++] = o->psf ? "--psf" : "--calib";
    args[n++] = o->psf ? o->psf : o->calib;
    args[n++] = "--exposure";
    args[n++] = o->exposure;
    args[n++] = "--rpm";
    args[n++] = o->rpm;
    args[n++] = "--direction";
    args[n++] = o->direction;
    if (o->start_angle) {
        /* A triggered rig knows where the grating is when the exposure starts; a square
         * wave that is dark at the window's ends cannot show it. */
        args[n++] = "--start-angle";
        args[n++] = o->start_angle;
    }
    if (o->max_memory) {
        args[n++] = "--max-memory";
        args[n++] = o->max_memory;
    }
    args[n++] = "-q"; /* the report is read from the JSON */
    args[n++] = "--json";
    args[n++] = json_tmp;
    char *argv[sizeof args / sizeof args[0]];
    size_t used = 0;
    for (int i = 0; i < n; i++) {
        size_t l = strlen(args[i]) + 1;
        if (used + l > sizeof buf) {
            snprintf(why, why_size, "file names too long for the flicker command");
            return -1;
        }
        memcpy(buf + used, args[i], l);
        argv[i] = buf + used;
        used += l;
    }
    argv[n] = NULL;
    unlink(json_tmp);
    int rc = rig_child_run(argv, o->step_timeout_s, &rig_sweep_signal, NULL, NULL, why, why_size);
    if (rc != 0) {
        if (rc > 0)
            snprintf(why, why_size, "'spincam flicker %s' failed (exit status %d)", frame, rc);
        if (rc == -2)
            snprintf(why, why_size, "interrupted");
        unlink(json_tmp);
        return -1;
    }
    char *text = NULL;
    size_t size = 0;
    sc_error err;
    sc_status st = sc_file_read_all(json_tmp, 16 << 20, &text, &size, &err);
    unlink(json_tmp);
    if (st != SC_OK) {
        snprintf(why, why_size, "flicker report: %s", err.message);
        return -1;
    }
    st = sc_rigsweep_take_flicker(sweep, text, frame, row, &err);
    free(text);
    if (st != SC_OK) {
        snprintf(why, why_size, "%s", err.message);
        return -1;
    }
    return 0;
}

/* ---- the rig ---- */



int rig_open(const sweep_opts *o, sweep_rig *r, sc_error *err)
{
    sc_serial_rig_info info;
    if (sc_serial_rig_open(o->conn.port, &o->conn.opt, &r->rig, &info, err) != SC_OK)
        return -1;
    r->f_cpu = (double)info.f_cpu_hz;
    r->clock_hz = isnan(o->clock_hz) ? r->f_cpu : o->clock_hz;
    return 0;
}



static int rig_failure(const sweep_rig *r)
{
    return sc_serial_rig_lost(r->rig) ? RIG_LOST : RIG_FAILED;
}

/* Sets the LED for row->commanded_hz (MODE SQUARE) and checks every answer: SET must
 * give the timer plan for the commanded frequency, MODE must keep that plan (a board
 * that reset between the two is back at its 1 kHz default) and no banner may come in
 * between. Fills the achieved fields with the board's real clock. */
static int set_led(sweep_rig *r, const sweep_opts *o, sc_rigsweep_row *row, char *why, size_t why_size)
{
    sc_error err;
    sc_serial_rig_state s1, s2;
    /* the firmware counts its own clock: ask for the frequency that its clock makes real */
    double send = row->commanded_hz * r->f_cpu / r->clock_hz;
    sc_serial_rig_reset_seen(r->rig);
    if (sc_serial_rig_set(r->rig, send, o->duty, &s1, &err) != SC_OK ||
        sc_serial_rig_set_mode(r->rig, SC_SERIAL_RIG_SQUARE, 0, 0, &s2, &err) != SC_OK) {
        snprintf(why, why_size, "%s", err.message);
        return rig_failure(r);
    }
    double made = r->f_cpu / (double)s1.period_cycles;
    if (!(fabs(made / send - 1) <= sc_rigsweep_plan_slack(send, s1.period_cycles))) {
        snprintf(why, why_size, "the rig answered SET FREQ %.6f with %.6f Hz (%lu cycles), not its timer's plan", send,
                 made, s1.period_cycles);
        return RIG_RESET;
    }
    if (sc_serial_rig_reset_seen(r->rig) || s2.mode != SC_SERIAL_RIG_SQUARE || s2.period_cycles != s1.period_cycles ||
        s2.high_cycles != s1.high_cycles) {
        snprintf(why, why_size, "the rig reset while being set (after SET: %lu cycles; after MODE: %s, %lu cycles)",
                 s1.period_cycles, sc_serial_rig_mode_name(s2.mode), s2.period_cycles);
        return RIG_RESET;
    }
    row->achieved_hz = r->clock_hz / (double)s2.period_cycles;
    row->period_cycles = s2.period_cycles;
    row->duty = s2.duty;
    return RIG_OK;
}

/* After a capture: is the LED still doing what was set? */
static int still_set(sweep_rig *r, const sc_rigsweep_row *row, char *why, size_t why_size)
{
    sc_serial_rig_state s;
    sc_error err;
    if (sc_serial_rig_status(r->rig, &s, &err) != SC_OK) {
        snprintf(why, why_size, "%s", err.message);
        return rig_failure(r);
    }
    if (sc_serial_rig_reset_seen(r->rig) || s.mode != SC_SERIAL_RIG_SQUARE || s.period_cycles != row->period_cycles) {
        snprintf(why, why_size, "the rig reset during the capture (now %s, %lu cycles)%s", sc_serial_rig_mode_name(s.mode),
                 s.period_cycles,
                 r->released ? "; with --release-port a board that resets when its port opens loses its settings" : "");
        return RIG_RESET;
    }
    return RIG_OK;
}

/* Trigger pulse length in LED periods: it lasts (periods - 1) periods + the high time. */
static long trigger_periods(const sweep_opts *o, const sc_rigsweep_row *row)
{
    if (isnan(o->trigger_width_s))
        return 1;
    double period = 1 / row->achieved_hz;
    double n = ceil((o->trigger_width_s - row->duty * period) / period - 1e-9) + 1;
    return n < 1 ? 1 : n > 1e6 ? 1000000 : (long)n;
}

typedef struct trigger_tick {
    sweep_rig *r;
    double at_s;
    long periods;
    int fired, failed;
    char why[512];
} trigger_tick;

static void fire_trigger(trigger_tick *t)
{
    sc_error err;
    t->fired = 1;
    if (sc_serial_rig_trigger(t->r->rig, (unsigned)t->periods, &err) != SC_OK) {
        t->failed = 1;
        snprintf(t->why, sizeof t->why, "TRIGGER: %s", err.message);
    }
}

static void on_tick(void *arg, double elapsed_s)
{
    trigger_tick *t = arg;
    if (!t->fired && elapsed_s >= t->at_s)
        fire_trigger(t);
}

static void nap_s(double s)
{
    double end = now_s() + s;
    while (!rig_sweep_signal && now_s() < end) {
        double left = end - now_s();
        struct timespec ts = {(time_t)left, (long)((left - floor(left)) * 1e9)};
        nanosleep(&ts, NULL);
    }
}

/* ---- one step ---- */



/* Gets the frame of one attempt. 0 captured, -1 failed (why), -2 interrupted. */
static int capture(sweep_ctx *c, sc_rigsweep_record *rec, char *why, size_t why_size)
{
    const sweep_opts *o = c->o;
    sc_rigsweep_row *row = &rec->row;
    trigger_tick tt;
    memset(&tt, 0, sizeof tt);
    tt.r = c->r;
    tt.at_s = o->trigger_delay_s;
    tt.periods = trigger_periods(o, row);
    if (o->trigger && tt.periods > 255) {
        snprintf(why, why_size, "--trigger-width %g s is %ld LED periods at %.6f Hz; the rig's pulse lasts at most 255",
                 o->trigger_width_s, tt.periods, row->achieved_hz);
        return -1;
    }
    if (!o->capture) {
        struct timespec ts;
        clock_gettime(CLOCK_REALTIME, &ts); /* file times are wall-clock */
        double since = ts.tv_sec + ts.tv_nsec * 1e-9;
        if (o->trigger) {
            fire_trigger(&tt);
            if (tt.failed) {
                snprintf(why, why_size, "%s", tt.why);
                return -1;
            }
        }
        int got = watch_frame(o, since, rec->frame, sizeof rec->frame, why, why_size);
        return rig_sweep_signal ? -2 : got;
    }
    snprintf(rec->frame, sizeof rec->frame, "%s/step-%03zu.tif", c->frames, rec->step);
    static char cmdline[16384];
    if (expand(o->capture, row, rec->step, rec->frame, cmdline, sizeof cmdline) != 0) {
        snprintf(why, why_size, "--capture: the command is too long once expanded");
        return -1;
    }
    unlink(rec->frame); /* a frame left by an earlier try must not pass for this one */
    if (o->release_port) {
        sc_serial_rig_close(c->r->rig);
        c->r->rig = NULL;
        c->r->released = 1;
    }
    char shell[] = "/bin/sh", dash_c[] = "-c";
    char *sh[] = {shell, dash_c, cmdline, NULL};
    int rc = rig_child_run(sh, o->step_timeout_s, &rig_sweep_signal, o->trigger ? on_tick : NULL, &tt, why, why_size);
    if (o->release_port) {
        sc_error err;
        if (rig_open(o, c->r, &err) != 0) {
            snprintf(why, why_size, "reopening the port after the capture: %s", err.message);
            return -3;
        }
    }
    if (rc == -2)
        return -2;
    if (rc > 0)
        snprintf(why, why_size, "the capture command failed (exit status %d): %s", rc, cmdline);
    if (rc != 0)
        return -1;
    if (o->trigger && !tt.fired) {
        snprintf(why, why_size, "the capture command ended before --trigger-delay %g s: no trigger was sent",
                 o->trigger_delay_s);
        return -1;
    }
    if (tt.failed) {
        snprintf(why, why_size, "%s", tt.why);
        return -1;
    }
    if (access(rec->frame, R_OK) != 0) {
        snprintf(why, why_size, "the capture command wrote no %s", rec->frame);
        return -1;
    }
    return 0;
}

/* One step, tried up to 1 + --retries times. Returns RIG_OK (rec measured or failed
 * with a reason), RIG_LOST (the port is gone: rec failed), or -3 interrupted. */
int run_step(sweep_ctx *c, sc_rigsweep_record *rec)
{
    const sweep_opts *o = c->o;
    sc_rigsweep_row *row = &rec->row;
    char why[PATH_MAX + 600] = "";
    for (long attempt = 0; attempt <= o->retries; attempt++) {
        if (rig_sweep_signal)
            return -3;
        if (attempt > 0)
            cli_warn(CMD, "step %zu (%.6f Hz): %s; trying again (%ld of %ld)", rec->step, row->commanded_hz, why,
                     attempt + 1, o->retries + 1);
        sc_rigsweep_row_init(row, o->freqs[rec->step]);
        rec->frame[0] = 0;
        int r = set_led(c->r, o, row, why, sizeof why);
        if (rig_sweep_signal)
            return -3;
        if (r == RIG_LOST)
            break;
        if (r != RIG_OK)
            continue;
        if (o->settle_s > 0)
            nap_s(o->settle_s);
        int got = capture(c, rec, why, sizeof why);
        if (got == -2 || rig_sweep_signal)
            return -3;
        if (got == -3) {
            r = RIG_LOST;
            break;
        }
        if (got != 0) {
            /* a capture command that fails is no rig fault, but may be passing: again */
            continue;
        }
        r = still_set(c->r, row, why, sizeof why);
        if (r == RIG_LOST)
            break;
        if (r != RIG_OK)
            continue;
        if (analyse(o, c->self, rec->frame, c->json_tmp, c->sweep, row, why, sizeof why) != 0) {
            if (rig_sweep_signal)
                return -3;
            break; /* the frame is what it is: analysing it again gives the same */
        }
        rec->failed = 0;
        rec->reason[0] = 0;
        return RIG_OK;
    }
    rec->failed = 1;
    snprintf(rec->reason, sizeof rec->reason, "%s", why);
    row->measured_hz = NAN;
    row->within = 0;
    return c->r->rig && sc_serial_rig_lost(c->r->rig) ? RIG_LOST : (c->r->rig ? RIG_OK : RIG_LOST);
}
