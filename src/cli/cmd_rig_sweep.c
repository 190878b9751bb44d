/* spincam rig sweep: step the LED through frequencies, capture a frame at each, measure
 * it with `spincam flicker`, log each step durably, then report the temporal resolution.
 *
 * Built to be left running on a bench: every step is appended to the CSV and synced
 * (a crash or unplug keeps what was measured, --resume skips it); a step whose rig
 * exchange fails, whose capture fails or whose rig resets is tried again and, failing
 * that, recorded as failed with the reason; SIGINT/SIGTERM/SIGHUP switch the LED off,
 * end the capture's process group, remove the temporary report and exit 128+signal
 * with one line saying what was kept. */
#include "cli.h"
#include "cmd_rig_sweep.h"
#include "cmd_rig_sweep_step.h"
#include "rig_connection.h"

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
#include <time.h>
#include <unistd.h>

#include <spincam/fileio.h>

#define CMD "rig sweep"


/* No SA_RESTART: waits return. */
volatile sig_atomic_t rig_sweep_signal;

static void on_signal(int sig)
{
    if (!rig_sweep_signal)
        rig_sweep_signal = sig;
}

static void catch_signals(void)
{
    struct sigaction sa;
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = on_signal;
    sigemptyset(&sa.sa_mask);
    sigaction(SIGINT, &sa, NULL);
    sigaction(SIGTERM, &sa, NULL);
    sigaction(SIGHUP, &sa, NULL);
}

static void print_help(void)
{
    printf("Usage: spincam rig sweep --port PORT --freqs LIST --csv FILE\n"
           "           (--capture 'COMMAND' | --watch DIR)\n"
           "           (--psf PSF.tif | --calib calib.json) --exposure T --rpm R [--direction ccw|cw]\n"
           "           [--resume | --force] [--duty D] [--source X,Y] [--tolerance 0.5%%] [--clock-hz F]\n"
           "           [--trigger [--trigger-delay T] [--trigger-width T] | --release-port]\n"
           "           [--json FILE] [--plot FILE.png] [--frames DIR] [--settle T] [--step-timeout T]\n"
           "           [--retries N] [--flicker PROGRAM] [--max-memory BYTES] [--baud B] [--timeout T]\n"
           "           [--boot-wait T]\n\n"
           "Measure the temporal resolution of the rig: for each frequency, set the LED,\n"
           "check the frequency its timer really makes, capture a frame, analyse it with\n"
           "'spincam flicker', and append a row to the CSV (synced to disk at once, so an\n"
           "unplug or crash loses nothing measured). Then report the highest frequency\n"
           "measured within tolerance and the amplitude response.\n\n"
           "  --freqs LIST       '100,1kHz,10kHz' or 'START:STOP:N' (N log-spaced steps);\n"
           "                     the sweep runs from the lowest frequency up\n"
           "  --csv FILE         the sweep's log; an existing one is refused unless\n"
           "  --resume           continues it: same plan (frequencies, duty, tolerance,\n"
           "                     clock), finished steps skipped, failed ones tried again\n"
           "  --force            starts it over (its rows are lost)\n"
           "                     --csv - streams the rows to standard output as they are\n"
           "                     measured (also a FIFO or device: written in place), with\n"
           "                     no text report there; such a sweep cannot be resumed\n"
           "  --capture COMMAND  shell command run per step; placeholders {freq} (commanded),\n"
           "                     {achieved}, {duty}, {period} (CPU cycles), {step}, {out}\n"
           "                     (the TIFF it must write: FRAMES/step-NNN.tif) are inserted\n"
           "                     as single-quoted shell words: do not quote them yourself\n"
           "  --watch DIR        instead, wait for a new *.tif in DIR after each setting\n"
           "  --frames DIR       where {out} frames go (default: the CSV's directory)\n"
           "  --psf, --calib, --exposure, --rpm, --direction, --start-angle\n"
           "                       passed to 'spincam flicker'\n"
           "  --source X,Y       the LED's position in the frame (pixels); by default the\n"
           "                     first step takes the source flickering most; every later\n"
           "                     step takes the source nearest the previous step's choice\n"
           "  --duty D           LED duty (default 0.5)\n"
           "  --tolerance X      measured vs achieved, fraction or percent (default 0.5%%)\n"
           "  --clock-hz F       the board's real CPU clock (measured; an Uno's resonator is\n"
           "                     a few 0.1 %% off): commands and achieved frequencies use it\n"
           "  --trigger          fire the rig's camera trigger (pin 10) at each step, with\n"
           "                     the LED's next period: --trigger-delay T after the capture\n"
           "                     command starts (default 0.5s), at once with --watch\n"
           "  --trigger-width T  trigger pulse of at least T (default: the LED's high time)\n"
           "  --release-port     close the port while the capture command runs (so it can\n"
           "                     use the rig itself, e.g. 'spincam rig trigger')\n"
           "  --settle T         wait after setting the LED (default 0)\n"
           "  --step-timeout T   longest capture / watch / analysis (default 60s)\n"
           "  --retries N        tries again of a step that failed (default 2)\n"
           "  --flicker PROGRAM  the spincam that analyses (default: this one)\n"
           "  --max-memory BYTES memory limit of each analysis (passed to flicker) and of\n"
           "                     the CSV read by --resume (default min(4G, RAM/2))\n"
           "  --json FILE        the report as JSON;  --plot FILE.png  a plot (needs cairo)\n\n"
           "A step is within tolerance only when the measured frequency is within it of the\n"
           "achieved one and the achieved one is what the timer makes for the commanded one.\n"
           "If the rig resets during a step (its banner comes, or its state is gone), it is\n"
           "set again and the step captured again. 'spincam rig report FILE.csv' reports\n"
           "any sweep CSV, finished or not. Exit status: 0 ok, 1 a step failed or the rig\n"
           "was lost, 2 bad usage, 128+N after signal N (130 Ctrl-C, 143 SIGTERM).\n");
    cli_help_footer();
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

/* ---- the CSV ---- */

/* Appends one record and flushes it; a journal file is synced too, so each step reaches
 * the disk before the next starts (a stream, standard output or a FIFO, cannot be). */
static int append_record(FILE *csv, int journal, const sc_rigsweep_record *rec, sc_error *err)
{
    static char line[2 * PATH_MAX + 1024];
    if (sc_rigsweep_csv_format(rec, line, sizeof line, err) != SC_OK)
        return -1;
    if (fputs(line, csv) < 0 || fflush(csv) != 0 || (journal && fsync(fileno(csv)) != 0)) {
        sc_error_set(err, SC_ERR_IO, "cannot write: %s", strerror(errno));
        return -1;
    }
    return 0;
}

/* Syncs the directory holding path, so a new file's name is on disk too. */
static void sync_parent(const char *path)
{
    char dir[PATH_MAX];
    snprintf(dir, sizeof dir, "%s", path);
    char *slash = strrchr(dir, '/');
    if (slash == dir)
        slash[1] = 0;
    else if (slash)
        *slash = 0;
    else
        strcpy(dir, ".");
    int fd = open(dir, O_RDONLY | O_DIRECTORY);
    if (fd >= 0) {
        fsync(fd);
        close(fd);
    }
}

static int near(double a, double b, double rel)
{
    return fabs(a - b) <= rel * fmax(fabs(a), fabs(b)) + 1e-6;
}

/* The records of an existing CSV, checked against this sweep's plan. Returns 0 (the
 * CSV's text length up to its last complete line in *complete; *ratio_layout set when
 * it is an older CSV whose tolerance column is a ratio), or an exit status. */
static int load_existing(const sweep_opts *o, sc_rigsweep_record **recs, size_t *n, size_t *complete,
                         size_t *file_size, int *ratio_layout)
{
    char *text = NULL;
    size_t size = 0;
    sc_error err;
    size_t limit = o->max_memory_bytes && o->max_memory_bytes < ((size_t)1 << 30) ? o->max_memory_bytes
                                                                                 : (size_t)1 << 30;
    if (sc_file_read_all(o->csv, limit, &text, &size, &err) != SC_OK)
        return cli_data_error(CMD, &err);
    *file_size = size;
    *ratio_layout = sc_rigsweep_csv_layout(text, size) == SC_RIGSWEEP_CSV_TOLERANCE_RATIO;
    sc_status st = sc_rigsweep_csv_parse(text, size, o->csv, recs, n, complete, &err);
    free(text);
    if (st != SC_OK)
        return cli_data_error(CMD, &err);
    for (size_t i = 0; i < *n; i++) {
        const sc_rigsweep_record *r = &(*recs)[i];
        const char *what = NULL;
        char have[64] = "", want[64] = "";
        if (r->step >= o->nfreqs) {
            fprintf(stderr, "spincam " CMD ": %s holds step %zu, this sweep has %zu steps (--freqs): a different plan;"
                            " give --force to start over\n", o->csv, r->step, o->nfreqs);
            free(*recs);
            *recs = NULL;
            return EXIT_DATA;
        }
        if (!near(r->row.commanded_hz, o->freqs[r->step], 1e-9))
            what = "frequency", snprintf(have, sizeof have, "%.6f Hz", r->row.commanded_hz),
            snprintf(want, sizeof want, "%.6f Hz", o->freqs[r->step]);
        else if (!near(r->commanded_duty, o->duty, 1e-9))
            what = "duty", snprintf(have, sizeof have, "%.6f", r->commanded_duty),
            snprintf(want, sizeof want, "%.6f", o->duty);
        else if (!near(r->tolerance, o->tolerance, 1e-6))
            what = "tolerance", snprintf(have, sizeof have, "%.6g %%", 100 * r->tolerance),
            snprintf(want, sizeof want, "%.6g %%", 100 * o->tolerance);
        if (what) {
            fprintf(stderr, "spincam " CMD ": %s: step %zu was measured with %s %s, this sweep asks for %s: a"
                            " different plan; give --force to start over\n", o->csv, r->step, what, have, want);
            free(*recs);
            *recs = NULL;
            return EXIT_DATA;
        }
    }
    return 0;
}

/* Rewrites an older journal (tolerance as a ratio) in the current layout before rows
 * are appended to it, so that one file never mixes two layouts. The rows are the ones
 * read, in their order (an unfinished last line is not one of them); the new file
 * replaces the old in one rename, synced first, so a crash leaves one or the other. */
static int upgrade_journal(const sweep_opts *o, const sc_rigsweep_record *recs, size_t n, size_t *complete,
                           size_t *file_size)
{
    sc_atomic_file f = {0};
    sc_error err;
    if (sc_atomic_begin(&f, o->csv, SC_OUTPUT_TEXT, &err) != SC_OK)
        return cli_data_error(CMD, &err);
    static char line[2 * PATH_MAX + 1024];
    long size = fprintf(f.fp, "%s\n", sc_rigsweep_csv_header());
    for (size_t i = 0; i < n && size >= 0; i++) {
        if (sc_rigsweep_csv_format(&recs[i], line, sizeof line, &err) != SC_OK) {
            sc_atomic_abort(&f);
            return cli_data_error(CMD, &err);
        }
        size = fputs(line, f.fp) < 0 ? -1 : size + (long)strlen(line);
    }
    if (size < 0 || fflush(f.fp) != 0 || fsync(fileno(f.fp)) != 0) {
        fprintf(stderr, "spincam " CMD ": %s: cannot write: %s\n", sc_atomic_name(&f), strerror(errno));
        sc_atomic_abort(&f);
        return EXIT_DATA;
    }
    if (sc_atomic_commit(&f, &err) != SC_OK)
        return cli_data_error(CMD, &err);
    sync_parent(o->csv);
    cli_warn(CMD, "%s: an older sweep CSV (its tolerance column a ratio): rewritten with tolerance_percent", o->csv);
    *complete = *file_size = (size_t)size;
    return 0;
}

/* Removes temporary flicker reports left in dir by sweeps that were killed. */
static void remove_stale_temporaries(const char *dir)
{
    DIR *d = opendir(dir);
    if (!d)
        return;
    struct dirent *e;
    while ((e = readdir(d))) {
        long pid;
        char tail[16];
        if (sscanf(e->d_name, ".spincam-sweep-%ld.%15s", &pid, tail) != 2 || strcmp(tail, "json") != 0 || pid <= 0)
            continue;
        if (kill((pid_t)pid, 0) == 0 || errno != ESRCH)
            continue; /* its sweep still runs */
        char full[PATH_MAX];
        snprintf(full, sizeof full, "%s/%s", dir, e->d_name);
        if (unlink(full) == 0)
            cli_warn(CMD, "removed %s, left by a sweep that was killed", full);
    }
    closedir(d);
}

/* The options passed on to 'spincam flicker' for each step: 1 taken, 0 not one of
 * them, -1 bad usage (reported). */
static int analysis_option(sweep_opts *o, int c, const char *arg)
{
    double v;
    switch (c) {
    case 'F': o->frames = arg; return 1;
    case 'k': o->flicker = arg; return 1;
    case 's': o->psf = arg; return 1;
    case 'L': o->calib = arg; return 1;
    case 'x':
        if (cli_quantity(CMD, "--exposure", arg, SC_UNIT_TIME, SC_POSITIVE, &v))
            return -1;
        o->exposure = arg;
        return 1;
    case 'r':
        if (cli_quantity(CMD, "--rpm", arg, SC_UNIT_SPEED, SC_POSITIVE, &v))
            return -1;
        o->rpm = arg;
        return 1;
    case 'A':
        if (cli_quantity(CMD, "--start-angle", arg, SC_UNIT_ANGLE, SC_ANY_SIGN, &v))
            return -1;
        o->start_angle = arg;
        return 1;
    case 'D':
        if (strcmp(arg, "ccw") && strcmp(arg, "cw")) {
            cli_usage_error(CMD, "--direction: '%s': expected ccw or cw", arg);
            return -1;
        }
        o->direction = arg;
        return 1;
    case 'T': {
        char num[64];
        snprintf(num, sizeof num, "%s", arg);
        size_t l = strlen(num);
        int pct = l && num[l - 1] == '%';
        if (pct)
            num[l - 1] = 0;
        if (cli_quantity(CMD, "--tolerance", num, SC_UNIT_NONE, SC_POSITIVE, &o->tolerance))
            return -1;
        if (pct)
            o->tolerance /= 100;
        if (o->tolerance >= 1) {
            cli_usage_error(CMD, "--tolerance: '%s': must be below 100%%", arg);
            return -1;
        }
        return 1;
    }
    case 'X': {
        char *end;
        o->source_x = strtod(arg, &end);
        if (end == arg || *end != ',') {
            cli_usage_error(CMD, "--source: '%s': expected X,Y in pixels", arg);
            return -1;
        }
        const char *ys = end + 1;
        o->source_y = strtod(ys, &end);
        if (end == ys || *end || !isfinite(o->source_x) || !isfinite(o->source_y)) {
            cli_usage_error(CMD, "--source: '%s': expected X,Y in pixels", arg);
            return -1;
        }
        return 1;
    }
    default:
        return 0;
    }
}

/* The combinations the sweep cannot run with, and the outputs' paths. */
static int args_check(const sweep_opts *o)
{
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
    if (o->resume && o->force)
        return cli_usage_error(CMD, "--resume continues the CSV, --force starts it over: give one");
    if (o->trigger && o->release_port)
        return cli_usage_error(CMD, "--trigger fires the trigger from the sweep, --release-port leaves the port to"
                                    " the capture command: give one");
    if (!o->trigger && (o->trigger_delay_given || !isnan(o->trigger_width_s)))
        return cli_usage_error(CMD, "--trigger-delay and --trigger-width need --trigger");
    if (o->release_port && !o->capture)
        return cli_usage_error(CMD, "--release-port is for a --capture command that uses the rig");
    if (sc_output_is_stdout(o->csv) && (o->resume || o->force))
        return cli_usage_error(CMD, "--csv -: the rows stream to standard output as they are measured, where "
                                    "no sweep can be continued or started over: %s needs the CSV file that "
                                    "keeps the sweep (--csv FILE)", o->resume ? "--resume" : "--force");
    const cli_output outs[] = {{"--csv", o->csv, SC_OUTPUT_TEXT}, {"--json", o->json, SC_OUTPUT_TEXT},
                               {"--plot", o->plot, SC_OUTPUT_BINARY}};
    int to_stdout;
    return cli_check_outputs(CMD, outs, sizeof outs / sizeof outs[0], &to_stdout);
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
        {"boot-wait", required_argument, NULL, 'W'}, {"resume", no_argument, NULL, 'R'},
        {"force", no_argument, NULL, 'Z'}, {"clock-hz", required_argument, NULL, 'K'},
        {"trigger", no_argument, NULL, 'G'}, {"trigger-delay", required_argument, NULL, 'g'},
        {"trigger-width", required_argument, NULL, 'H'}, {"release-port", no_argument, NULL, 'E'},
        {"retries", required_argument, NULL, 'Y'}, {"max-memory", required_argument, NULL, 'M'},
        {"help", no_argument, NULL, 'h'}, {"version", no_argument, NULL, 'V'}, {NULL, 0, NULL, 0}};
    int c;
    opterr = 0;
    optind = 1;
    while ((c = getopt_long(argc, argv, ":hV", longopts, NULL)) != -1) {
        int r = rig_connection_option(&o->conn, CMD, c, optarg);
        if (r < 0)
            return EXIT_USAGE;
        if (r > 0)
            continue;
        r = analysis_option(o, c, optarg);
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
        case 'S':
            if (cli_quantity(CMD, "--settle", optarg, SC_UNIT_TIME, SC_NONNEGATIVE, &o->settle_s))
                return EXIT_USAGE;
            break;
        case 'O':
            if (cli_quantity(CMD, "--step-timeout", optarg, SC_UNIT_TIME, SC_POSITIVE, &o->step_timeout_s))
                return EXIT_USAGE;
            break;
        case 'R': o->resume = 1; break;
        case 'Z': o->force = 1; break;
        case 'G': o->trigger = 1; break;
        case 'E': o->release_port = 1; break;
        case 'K':
            if (cli_quantity(CMD, "--clock-hz", optarg, SC_UNIT_FREQUENCY, SC_POSITIVE, &o->clock_hz))
                return EXIT_USAGE;
            if (o->clock_hz < 1e6 || o->clock_hz > 1e8)
                return cli_usage_error(CMD, "--clock-hz: '%s': expected the board's CPU clock, 1 to 100 MHz", optarg);
            break;
        case 'g':
            if (cli_quantity(CMD, "--trigger-delay", optarg, SC_UNIT_TIME, SC_NONNEGATIVE, &o->trigger_delay_s))
                return EXIT_USAGE;
            o->trigger_delay_given = 1;
            break;
        case 'H':
            if (cli_quantity(CMD, "--trigger-width", optarg, SC_UNIT_TIME, SC_POSITIVE, &o->trigger_width_s))
                return EXIT_USAGE;
            break;
        case 'Y':
            if (cli_integer(CMD, "--retries", optarg, 0, 100, &o->retries))
                return EXIT_USAGE;
            break;
        case 'M':
            if (cli_max_memory(CMD, optarg, &o->max_memory_bytes))
                return EXIT_USAGE;
            o->max_memory = optarg;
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
            return cli_unknown_option(CMD, argv[optind - 1], longopts);
        }
    }
    if (optind < argc)
        return cli_usage_error(CMD, "unexpected argument '%s'", argv[optind]);
    return args_check(o);
}

/* The CSV is a stream (standard output, a FIFO, a device), not a resumable journal. */
static int stream_only(const sweep_opts *o)
{
    struct stat st;
    return sc_output_is_stdout(o->csv) || (stat(o->csv, &st) == 0 && !S_ISREG(st.st_mode));
}

/* What the interrupted sweep says, in one line, before exiting 128 + signal. */
static int interrupted(const sweep_opts *o, sweep_rig *r, size_t kept, size_t total)
{
    int sig = rig_sweep_signal;
    const char *led = "the LED state is unknown (the rig did not answer)";
    sc_error err;
    if (!r->rig)
        rig_open(o, r, &err);
    if (r->rig && sc_serial_rig_set_mode(r->rig, SC_SERIAL_RIG_OFF, 0, 0, NULL, &err) == SC_OK)
        led = "LED off";
    sc_serial_rig_close(r->rig);
    r->rig = NULL;
    fprintf(stderr, "spincam " CMD ": interrupted by %s: %s, capture ended; %zu of %zu steps measured and kept in %s"
                    "%s\n", sig == SIGINT ? "SIGINT" : sig == SIGTERM ? "SIGTERM" : "SIGHUP",
            led, kept, total, sc_output_is_stdout(o->csv) ? "standard output" : o->csv,
            stream_only(o) ? "" : " (continue with --resume)");
    return 128 + sig;
}

/* How many steps of the plan have a measured (not failed) latest record. */
static size_t count_measured(sc_rigsweep_record *recs, size_t n, const sweep_opts *o, unsigned char *done)
{
    memset(done, 0, o->nfreqs);
    for (size_t i = 0; i < n; i++)
        done[recs[i].step] = !recs[i].failed; /* the last record of a step counts */
    size_t k = 0;
    for (size_t i = 0; i < o->nfreqs; i++)
        k += done[i];
    return k;
}

/* What a sweep holds while it runs; sweep_close releases it. */
typedef struct sweep_run {
    sweep_opts *o;
    char self[PATH_MAX];            /* the flicker program each step runs */
    char frames[PATH_MAX];          /* where the captured frames and the step's report go */
    char json_tmp[PATH_MAX + 32];   /* the step's flicker report, removed at the end */
    const char *csv_name;           /* the CSV as messages name it */
    int stream;                     /* the CSV is a stream, not a resumable journal */
    sc_rigsweep_record *recs;       /* the journal's records, then this run's */
    size_t nrecs, complete, file_size;
    int ratio_layout;               /* the journal has the old layout: rewritten first */
    sweep_rig rig;
    sc_atomic_file csv_stream;
    int fd;
    FILE *csv;
    sc_rigsweep sweep;
    size_t kept, failed;            /* steps measured (journal and this run), failed here */
} sweep_run;

static void sweep_opts_defaults(sweep_opts *o)
{
    memset(o, 0, sizeof *o);
    o->duty = 0.5;
    o->tolerance = 0.005;
    o->step_timeout_s = 60;
    o->direction = "ccw";
    o->source_x = o->source_y = NAN;
    o->clock_hz = NAN;
    o->trigger_delay_s = 0.5;
    o->trigger_width_s = NAN;
    o->retries = 2;
    o->max_memory_bytes = cli_default_max_memory();
}

/* Closes what is open: the CSV (aborted if a stream not yet committed), the rig. */
static void sweep_close(sweep_run *w)
{
    if (w->csv) {
        if (w->stream)
            sc_atomic_abort(&w->csv_stream);
        else
            fclose(w->csv);
        w->csv = NULL;
    }
    sc_serial_rig_close(w->rig.rig);
    w->rig.rig = NULL;
    free(w->recs);
    w->recs = NULL;
}

/* The flicker program (--flicker, else this executable) and the frames' folder (--frames,
 * else the CSV's). */
static int sweep_paths(sweep_run *w)
{
    const sweep_opts *o = w->o;
    if (o->flicker) {
        snprintf(w->self, sizeof w->self, "%s", o->flicker);
    } else {
        ssize_t l = readlink("/proc/self/exe", w->self, sizeof w->self - 1);
        if (l <= 0) {
            fprintf(stderr, "spincam " CMD ": cannot find this program (/proc/self/exe): %s\n", strerror(errno));
            return EXIT_DATA;
        }
        w->self[l] = 0;
    }
    if (o->frames) {
        snprintf(w->frames, sizeof w->frames, "%s", o->frames);
    } else if (sc_output_is_stdout(o->csv)) {
        strcpy(w->frames, ".");
    } else {
        snprintf(w->frames, sizeof w->frames, "%s", o->csv);
        char *slash = strrchr(w->frames, '/');
        if (slash)
            *slash = 0;
        else
            strcpy(w->frames, ".");
    }
    snprintf(w->json_tmp, sizeof w->json_tmp, "%s/.spincam-sweep-%ld.json", w->frames, (long)getpid());
    return 0;
}

/* A stream (standard output, a FIFO, a device) gets the rows as they are measured,
 * through the output helper, which writes it in place; a file is the sweep's journal:
 * appended, synced, resumable, never truncated unless --force; --resume reads what it
 * holds. Room is made for this run's records. */
static int journal_read(sweep_run *w)
{
    const sweep_opts *o = w->o;
    struct stat st;
    int exists = stat(o->csv, &st) == 0, r;
    w->stream = sc_output_is_stdout(o->csv) || (exists && !S_ISREG(st.st_mode));
    w->csv_name = sc_output_is_stdout(o->csv) ? "standard output" : o->csv;
    if (w->stream && (o->resume || o->force)) {
        fprintf(stderr, "spincam " CMD ": %s is not a regular file: its rows stream out as they are measured, "
                        "and such a sweep cannot be %s; give a CSV file\n", o->csv,
                o->resume ? "continued (--resume)" : "started over (--force)");
        return EXIT_USAGE;
    }
    if (!w->stream && exists && st.st_size > 0 && !o->force) {
        if (!o->resume) {
            fprintf(stderr, "spincam " CMD ": %s already exists: give --resume to continue that sweep, or --force to"
                            " start over (its rows would be lost)\n", o->csv);
            return EXIT_DATA;
        }
        if ((r = load_existing(o, &w->recs, &w->nrecs, &w->complete, &w->file_size, &w->ratio_layout)) != 0)
            return r;
    }
    size_t cap = w->nrecs + o->nfreqs * (size_t)(o->retries + 2) + 1;
    sc_rigsweep_record *grown = realloc(w->recs, cap * sizeof *w->recs);
    if (!grown) {
        fprintf(stderr, "spincam " CMD ": out of memory\n");
        return EXIT_DATA;
    }
    w->recs = grown;
    return 0;
}

/* The journal's steps were measured with this board's clock (else another plan), and an
 * old layout is rewritten before anything is appended. */
static int journal_check(sweep_run *w)
{
    const sweep_opts *o = w->o;
    for (size_t i = 0; i < w->nrecs; i++)
        if (!near(w->recs[i].clock_hz, w->rig.clock_hz, 1e-9)) {
            fprintf(stderr, "spincam " CMD ": %s: step %zu was measured with a board clock of %.3f Hz, this sweep uses"
                            " %.3f Hz (%s): a different plan; give --force to start over\n", o->csv, w->recs[i].step,
                    w->recs[i].clock_hz, w->rig.clock_hz, isnan(o->clock_hz) ? "the rig's banner" : "--clock-hz");
            return EXIT_DATA;
        }
    if (!w->ratio_layout)
        return 0;
    if (w->complete < w->file_size)
        cli_warn(CMD, "%s: its last line is unfinished (%zu bytes, cut by a crash?): dropped", o->csv,
                 w->file_size - w->complete);
    return upgrade_journal(o, w->recs, w->nrecs, &w->complete, &w->file_size);
}

/* Opens the CSV for appending (or the stream), drops a line cut by a crash, writes the
 * header to a new one. */
static int journal_open(sweep_run *w)
{
    const sweep_opts *o = w->o;
    sc_error err;
    if (w->stream) {
        if (sc_atomic_begin(&w->csv_stream, o->csv, SC_OUTPUT_TEXT, &err) != SC_OK)
            return cli_data_error(CMD, &err);
        w->csv = w->csv_stream.fp;
        w->fd = fileno(w->csv);
    } else {
        w->fd = open(o->csv, O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC | (o->force ? O_TRUNC : 0), 0666);
        w->csv = w->fd >= 0 ? fdopen(w->fd, "a") : NULL;
        if (!w->csv) {
            fprintf(stderr, "spincam " CMD ": %s: cannot open: %s\n", o->csv, strerror(errno));
            if (w->fd >= 0)
                close(w->fd);
            return EXIT_DATA;
        }
    }
    if (w->complete < w->file_size) {
        /* a line cut by a crash in the middle of a write: never a finished row */
        cli_warn(CMD, "%s: its last line is unfinished (%zu bytes, cut by a crash?): dropped", o->csv,
                 w->file_size - w->complete);
        if (ftruncate(w->fd, (off_t)w->complete) != 0) {
            fprintf(stderr, "spincam " CMD ": %s: cannot drop the unfinished line: %s\n", o->csv, strerror(errno));
            return EXIT_DATA;
        }
    }
    if (w->nrecs == 0 && w->complete == 0) {
        fprintf(w->csv, "%s\n", sc_rigsweep_csv_header());
        if (fflush(w->csv) != 0 || (!w->stream && fsync(w->fd) != 0)) {
            fprintf(stderr, "spincam " CMD ": %s: cannot write: %s\n", w->csv_name, strerror(errno));
            return EXIT_DATA;
        }
        if (!w->stream)
            sync_parent(o->csv);
    }
    return 0;
}

/* The sweep's state, resumed from the journal's kept steps (the amplitude reference and
 * the LED's position come from them). */
static int sweep_start(sweep_run *w, unsigned char *done)
{
    const sweep_opts *o = w->o;
    sc_error err;
    if (sc_rigsweep_init(&w->sweep, o->tolerance, o->source_x, o->source_y, &err) != SC_OK)
        return cli_data_error(CMD, &err);
    w->kept = count_measured(w->recs, w->nrecs, o, done);
    if (!w->nrecs)
        return 0;
    sc_rigsweep_record *latest = malloc(w->nrecs * sizeof *latest);
    if (latest) {
        memcpy(latest, w->recs, w->nrecs * sizeof *latest);
        size_t nl = sc_rigsweep_records_latest(latest, w->nrecs);
        sc_rigsweep_resume(&w->sweep, latest, nl);
        free(latest);
    }
    fprintf(stderr, "spincam " CMD ": resuming %s: %zu of %zu steps measured, %zu to go\n", o->csv, w->kept,
            o->nfreqs, o->nfreqs - w->kept);
    return 0;
}

/* One line per step: where the sweep is and what it measured. */
static void step_say(const sweep_opts *o, size_t i, const sc_rigsweep_record *rec, int res)
{
    if (res == RIG_LOST) {
        fprintf(stderr, "spincam " CMD ": step %zu (%.6f Hz): the rig stopped answering (%s); stopping\n", i,
                rec->row.commanded_hz, rec->reason);
    } else if (rec->failed) {
        fprintf(stderr, "spincam " CMD ": (%zu/%zu) step %zu (%.6f Hz): failed: %s\n", i + 1, o->nfreqs, i,
                rec->row.commanded_hz, rec->reason);
    } else {
        fprintf(stderr, "spincam " CMD ": (%zu/%zu) step %zu: %.6f Hz achieved, ", i + 1, o->nfreqs, i,
                rec->row.achieved_hz);
        if (isfinite(rec->row.measured_hz))
            fprintf(stderr, "%.6f Hz measured, %s\n", rec->row.measured_hz,
                    rec->row.within ? "within tolerance" : "outside tolerance");
        else
            fprintf(stderr, "no flicker measured\n");
    }
}

/* Measures the steps not done, each appended to the CSV as it ends. *lost when the rig
 * stopped answering; EXIT_DATA when the CSV could not be written. */
static int sweep_steps(sweep_run *w, const unsigned char *done, int *lost)
{
    const sweep_opts *o = w->o;
    sweep_ctx ctx = {o, &w->rig, &w->sweep, w->self, w->frames, w->json_tmp};
    sc_error err;
    *lost = 0;
    for (size_t i = 0; i < o->nfreqs && !*lost; i++) {
        if (done[i])
            continue;
        if (rig_sweep_signal)
            break;
        sc_rigsweep_record *rec = &w->recs[w->nrecs];
        memset(rec, 0, sizeof *rec);
        rec->step = i;
        rec->commanded_duty = o->duty;
        rec->clock_hz = w->rig.clock_hz;
        rec->tolerance = o->tolerance;
        int res = run_step(&ctx, rec);
        if (res == -3)
            break; /* interrupted: nothing half-measured is written */
        *lost = res == RIG_LOST;
        step_say(o, i, rec, res);
        if (append_record(w->csv, !w->stream, rec, &err) != 0) {
            fprintf(stderr, "spincam " CMD ": %s: %s\n", w->csv_name, err.message);
            return EXIT_DATA;
        }
        w->nrecs++;
        if (rec->failed)
            w->failed++;
        else
            w->kept++;
    }
    return EXIT_OK;
}

/* Ends the CSV: a file is closed (every row already synced), a stream committed (a
 * write error there, a closed pipe or a full device, is the run's error). */
static int journal_end(sweep_run *w, int status)
{
    sc_error err;
    FILE *csv = w->csv;
    w->csv = NULL;
    if (!w->stream) {
        fclose(csv);
    } else if (sc_atomic_commit(&w->csv_stream, &err) != SC_OK && status == EXIT_OK) {
        fprintf(stderr, "spincam " CMD ": %s\n", err.message);
        return EXIT_DATA;
    }
    return status;
}

/* The LED off, the serial line's troubles told, the rig closed. */
static void rig_finish(sweep_run *w, int lost)
{
    if (w->rig.rig && !lost)
        sc_serial_rig_set_mode(w->rig.rig, SC_SERIAL_RIG_OFF, 0, 0, NULL, NULL);
    sc_serial_rig_stats stats = {0};
    if (w->rig.rig)
        sc_serial_rig_get_stats(w->rig.rig, &stats);
    sc_serial_rig_close(w->rig.rig);
    w->rig.rig = NULL;
    if (stats.retries || stats.stale || stats.noise)
        cli_warn(CMD, "the serial line needed %lu retries (%lu timeouts, %lu garbled replies); %lu late replies and"
                      " %lu noise lines were dropped", stats.retries, stats.timeouts, stats.garbled, stats.stale,
                 stats.noise);
}

/* The text report (to standard output unless the CSV or the JSON stream there), the
 * JSON, the plot, and the exit status: failed steps make it EXIT_DATA. */
static int sweep_results(sweep_run *w)
{
    const sweep_opts *o = w->o;
    sc_error err;
    size_t nl = sc_rigsweep_records_latest(w->recs, w->nrecs);
    int text_free = !sc_output_is_stdout(o->csv) && !(o->json && sc_output_is_stdout(o->json));
    if (sweep_report(w->recs, nl, o->tolerance, text_free ? stdout : NULL, o->json, &err) != SC_OK)
        return cli_data_error(CMD, &err);
    if (o->plot && sweep_plot(w->recs, nl, o->tolerance, o->plot, &err) != SC_OK)
        return cli_data_error(CMD, &err);
    if (w->failed) {
        fprintf(stderr, "spincam " CMD ": %zu of %zu steps failed (reasons in %s); %s\n", w->failed, o->nfreqs,
                w->csv_name, w->stream ? "run again to measure them" : "run again with --resume to measure them");
        return EXIT_DATA;
    }
    return EXIT_OK;
}

int rig_sweep_main(int argc, char **argv)
{
    static sweep_opts o;
    static unsigned char done[MAX_STEPS];
    static sweep_run w;
    sweep_opts_defaults(&o);
    int r = parse_args(&o, argc, argv);
    if (r)
        return r < 0 ? EXIT_OK : r;
    memset(&w, 0, sizeof w);
    w.o = &o;
    w.fd = -1;
    if ((r = sweep_paths(&w)) != 0 || (r = journal_read(&w)) != 0) {
        sweep_close(&w);
        return r;
    }
    catch_signals();
    remove_stale_temporaries(w.frames);
    sc_error err;
    if (rig_open(&o, &w.rig, &err) != 0) {
        sweep_close(&w);
        return cli_data_error(CMD, &err);
    }
    if ((r = journal_check(&w)) != 0 || (r = journal_open(&w)) != 0 || (r = sweep_start(&w, done)) != 0) {
        sweep_close(&w);
        return r;
    }
    int lost;
    int status = sweep_steps(&w, done, &lost);
    unlink(w.json_tmp);
    status = journal_end(&w, status);
    if (rig_sweep_signal) {
        free(w.recs);
        return interrupted(&o, &w.rig, w.kept, o.nfreqs);
    }
    rig_finish(&w, lost);
    if (status != EXIT_OK || lost) {
        fprintf(stderr, "spincam " CMD ": %zu of %zu steps measured and kept in %s\n", w.kept, o.nfreqs, w.csv_name);
        sweep_close(&w);
        return EXIT_DATA;
    }
    r = sweep_results(&w);
    sweep_close(&w);
    return r;
}
