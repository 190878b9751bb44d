/* spincam flicker: frame(s) + calibration + exposure + rpm -> flicker report per source. */
#include "cli.h"
#include "config.h"
#include "plot.h"

#include <getopt.h>
#include <math.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <spincam/analyser.h>
#include <spincam/digest.h>
#include <spincam/flicker.h>
#include <spincam/psf.h>
#include <spincam/report.h>
#include <spincam/solve1d.h>

static const char *const CMD = "flicker";

#define MAX_SOURCES 64
/* Longer than 10 s or faster than 1e6 rpm is not a spinning-grating capture. */
#define MAX_EXPOSURE_S 10.0
#define MAX_RPM 1e6
/* Frames analysed at once: more threads than this is no capture station's machine. */
#define MAX_THREADS 256

static void usage(void)
{
    printf("Usage: spincam flicker FRAME.tif... (--psf PSF.tif | --calib calib.json)\n"
           "                       [--exposure T] [--rpm R] [OPTIONS]\n\n"
           "Recovers the light signal of every point source in each frame from the lobes'\n"
           "arcs and reports its flicker: fundamental frequency with its uncertainty,\n"
           "harmonics, percent flicker, flicker index, IEEE 1789-2015 verdict, SVM estimate,\n"
           "JA10 band-limited percent flicker, duty cycle, the resolvable frequency limit.\n\n"
           "Options:\n"
           "      --psf FILE          stationary point-source image to calibrate from\n"
           "      --calib FILE        calibration written by 'spincam calibrate'\n"
           "      --exposure T        exposure time (0.95ms, 950us, 0.00095; default: the frame's\n"
           "                          EXIF ExposureTime, else the --calib file's rig block)\n"
           "      --rpm R             grating speed (15000, 15000rpm, 250rps; default: the\n"
           "                          rig block of the --calib file)\n"
           "      --direction D       ccw or cw, as seen in the image (default: the --calib\n"
           "                          file's rig block, else ccw)\n"
           "      --source X,Y        analyse the source at X,Y (repeatable; default: the\n"
           "                          calibration's sources, re-centroided on the frame)\n"
           "      --find-sources      find the sources in the frame alone (a DC spot with its\n"
           "                          star of arcs), not from the calibration\n"
           "      --start-angle DEG   grating angle at exposure start (default: from the arc)\n"
           "      --method M          direct, wiener or tv (default tv)\n"
           "      --samples N         signal samples over the exposure (default: auto)\n"
           "      --accuracy A        fast, balanced (default) or best: samples and tv\n"
           "                          iterations (see spincam-flicker(1))\n"
           "      --rpm-uncertainty U\n"
           "                          relative 1-sigma of --rpm (0.1%%, 0.001; default 0.1%%)\n"
           "      --exposure-uncertainty U\n"
           "                          relative 1-sigma of --exposure (default 0.1%%)\n"
           "      --threads N         analyse N frames at once (default 1)\n"
           "      --reference X,Y=FREQ\n"
           "                          the source at X,Y flickers at FREQ (e.g. the rig's LED):\n"
           "                          calibrates the time base of every source on it\n"
           "      --json FILE         write the report as JSON (schema spincam-flicker/2)\n"
           "      --csv FILE          write the metrics table as CSV (one row per source and\n"
           "                          frame, columns named by their JSON keys)\n"
           "      --series FILE       write the waveforms, impulse responses and spectra as CSV\n"
           "      --plot FILE         write waveform, spectrum and IEEE 1789 chart as PNG\n"
           "  -q, --quiet             no text report on stdout\n"
           CLI_IMAGE_OPTIONS_HELP_AT("      ")
           "  -h, --help              this help\n"
           "  -V, --version           version\n\n"
           "Exit status: 0 ok, 1 the data could not be analysed, 2 bad usage.\n");
    cli_help_footer();
}

typedef struct flicker_args {
    const char *psf, *calib, *json, *csv, *series, *plot;
    int have_exposure, have_rpm, have_direction, quiet;
    long threads;
    const char *rpm_origin, *direction_origin;
    double option_exposure_s;   /* --exposure (each frame may have its own otherwise) */
    sc_analyser_options analyser;
    sc_point sources[MAX_SOURCES];
    sc_image_read_options read;
} flicker_args;

/* A relative uncertainty: a fraction (0.001) or a percentage (0.1%), from 0 to 50 %. */
static int parse_relative(const char *opt, const char *text, double *out)
{
    char *end;
    double v = strtod(text, &end);
    if (end != text && *end == '%' && end[1] == '\0') {
        v /= 100;
        end++;
    }
    if (end == text || *end || !isfinite(v) || v < 0 || v > 0.5)
        return cli_usage_error(CMD, "%s: '%s': expected a relative uncertainty from 0 to 50 %% "
                                    "(0.001 or 0.1%%)", opt, text);
    *out = v;
    return EXIT_OK;
}

/* X,Y=FREQ: a reference source and its frequency. */
static int parse_reference(const char *text, sc_analyser_options *o)
{
    const char *eq = strchr(text, '=');
    char xy[128];
    if (!eq || (size_t)(eq - text) >= sizeof xy)
        return cli_usage_error(CMD, "--reference: '%s': expected X,Y=FREQ (e.g. 180,160=96kHz)", text);
    memcpy(xy, text, (size_t)(eq - text));
    xy[eq - text] = '\0';
    char *end;
    o->reference.x = strtod(xy, &end);
    const char *s = end + 1;
    if (end == xy || *end != ',' || (o->reference.y = strtod(s, &end), end == s || *end) ||
        !isfinite(o->reference.x) || !isfinite(o->reference.y))
        return cli_usage_error(CMD, "--reference: '%s': expected X,Y=FREQ (e.g. 180,160=96kHz)", text);
    if (cli_quantity(CMD, "--reference", eq + 1, SC_UNIT_FREQUENCY, SC_POSITIVE, &o->reference_hz))
        return EXIT_USAGE;
    o->reference_given = 1;
    return EXIT_OK;
}

static int parse_point(const char *text, sc_point *p)
{
    char *end;
    p->x = strtod(text, &end);
    if (end == text || *end != ',')
        return -1;
    const char *s = end + 1;
    p->y = strtod(s, &end);
    return end == s || *end || !isfinite(p->x) || !isfinite(p->y) ? -1 : 0;
}

/* The options of the rig, the time base and the recovery: 1 taken, 0 not one of them,
 * -1 bad usage (reported). */
static int analysis_option(flicker_args *a, int c, const char *arg)
{
    long lv;
    sc_error err;
    sc_analyser_options *o = &a->analyser;
    switch (c) {
    case 'e':
        if (cli_quantity(CMD, "--exposure", arg, SC_UNIT_TIME, SC_POSITIVE, &a->option_exposure_s))
            return -1;
        a->have_exposure = 1;
        return 1;
    case 'r':
        if (cli_quantity(CMD, "--rpm", arg, SC_UNIT_SPEED, SC_POSITIVE, &o->rotation.rpm))
            return -1;
        a->have_rpm = 1;
        return 1;
    case 'd':
        if (sc_direction_parse(arg, &o->rotation.direction, &err)) {
            cli_usage_error(CMD, "--direction: %s", err.message);
            return -1;
        }
        a->have_direction = 1;
        return 1;
    case 's':
        if (o->source_count == MAX_SOURCES) {
            cli_usage_error(CMD, "at most %d --source options", MAX_SOURCES);
            return -1;
        }
        if (parse_point(arg, &a->sources[o->source_count])) {
            cli_usage_error(CMD, "--source: '%s': expected X,Y in pixels", arg);
            return -1;
        }
        o->sources = a->sources;
        o->source_count++;
        return 1;
    case 'a':
        if (cli_quantity(CMD, "--start-angle", arg, SC_UNIT_ANGLE, SC_ANY_SIGN,
                         &o->rotation.start_angle_deg))
            return -1;
        o->start_angle_given = 1;
        return 1;
    case 'm':
        if (sc_method_parse(arg, &o->method, &err)) {
            cli_usage_error(CMD, "--method: %s", err.message);
            return -1;
        }
        o->method_given = 1;
        return 1;
    case 'n':
        if (cli_integer(CMD, "--samples", arg, 8, 1 << 20, &lv))
            return -1;
        o->samples = (size_t)lv;
        return 1;
    case 'A':
        if (sc_accuracy_parse(arg, &o->accuracy, &err)) {
            cli_usage_error(CMD, "--accuracy: %s", err.message);
            return -1;
        }
        return 1;
    case 'U':
        if (parse_relative("--rpm-uncertainty", arg, &o->rpm_uncertainty))
            return -1;
        return 1;
    case 'E':
        if (parse_relative("--exposure-uncertainty", arg, &o->exposure_uncertainty))
            return -1;
        return 1;
    case 'R':
        if (parse_reference(arg, o))
            return -1;
        return 1;
    default:
        return 0;
    }
}

/* The combinations and ranges the options must satisfy, and the outputs' paths. */
static int args_check(flicker_args *a)
{
    const sc_analyser_options *o = &a->analyser;
    if (!a->psf == !a->calib)
        return cli_usage_error(CMD, "give exactly one of --psf PSF.tif or --calib calib.json");
    /* Only a --calib file can carry the rig's speed. */
    if (!a->have_rpm && a->psf)
        return cli_usage_error(CMD, "--rpm is required (e.g. --rpm 15000), or a --calib file made with "
                                    "calibrate --rpm R");
    if (a->have_exposure && a->option_exposure_s > MAX_EXPOSURE_S)
        return cli_usage_error(CMD, "--exposure: %g s is absurd for a spinning-grating frame (at most %g s)",
                               a->option_exposure_s, MAX_EXPOSURE_S);
    if (o->rotation.rpm > MAX_RPM)
        return cli_usage_error(CMD, "--rpm: %g rpm is absurd (at most %g)", o->rotation.rpm, MAX_RPM);
#ifndef HAVE_CAIRO
    if (a->plot)
        return cli_usage_error(CMD, "--plot: spincam was built without cairo: install libcairo2-dev and "
                                    "configure again");
#endif
    const cli_output outs[] = {{"--json", a->json, SC_OUTPUT_TEXT}, {"--csv", a->csv, SC_OUTPUT_TEXT},
                               {"--series", a->series, SC_OUTPUT_TEXT}, {"--plot", a->plot, SC_OUTPUT_BINARY}};
    int to_stdout, rc = cli_check_outputs(CMD, outs, sizeof outs / sizeof outs[0], &to_stdout);
    /* An output on standard output replaces the text report there. */
    if (to_stdout)
        a->quiet = 1;
    return rc;
}

static int parse_args(int argc, char **argv, flicker_args *a, int *done)
{
    static const struct option longopts[] = {
        {"psf", required_argument, NULL, 'p'}, {"calib", required_argument, NULL, 'C'},
        {"exposure", required_argument, NULL, 'e'}, {"rpm", required_argument, NULL, 'r'},
        {"direction", required_argument, NULL, 'd'}, {"source", required_argument, NULL, 's'},
        {"start-angle", required_argument, NULL, 'a'}, {"method", required_argument, NULL, 'm'},
        {"samples", required_argument, NULL, 'n'}, {"accuracy", required_argument, NULL, 'A'},
        {"json", required_argument, NULL, 'j'}, {"csv", required_argument, NULL, 'v'},
        {"plot", required_argument, NULL, 'P'}, {"quiet", no_argument, NULL, 'q'},
        {"series", required_argument, NULL, 'S'},
        {"rpm-uncertainty", required_argument, NULL, 'U'},
        {"exposure-uncertainty", required_argument, NULL, 'E'},
        {"reference", required_argument, NULL, 'R'},
        {"find-sources", no_argument, NULL, 'F'}, {"threads", required_argument, NULL, 'T'},
        {"channel", required_argument, NULL, 'c'}, {"max-pixels", required_argument, NULL, 'X'},
        {"max-memory", required_argument, NULL, 'M'},
        {"help", no_argument, NULL, 'h'}, {"version", no_argument, NULL, 'V'}, {NULL, 0, NULL, 0}};
    int c;
    sc_analyser_options *o = &a->analyser;
    *done = 0;
    opterr = 0;
    optind = 1;
    while ((c = getopt_long(argc, argv, ":qhV", longopts, NULL)) != -1) {
        int r = analysis_option(a, c, optarg);
        if (r < 0)
            return EXIT_USAGE;
        if (r > 0)
            continue;
        switch (c) {
        case 'p': a->psf = optarg; break;
        case 'C': a->calib = optarg; break;
        case 'j': a->json = optarg; break;
        case 'v': a->csv = optarg; break;
        case 'S': a->series = optarg; break;
        case 'P': a->plot = optarg; break;
        case 'q': a->quiet = 1; break;
        case 'F': o->find_sources = 1; break;
        case 'T':
            if (cli_integer(CMD, "--threads", optarg, 1, MAX_THREADS, &a->threads))
                return EXIT_USAGE;
            break;
        case 'c':
            if (cli_channel(CMD, optarg, &a->read))
                return EXIT_USAGE;
            break;
        case 'X':
            if (cli_max_pixels(CMD, optarg, &a->read))
                return EXIT_USAGE;
            break;
        case 'M':
            /* One budget for the images read and for each recovery's working arrays
             * (which --samples sizes). */
            if (cli_max_memory(CMD, optarg, &a->read.max_bytes))
                return EXIT_USAGE;
            o->max_memory_bytes = a->read.max_bytes;
            break;
        case 'h': usage(); *done = 1; return EXIT_OK;
        case 'V': *done = 1; return cli_version(CMD);
        case ':': return cli_usage_error(CMD, "option '%s' needs a value", argv[optind - 1]);
        default: return cli_unknown_option(CMD, argv[optind - 1], longopts);
        }
    }
    if (optind == argc)
        return cli_usage_error(CMD, "no frame given");
    return args_check(a);
}

/* The calibration: loaded, or made from --psf (its notes printed). */
static int load_calibration(const flicker_args *a, sc_calibration *cal)
{
    sc_error err;
    if (a->calib)
        return sc_calibration_load_limited(a->calib, &a->read, cal, &err) ? cli_data_error(CMD, &err) : EXIT_OK;
    sc_image img = {0};
    if (sc_image_read(a->psf, &a->read, 0, &img, &err))
        return cli_data_error(CMD, &err);
    sc_calibrate_options copts;
    sc_calibrate_options_init(&copts);
    sc_status st = sc_calibrate(&img, NULL, a->psf, &copts, cal, &err);
    sc_image_free(&img);
    if (st)
        return cli_data_error(CMD, &err);
    for (size_t i = 0; i < cal->notes.count; i++)
        cli_warn(CMD, "%s: %s", a->psf, cal->notes.items[i]);
    return EXIT_OK;
}

/* rpm and direction: the options, else the calibration's rig block (direction: else ccw). */
static int resolve_rig(flicker_args *a, const sc_calibration *cal)
{
    sc_rotation *rot = &a->analyser.rotation;
    a->rpm_origin = a->direction_origin = SC_ORIGIN_OPTION;
    if (!a->have_rpm) {
        if (!(cal->rig.rpm > 0))
            return cli_usage_error(CMD, "--rpm is required (e.g. --rpm 15000)%s",
                                   a->calib ? ": the calibration holds no rig speed (calibrate --rpm R stores one)"
                                            : ", or a --calib file made with calibrate --rpm R");
        rot->rpm = cal->rig.rpm;
        a->rpm_origin = SC_ORIGIN_CALIBRATION;
    }
    if (!a->have_direction) {
        rot->direction = cal->rig.direction ? (sc_direction)cal->rig.direction : SC_CCW;
        a->direction_origin = cal->rig.direction ? SC_ORIGIN_CALIBRATION : SC_ORIGIN_DEFAULT;
    }
    return EXIT_OK;
}

/* The exposure of one frame: --exposure, else the frame's EXIF ExposureTime, else the
 * calibration's rig block. */
static int resolve_exposure(const flicker_args *a, const sc_calibration *cal, const char *path,
                            double *exposure_s, const char **origin)
{
    sc_error err;
    double exif = 0;
    if (sc_image_exposure_time(path, &exif, &err))
        return cli_data_error(CMD, &err);
    if (a->have_exposure) {
        if (exif > 0 && fabs(exif - a->option_exposure_s) > 0.01 * a->option_exposure_s)
            cli_warn(CMD, "%s: --exposure %.6g ms differs from the frame's EXIF ExposureTime %.6g ms: using "
                     "--exposure", path, a->option_exposure_s * 1e3, exif * 1e3);
        *exposure_s = a->option_exposure_s;
        *origin = SC_ORIGIN_OPTION;
    } else if (exif > 0) {
        if (exif > MAX_EXPOSURE_S)
            return cli_usage_error(CMD, "%s: EXIF ExposureTime %g s is absurd for a spinning-grating frame (at "
                                        "most %g s): give --exposure", path, exif, MAX_EXPOSURE_S);
        *exposure_s = exif;
        *origin = SC_ORIGIN_EXIF;
    } else if (cal->rig.exposure_s > 0) {
        *exposure_s = cal->rig.exposure_s;
        *origin = SC_ORIGIN_CALIBRATION;
    } else {
        return cli_usage_error(CMD, "--exposure is required (e.g. --exposure 0.95ms): %s has no EXIF "
                                    "ExposureTime and %s", path,
                               a->calib ? "the calibration no rig exposure (calibrate --exposure T stores one)"
                                        : "--psf carries no rig settings");
    }
    return EXIT_OK;
}

/* The analyser of every frame. A sweep too short to recover anything is a usage mistake
 * (exit 2); the analyser's other refusals are the data's. */
static int make_analyser(flicker_args *a, const sc_calibration *cal, sc_analyser **an)
{
    sc_error err;
    *an = NULL;
    if (sc_analyser_check_sweep(cal, &a->analyser.rotation, &err))
        return cli_usage_error(CMD, "%s", err.message);
    a->analyser.calibration_name = a->calib ? a->calib : a->psf;
    sc_status st = sc_analyser_new(cal, &a->analyser, an, &err);
    if (*an) {
        const sc_notes *notes = sc_analyser_notes(*an);
        for (size_t i = 0; i < notes->count; i++)
            cli_warn(CMD, "%s", notes->items[i]);
    }
    return st ? cli_data_error(CMD, &err) : EXIT_OK;
}

/* One frame's outcome: its reports, or why it could not be read or analysed. */
typedef struct frame_result {
    sc_frame_reports reports;
    sc_status status;
    sc_error error;
    const char *exposure_origin;
} frame_result;

static void analyse_frame(sc_analyser *an, const char *path, const sc_image_read_options *read,
                          frame_result *out)
{
    sc_image frame = {0};
    memset(&out->reports, 0, sizeof out->reports);
    out->status = sc_image_read(path, read, 0, &frame, &out->error);
    if (out->status == SC_OK)
        out->status = sc_analyser_run(an, &frame, path, &out->reports, &out->error);
    sc_image_free(&frame);
}

/* What analysing a frame says on stderr, in the order it happened; returns 1 when the
 * frame itself failed, and counts the sources refused in *refused. A refused source is in
 * the report too: it fails the run only when it was named with --source (an error here),
 * or when no source at all was analysed (analyse_frames); else a warning. */
static size_t print_frame(const frame_result *r, int named, size_t *refused)
{
    const sc_frame_reports *fr = &r->reports;
    for (size_t i = 0; i < fr->notes.count; i++)
        cli_warn(CMD, "%s", fr->notes.items[i]);
    for (size_t i = 0; i < fr->failure_count; i++) {
        if (named)
            cli_data_error(CMD, &fr->failures[i].error);
        else
            cli_warn(CMD, "refused: %s", fr->failures[i].error.message);
    }
    *refused += fr->failure_count;
    if (r->status)
        cli_data_error(CMD, &r->error);
    return r->status != SC_OK;
}

/* What the report rests on: the analyser's settings, the rig settings' origins, the
 * calibration file and its SHA-256, the image options. */
static int fill_run(const flicker_args *a, const sc_analyser *an, double exposure_s, const char *exposure_origin,
                    sc_report_run *run)
{
    static const char *const channels[] = {"luminance", "red", "green", "blue"};
    sc_report_run_init(run, CMD, PACKAGE_VERSION, &a->analyser, sc_analyser_recover_options(an));
    run->exposure_s = exposure_s;
    run->rpm_origin = a->rpm_origin;
    run->direction_origin = a->direction_origin;
    run->exposure_origin = exposure_origin;
    run->calibration_file = a->calib ? a->calib : a->psf;
    run->calibration_kind = a->calib ? "calibration json" : "psf image";
    sc_error err;
    if (sc_file_sha256(run->calibration_file, run->calibration_sha256, &err))
        return cli_data_error(CMD, &err);
    run->channel = channels[a->read.channel + 1];
    run->max_pixels = a->read.max_pixels ? a->read.max_pixels : SC_IMAGE_DEFAULT_MAX_PIXELS;
    run->max_memory_bytes = a->read.max_bytes;
    return EXIT_OK;
}

/* all: every source, refused ones too (text, JSON, CSV); entries: the analysed ones
 * (series, plot). */
static int write_outputs(const flicker_args *a, const sc_report_run *run, const sc_report_entry *all,
                         size_t all_count, const sc_report_entry *entries, size_t count, size_t frames)
{
    sc_error err;
    if (!a->quiet) {
        sc_report_text_run(stdout, run, &err);
        for (size_t i = 0; i < all_count; i++) {
            if (i)
                putchar('\n');
            sc_report_text(stdout, &all[i], &err);
        }
        if (all_count > 1 || frames > 1) {
            putchar('\n');
            sc_report_summary(stdout, all, all_count, &err);
        }
    }
    if (a->json && sc_report_write_json(a->json, run, all, all_count, &err))
        return cli_data_error(CMD, &err);
    if (a->csv && sc_report_write_csv(a->csv, all, all_count, &err))
        return cli_data_error(CMD, &err);
    if (a->series && sc_report_write_series(a->series, entries, count, &err))
        return cli_data_error(CMD, &err);
    if (a->plot && count && plot_flicker_png(a->plot, entries, count, &err))
        return cli_data_error(CMD, &err);
    return EXIT_OK;
}

/* The reason of a refusal without the frame's name its message starts with. */
static const char *refusal_reason(const char *frame, const sc_source_failure *f)
{
    size_t n = strlen(frame);
    const char *m = f->error.message;
    return !strncmp(m, frame, n) && m[n] == ':' && m[n + 1] == ' ' ? m + n + 2 : m;
}

/* Every frame's reports, in frame order, as report entries: with refused (1) the refused
 * sources too, each in its place among the frame's sources. */
static sc_report_entry *collect_entries(char **paths, const frame_result *res, size_t frames, int refused,
                                        size_t *count)
{
    size_t n = 0;
    for (size_t f = 0; f < frames; f++)
        n += res[f].reports.count + (refused ? res[f].reports.failure_count : 0);
    *count = n;
    sc_report_entry *e = malloc((n ? n : 1) * sizeof *e);
    if (!e)
        return NULL;
    n = 0;
    for (size_t f = 0; f < frames; f++) {
        const sc_frame_reports *fr = &res[f].reports;
        size_t i = 0, j = refused ? 0 : fr->failure_count;
        while (i < fr->count || j < fr->failure_count) {
            if (j < fr->failure_count && (i == fr->count || fr->failures[j].source < fr->source[i])) {
                const sc_source_failure *x = &fr->failures[j++];
                e[n++] = (sc_report_entry){paths[f], x->source, NULL, res[f].exposure_origin,
                                           refusal_reason(paths[f], x), x->x, x->y};
            } else {
                e[n++] = (sc_report_entry){paths[f], fr->source[i], &fr->reports[i], res[f].exposure_origin,
                                           NULL, 0, 0};
                i++;
            }
        }
    }
    return e;
}

/* Frames shared out to --threads workers: each takes the next frame not yet taken. */
typedef struct frame_queue {
    sc_analyser *an;
    char **paths;
    const sc_image_read_options *read;
    frame_result *res;
    size_t frames, next;
    pthread_mutex_t lock;
} frame_queue;

static void *frame_worker(void *arg)
{
    frame_queue *q = arg;
    for (;;) {
        pthread_mutex_lock(&q->lock);
        size_t f = q->next < q->frames ? q->next++ : q->frames;
        pthread_mutex_unlock(&q->lock);
        if (f == q->frames)
            return NULL;
        analyse_frame(q->an, q->paths[f], q->read, &q->res[f]);
    }
}

/* Analyses every frame on `threads` threads (the calling one among them) with the first
 * frame's analyser; what each frame says is printed afterwards in frame order, as one
 * thread would have printed it (analyse_frames). */
static void analyse_parallel(sc_analyser *an, char **paths, const sc_image_read_options *read, frame_result *res,
                             size_t frames, size_t threads)
{
    frame_queue q = {an, paths, read, res, frames, 0, PTHREAD_MUTEX_INITIALIZER};
    pthread_t *tid = calloc(threads, sizeof *tid);
    size_t started = 0;
    for (; tid && started + 1 < threads && started + 1 < frames; started++)
        if (pthread_create(&tid[started], NULL, frame_worker, &q))
            break; /* fewer threads than asked: the others share the frames */
    frame_worker(&q);
    for (size_t i = 0; i < started; i++)
        pthread_join(tid[i], NULL);
    free(tid);
}

/* Frames are analysed by the first frame's analyser; a frame whose EXIF exposure differs
 * gets an analyser of its own. */
static int analyse_frames(flicker_args *a, const sc_calibration *cal, sc_analyser *an, char **paths, size_t frames)
{
    sc_error err;
    frame_result *res = calloc(frames, sizeof *res);
    if (!res) {
        sc_error_set(&err, SC_ERR_NOMEM, "out of memory for the reports");
        return cli_data_error(CMD, &err);
    }
    size_t failed = 0, analysed = 0, refused = 0;
    const int named = a->analyser.source_count > 0;
    int rc = EXIT_OK, parallel = a->threads > 1 && frames > 1;
    const double first_exposure_s = a->analyser.rotation.exposure_s;
    /* --threads: every frame analysed at once by the first frame's analyser; below, a frame
     * that turns out to need its own (another EXIF exposure) is analysed again with it, one
     * whose exposure is refused is dropped, so that what is printed and reported is what
     * one thread gives. */
    if (parallel)
        analyse_parallel(an, paths, &a->read, res, frames, (size_t)a->threads);
    for (size_t f = 0; f < frames; f++) {
        double exposure_s = first_exposure_s;
        const char *origin = a->rpm_origin; /* replaced below */
        if (resolve_exposure(a, cal, paths[f], &exposure_s, &origin) != EXIT_OK) {
            sc_frame_reports_free(&res[f].reports);
            res[f].exposure_origin = origin;
            failed++;
            continue;
        }
        res[f].exposure_origin = origin;
        sc_analyser *own = NULL;
        if (exposure_s != first_exposure_s) {
            sc_frame_reports_free(&res[f].reports);
            a->analyser.rotation.exposure_s = exposure_s;
            int mrc = make_analyser(a, cal, &own);
            a->analyser.rotation.exposure_s = first_exposure_s;
            if (mrc != EXIT_OK) {
                sc_analyser_free(own);
                failed++;
                continue;
            }
        }
        if (!parallel || own)
            analyse_frame(own ? own : an, paths[f], &a->read, &res[f]);
        sc_analyser_free(own);
        failed += print_frame(&res[f], named, &refused);
        analysed += res[f].reports.count;
        /* Out of memory ends the run: what follows would fail the same way. */
        if (res[f].status == SC_ERR_NOMEM) {
            rc = EXIT_DATA;
            break;
        }
    }
    if (rc == EXIT_OK && analysed == 0) {
        if (refused) {
            sc_error_set(&err, SC_ERR_NODATA, "no source could be analysed in %s: %zu refused (above)",
                         frames == 1 ? paths[0] : "the frames", refused);
            cli_data_error(CMD, &err);
        } else if (!failed) {
            sc_error_set(&err, SC_ERR_NODATA, "no point source with lobes found in %s",
                         frames == 1 ? paths[0] : "the frames");
            cli_data_error(CMD, &err);
        }
        rc = EXIT_DATA;
    } else if (rc == EXIT_OK) {
        size_t count, all_count;
        sc_report_entry *entries = collect_entries(paths, res, frames, 0, &count);
        sc_report_entry *all = collect_entries(paths, res, frames, 1, &all_count);
        if (!entries || !all) {
            sc_error_set(&err, SC_ERR_NOMEM, "out of memory for the reports");
            rc = cli_data_error(CMD, &err);
        } else {
            sc_report_run run;
            rc = fill_run(a, an, first_exposure_s, res[0].exposure_origin, &run);
            if (rc == EXIT_OK)
                rc = write_outputs(a, &run, all, all_count, entries, count, frames);
            if (rc == EXIT_OK && (failed || (named && refused)))
                rc = EXIT_DATA;
        }
        free(entries);
        free(all);
    }
    for (size_t f = 0; f < frames; f++)
        sc_frame_reports_free(&res[f].reports);
    free(res);
    return rc;
}

int sc_cli_flicker(int argc, char **argv)
{
    flicker_args a;
    memset(&a, 0, sizeof a);
    sc_analyser_options_init(&a.analyser);
    sc_image_read_options_init(&a.read);
    a.read.max_bytes = a.analyser.max_memory_bytes = cli_default_max_memory();
    a.threads = 1;
    int done, rc = parse_args(argc, argv, &a, &done);
    if (rc != EXIT_OK || done)
        return rc;
    sc_calibration cal;
    memset(&cal, 0, sizeof cal);
    sc_analyser *an = NULL;
    char **paths = argv + optind;
    const char *origin;
    /* The first frame's exposure is checked before any work; the others' as they come. */
    if ((rc = load_calibration(&a, &cal)) == EXIT_OK && (rc = resolve_rig(&a, &cal)) == EXIT_OK &&
        (rc = resolve_exposure(&a, &cal, paths[0], &a.analyser.rotation.exposure_s, &origin)) == EXIT_OK &&
        (rc = make_analyser(&a, &cal, &an)) == EXIT_OK)
        rc = analyse_frames(&a, &cal, an, paths, (size_t)(argc - optind));
    sc_analyser_free(an);
    sc_calibration_free(&cal);
    return rc;
}
