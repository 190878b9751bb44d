/* spincam flicker: frame(s) + calibration + exposure + rpm -> flicker report per source. */
#include "cli.h"
#include "config.h"
#include "plot.h"

#include <getopt.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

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
           "                          --calib file's rig block)\n"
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
           "      --rpm-uncertainty U relative 1-sigma of --rpm (0.1%%, 0.001; default 0.1%%)\n"
           "      --exposure-uncertainty U  relative 1-sigma of --exposure (default 0.1%%)\n"
           "      --reference X,Y=FREQ  the source at X,Y flickers at FREQ (e.g. the rig's LED):\n"
           "                          calibrates the time base of every source on it\n"
           "      --json FILE         write the report as JSON (schema spincam-flicker/2)\n"
           "      --csv FILE          write the metrics table as CSV (one row per source and\n"
           "                          frame, columns named by their JSON keys)\n"
           "      --series FILE       write the waveforms, impulse responses and spectra as CSV\n"
           "      --plot FILE         write waveform, spectrum and IEEE 1789 chart as PNG\n"
           "  -q, --quiet             no text report on stdout\n"
           CLI_IMAGE_OPTIONS_HELP
           "  -h, --help              this help\n"
           "  -V, --version           version\n\n"
           "Exit status: 0 ok, 1 the data could not be analysed, 2 bad usage.\n");
}

/* --accuracy presets, chosen from analysis/accuracy-time.md (see apply_accuracy). */
typedef enum accuracy { ACCURACY_BALANCED = 0, ACCURACY_FAST, ACCURACY_BEST } accuracy;

typedef struct flicker_args {
    const char *psf, *calib, *json, *csv, *series, *plot;
    double exposure_s, rpm, start_angle_deg;
    int have_exposure, have_rpm, have_direction, have_start, have_method, have_samples, quiet, find_sources;
    accuracy accuracy;
    double rpm_uncertainty, exposure_uncertainty;
    int have_reference;
    sc_point reference;
    double reference_hz;
    sc_direction direction;
    const char *rpm_origin, *direction_origin;
    const char *exposure_origin; /* of the first frame (each frame has its own) */
    sc_point sources[MAX_SOURCES];
    size_t source_count;
    sc_recover_options recover;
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
static int parse_reference(const char *text, flicker_args *a)
{
    const char *eq = strchr(text, '=');
    char xy[128];
    if (!eq || (size_t)(eq - text) >= sizeof xy)
        return cli_usage_error(CMD, "--reference: '%s': expected X,Y=FREQ (e.g. 180,160=96kHz)", text);
    memcpy(xy, text, (size_t)(eq - text));
    xy[eq - text] = '\0';
    char *end;
    a->reference.x = strtod(xy, &end);
    const char *s = end + 1;
    if (end == xy || *end != ',' || (a->reference.y = strtod(s, &end), end == s || *end) ||
        !isfinite(a->reference.x) || !isfinite(a->reference.y))
        return cli_usage_error(CMD, "--reference: '%s': expected X,Y=FREQ (e.g. 180,160=96kHz)", text);
    if (cli_quantity(CMD, "--reference", eq + 1, SC_UNIT_FREQUENCY, SC_POSITIVE, &a->reference_hz))
        return EXIT_USAGE;
    a->have_reference = 1;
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

/* The presets (analysis/accuracy-time.md, fixture scenes bright to dim): tv is the most
 * accurate method on square-wave flicker and close to direct on a sine; its accuracy
 * stops changing after ~30 iterations and more samples than one per pixel of arc (auto)
 * add time, not accuracy.
 *   fast:     tv, 512 samples, 30 iterations: 1/4-1/3 of the time (the resolvable limit
 *             falls to what 512 samples over the exposure carry);
 *   balanced: tv, auto samples, 100 iterations (tolerance 1e-5): the default;
 *   best:     tv, auto samples, 1000 iterations (tolerance 1e-7): ~2x the time, for
 *             signals whose TV problem converges slowly.
 * --method and --samples given explicitly win over the preset. */
static void apply_accuracy(flicker_args *a)
{
    static const struct {
        size_t samples, iterations;
        double tolerance;
    } preset[] = {[ACCURACY_BALANCED] = {0, 100, 1e-5}, [ACCURACY_FAST] = {512, 30, 1e-4},
                  [ACCURACY_BEST] = {0, 1000, 1e-7}};
    if (!a->have_method)
        a->recover.method = SC_METHOD_TV;
    if (!a->have_samples)
        a->recover.samples = preset[a->accuracy].samples;
    a->recover.max_iterations = preset[a->accuracy].iterations;
    a->recover.tolerance = preset[a->accuracy].tolerance;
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
        {"find-sources", no_argument, NULL, 'F'},
        {"channel", required_argument, NULL, 'c'}, {"max-pixels", required_argument, NULL, 'X'},
        {"max-memory", required_argument, NULL, 'M'},
        {"help", no_argument, NULL, 'h'}, {"version", no_argument, NULL, 'V'}, {NULL, 0, NULL, 0}};
    int c;
    long lv;
    sc_error err;
    *done = 0;
    opterr = 0;
    optind = 1;
    while ((c = getopt_long(argc, argv, ":qhV", longopts, NULL)) != -1) {
        switch (c) {
        case 'p': a->psf = optarg; break;
        case 'C': a->calib = optarg; break;
        case 'e':
            if (cli_quantity(CMD, "--exposure", optarg, SC_UNIT_TIME, SC_POSITIVE, &a->exposure_s))
                return EXIT_USAGE;
            a->have_exposure = 1;
            break;
        case 'r':
            if (cli_quantity(CMD, "--rpm", optarg, SC_UNIT_SPEED, SC_POSITIVE, &a->rpm))
                return EXIT_USAGE;
            a->have_rpm = 1;
            break;
        case 'd':
            if (sc_direction_parse(optarg, &a->direction, &err))
                return cli_usage_error(CMD, "--direction: %s", err.message);
            a->have_direction = 1;
            break;
        case 's':
            if (a->source_count == MAX_SOURCES)
                return cli_usage_error(CMD, "at most %d --source options", MAX_SOURCES);
            if (parse_point(optarg, &a->sources[a->source_count]))
                return cli_usage_error(CMD, "--source: '%s': expected X,Y in pixels", optarg);
            a->source_count++;
            break;
        case 'a':
            if (cli_quantity(CMD, "--start-angle", optarg, SC_UNIT_ANGLE, SC_ANY_SIGN, &a->start_angle_deg))
                return EXIT_USAGE;
            a->have_start = 1;
            break;
        case 'm':
            if (sc_method_parse(optarg, &a->recover.method, &err))
                return cli_usage_error(CMD, "--method: %s", err.message);
            a->have_method = 1;
            break;
        case 'n':
            if (cli_integer(CMD, "--samples", optarg, 8, 1 << 20, &lv))
                return EXIT_USAGE;
            a->recover.samples = (size_t)lv;
            a->have_samples = 1;
            break;
        case 'A':
            if (!strcmp(optarg, "fast"))
                a->accuracy = ACCURACY_FAST;
            else if (!strcmp(optarg, "balanced"))
                a->accuracy = ACCURACY_BALANCED;
            else if (!strcmp(optarg, "best"))
                a->accuracy = ACCURACY_BEST;
            else
                return cli_usage_error(CMD, "--accuracy: '%s': expected fast, balanced or best", optarg);
            break;
        case 'U':
            if (parse_relative("--rpm-uncertainty", optarg, &a->rpm_uncertainty))
                return EXIT_USAGE;
            break;
        case 'E':
            if (parse_relative("--exposure-uncertainty", optarg, &a->exposure_uncertainty))
                return EXIT_USAGE;
            break;
        case 'R':
            if (parse_reference(optarg, a))
                return EXIT_USAGE;
            break;
        case 'j': a->json = optarg; break;
        case 'v': a->csv = optarg; break;
        case 'S': a->series = optarg; break;
        case 'P': a->plot = optarg; break;
        case 'q': a->quiet = 1; break;
        case 'F': a->find_sources = 1; break;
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
            a->recover.max_memory_bytes = a->read.max_bytes;
            break;
        case 'h': usage(); *done = 1; return EXIT_OK;
        case 'V': *done = 1; return cli_version(CMD);
        case ':': return cli_usage_error(CMD, "option '%s' needs a value", argv[optind - 1]);
        default: return cli_usage_error(CMD, "unknown option '%s'", argv[optind - 1]);
        }
    }
    apply_accuracy(a);
    if (optind == argc)
        return cli_usage_error(CMD, "no frame given");
    if (!a->psf == !a->calib)
        return cli_usage_error(CMD, "give exactly one of --psf PSF.tif or --calib calib.json");
    if (a->have_exposure && a->exposure_s > MAX_EXPOSURE_S)
        return cli_usage_error(CMD, "--exposure: %g s is absurd for a spinning-grating frame (at most %g s)",
                               a->exposure_s, MAX_EXPOSURE_S);
    if (a->rpm > MAX_RPM)
        return cli_usage_error(CMD, "--rpm: %g rpm is absurd (at most %g)", a->rpm, MAX_RPM);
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

/* A DC spot whose centre lies this close to the calibration image's border is cut off:
 * its centre, and so every lobe radius and angle, cannot be trusted. */
#define BORDER_PX 3.0

/* Refuses a calibration whose every source is cut off by the image border and warns about
 * single cut-off sources. Lobes off the image are normal (a source near a corner of a
 * long-focal-length rig): the calibration infers them from the PSF's period. */
static int check_calibration(const char *name, const sc_calibration *cal)
{
    size_t cut = 0;
    for (size_t i = 0; i < cal->count; i++) {
        const sc_psf *p = &cal->psfs[i];
        double d = fmin(fmin(p->x, p->y), fmin((double)cal->image_width - 1 - p->x,
                                               (double)cal->image_height - 1 - p->y));
        if (cal->image_width && d < BORDER_PX) {
            cut++;
            cli_warn(CMD, "%s: the source at (%.1f, %.1f) is cut off by the image border", name, p->x, p->y);
        }
    }
    if (cal->count && cut == cal->count) {
        sc_error err;
        sc_error_set(&err, SC_ERR_INVALID, "%s: every source is cut off by the image border: calibrate "
                                           "from an image that holds the whole DC spot and its lobes", name);
        return cli_data_error(CMD, &err);
    }
    return EXIT_OK;
}

/* rpm and direction: the options, else the calibration's rig block (direction: else ccw). */
static int resolve_rig(flicker_args *a, const sc_calibration *cal)
{
    a->rpm_origin = a->direction_origin = SC_ORIGIN_OPTION;
    if (!a->have_rpm) {
        if (!(cal->rig.rpm > 0))
            return cli_usage_error(CMD, "--rpm is required (e.g. --rpm 15000)%s",
                                   a->calib ? ": the calibration holds no rig speed (calibrate --rpm R stores one)"
                                            : ", or a --calib file made with calibrate --rpm R");
        a->rpm = cal->rig.rpm;
        a->rpm_origin = SC_ORIGIN_CALIBRATION;
    }
    if (!a->have_direction) {
        a->direction = cal->rig.direction ? (sc_direction)cal->rig.direction : SC_CCW;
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
        if (exif > 0 && fabs(exif - a->exposure_s) > 0.01 * a->exposure_s)
            cli_warn(CMD, "%s: --exposure %.6g ms differs from the frame's EXIF ExposureTime %.6g ms: using "
                     "--exposure", path, a->exposure_s * 1e3, exif * 1e3);
        *exposure_s = a->exposure_s;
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

/* The lobes must move some pixels during the exposure, or the options are wrong. */
static int check_sweep(const flicker_args *a, double exposure_s, const sc_calibration *cal)
{
    double sweep_deg = 6.0 * a->rpm * exposure_s, r = 0;
    for (size_t i = 0; i < cal->count; i++)
        r = fmax(r, cal->psfs[i].r_max_px);
    double arc_px = sweep_deg * M_PI / 180.0 * r;
    if (r > 0 && arc_px < 8.0)
        return cli_usage_error(CMD, "--rpm %g with --exposure %g s sweeps %.3g deg: the lobes (radius %.0f px) "
                                    "move %.2g px, too little to recover a signal (check both options)",
                               a->rpm, exposure_s, sweep_deg, r, arc_px);
    return EXIT_OK;
}

static int load_calibration(const flicker_args *a, sc_calibration *cal)
{
    sc_error err;
    if (a->calib) {
        if (sc_calibration_load(a->calib, cal, &err))
            return cli_data_error(CMD, &err);
        return check_calibration(a->calib, cal);
    }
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
    return check_calibration(a->psf, cal);
}

/* The frame's clipping level: a plateau of >= 3 pixels at exactly the maximum of an
 * integer image (a real optical peak is never flat to the last bit); 0 = none. */
static double saturation_level(const sc_image *frame)
{
    if (frame->is_float)
        return 0;
    size_t n = frame->width * frame->height, at = 0;
    float maxv = -INFINITY;
    for (size_t i = 0; i < n; i++)
        maxv = frame->data[i] > maxv ? frame->data[i] : maxv;
    for (size_t i = 0; i < n; i++)
        at += frame->data[i] == maxv;
    return at >= 3 && maxv > 0 ? maxv : 0;
}

/* Pixels at the clipping level in the band of radii the recovery reads around (x, y)
 * (the DC spot inside it may saturate harmlessly). */
static size_t saturated_lobe_pixels(const sc_image *frame, double level, const sc_calibration *cal,
                                    double x, double y, const sc_point *others, size_t n_others)
{
    if (!(level > 0))
        return 0;
    const sc_psf *psf = sc_calibration_for(cal, x, y);
    double r0 = psf->r_min_px, r1 = psf->r_max_px;
    long y0 = (long)floor(y - r1), y1 = (long)ceil(y + r1), x0 = (long)floor(x - r1), x1 = (long)ceil(x + r1);
    size_t count = 0;
    /* The level test first: clipped pixels are rare, so the radius is seldom needed. */
    for (long v = y0 < 0 ? 0 : y0; v <= y1 && v < (long)frame->height; v++)
        for (long u = x0 < 0 ? 0 : x0; u <= x1 && u < (long)frame->width; u++) {
            if (!(frame->data[(size_t)v * frame->width + (size_t)u] >= level))
                continue;
            double r = hypot((double)u - x, (double)v - y);
            /* another source's clipped DC spot on this one's band is not this one's light */
            int other_dc = 0;
            for (size_t k = 0; k < n_others && !other_dc; k++)
                other_dc = hypot((double)u - others[k].x, (double)v - others[k].y) < 15.0 &&
                           hypot(others[k].x - x, others[k].y - y) >= 1.0;
            count += r >= r0 && r <= r1 && !other_dc;
        }
    return count;
}

/* Analysed sources of all frames. */
typedef struct results {
    sc_flicker_report *reports;
    sc_report_entry *entries;
    size_t count, cap;
} results;

static int results_grow(results *r)
{
    if (r->count < r->cap)
        return 0;
    size_t cap = r->cap ? 2 * r->cap : 8;
    sc_flicker_report *rep = realloc(r->reports, cap * sizeof *rep);
    if (!rep)
        return -1;
    r->reports = rep;
    sc_report_entry *ent = realloc(r->entries, cap * sizeof *ent);
    if (!ent)
        return -1;
    r->entries = ent;
    r->cap = cap;
    return 0;
}

/* Recovers and analyses every source of one frame; returns the number that failed. */
static size_t analyse_frame(const char *path, const flicker_args *a, double exposure_s, const char *exposure_origin,
                            const sc_calibration *cal, sc_spectrum_context *ctx, results *res, int *fatal)
{
    sc_error err;
    sc_image frame = {0};
    if (sc_image_read(path, &a->read, 0, &frame, &err)) {
        cli_data_error(CMD, &err);
        return 1;
    }
    sc_point *points = NULL;
    size_t count = a->source_count;
    if (count == 0) {
        sc_source_options so;
        sc_source_options_init(&so);
        so.frame_only = a->find_sources;
        sc_notes notes = {0};
        sc_status st = sc_sources_select(&frame, cal, &so, &points, &count, &notes, &err);
        for (size_t i = 0; i < notes.count; i++)
            cli_warn(CMD, "%s: %s", path, notes.items[i]);
        sc_notes_free(&notes);
        if (st) {
            sc_error_prefix(&err, "%s", path);
            cli_data_error(CMD, &err);
            sc_image_free(&frame);
            return 1;
        }
    }
    const sc_point *pts = points ? points : a->sources;
    sc_rotation rot = {a->rpm, exposure_s, a->direction, a->have_start ? a->start_angle_deg : 0, 0};
    sc_recover_options ro = a->recover;
    ro.start_angle_given = a->have_start;
    ro.others = pts;
    ro.n_others = count;
    sc_flicker_options fo;
    sc_flicker_options_init(&fo);
    fo.exposure_s = exposure_s;
    fo.rpm_uncertainty = a->rpm_uncertainty;
    fo.exposure_uncertainty = a->exposure_uncertainty;
    double clip = saturation_level(&frame);
    size_t failed = 0;
    for (size_t i = 0; i < count; i++) {
        sc_signal sig;
        memset(&sig, 0, sizeof sig);
        /* A lamp the calibration did not hold may be of another colour: its kernel is
         * stretched to the lobe radius the frame shows (before any consistency check of
         * that radius), or, when that cannot be measured, the source is refused. */
        const sc_psf *cp = sc_calibration_for(cal, pts[i].x, pts[i].y);
        sc_psf scaled;
        memset(&scaled, 0, sizeof scaled);
        sc_calibration one = *cal;
        double scale = 1.0;
        if (hypot(cp->x - pts[i].x, cp->y - pts[i].y) > 6.0) {
            double rf = 0, rc = 0;
            int nm = 0;
            for (size_t k = 0; k < cp->lobe_count && k < SC_PSF_MAX_LOBES; k++)
                if (cp->lobe_measured[k]) {
                    rc += cp->lobe_radius_px[k];
                    nm++;
                }
            rc = nm ? rc / nm : 0;
            if (sc_psf_frame_lobe_radius(&frame, pts[i].x, pts[i].y, cp, &rf, &err) || !(rf > 0) || !(rc > 0)) {
                sc_error_set(&err, SC_ERR_NODATA, "%s: source at (%.1f, %.1f): the calibration holds no lamp "
                             "there (nearest at (%.1f, %.1f)) and the frame shows no lobe ring to scale its "
                             "kernel to (its colour may differ)", path, pts[i].x, pts[i].y, cp->x, cp->y);
                cli_data_error(CMD, &err);
                failed++;
                continue;
            }
            scale = rf / rc;
            if (fabs(scale - 1.0) > 0.03) {
                if (sc_psf_scaled(cp, scale, &scaled, &err)) {
                    cli_data_error(CMD, &err);
                    failed++;
                    continue;
                }
                one.count = 1;
                one.psfs = &scaled;
            } else {
                scale = 1.0;
            }
        }
        const sc_calibration *use = scale != 1.0 ? &one : cal;
        sc_status rst = sc_recover_signal(&frame, use, pts[i].x, pts[i].y, &rot, &ro, &sig, &err);
        if (!rst && scale != 1.0)
            sc_notes_add(&sig.notes, "the calibration's lamp at (%.1f, %.1f) has another colour: its kernel was "
                         "scaled radially by %.4f to the lobe radius the frame shows (%.1f px)", cp->x, cp->y,
                         scale, scale * cp->lobe_radius_px[0]);
        sc_image_free(&scaled.kernel);
        if (rst) {
            sc_error_prefix(&err, "%s: source at (%.1f, %.1f)", path, pts[i].x, pts[i].y);
            cli_data_error(CMD, &err);
            failed++;
            continue;
        }
        if (results_grow(res)) {
            sc_signal_free(&sig);
            *fatal = 1;
            break;
        }
        fo.saturated_pixels = saturated_lobe_pixels(&frame, clip, cal, sig.x, sig.y, pts, count);
        sc_status st = sc_flicker_analyze(ctx, &sig, sc_method_name(ro.method), &fo,
                                          &res->reports[res->count], &err);
        sc_signal_free(&sig);
        if (st) {
            sc_error_prefix(&err, "%s: source at (%.1f, %.1f)", path, pts[i].x, pts[i].y);
            cli_data_error(CMD, &err);
            failed++;
            continue;
        }
        res->entries[res->count] = (sc_report_entry){path, i, &res->reports[res->count], exposure_origin};
        res->count++;
    }
    free(points);
    sc_image_free(&frame);
    return failed;
}

/* The reference source is the analysed source nearest --reference's X,Y, within 5 px
 * (per frame: each frame has its own time base). */
static int apply_reference(const flicker_args *a, results *res)
{
    enum { NEAR_PX = 5 };
    sc_error err;
    size_t start = 0;
    while (start < res->count) {
        const char *frame = res->entries[start].frame;
        size_t end = start, best = SIZE_MAX;
        double bd = INFINITY;
        while (end < res->count && res->entries[end].frame == frame) {
            const sc_flicker_report *r = &res->reports[end];
            double d = hypot(r->x - a->reference.x, r->y - a->reference.y);
            if (d < bd) {
                bd = d;
                best = end;
            }
            end++;
        }
        if (!(bd <= NEAR_PX)) {
            sc_error_set(&err, SC_ERR_INVALID, "%s: --reference %.1f,%.1f: no analysed source within "
                         "%d px (nearest at %.1f px)", frame, a->reference.x, a->reference.y, NEAR_PX, bd);
            return cli_data_error(CMD, &err);
        }
        if (sc_flicker_reference(res->reports + start, end - start, best - start, a->reference_hz, &err)) {
            sc_error_prefix(&err, "%s: --reference", frame);
            return cli_data_error(CMD, &err);
        }
        start = end;
    }
    return EXIT_OK;
}

static const char *const ACCURACY_NAMES[] = {[ACCURACY_BALANCED] = "balanced", [ACCURACY_FAST] = "fast",
                                             [ACCURACY_BEST] = "best"};

/* What the report rests on: program, rig settings and their origins, the calibration file
 * and its SHA-256, every option in effect. */
static int fill_run(const flicker_args *a, sc_report_run *run)
{
    static const char *const channels[] = {"luminance", "red", "green", "blue"};
    memset(run, 0, sizeof *run);
    run->command = CMD;
    run->version = PACKAGE_VERSION;
    sc_report_run_stamp(run);
    run->rpm = a->rpm;
    run->rpm_origin = a->rpm_origin;
    run->direction = (int)a->direction;
    run->direction_origin = a->direction_origin;
    run->exposure_s = a->exposure_s;
    run->exposure_origin = a->exposure_origin;
    run->calibration_file = a->calib ? a->calib : a->psf;
    run->calibration_kind = a->calib ? "calibration json" : "psf image";
    sc_error err;
    if (sc_file_sha256(run->calibration_file, run->calibration_sha256, &err))
        return cli_data_error(CMD, &err);
    run->method = sc_method_name(a->recover.method);
    run->accuracy = ACCURACY_NAMES[a->accuracy];
    run->samples = a->recover.samples;
    run->max_iterations = a->recover.max_iterations;
    run->tolerance = a->recover.tolerance;
    run->start_angle_given = a->have_start;
    run->start_angle_deg = a->start_angle_deg;
    run->rpm_uncertainty = a->rpm_uncertainty;
    run->exposure_uncertainty = a->exposure_uncertainty;
    run->reference_given = a->have_reference;
    run->reference_x = a->reference.x;
    run->reference_y = a->reference.y;
    run->reference_hz = a->reference_hz;
    run->find_sources = a->find_sources;
    run->sources_given = a->source_count;
    run->sources = a->sources;
    run->channel = channels[a->read.channel + 1];
    run->max_pixels = a->read.max_pixels ? a->read.max_pixels : SC_IMAGE_DEFAULT_MAX_PIXELS;
    run->max_memory_bytes = a->read.max_bytes;
    return EXIT_OK;
}

static int write_outputs(const flicker_args *a, const results *res, size_t frames)
{
    sc_error err;
    /* Entries point into the reports array, which may have moved while growing. */
    for (size_t i = 0; i < res->count; i++)
        res->entries[i].report = &res->reports[i];
    sc_report_run run;
    if (fill_run(a, &run) != EXIT_OK)
        return EXIT_DATA;
    if (!a->quiet) {
        sc_report_text_run(stdout, &run, &err);
        for (size_t i = 0; i < res->count; i++) {
            if (i)
                putchar('\n');
            sc_report_text(stdout, &res->entries[i], &err);
        }
        if (res->count > 1 || frames > 1) {
            putchar('\n');
            sc_report_summary(stdout, res->entries, res->count, &err);
        }
    }
    if (a->json && sc_report_write_json(a->json, &run, res->entries, res->count, &err))
        return cli_data_error(CMD, &err);
    if (a->csv && sc_report_write_csv(a->csv, res->entries, res->count, &err))
        return cli_data_error(CMD, &err);
    if (a->series && sc_report_write_series(a->series, res->entries, res->count, &err))
        return cli_data_error(CMD, &err);
    if (a->plot && res->count && plot_flicker_png(a->plot, res->entries, res->count, &err))
        return cli_data_error(CMD, &err);
    return EXIT_OK;
}

int sc_cli_flicker(int argc, char **argv)
{
    flicker_args a;
    memset(&a, 0, sizeof a);
    a.direction = SC_CCW;
    a.rpm_uncertainty = SC_RPM_UNCERTAINTY_DEFAULT;
    a.exposure_uncertainty = SC_EXPOSURE_UNCERTAINTY_DEFAULT;
    sc_recover_options_init(&a.recover);
    sc_image_read_options_init(&a.read);
    a.read.max_bytes = a.recover.max_memory_bytes = cli_default_max_memory();
    int done, rc = parse_args(argc, argv, &a, &done);
    if (rc != EXIT_OK || done)
        return rc;
    sc_calibration cal;
    memset(&cal, 0, sizeof cal);
    size_t frames = (size_t)(argc - optind);
    char **paths = argv + optind;
    /* The first frame's exposure is checked before any work; the others' as they come. */
    if ((rc = load_calibration(&a, &cal)) != EXIT_OK || (rc = resolve_rig(&a, &cal)) != EXIT_OK ||
        (rc = resolve_exposure(&a, &cal, paths[0], &a.exposure_s, &a.exposure_origin)) != EXIT_OK ||
        (rc = check_sweep(&a, a.exposure_s, &cal)) != EXIT_OK) {
        sc_calibration_free(&cal);
        return rc;
    }
    sc_spectrum_context *ctx = NULL;
    sc_error err;
    if (sc_spectrum_context_new(&ctx, &err)) {
        sc_calibration_free(&cal);
        return cli_data_error(CMD, &err);
    }
    results res = {0};
    size_t failed = 0;
    int fatal = 0;
    for (size_t f = 0; f < frames && !fatal; f++) {
        double exposure_s = a.exposure_s;
        const char *origin = a.exposure_origin;
        if (f > 0 && (resolve_exposure(&a, &cal, paths[f], &exposure_s, &origin) != EXIT_OK ||
                      check_sweep(&a, exposure_s, &cal) != EXIT_OK)) {
            failed++;
            continue;
        }
        failed += analyse_frame(paths[f], &a, exposure_s, origin, &cal, ctx, &res, &fatal);
    }
    if (fatal) {
        sc_error_set(&err, SC_ERR_NOMEM, "out of memory for the reports");
        rc = cli_data_error(CMD, &err);
    } else if (res.count == 0) {
        if (!failed) {
            sc_error_set(&err, SC_ERR_NODATA, "no point source with lobes found in %s",
                         frames == 1 ? paths[0] : "the frames");
            cli_data_error(CMD, &err);
        }
        rc = EXIT_DATA;
    } else if (a.have_reference && apply_reference(&a, &res) != EXIT_OK) {
        rc = EXIT_DATA;
    } else {
        rc = write_outputs(&a, &res, frames);
        if (rc == EXIT_OK && failed)
            rc = EXIT_DATA;
    }
    for (size_t i = 0; i < res.count; i++)
        sc_flicker_report_free(&res.reports[i]);
    free(res.reports);
    free(res.entries);
    sc_spectrum_context_free(ctx);
    sc_calibration_free(&cal);
    return rc;
}
