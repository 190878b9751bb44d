/* spincam calibrate: stationary point-source image -> calib.json + kernel TIFFs. */
#include "cli.h"

#include <getopt.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <spincam/psf.h>
#include <spincam/rotation.h>

static const char *const CMD = "calibrate";

static void usage(void)
{
    printf("Usage: spincam calibrate PSF.tif [--dark DARK.tif] [-o calib.json]\n"
           "                         [--rpm R] [--direction D] [--exposure T]\n\n"
           "Calibrates the PSF from a stationary image of one or more point sources seen\n"
           "through the grating at angle 0: finds each DC spot to sub-pixel accuracy,\n"
           "subtracts the background, detects saturated pixels (kept out of the model),\n"
           "measures the lobes (angles, radial band, angular width, SNR) and the noise,\n"
           "and writes calib.json plus one float32 kernel TIFF per source beside it\n"
           "(calib.kernel0.tif, ...). Prints a short summary.\n\n"
           "Options:\n"
           "  -o, --output FILE    calibration file to write (default calib.json)\n"
           "      --dark FILE      dark frame subtracted before calibrating\n"
           "      --saturation DN  level treated as saturated (default: a plateau at the\n"
           "                       image maximum)\n"
           "      --min-snr X      weakest lobe peak over the noise that counts (default 3)\n"
           "      --max-sources N  calibrate at most N sources\n"
           "      --lines-per-mm L grating lines per mm, for the wavelength estimate (531)\n"
           "      --focal-length F lens focal length (12mm); with --pixel-pitch the wavelength\n"
           "      --pixel-pitch P  comes from the lobe radius (5.86um); else from the cross\n"
           "                       orders' radius over the first orders'\n"
           "      --rpm R          the rig's grating speed, stored as the default for flicker\n"
           "      --direction D    ccw or cw, the rig's turning direction, stored likewise\n"
           "      --exposure T     the camera's exposure (0.95ms), stored likewise\n"
           "  -q, --quiet          no summary\n"
           CLI_IMAGE_OPTIONS_HELP
           "  -h, --help           this help\n"
           "  -V, --version        version\n\n"
           "Exit status: 0 ok, 1 the image could not be calibrated, 2 bad usage.\n");
    cli_help_footer();
}

static void summary(const sc_calibration *cal, const char *path)
{
    printf("%s: %zu source%s (image %zux%zu", path, cal->count, cal->count == 1 ? "" : "s",
           cal->image_width, cal->image_height);
    if (cal->saturation_dn > 0)
        printf(", saturation at %.6g DN", cal->saturation_dn);
    printf(")\n");
    if (cal->rig.rpm > 0 || cal->rig.exposure_s > 0 || cal->rig.direction) {
        printf("  rig defaults for flicker:");
        if (cal->rig.rpm > 0)
            printf(" %.6g rpm", cal->rig.rpm);
        if (cal->rig.direction)
            printf(" %s", cal->rig.direction < 0 ? "cw" : "ccw");
        if (cal->rig.exposure_s > 0)
            printf(" exposure %.6g ms", cal->rig.exposure_s * 1e3);
        printf("\n");
    }
    for (size_t i = 0; i < cal->count; i++) {
        const sc_psf *p = &cal->psfs[i];
        printf("  source %zu at (%.2f, %.2f): DC peak %.4g DN%s, background %.4g DN, noise %.3g DN\n",
               i, p->x, p->y, p->dc_peak_dn, p->dc_saturated ? " (saturated)" : "", p->background_dn,
               p->noise_dn);
        printf("    period %.0f deg; lobes at", p->period_deg);
        for (size_t k = 0; k < p->lobe_count; k++)
            printf(" %.2f%s", p->lobe_angle_deg[k], p->lobe_measured[k] ? "" : "(off image)");
        printf(" deg; radial band %.0f-%.0f px; angular FWHM %.3f deg; lobe SNR %.1f\n",
               p->r_min_px, p->r_max_px, p->angular_fwhm_deg, p->lobe_snr);
        /* say where the colour came from */
        if (!(p->wavelength_nm > 0))
            printf("    dominant wavelength unknown (no second or cross order measured; give --focal-length and "
                   "--pixel-pitch)\n");
        else if (p->colour_from == SC_COLOUR_OPTICS)
            printf("    dominant wavelength ~%.0f nm (sin of the diffraction angle %.4f, from the focal length)\n",
                   p->wavelength_nm, p->sin_diffraction);
        else if (p->colour_from == SC_COLOUR_SECOND_ORDERS)
            printf("    dominant wavelength ~%.0f nm (sin of the diffraction angle %.4f, from its second orders%s)\n",
                   p->wavelength_nm, p->sin_diffraction,
                   p->second_order_ratio > 0 ? "" : " and the focal length other lamps' orders give");
        else if (p->colour_from == SC_COLOUR_FIRST_ORDERS)
            printf("    dominant wavelength ~%.0f nm (sin of the diffraction angle %.4f, from its first orders and "
                   "the focal length other lamps' orders give)\n", p->wavelength_nm, p->sin_diffraction);
        else
            printf("    dominant wavelength ~%.0f nm, coarse (sin of the diffraction angle %.4f; no second order "
                   "seen, cross orders at %.4f x the lobe radius)\n", p->wavelength_nm, p->sin_diffraction,
                   p->cross_order_ratio);
    }
}

/* What the command line asks for. */
typedef struct calib_args {
    const char *output, *dark_path, *path;
    sc_rig_defaults rig;
    int quiet;
    sc_calibrate_options copts;
    sc_image_read_options ropts;
} calib_args;

/* Parses the command line into *a; returns EXIT_OK to go on, else the exit status
 * (*done set for --help and --version). */
/* --rpm, --exposure and --direction: the rig's settings stored in the calibration. */
static int parse_rig_option(int c, const char *arg, calib_args *a)
{
    sc_error err;
    switch (c) {
    case 'r':
        if (cli_quantity(CMD, "--rpm", arg, SC_UNIT_SPEED, SC_POSITIVE, &a->rig.rpm))
            return EXIT_USAGE;
        if (a->rig.rpm > 1e6)
            return cli_usage_error(CMD, "--rpm: %g rpm is absurd (at most 1e+06)", a->rig.rpm);
        return EXIT_OK;
    case 'e':
        if (cli_quantity(CMD, "--exposure", arg, SC_UNIT_TIME, SC_POSITIVE, &a->rig.exposure_s))
            return EXIT_USAGE;
        if (a->rig.exposure_s > 10)
            return cli_usage_error(CMD, "--exposure: %g s is absurd for a spinning-grating frame (at most "
                                        "10 s)", a->rig.exposure_s);
        return EXIT_OK;
    default: {
        sc_direction dir;
        if (sc_direction_parse(arg, &dir, &err))
            return cli_usage_error(CMD, "--direction: %s", err.message);
        a->rig.direction = (int)dir;
        return EXIT_OK;
    }
    }
}

static int parse_args(int argc, char **argv, calib_args *a, int *done)
{
    static const struct option longopts[] = {
        {"output", required_argument, NULL, 'o'}, {"dark", required_argument, NULL, 'd'},
        {"saturation", required_argument, NULL, 's'}, {"min-snr", required_argument, NULL, 'm'},
        {"max-sources", required_argument, NULL, 'n'}, {"quiet", no_argument, NULL, 'q'},
        {"channel", required_argument, NULL, 'c'}, {"max-pixels", required_argument, NULL, 'P'},
        {"lines-per-mm", required_argument, NULL, 'L'}, {"focal-length", required_argument, NULL, 'F'},
        {"pixel-pitch", required_argument, NULL, 'X'}, {"max-memory", required_argument, NULL, 'M'},
        {"rpm", required_argument, NULL, 'r'}, {"direction", required_argument, NULL, 'D'},
        {"exposure", required_argument, NULL, 'e'},
        {"help", no_argument, NULL, 'h'}, {"version", no_argument, NULL, 'V'}, {NULL, 0, NULL, 0}};
    memset(a, 0, sizeof *a);
    a->output = "calib.json";
    double focal_m = 0, pitch_m = 0;
    *done = 0;
    sc_calibrate_options_init(&a->copts);
    sc_image_read_options_init(&a->ropts);
    a->ropts.max_bytes = cli_default_max_memory();
    int c;
    long lv;
    opterr = 0;
    optind = 1;
    while ((c = getopt_long(argc, argv, ":o:qhV", longopts, NULL)) != -1) {
        switch (c) {
        case 'o': a->output = optarg; break;
        case 'd': a->dark_path = optarg; break;
        case 's':
            if (cli_quantity(CMD, "--saturation", optarg, SC_UNIT_NONE, SC_POSITIVE, &a->copts.saturation_dn))
                return EXIT_USAGE;
            break;
        case 'm':
            if (cli_quantity(CMD, "--min-snr", optarg, SC_UNIT_NONE, SC_POSITIVE, &a->copts.min_lobe_snr))
                return EXIT_USAGE;
            break;
        case 'n':
            if (cli_integer(CMD, "--max-sources", optarg, 1, 64, &lv))
                return EXIT_USAGE;
            a->copts.max_sources = (size_t)lv;
            break;
        case 'L':
            if (cli_quantity(CMD, "--lines-per-mm", optarg, SC_UNIT_NONE, SC_POSITIVE, &a->copts.lines_per_mm))
                return EXIT_USAGE;
            break;
        case 'F':
            if (cli_quantity(CMD, "--focal-length", optarg, SC_UNIT_LENGTH, SC_POSITIVE, &focal_m))
                return EXIT_USAGE;
            break;
        case 'X':
            if (cli_quantity(CMD, "--pixel-pitch", optarg, SC_UNIT_LENGTH, SC_POSITIVE, &pitch_m))
                return EXIT_USAGE;
            break;
        case 'r':
        case 'e':
        case 'D':
            if (parse_rig_option(c, optarg, a))
                return EXIT_USAGE;
            break;
        case 'q': a->quiet = 1; break;
        case 'c':
            if (cli_channel(CMD, optarg, &a->ropts))
                return EXIT_USAGE;
            break;
        case 'P':
            if (cli_max_pixels(CMD, optarg, &a->ropts))
                return EXIT_USAGE;
            break;
        case 'M':
            if (cli_max_memory(CMD, optarg, &a->ropts.max_bytes))
                return EXIT_USAGE;
            break;
        case 'h': usage(); *done = 1; return EXIT_OK;
        case 'V': *done = 1; return cli_version(CMD);
        case ':': return cli_usage_error(CMD, "option '%s' needs a value", argv[optind - 1]);
        default: return cli_unknown_option(CMD, argv[optind - 1], longopts);
        }
    }
    if ((focal_m > 0) != (pitch_m > 0))
        return cli_usage_error(CMD, "--focal-length and --pixel-pitch go together");
    if (focal_m > 0)
        a->copts.focal_px = focal_m / pitch_m;
    if (optind != argc - 1)
        return cli_usage_error(CMD, optind == argc ? "no calibration image given" : "expected one calibration image");
    if (sc_output_is_stdout(a->output))
        return cli_usage_error(CMD, "-o -: the kernel TIFFs are written beside the calibration; give a file name");
    a->path = argv[optind];
    return EXIT_OK;
}

int sc_cli_calibrate(int argc, char **argv)
{
    calib_args a;
    int done, rc = parse_args(argc, argv, &a, &done);
    if (rc != EXIT_OK || done)
        return rc;
    const cli_output outs[] = {{"-o", a.output, SC_OUTPUT_TEXT}};
    int to_stdout;
    rc = cli_check_outputs(CMD, outs, 1, &to_stdout);
    if (rc != EXIT_OK)
        return rc;
    sc_error err;
    sc_image img = {0}, dark = {0};
    if (sc_image_read(a.path, &a.ropts, 0, &img, &err))
        return cli_data_error(CMD, &err);
    if (a.dark_path && sc_image_read(a.dark_path, &a.ropts, 0, &dark, &err)) {
        sc_image_free(&img);
        return cli_data_error(CMD, &err);
    }
    sc_calibration cal;
    sc_status st = sc_calibrate(&img, a.dark_path ? &dark : NULL, a.path, &a.copts, &cal, &err);
    sc_image_free(&img);
    sc_image_free(&dark);
    if (st)
        return cli_data_error(CMD, &err);
    for (size_t i = 0; i < cal.notes.count; i++)
        cli_warn(CMD, "%s: %s", a.path, cal.notes.items[i]);
    cal.rig = a.rig;
    st = sc_calibration_save(&cal, a.output, &err);
    if (st) {
        sc_calibration_free(&cal);
        return cli_data_error(CMD, &err);
    }
    if (!a.quiet)
        summary(&cal, a.path);
    sc_calibration_free(&cal);
    return EXIT_OK;
}
