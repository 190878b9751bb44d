/* spincam simulate: scene file -> frame, calibration image and ground truth. */
#include "cli.h"

#include <spincam/scene.h>
#include <spincam/simulate.h>

#include <getopt.h>
#include <stdio.h>
#include <string.h>

static void usage(void)
{
    printf("Usage: spincam simulate SCENE.json -o FRAME.tif [--psf-out PSF.tif] [--truth TRUTH.json]\n"
           "                        [--seed N] [--time-model continuous|discrete] [--time-steps N]\n"
           "                        [--compression deflate|lzw|none] [--progress]\n\n"
           "Renders the frame a camera with a spinning diffraction grating records of the scene,\n"
           "with only the effects the scene names (noise, saturation, quantisation, blur...).\n\n"
           "Options:\n"
           "  -o, --output FILE      the frame (uint16 DN when the scene quantises, else float32)\n"
           "      --psf-out FILE     the stationary calibration image (grating at angle 0)\n"
           "      --truth FILE       ground truth JSON (and FILE.video.tif for video scenes)\n"
           "      --seed N           random seed of the noise (default 1)\n"
           "      --time-model M     continuous (the scene's default) or discrete (N_E steps)\n"
           "      --time-steps N     N_E for the discrete model\n"
           "      --compression C    TIFF compression of every image: deflate (default), lzw or\n"
           "                         none (float32 images have no predictor: any reader opens them)\n"
           "      --max-memory B     refuse a frame, a truth video page, a scene's image or a\n"
           "                         brightness render needing more memory (bytes, or K/M/G\n"
           "                         suffix; default the smaller of 4G and half of RAM)\n"
           "  -v, --verbose          print the number of sub-steps and splats\n"
           "      --progress         show the render's progress even when standard error is\n"
           "                         not a terminal (a line per 10 %%; on a terminal it\n"
           "                         is always shown, rewritten in place)\n"
           "  -h, --help             this help\n"
           "  -V, --version          the version\n\n"
           "The scene format is described in spincam-scene(5).\n");
    cli_help_footer();
}

/* "rendering 45 %": on a terminal's stderr rewritten in place at every percent; in a
 * log (--progress with stderr redirected) one line per tenth, so a log stays short. */
typedef struct progress_state {
    int in_place;
    int last_tenth;
} progress_state;

static void show_progress(void *data, size_t done, size_t total)
{
    progress_state *p = data;
    double percent = 100.0 * (double)done / (double)total;
    if (p->in_place) {
        fprintf(stderr, "\rspincam simulate: rendering %3.0f %% (%zu of %zu time steps)", percent, done, total);
        if (done == total)
            fputc('\n', stderr);
        return;
    }
    int tenth = (int)(10 * done / total);
    if (tenth == p->last_tenth)
        return;
    p->last_tenth = tenth;
    fprintf(stderr, "spincam simulate: rendering %3.0f %% (%zu of %zu time steps)\n", percent, done, total);
}

/* What the command line asks for. */
typedef struct sim_args {
    const char *scene_path, *out_path, *psf_path, *truth_path;
    sc_simulate_options opts;
    int verbose, progress;
} sim_args;

static const char *cmd = "simulate";

/* Parses the command line into *a; returns EXIT_OK to go on, else the exit status
 * (*done set for --help and --version). */
static int parse_args(int argc, char **argv, sim_args *a, int *done)
{
    static const struct option longopts[] = {{"output", required_argument, NULL, 'o'},
                                             {"psf-out", required_argument, NULL, 'p'},
                                             {"truth", required_argument, NULL, 't'},
                                             {"seed", required_argument, NULL, 's'},
                                             {"time-model", required_argument, NULL, 'm'},
                                             {"time-steps", required_argument, NULL, 'n'},
                                             {"verbose", no_argument, NULL, 'v'},
                                             {"progress", no_argument, NULL, 'P'},
                                             {"max-memory", required_argument, NULL, 'M'},
                                             {"compression", required_argument, NULL, 'c'},
                                             {"help", no_argument, NULL, 'h'},
                                             {"version", no_argument, NULL, 'V'},
                                             {NULL, 0, NULL, 0}};
    memset(a, 0, sizeof *a);
    sc_simulate_options_init(&a->opts);
    a->opts.max_memory_bytes = cli_default_max_memory();
    *done = 0;
    int c;
    long v;
    opterr = 0;
    optind = 1;
    while ((c = getopt_long(argc, argv, ":o:vhV", longopts, NULL)) != -1) {
        switch (c) {
        case 'o':
            a->out_path = optarg;
            break;
        case 'p':
            a->psf_path = optarg;
            break;
        case 't':
            a->truth_path = optarg;
            break;
        case 's':
            if (cli_integer(cmd, "--seed", optarg, 0, 4294967295L, &v))
                return EXIT_USAGE;
            a->opts.seed = (unsigned long)v;
            break;
        case 'm':
            if (strcmp(optarg, "continuous") == 0)
                a->opts.time_model = SC_TIME_CONTINUOUS;
            else if (strcmp(optarg, "discrete") == 0)
                a->opts.time_model = SC_TIME_DISCRETE;
            else
                return cli_usage_error(cmd, "--time-model: '%s': expected continuous or discrete", optarg);
            break;
        case 'n':
            if (cli_integer(cmd, "--time-steps", optarg, 1, 1000000, &v))
                return EXIT_USAGE;
            a->opts.time_steps = (size_t)v;
            break;
        case 'v':
            a->verbose = 1;
            break;
        case 'P':
            a->progress = 1;
            break;
        case 'c': {
            sc_error cerr = {0};
            if (sc_tiff_compression_parse(optarg, &a->opts.compression, &cerr) != SC_OK)
                return cli_usage_error(cmd, "--compression: %s", cerr.message);
            break;
        }
        case 'M':
            if (cli_max_memory(cmd, optarg, &a->opts.max_memory_bytes))
                return EXIT_USAGE;
            break;
        case 'h':
            usage();
            *done = 1;
            return EXIT_OK;
        case 'V':
            *done = 1;
            return cli_version(cmd);
        case ':':
            return cli_usage_error(cmd, "option '%s' needs a value", argv[optind - 1]);
        default:
            return cli_unknown_option(cmd, argv[optind - 1], longopts);
        }
    }
    if (optind >= argc)
        return cli_usage_error(cmd, "no scene file given");
    if (optind + 1 < argc)
        return cli_usage_error(cmd, "one scene file expected, got '%s' too", argv[optind + 1]);
    if (!a->out_path)
        return cli_usage_error(cmd, "no output frame given (-o FRAME.tif)");
    a->scene_path = argv[optind];
    return EXIT_OK;
}

/* Loads the scene within the render's memory limit and resolves its brightness once
 * for the frame, the calibration image and the truth. */
static sc_status scene_prepare(const sim_args *a, sc_scene *scene, sc_notes *notes, sc_error *err)
{
    /* The images the scene names and the renders its loading makes share the memory
     * limit of the frame's render. */
    sc_image_read_options limits;
    sc_image_read_options_init(&limits);
    limits.max_bytes = a->opts.max_memory_bytes;
    sc_status st = sc_scene_load_limited(a->scene_path, &limits, scene, notes, err);
    if (st)
        return st;
    st = sc_simulate_resolve_brightness(scene, err);
    if (st)
        sc_scene_free(scene);
    return st;
}

/* One transaction: the frame, the calibration image, the truth video and the truth JSON
 * (last) are renamed into place only when all are written; a failure replaces none. */
enum { OUT_FRAME, OUT_PSF, OUT_VIDEO, OUT_TRUTH, OUT_COUNT };

/* Renders what was asked into the transaction's files and commits them. */
static sc_status render_all(const sim_args *a, const sc_scene *scene, const sc_simulate_options *opts,
                            sc_atomic_file *outs, sc_notes *notes, sc_error *err)
{
    sc_image frame = {0}, psf = {0};
    sc_render_info info, pinfo;
    sc_image_write_options wo;
    sc_simulate_write_options(opts, &wo);
    sc_status st = sc_simulate_frame(scene, opts, &frame, &info, notes, err);
    if (!st)
        st = sc_atomic_begin(&outs[OUT_FRAME], a->out_path, SC_OUTPUT_BINARY, err);
    if (!st)
        st = sc_image_write_to(&outs[OUT_FRAME], &frame, 1, info.is_uint16 ? SC_SAMPLE_UINT16 : SC_SAMPLE_FLOAT32,
                               &wo, err);
    if (!st && a->verbose)
        fprintf(stderr, "spincam simulate: %zu time steps (%zu lit), %zu PSF samples placed, %.6g electrons, "
                "brightest lobe pixel %.6g electrons\n",
                info.substeps, info.lit_substeps, info.splats, info.energy_e, info.peak_lobe_e);
    if (!st && a->psf_path) {
        st = sc_simulate_calibration(scene, opts, &psf, &pinfo, err);
        if (!st)
            st = sc_atomic_begin(&outs[OUT_PSF], a->psf_path, SC_OUTPUT_BINARY, err);
        if (!st)
            st = sc_image_write_to(&outs[OUT_PSF], &psf, 1, pinfo.is_uint16 ? SC_SAMPLE_UINT16 : SC_SAMPLE_FLOAT32,
                                   &wo, err);
    }
    if (!st && a->truth_path)
        st = sc_simulate_truth_write_to(scene, opts, a->truth_path, &outs[OUT_TRUTH], &outs[OUT_VIDEO], err);
    if (!st)
        st = sc_atomic_commit_all(outs, OUT_COUNT, err);
    sc_image_free(&frame);
    sc_image_free(&psf);
    return st;
}

int sc_cli_simulate(int argc, char **argv)
{
    sim_args a;
    int done, rc = parse_args(argc, argv, &a, &done);
    if (rc != EXIT_OK || done)
        return rc;
    const cli_output outputs[] = {{"-o", a.out_path, SC_OUTPUT_BINARY},
                                  {"--psf-out", a.psf_path, SC_OUTPUT_BINARY},
                                  {"--truth", a.truth_path, SC_OUTPUT_TEXT}};
    int to_stdout;
    rc = cli_check_outputs(cmd, outputs, sizeof outputs / sizeof outputs[0], &to_stdout);
    if (rc != EXIT_OK)
        return rc;
    sc_error err = {0};
    sc_notes notes = {0};
    sc_scene scene;
    if (scene_prepare(&a, &scene, &notes, &err) != SC_OK) {
        sc_notes_free(&notes);
        return cli_data_error(cmd, &err);
    }
    /* Long renders (up to tens of seconds) say where they are: on a terminal, or
     * anywhere when asked (--progress); never into a file or pipe unasked. */
    progress_state progress_at = {cli_stderr_is_tty(), 0};
    if (progress_at.in_place || a.progress) {
        a.opts.progress = show_progress;
        a.opts.progress_data = &progress_at;
    }
    sc_atomic_file outs[OUT_COUNT];
    memset(outs, 0, sizeof outs);
    int status = render_all(&a, &scene, &a.opts, outs, &notes, &err) == SC_OK ? EXIT_OK : cli_data_error(cmd, &err);
    for (int i = 0; i < OUT_COUNT; i++)
        sc_atomic_abort(&outs[i]);
    for (size_t i = 0; i < notes.count; i++)
        cli_warn(cmd, "%s", notes.items[i]);
    sc_notes_free(&notes);
    sc_scene_free(&scene);
    return status;
}
