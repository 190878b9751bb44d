/* spincam rig sweep: step the LED through frequencies, capture a frame at each, measure
 * it with `spincam flicker`, log each step durably, then report the temporal resolution. */
#include "cli.h"
#include "cmd_rig.h"
#include "cmd_rig_sweep.h"

#include <dirent.h>
#include <errno.h>
#include <fcntl.h>
#include <getopt.h>
#include <limits.h>
#include <math.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <spincam/fileio.h>

#define CMD "rig sweep"
#define MAX_STEPS 1000

typedef struct sweep_opts {
    rig_connection conn;
    double freqs[MAX_STEPS];
    size_t nfreqs;
    double duty;
    const char *capture, *watch, *csv, *json, *plot, *frames, *flicker;
    const char *psf, *calib, *exposure, *rpm, *direction;
    const char *start_angle; /* NULL: flicker finds it from the lit arc */
    const char *max_memory;  /* NULL: flicker's default */
    double tolerance, settle_s, step_timeout_s;
    double source_x, source_y; /* --source: the LED's position in the frame (NaN: unknown) */
} sweep_opts;

static void print_help(void)
{
    printf("Usage: spincam rig sweep --port PORT --freqs LIST --csv FILE\n"
           "           (--capture 'COMMAND' | --watch DIR)\n"
           "           (--psf PSF.tif | --calib calib.json) --exposure T --rpm R [--direction ccw|cw]\n"
           "           [--duty D] [--source X,Y] [--tolerance 0.5%%] [--json FILE] [--plot FILE.png] [--frames DIR]\n"
           "           [--settle T] [--step-timeout T] [--flicker PROGRAM] [--baud B] [--timeout T]\n\n"
           "Measure the temporal resolution of the rig: for each frequency, set the LED,\n"
           "read back the frequency its timer really makes, capture a frame, analyse it with\n"
           "'spincam flicker', and append a row to the CSV (flushed to disk at once, so an\n"
           "unplug or crash loses nothing measured). Then report the highest frequency\n"
           "measured within tolerance and the amplitude response.\n\n"
           "  --freqs LIST       '100,1kHz,10kHz' or 'START:STOP:N' (N log-spaced steps);\n"
           "                     the sweep runs from the lowest frequency up\n"
           "  --capture COMMAND  shell command run per step; placeholders {freq} (commanded),\n"
           "                     {achieved}, {duty}, {period} (CPU cycles), {step}, {out}\n"
           "                     (the TIFF it must write: FRAMES/step-NNN.tif)\n"
           "  --watch DIR        instead, wait for a new *.tif in DIR after each setting\n"
           "  --frames DIR       where {out} frames go (default: the CSV's directory)\n"
           "  --psf, --calib, --exposure, --rpm, --direction, --start-angle, --max-memory\n"
           "                       passed to 'spincam flicker'\n"
           "  --source X,Y       the LED's position in the frame (pixels); by default the\n"
           "                     first step takes the source flickering most; every later\n"
           "                     step takes the source nearest the previous step's choice\n"
           "  --duty D           LED duty (default 0.5)\n"
           "  --tolerance X      measured vs achieved, fraction or percent (default 0.5%%)\n"
           "  --settle T         wait after setting the LED (default 0)\n"
           "  --step-timeout T   longest capture / watch / analysis (default 60s)\n"
           "  --flicker PROGRAM  the spincam that analyses (default: this one)\n"
           "  --json FILE        the report as JSON;  --plot FILE.png  a plot (needs cairo)\n\n"
           "If the rig resets during a step (its banner reappears), the settings are sent\n"
           "again and the step is captured again; if it stops answering, the sweep stops\n"
           "with the rows measured so far kept. Exit status: 0 ok, 1 failed, 2 bad usage.\n");
}

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

static int parse_freqs(sweep_opts *o, const char *text)
{
    char buf[4096];
    if (strlen(text) >= sizeof buf)
        return cli_usage_error(CMD, "--freqs: too long");
    strcpy(buf, text);
    if (strchr(buf, ':')) {
        char *a = strtok(buf, ":"), *b = strtok(NULL, ":"), *c = strtok(NULL, ":");
        double lo, hi;
        long n;
        if (!a || !b || !c || strtok(NULL, ":"))
            return cli_usage_error(CMD, "--freqs: '%s': expected START:STOP:N", text);
        if (cli_quantity(CMD, "--freqs", a, SC_UNIT_FREQUENCY, SC_POSITIVE, &lo) ||
            cli_quantity(CMD, "--freqs", b, SC_UNIT_FREQUENCY, SC_POSITIVE, &hi) ||
            cli_integer(CMD, "--freqs", c, 1, MAX_STEPS, &n))
            return EXIT_USAGE;
        for (long i = 0; i < n; i++)
            o->freqs[i] = n == 1 ? lo : lo * pow(hi / lo, (double)i / (double)(n - 1));
        o->nfreqs = (size_t)n;
    } else {
        o->nfreqs = 0;
        for (char *s = strtok(buf, ","); s; s = strtok(NULL, ",")) {
            if (o->nfreqs == MAX_STEPS)
                return cli_usage_error(CMD, "--freqs: more than %d frequencies", MAX_STEPS);
            if (cli_quantity(CMD, "--freqs", s, SC_UNIT_FREQUENCY, SC_POSITIVE, &o->freqs[o->nfreqs]))
                return EXIT_USAGE;
            o->nfreqs++;
        }
        if (o->nfreqs == 0)
            return cli_usage_error(CMD, "--freqs: no frequency given");
    }
    qsort(o->freqs, o->nfreqs, sizeof o->freqs[0], cmp_double);
    return 0;
}

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + ts.tv_nsec * 1e-9;
}

/* Runs argv (no shell) with a deadline; the child gets its own process group so a
 * timeout kills everything it started. Returns its exit status, or -1 with why. */
static int run_child(char *const argv[], double timeout_s, char *why, size_t why_size)
{
    pid_t pid = fork();
    if (pid < 0) {
        snprintf(why, why_size, "cannot start '%s': %s", argv[0], strerror(errno));
        return -1;
    }
    if (pid == 0) {
        setpgid(0, 0);
        execv(argv[0], argv);
        fprintf(stderr, "spincam " CMD ": cannot run '%s': %s\n", argv[0], strerror(errno));
        _exit(127);
    }
    setpgid(pid, pid);
    double end = now_s() + timeout_s;
    for (;;) {
        int status;
        pid_t r = waitpid(pid, &status, WNOHANG);
        if (r == pid) {
            if (WIFEXITED(status))
                return WEXITSTATUS(status);
            snprintf(why, why_size, "'%s' was killed by signal %d", argv[0], WTERMSIG(status));
            return -1;
        }
        if (r < 0 && errno != EINTR) {
            snprintf(why, why_size, "waiting for '%s': %s", argv[0], strerror(errno));
            return -1;
        }
        if (now_s() > end) {
            kill(-pid, SIGKILL);
            waitpid(pid, &status, 0);
            snprintf(why, why_size, "'%s' did not finish within %g s (killed)", argv[0], timeout_s);
            return -1;
        }
        struct timespec ts = {0, 10 * 1000 * 1000};
        nanosleep(&ts, NULL);
    }
}

/* Copies template into out with {freq} {achieved} {duty} {period} {step} {out} replaced. */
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
            size_t l = strlen(val);
            if (n + l >= size)
                return -1;
            memcpy(out + n, val, l);
            n += l;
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

static double wall_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_REALTIME, &ts);
    return ts.tv_sec + ts.tv_nsec * 1e-9;
}

/* Waits for a TIFF newer than `since` whose size has stopped changing. */
static int watch_frame(const sweep_opts *o, double since, char *frame, size_t size, char *why, size_t why_size)
{
    double end = now_s() + o->step_timeout_s;
    off_t last = -1;
    while (now_s() < end) {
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
    args[n++] = "--json";
    args[n++] = json_tmp;
    char *argv[20];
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
    int rc = run_child(argv, o->step_timeout_s, why, why_size);
    if (rc != 0) {
        if (rc > 0)
            snprintf(why, why_size, "'spincam flicker %s' failed (exit status %d)", frame, rc);
        return -1;
    }
    char *text = NULL;
    size_t size = 0;
    sc_error err;
    if (sc_file_read_all(json_tmp, 16 << 20, &text, &size, &err) != SC_OK) {
        snprintf(why, why_size, "flicker report: %s", err.message);
        return -1;
    }
    sc_status st = sc_rigsweep_take_flicker(sweep, text, frame, row, &err);
    free(text);
    if (st != SC_OK) {
        snprintf(why, why_size, "%s", err.message);
        return -1;
    }
    return 0;
}

static int write_row(FILE *csv, size_t step, const sc_rigsweep_row *r, const char *frame)
{
    fprintf(csv, "%zu,%.6f,%.9f,%lu,%.6f,", step, r->commanded_hz, r->achieved_hz, r->period_cycles, r->duty);
    if (isnan(r->measured_hz))
        fprintf(csv, ",,");
    else
        fprintf(csv, "%.9f,%.6g,", r->measured_hz, r->rel_error);
    if (isnan(r->percent_flicker))
        fprintf(csv, ",");
    else
        fprintf(csv, "%.6g,", r->percent_flicker);
    if (isnan(r->amplitude))
        fprintf(csv, ",");
    else
        fprintf(csv, "%.6g,", r->amplitude);
    fprintf(csv, "%d,", r->within);
    if (isfinite(r->source_x) && isfinite(r->source_y))
        fprintf(csv, "%.6g,%.6g,", r->source_x, r->source_y);
    else
        fprintf(csv, ",,");
    fprintf(csv, "%s\n", frame);
    /* each step reaches the disk before the next one starts */
    return (fflush(csv) == 0 && fsync(fileno(csv)) == 0) ? 0 : -1;
}

/* Sets the LED for row->commanded_hz (mode SQUARE) and fills the achieved fields. */
static sc_status set_led(sc_serial_rig *rig, const sweep_opts *o, sc_rigsweep_row *row, sc_error *err)
{
    sc_serial_rig_state s;
    sc_status st = sc_serial_rig_set(rig, row->commanded_hz, o->duty, &s, err);
    if (st == SC_OK && s.mode != SC_SERIAL_RIG_SQUARE)
        st = sc_serial_rig_set_mode(rig, SC_SERIAL_RIG_SQUARE, 0, 0, &s, err);
    if (st != SC_OK)
        return st;
    row->achieved_hz = s.freq_hz;
    row->period_cycles = s.period_cycles;
    row->duty = s.duty;
    return SC_OK;
}

/* After a capture: is the LED still doing what was set? 1 yes, 0 the rig reset, -1 error. */
static int still_set(sc_serial_rig *rig, const sc_rigsweep_row *row, sc_error *err)
{
    sc_serial_rig_state s;
    if (sc_serial_rig_status(rig, &s, err) != SC_OK)
        return -1;
    if (sc_serial_rig_reset_seen(rig) || s.mode != SC_SERIAL_RIG_SQUARE || s.period_cycles != row->period_cycles)
        return 0;
    return 1;
}

static int parse_args(sweep_opts *o, int argc, char **argv)
{
    static const struct option longopts[] = {
        {"port", required_argument, NULL, 'p'}, {"baud", required_argument, NULL, 'b'},
        {"timeout", required_argument, NULL, 't'}, {"freqs", required_argument, NULL, 'f'},
        {"duty", required_argument, NULL, 'd'}, {"capture", required_argument, NULL, 'c'},
        {"watch", required_argument, NULL, 'w'}, {"csv", required_argument, NULL, 'C'},
        {"json", required_argument, NULL, 'j'}, {"plot", required_argument, NULL, 'P'},
        {"frames", required_argument, NULL, 'F'}, {"flicker", required_argument, NULL, 'k'},
        {"psf", required_argument, NULL, 's'}, {"calib", required_argument, NULL, 'L'},
        {"exposure", required_argument, NULL, 'x'}, {"rpm", required_argument, NULL, 'r'},
        {"direction", required_argument, NULL, 'D'}, {"tolerance", required_argument, NULL, 'T'},
        {"start-angle", required_argument, NULL, 'A'}, {"source", required_argument, NULL, 'X'},
        {"settle", required_argument, NULL, 'S'}, {"step-timeout", required_argument, NULL, 'O'},
        {"max-memory", required_argument, NULL, 'M'},
        {"help", no_argument, NULL, 'h'}, {"version", no_argument, NULL, 'V'}, {NULL, 0, NULL, 0}};
    int c;
    double v;
    opterr = 0;
    optind = 1;
    while ((c = getopt_long(argc, argv, ":hV", longopts, NULL)) != -1) {
        int r = rig_connection_option(&o->conn, CMD, c, optarg);
        if (r < 0)
            return EXIT_USAGE;
        if (r > 0)
            continue;
        switch (c) {
        case 'f':
            if (parse_freqs(o, optarg))
                return EXIT_USAGE;
            break;
        case 'd':
            if (cli_quantity(CMD, "--duty", optarg, SC_UNIT_NONE, SC_POSITIVE, &o->duty))
                return EXIT_USAGE;
            if (o->duty >= 1)
                return cli_usage_error(CMD, "--duty: '%s': must be in (0,1)", optarg);
            break;
        case 'c': o->capture = optarg; break;
        case 'w': o->watch = optarg; break;
        case 'C': o->csv = optarg; break;
        case 'j': o->json = optarg; break;
        case 'P': o->plot = optarg; break;
        case 'F': o->frames = optarg; break;
        case 'k': o->flicker = optarg; break;
        case 's': o->psf = optarg; break;
        case 'L': o->calib = optarg; break;
        case 'x':
            if (cli_quantity(CMD, "--exposure", optarg, SC_UNIT_TIME, SC_POSITIVE, &v))
                return EXIT_USAGE;
            o->exposure = optarg;
            break;
        case 'r':
            if (cli_quantity(CMD, "--rpm", optarg, SC_UNIT_SPEED, SC_POSITIVE, &v))
                return EXIT_USAGE;
            o->rpm = optarg;
            break;
        case 'M': {
            size_t bytes;
            if (cli_max_memory(CMD, optarg, &bytes))
                return EXIT_USAGE;
            o->max_memory = optarg;
            break;
        }
        case 'A':
            if (cli_quantity(CMD, "--start-angle", optarg, SC_UNIT_ANGLE, SC_ANY_SIGN, &v))
                return EXIT_USAGE;
            o->start_angle = optarg;
            break;
        case 'D':
            if (strcmp(optarg, "ccw") && strcmp(optarg, "cw"))
                return cli_usage_error(CMD, "--direction: '%s': expected ccw or cw", optarg);
            o->direction = optarg;
            break;
        case 'T': {
            char num[64];
            snprintf(num, sizeof num, "%s", optarg);
            size_t l = strlen(num);
            int pct = l && num[l - 1] == '%';
            if (pct)
                num[l - 1] = 0;
            if (cli_quantity(CMD, "--tolerance", num, SC_UNIT_NONE, SC_POSITIVE, &o->tolerance))
                return EXIT_USAGE;
            if (pct)
                o->tolerance /= 100;
            if (o->tolerance >= 1)
                return cli_usage_error(CMD, "--tolerance: '%s': must be below 100%%", optarg);
            break;
        }
        case 'X': {
            char *end;
            o->source_x = strtod(optarg, &end);
            if (end == optarg || *end != ',')
                return cli_usage_error(CMD, "--source: '%s': expected X,Y in pixels", optarg);
            const char *ys = end + 1;
            o->source_y = strtod(ys, &end);
            if (end == ys || *end || !isfinite(o->source_x) || !isfinite(o->source_y))
                return cli_usage_error(CMD, "--source: '%s': expected X,Y in pixels", optarg);
            break;
        }
        case 'S':
            if (cli_quantity(CMD, "--settle", optarg, SC_UNIT_TIME, SC_NONNEGATIVE, &o->settle_s))
                return EXIT_USAGE;
            break;
        case 'O':
            if (cli_quantity(CMD, "--step-timeout", optarg, SC_UNIT_TIME, SC_POSITIVE, &o->step_timeout_s))
                return EXIT_USAGE;
            break;
        case 'h':
            print_help();
            return -1;
        case 'V':
            cli_version(CMD);
            return -1;
        case ':':
            return cli_usage_error(CMD, "option '%s' needs a value", argv[optind - 1]);
        default:
            return cli_usage_error(CMD, "unknown option '%s'", argv[optind - 1]);
        }
    }
    if (optind < argc)
        return cli_usage_error(CMD, "unexpected argument '%s'", argv[optind]);
    if (!o->conn.port)
        return cli_usage_error(CMD, "--port is required (see 'spincam rig list')");
    if (!o->nfreqs)
        return cli_usage_error(CMD, "--freqs is required");
    if (!o->csv)
        return cli_usage_error(CMD, "--csv FILE is required (each step is appended to it)");
    if (!o->capture == !o->watch)
        return cli_usage_error(CMD, "give exactly one of --capture COMMAND and --watch DIR");
    if (!o->psf == !o->calib)
        return cli_usage_error(CMD, "give exactly one of --psf and --calib (for 'spincam flicker')");
    if (!o->exposure || !o->rpm)
        return cli_usage_error(CMD, "--exposure and --rpm are required (for 'spincam flicker')");
    return 0;
}

int rig_sweep_main(int argc, char **argv)
{
    static sweep_opts o;
    memset(&o, 0, sizeof o);
    o.duty = 0.5;
    o.tolerance = 0.005;
    o.step_timeout_s = 60;
    o.direction = "ccw";
    o.source_x = o.source_y = NAN;
    int r = parse_args(&o, argc, argv);
    if (r)
        return r < 0 ? EXIT_OK : r;

    char self[PATH_MAX];
    if (o.flicker) {
        snprintf(self, sizeof self, "%s", o.flicker);
    } else {
        ssize_t l = readlink("/proc/self/exe", self, sizeof self - 1);
        if (l <= 0) {
            fprintf(stderr, "spincam " CMD ": cannot find this program (/proc/self/exe): %s\n", strerror(errno));
            return EXIT_DATA;
        }
        self[l] = 0;
    }
    char frames[PATH_MAX];
    if (o.frames) {
        snprintf(frames, sizeof frames, "%s", o.frames);
    } else {
        snprintf(frames, sizeof frames, "%s", o.csv);
        char *slash = strrchr(frames, '/');
        if (slash)
            *slash = 0;
        else
            strcpy(frames, ".");
    }
    char json_tmp[PATH_MAX + 32];
    snprintf(json_tmp, sizeof json_tmp, "%s/.spincam-sweep-%ld.json", frames, (long)getpid());

    sc_serial_rig *rig;
    if (rig_connect(&o.conn, CMD, &rig, NULL) != SC_OK)
        return EXIT_DATA;
    FILE *csv = fopen(o.csv, "w");
    if (!csv) {
        fprintf(stderr, "spincam " CMD ": %s: cannot create: %s\n", o.csv, strerror(errno));
        sc_serial_rig_close(rig);
        return EXIT_DATA;
    }
    fprintf(csv, "step,commanded_hz,achieved_hz,period_cycles,duty,measured_hz,relative_error,"
                 "percent_flicker,amplitude_response,within_tolerance,source_x,source_y,frame\n");
    fflush(csv);

    static sc_rigsweep_row rows[MAX_STEPS];
    size_t nrows = 0;
    int status = EXIT_OK;
    sc_rigsweep sweep;
    sc_error init_err;
    if (sc_rigsweep_init(&sweep, o.tolerance, o.source_x, o.source_y, &init_err) != SC_OK) {
        fclose(csv);
        sc_serial_rig_close(rig);
        return cli_data_error(CMD, &init_err);
    }
    for (size_t i = 0; i < o.nfreqs && status == EXIT_OK; i++) {
        sc_rigsweep_row *row = &rows[nrows];
        sc_rigsweep_row_init(row, o.freqs[i]);
        char frame[PATH_MAX], why[PATH_MAX + 128];
        sc_error err;
        int done = 0;
        for (int attempt = 0; attempt < 2 && !done && status == EXIT_OK; attempt++) {
            double since = wall_s();
            if (set_led(rig, &o, row, &err) != SC_OK) {
                fprintf(stderr, "spincam " CMD ": step %zu (%.6f Hz): %s\n", i, row->commanded_hz, err.message);
                status = EXIT_DATA;
                break;
            }
            sc_serial_rig_reset_seen(rig);
            if (o.settle_s > 0) {
                struct timespec ts = {(time_t)o.settle_s, (long)((o.settle_s - floor(o.settle_s)) * 1e9)};
                nanosleep(&ts, NULL);
            }
            int got;
            if (o.capture) {
                char cmdline[8192];
                snprintf(frame, sizeof frame, "%s/step-%03zu.tif", frames, i);
                if (expand(o.capture, row, i, frame, cmdline, sizeof cmdline) != 0) {
                    fprintf(stderr, "spincam " CMD ": --capture: the command is too long once expanded\n");
                    status = EXIT_DATA;
                    break;
                }
                char shell[] = "/bin/sh", dash_c[] = "-c";
                char *sh[] = {shell, dash_c, cmdline, NULL};
                int rc = run_child(sh, o.step_timeout_s, why, sizeof why);
                if (rc > 0)
                    snprintf(why, sizeof why, "the capture command failed (exit status %d): %s", rc, cmdline);
                got = rc == 0 ? 0 : -1;
                if (got == 0 && access(frame, R_OK) != 0) {
                    snprintf(why, sizeof why, "the capture command wrote no %s", frame);
                    got = -1;
                }
            } else {
                got = watch_frame(&o, since, frame, sizeof frame, why, sizeof why);
            }
            if (got != 0) {
                fprintf(stderr, "spincam " CMD ": step %zu (%.6f Hz): %s\n", i, row->commanded_hz, why);
                status = EXIT_DATA;
                break;
            }
            int ok = still_set(rig, row, &err);
            if (ok < 0) {
                fprintf(stderr, "spincam " CMD ": step %zu (%.6f Hz): the rig stopped answering during the capture (%s); stopping\n",
                        i, row->commanded_hz, err.message);
                status = EXIT_DATA;
                break;
            }
            if (ok == 0) {
                if (attempt == 0)
                    cli_warn(CMD, "step %zu (%.6f Hz): the rig reset during the capture; setting it again and capturing again",
                             i, row->commanded_hz);
                else {
                    fprintf(stderr, "spincam " CMD ": step %zu (%.6f Hz): the rig reset again during the capture; stopping\n",
                            i, row->commanded_hz);
                    status = EXIT_DATA;
                }
                continue;
            }
            done = 1;
        }
        if (!done)
            break;
        if (analyse(&o, self, frame, json_tmp, &sweep, row, why, sizeof why) != 0) {
            fprintf(stderr, "spincam " CMD ": step %zu (%.6f Hz): %s\n", i, row->commanded_hz, why);
            status = EXIT_DATA;
            break;
        }
        if (write_row(csv, i, row, frame) != 0) {
            fprintf(stderr, "spincam " CMD ": %s: cannot write: %s\n", o.csv, strerror(errno));
            status = EXIT_DATA;
            break;
        }
        nrows++;
    }
    unlink(json_tmp);
    fclose(csv);
    if (status == EXIT_OK)
        sc_serial_rig_set_mode(rig, SC_SERIAL_RIG_OFF, 0, 0, NULL, NULL);
    sc_serial_rig_close(rig);
    if (status != EXIT_OK) {
        fprintf(stderr, "spincam " CMD ": %zu of %zu steps measured and kept in %s\n", nrows, o.nfreqs, o.csv);
        return status;
    }
    sc_error err;
    if (sweep_report(rows, nrows, o.tolerance, o.json, &err) != SC_OK)
        return cli_data_error(CMD, &err);
    if (o.plot && sweep_plot(rows, nrows, o.tolerance, o.plot, &err) != SC_OK)
        return cli_data_error(CMD, &err);
    return EXIT_OK;
}
