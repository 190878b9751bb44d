/* spincam reconstruct: one frame + the calibrated PSF -> a high-speed video (paper Eq. 4). */
#include "cli.h"
#include "cmd_reconstruct.h"

#include <getopt.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* Start angles found looser than this (deg) are flagged. */
#define LOOSE_START_DEG 8.0
#include <sys/resource.h>
#include <time.h>

#include <spincam/image.h>
#include <spincam/consistency.h>
#include <spincam/psf.h>
#include <spincam/rotation.h>

static const char *const CMD = "reconstruct";

static void usage(void)
{
    printf("Usage: spincam reconstruct FRAME.tif (--psf PSF.tif | --calib calib.json) --exposure T\n"
           "         --rpm R --frames N [OPTIONS] -o VIDEO.tif\n\n"
           "Recovers N frames from one exposure taken through the spinning grating by solving\n"
           "  min ||I - M x||^2 + [x >= 0] + l1 ||x||_1 + tv (||Dx x||_1 + ||Dy x||_1) + t ||Dt x||_1\n"
           "(SpinCam, ICCV 2023, Eq. 4), frame k seen through the PSF rotated to the grating angle\n"
           "at the centre of its time bin. Writes an N-page float32 TIFF.\n\n"
           "Options:\n"
           "  -o, --output FILE      video to write (multi-page float32 TIFF), required\n"
           "      --psf FILE         stationary point-source image (calibrated on the fly)\n"
           "      --calib FILE       calibration from 'spincam calibrate'\n"
           "      --exposure T       exposure time (950us, 22.178ms, 0.02)\n"
           "      --rpm R            motor speed (15000rpm or a plain number)\n"
           "      --frames N         frames to recover (2..4096)\n"
           "      --start-angle DEG  grating angle at the start of the exposure; default: searched\n"
           "                         modulo the PSF's period (short trial reconstructions); exit 1\n"
           "                         when the search's confidence is below 0.15\n"
           "      --direction D      ccw (default) or cw, as seen in the image\n"
           "      --solver S         admm (default, fast) or fista (as the paper)\n"
           "      --iterations N     iterations (default 200 admm, 2000 fista)\n"
           "      --tolerance X      stop when the objective changes by less than X (relative)\n"
           "      --lambda-tv X      spatial TV weight (default 1e-3; relative, see below)\n"
           "      --lambda-t X       temporal TV weight (default 1e-5; relative)\n"
           "      --lambda-l1 X      sparsity weight (default 0; relative)\n"
           "      --raw-weights      the lambdas in the frame's own units instead\n"
           "      --rho X            ADMM penalty scale (default 0.02)\n"
           "      --downsample K     bin the frame and the PSF by K first (default 1)\n"
           "      --threads N        worker threads (default 1)\n"
           "      --log FILE         JSON log (iterations, objective, residual, seconds, memory);\n"
           "                         default: beside the video, VIDEO.json\n"
           "      --compression C    video TIFF compression: deflate (default), lzw or none\n"
           "      --time-image FILE  colour-coded time image (PNG, red = first frame, blue = last)\n"
           "  -q, --quiet            no progress or summary\n"
           CLI_IMAGE_OPTIONS_HELP_AT("     ")
           "  -h, --help             this help\n"
           "  -V, --version          version\n\n"
           "Weights are scale-free: applied as lambda * s (tv, l1) and lambda_t * s * N, s the\n"
           "frame's 99.9th percentile, so the same values suit any exposure, gain and N.\n"
           "Memory: admm 16 bytes per padded voxel + 16 per sensor voxel, fista 8 + 16.\n"
           "Exit status: 0 ok, 1 the data could not be reconstructed, 2 bad usage.\n");
    cli_help_footer();
}

typedef struct progress_state {
    int active;
    const char *stage; /* what is counted: "iteration", or the start search's period videos */
} progress_state;

static int progress_cb(void *data, size_t it, size_t max_it, double obj, double seconds)
{
    progress_state *ps = data;
    if (!ps->active) return 0;
    double eta = it > 0 ? seconds * (double)(max_it - it) / (double)it : 0;
    if (obj != 0) /* the start search reports no objective */
        fprintf(stderr, "\rspincam reconstruct: %s %zu/%zu  objective %.6g  ETA %.0f s   ", ps->stage, it,
                max_it, obj, eta);
    else
        fprintf(stderr, "\rspincam reconstruct: %s %zu/%zu  ETA %.0f s   ", ps->stage, it, max_it, eta);
    fflush(stderr);
    return 0;
}

typedef struct recon_opts {
    const char *output, *psf, *calib, *log, *time_image;
    sc_tiff_compression compression;
    double exposure, rpm, start_angle;
    int have_start, have_exposure, have_rpm, quiet;
    long frames, downsample;
    sc_direction direction;
    sc_solve2d_params p;
    sc_image_read_options ropts;
} recon_opts;

/* The long options without a short form. */
enum { O_PSF = 256, O_CALIB, O_EXP, O_RPM, O_FRAMES, O_START, O_DIR, O_SOLVER, O_ITER, O_TOL, O_LTV,
       O_LT, O_LL1, O_RHO, O_DOWN, O_THREADS, O_MEM, O_LOG, O_TIME, O_CHAN, O_MAXPIX, O_COMP, O_RAW };

/* The solver's options: 1 taken, 0 not one of them, -1 bad usage (reported). */
static int solver_option(recon_opts *o, int c, const char *arg)
{
    long lv;
    double dv;
    sc_error err;
    switch (c) {
    case O_SOLVER:
        if (sc_solver_parse(arg, &o->p.solver, &err)) {
            cli_usage_error(CMD, "--solver: %s", err.message);
            return -1;
        }
        return 1;
    case O_ITER:
        if (cli_integer(CMD, "--iterations", arg, 1, 1000000, &lv)) return -1;
        o->p.max_iterations = (size_t)lv;
        return 1;
    case O_TOL:
        if (cli_quantity(CMD, "--tolerance", arg, SC_UNIT_NONE, SC_NONNEGATIVE, &o->p.tolerance)) return -1;
        return 1;
    case O_LTV:
        if (cli_quantity(CMD, "--lambda-tv", arg, SC_UNIT_NONE, SC_NONNEGATIVE, &dv)) return -1;
        o->p.lambda_x = o->p.lambda_y = dv;
        return 1;
    case O_LT:
        if (cli_quantity(CMD, "--lambda-t", arg, SC_UNIT_NONE, SC_NONNEGATIVE, &o->p.lambda_t)) return -1;
        return 1;
    case O_LL1:
        if (cli_quantity(CMD, "--lambda-l1", arg, SC_UNIT_NONE, SC_NONNEGATIVE, &o->p.lambda_l1)) return -1;
        return 1;
    case O_RHO:
        if (cli_quantity(CMD, "--rho", arg, SC_UNIT_NONE, SC_POSITIVE, &o->p.rho)) return -1;
        return 1;
    case O_DOWN:
        if (cli_integer(CMD, "--downsample", arg, 1, 64, &o->downsample)) return -1;
        return 1;
    case O_THREADS:
        if (cli_integer(CMD, "--threads", arg, 1, 64, &lv)) return -1;
        o->p.threads = (size_t)lv;
        return 1;
    case O_RAW: o->p.scale_free = 0; return 1;
    default:
        return 0;
    }
}

static int parse(int argc, char **argv, recon_opts *o)
{
    static const struct option longopts[] = {
        {"output", required_argument, NULL, 'o'}, {"psf", required_argument, NULL, O_PSF},
        {"calib", required_argument, NULL, O_CALIB}, {"exposure", required_argument, NULL, O_EXP},
        {"rpm", required_argument, NULL, O_RPM}, {"frames", required_argument, NULL, O_FRAMES},
        {"start-angle", required_argument, NULL, O_START}, {"direction", required_argument, NULL, O_DIR},
        {"solver", required_argument, NULL, O_SOLVER}, {"iterations", required_argument, NULL, O_ITER},
        {"tolerance", required_argument, NULL, O_TOL}, {"lambda-tv", required_argument, NULL, O_LTV},
        {"lambda-t", required_argument, NULL, O_LT}, {"lambda-l1", required_argument, NULL, O_LL1},
        {"rho", required_argument, NULL, O_RHO}, {"downsample", required_argument, NULL, O_DOWN},
        {"threads", required_argument, NULL, O_THREADS}, {"max-memory", required_argument, NULL, O_MEM},
        {"log", required_argument, NULL, O_LOG}, {"compression", required_argument, NULL, O_COMP},
        {"raw-weights", no_argument, NULL, O_RAW}, {"time-image", required_argument, NULL, O_TIME},
        {"channel", required_argument, NULL, O_CHAN}, {"max-pixels", required_argument, NULL, O_MAXPIX},
        {"quiet", no_argument, NULL, 'q'}, {"help", no_argument, NULL, 'h'},
        {"version", no_argument, NULL, 'V'}, {NULL, 0, NULL, 0}};
    int c;
    sc_error err;
    opterr = 0;
    optind = 1;
    while ((c = getopt_long(argc, argv, ":o:qhV", longopts, NULL)) != -1) {
        int r = solver_option(o, c, optarg);
        if (r < 0)
            return EXIT_USAGE;
        if (r > 0)
            continue;
        switch (c) {
        case 'o': o->output = optarg; break;
        case O_PSF: o->psf = optarg; break;
        case O_CALIB: o->calib = optarg; break;
        case O_EXP:
            if (cli_quantity(CMD, "--exposure", optarg, SC_UNIT_TIME, SC_POSITIVE, &o->exposure)) return EXIT_USAGE;
            o->have_exposure = 1;
            break;
        case O_RPM:
            if (cli_quantity(CMD, "--rpm", optarg, SC_UNIT_SPEED, SC_POSITIVE, &o->rpm)) return EXIT_USAGE;
            o->have_rpm = 1;
            break;
        case O_FRAMES:
            if (cli_integer(CMD, "--frames", optarg, 2, 4096, &o->frames)) return EXIT_USAGE;
            break;
        case O_START:
            if (cli_quantity(CMD, "--start-angle", optarg, SC_UNIT_ANGLE, SC_ANY_SIGN, &o->start_angle)) return EXIT_USAGE;
            o->have_start = 1;
            break;
        case O_DIR:
            if (sc_direction_parse(optarg, &o->direction, &err)) return cli_usage_error(CMD, "--direction: %s", err.message);
            break;
        case O_MEM:
            if (cli_max_memory(CMD, optarg, &o->p.max_memory_bytes)) return EXIT_USAGE;
            o->ropts.max_bytes = o->p.max_memory_bytes;
            break;
        case O_LOG: o->log = optarg; break;
        case O_COMP:
            if (sc_tiff_compression_parse(optarg, &o->compression, &err))
                return cli_usage_error(CMD, "--compression: %s", err.message);
            break;
        case O_TIME: o->time_image = optarg; break;
        case O_CHAN:
            if (cli_channel(CMD, optarg, &o->ropts)) return EXIT_USAGE;
            break;
        case O_MAXPIX:
            if (cli_max_pixels(CMD, optarg, &o->ropts)) return EXIT_USAGE;
            break;
        case 'q': o->quiet = 1; break;
        case 'h': usage(); return -1;
        case 'V': return -2;
        case ':': return cli_usage_error(CMD, "option '%s' needs a value", argv[optind - 1]);
        default: return cli_unknown_option(CMD, argv[optind - 1], longopts);
        }
    }
    if (optind != argc - 1)
        return cli_usage_error(CMD, optind == argc ? "no frame given" : "expected one frame");
    if (!o->psf == !o->calib) return cli_usage_error(CMD, "give exactly one of --psf and --calib");
    if (!o->have_exposure) return cli_usage_error(CMD, "--exposure is required");
    if (!o->have_rpm) return cli_usage_error(CMD, "--rpm is required");
    if (!o->frames) return cli_usage_error(CMD, "--frames is required");
    if (!o->output) return cli_usage_error(CMD, "-o VIDEO.tif is required");
    return 0;
}

/* The log goes beside the video unless named: VIDEO.tif -> VIDEO.json (a video on
 * standard output has no "beside": no log unless --log names one). buf holds the name. */
static int log_path_default(recon_opts *o, char *buf, size_t size)
{
    if (o->log || sc_output_is_stdout(o->output))
        return EXIT_OK;
    size_t len = strlen(o->output);
    const char *dot = strrchr(o->output, '.'), *slash = strrchr(o->output, '/');
    if (dot && (!slash || dot > slash) && (strcmp(dot, ".tif") == 0 || strcmp(dot, ".tiff") == 0))
        len = (size_t)(dot - o->output);
    if (len + 6 > size)
        return cli_usage_error(CMD, "-o '%s': name too long", o->output);
    memcpy(buf, o->output, len);
    strcpy(buf + len, ".json");
    o->log = buf;
    return EXIT_OK;
}

/* The frame (binned by --downsample) and the calibration, with the library's consistency
 * checks as spincam flicker has them: a calibration image given as the frame, options
 * whose sweep the arcs contradict, another lens. */
static sc_status inputs_load(const recon_opts *o, const char *frame_path, sc_rotation *rot, sc_image *frame,
                             sc_calibration *cal, sc_error *err)
{
    sc_image raw = {0};
    sc_status st = sc_image_read(frame_path, &o->ropts, 0, &raw, err);
    if (st)
        return st;
    if (o->calib) {
        st = sc_calibration_load_limited(o->calib, &o->ropts, cal, err);
    } else {
        sc_image psf_img = {0};
        sc_calibrate_options copts;
        sc_calibrate_options_init(&copts);
        st = sc_image_read(o->psf, &o->ropts, 0, &psf_img, err);
        if (!st)
            st = sc_calibrate(&psf_img, NULL, o->psf, &copts, cal, err);
        sc_image_free(&psf_img);
    }
    rot->start_angle_deg = o->have_start ? o->start_angle : 0;
    if (!st && (st = sc_frame_check(&raw, cal, rot, o->have_start, err)))
        sc_error_prefix(err, "%s", frame_path);
    if (!st && o->downsample > 1) {
        if ((st = sc_solve2d_bin_frame(&raw, (size_t)o->downsample, frame, err)))
            sc_error_prefix(err, "%s", frame_path);
        sc_image_free(&raw);
    } else if (!st) {
        *frame = raw;
        raw = (sc_image){0};
    }
    sc_image_free(&raw);
    return st;
}

/* The start angle from the search (refused below SC_START_MIN_CONFIDENCE), into rot and
 * info, said on standard error unless quiet. */
static sc_status start_angle_search(recon_opts *o, const char *frame_path, const sc_image *frame, const sc_psf *psf,
                                    double sweep, progress_state *ps, sc_rotation *rot, recon_info *info,
                                    sc_error *err)
{
    sc_start_search ss;
    sc_start_search_params sp;
    sc_start_search_params_init(&sp);
    sp.period_deg = psf->period_deg > 0 ? psf->period_deg : 90;
    sp.sweep_deg = sweep;
    sp.direction = o->direction;
    ps->stage = "start angle search: period video";
    sc_status st = sc_solve2d_find_start(frame, &psf->kernel, psf->kernel_cx, psf->kernel_cy, (size_t)o->downsample,
                                         &sp, &o->p, &ss, err);
    if (ps->active) fputc('\n', stderr);
    ps->stage = "iteration";
    if (st)
        return st;
    rot->start_angle_deg = ss.start_angle_deg;
    info->start_angle_searched = 1;
    info->start_confidence = ss.confidence;
    info->start_uncertainty_deg = ss.uncertainty_deg;
    sc_start_search_free(&ss);
    if (info->start_confidence < SC_START_MIN_CONFIDENCE)
        return sc_error_set(err, SC_ERR_NODATA,
                            "%s: the start angle search is not confident (%.2f, below %.2f; best %.1f deg "
                            "modulo %.0f): the frame does not show where the sweep starts, give --start-angle",
                            frame_path, info->start_confidence, SC_START_MIN_CONFIDENCE, rot->start_angle_deg,
                            sp.period_deg);
    if (!o->quiet)
        fprintf(stderr, "spincam reconstruct: start angle %.1f +- %.1f deg (modulo the PSF's %.0f-degree "
                "period) from the start angle search, confidence %.2f\n", rot->start_angle_deg,
                info->start_uncertainty_deg, sp.period_deg, info->start_confidence);
    /* A bound this loose (a static scene's: only its sweep's ends place it) costs the
     * video 1.0-1.7 dB on the tests' scenes against the true start: said, not refused. */
    if (!o->quiet && info->start_uncertainty_deg > LOOSE_START_DEG)
        fprintf(stderr, "spincam reconstruct: warning: the start angle is bound only to +- %.1f deg (a "
                "scene that hardly moves shows no cut in time); give --start-angle for a sharper video\n",
                info->start_uncertainty_deg);
    return SC_OK;
}

/* One transaction: the video, the time image and the log (last) replace their files
 * together or not at all. */
static sc_status outputs_write(const recon_opts *o, const sc_solve2d_result *res, const recon_info *info,
                               const double *angles, const sc_psfdict *dict, sc_atomic_file outs[3], sc_error *err)
{
    sc_status st = sc_atomic_begin(&outs[0], o->output, SC_OUTPUT_BINARY, err);
    if (!st)
        st = recon_write_video(&outs[0], res, info, angles, o->compression, err);
    if (st)
        return st;
    if (o->time_image && (sc_atomic_begin(&outs[1], o->time_image, SC_OUTPUT_BINARY, err) ||
                          recon_write_time_image(&outs[1], res, err))) {
        if (err->status != SC_ERR_UNSUPPORTED)
            return err->status;
        cli_warn(CMD, "%s", err->message);
        sc_atomic_abort(&outs[1]);
    }
    if (o->log && (st = sc_atomic_begin(&outs[2], o->log, SC_OUTPUT_TEXT, err)) == SC_OK)
        st = recon_write_log(&outs[2], info, &o->p, dict, res, err);
    if (st)
        return st;
    return sc_atomic_commit_all(outs, 3, err);
}

int sc_cli_reconstruct(int argc, char **argv)
{
    recon_opts o = {0};
    o.direction = SC_CCW;
    o.downsample = 1;
    sc_solve2d_params_init(&o.p);
    sc_image_read_options_init(&o.ropts);
    o.p.max_memory_bytes = o.ropts.max_bytes = cli_default_max_memory();
    int rc = parse(argc, argv, &o);
    if (rc == -1) return EXIT_OK;
    if (rc == -2) return cli_version(CMD);
    if (rc) return rc;
    const char *frame_path = argv[optind];
    sc_error err;
    char log_default[4096];
    if ((rc = log_path_default(&o, log_default, sizeof log_default))) return rc;
    if (o.log && strcmp(o.log, o.output) == 0)
        return cli_usage_error(CMD, "--log and -o name the same file '%s'", o.log);
    const cli_output checked[] = {{"-o", o.output, SC_OUTPUT_BINARY}, {"--time-image", o.time_image, SC_OUTPUT_BINARY},
                                  {"--log", o.log, SC_OUTPUT_TEXT}};
    int to_stdout;
    if ((rc = cli_check_outputs(CMD, checked, sizeof checked / sizeof checked[0], &to_stdout))) return rc;
    sc_image frame = {0};
    sc_calibration cal = {0};
    sc_psfdict dict = {0};
    sc_solve2d_result res = {0};
    double *angles = NULL;
    sc_atomic_file outs[3];
    memset(outs, 0, sizeof outs);
    int status = EXIT_DATA;
    sc_rotation rot = {o.rpm, o.exposure, o.direction, 0, 0};
    if (sc_rotation_check(&rot, &err)) {
        status = cli_usage_error(CMD, "%s", err.message);
        goto done;
    }
    if (inputs_load(&o, frame_path, &rot, &frame, &cal, &err)) goto fail;
    for (size_t i = 0; i < cal.notes.count; i++) cli_warn(CMD, "%s", cal.notes.items[i]);
    const sc_psf *psf = sc_calibration_for(&cal, (double)frame.width * o.downsample / 2.0,
                                           (double)frame.height * o.downsample / 2.0);
    double sweep = sc_rotation_sweep_deg(&rot);
    if (sweep > 1.05 * psf->period_deg && psf->period_deg > 0)
        cli_warn(CMD, "the sweep (%.1f deg) exceeds the PSF's %.0f-degree period: frames a period apart "
                 "look alike and cannot be told apart", sweep, psf->period_deg);
    progress_state ps = {!o.quiet && cli_stderr_is_tty(), "iteration"};
    o.p.progress = progress_cb;
    o.p.progress_data = &ps;
    recon_info info = {frame_path, o.psf, o.calib, frame.width, frame.height, (size_t)o.downsample,
                       o.exposure, o.rpm, 0, sweep, o.direction, 0, 0, 0, 0};
    if (o.have_start)
        rot.start_angle_deg = o.start_angle;
    else if (start_angle_search(&o, frame_path, &frame, psf, sweep, &ps, &rot, &info, &err))
        goto fail;
    info.start_angle_deg = rot.start_angle_deg;
    angles = malloc((size_t)o.frames * sizeof(double));
    if (!angles) {
        sc_error_set(&err, SC_ERR_NOMEM, "out of memory");
        goto fail;
    }
    for (long k = 0; k < o.frames; k++)
        angles[k] = sc_rotation_angle_at(&rot, ((double)k + 0.5) * o.exposure / (double)o.frames);
    if (sc_psfdict_build(&psf->kernel, psf->kernel_cx, psf->kernel_cy, angles, (size_t)o.frames,
                         (size_t)o.downsample, 4, 0, &dict, &err))
        goto fail;
    sc_status st = sc_solve2d(&frame, &dict, &o.p, &res, &err);
    if (ps.active) fputc('\n', stderr);
    if (st) goto fail;
    struct rusage ru;
    if (getrusage(RUSAGE_SELF, &ru) == 0) info.peak_rss_kib = ru.ru_maxrss;
    for (size_t i = 0; i < res.notes.count; i++) cli_warn(CMD, "%s", res.notes.items[i]);
    if (outputs_write(&o, &res, &info, angles, &dict, outs, &err)) goto fail;
    if (!o.quiet)
        fprintf(stderr, "spincam reconstruct: %zu frames of %zux%zu, %s, %zu iterations, objective %.6g, "
                "residual %.3g DN rms, %.2f s\n", res.frames, res.width, res.height,
                sc_solver_name(o.p.solver), res.iterations, res.objective, res.residual_rms, res.seconds);
    status = EXIT_OK;
    goto done;
fail:
    status = cli_data_error(CMD, &err);
done:
    for (int i = 0; i < 3; i++) sc_atomic_abort(&outs[i]);
    free(angles);
    sc_solve2d_result_free(&res);
    sc_psfdict_free(&dict);
    sc_calibration_free(&cal);
    sc_image_free(&frame);
    return status;
}
