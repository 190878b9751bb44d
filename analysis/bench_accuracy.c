/* What accuracy costs in time on the flicker path (issue 5, item 8).
 * Usage: bench_accuracy TEMPLATE.md.in OUT.md OUT.png RUNS SEEDS SCENE.json...
 *
 * For each scene and brightness level (the scene's source brightness x 1, 0.1, 0.01: peak
 * lobe pixel ~3000, ~300, ~30 e- for the fixtures) it renders SEEDS noisy frames with
 * sc_simulate_frame and one calibration image with sc_simulate_calibration (bright: the
 * calibration is a separate, well-exposed capture), calibrates once, then for every
 * method x sample count x tv iteration count times recover + analyse (median over
 * RUNS x SEEDS runs; frames pass through a TIFF file as in spincam) and scores against the simulator's truth:
 *   frequency error   |f - f_true| / f_true (relative; "miss" when nothing was detected);
 *   percent flicker   |Mod% - Mod%_true| in points;
 *   waveform NRMSE    rms(x / a - g) / (max g - min g), g the truth waveform averaged over
 *                     each sample's interval, a the least-squares gain (the recovery's
 *                     units are arbitrary), over the samples read.
 * Errors are means over the seeds. Writes OUT.md (TEMPLATE with the line "@TABLE@"
 * replaced by the table) and, with cairo, error against time to OUT.png. */
#include "config.h"

#include "bench_accuracy.h"

#include <spincam/simulate.h>
#include <spincam/solve1d.h>

#include <gsl/gsl_sort.h>
#include <gsl/gsl_statistics_double.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#ifdef HAVE_CAIRO
#include <cairo.h>
#endif

#define LEVELS 3
static const double level_scale[LEVELS] = {1.0, 0.1, 0.01};
static const char *const level_name[LEVELS] = {"bright", "medium", "dim"};

/* One configuration of the recovery. */
typedef struct config {
    sc_method method;
    size_t samples;       /* 0 = auto */
    size_t iterations;    /* tv only; tolerance 0 so it runs exactly this many */
} config;

/* What one configuration measured on one scene and level. */
typedef struct result {
    const char *scene;
    int level;
    config cfg;
    size_t n;             /* samples the recovery produced */
    double ms;            /* median wall time of recover + analyse */
    double cpu_ms;        /* median CPU time of this thread for the same (what the wall
                             time is on an idle core; the machine is shared) */
    double freq_rel;      /* mean relative frequency error over detected seeds */
    int misses;           /* seeds where no flicker was detected */
    double pf_err;        /* mean |Mod% error|, points */
    double nrmse;         /* mean */
} result;

static double clock_s(clockid_t id)
{
    struct timespec ts;
    clock_gettime(id, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static void fail(const char *what, const sc_error *err)
{
    fprintf(stderr, "bench_accuracy: %s: %s\n", what, err->message);
    exit(1);
}

/* Writes img as spincam simulate would (uint16 DN or float32) and reads it back, so the
 * recovery sees exactly what it sees from files. */
static void tiff_round_trip(sc_image *img, int is_uint16)
{
    char path[] = "/tmp/bench-accuracy-XXXXXX";
    int fd = mkstemp(path);
    sc_error err;
    if (fd < 0) {
        perror("mkstemp");
        exit(1);
    }
    close(fd);
    if (sc_image_write(path, img, 1, is_uint16 ? SC_SAMPLE_UINT16 : SC_SAMPLE_FLOAT32, &err))
        fail(path, &err);
    sc_image_free(img);
    if (sc_image_read(path, NULL, 0, img, &err))
        fail(path, &err);
    unlink(path);
}

static double waveform_nrmse(const sc_signal *s, const sc_waveform *w)
{
    double dt = 1.0 / s->sample_rate_hz, num = 0, den = 0, gmin = INFINITY, gmax = -INFINITY;
    double *g = malloc(s->n * sizeof *g);
    for (size_t i = 0; i < s->n; i++) {
        g[i] = sc_waveform_integral(w, s->t_s[i] - dt / 2, s->t_s[i] + dt / 2) / dt;
        num += s->value[i] * g[i];
        den += g[i] * g[i];
        gmin = fmin(gmin, g[i]);
        gmax = fmax(gmax, g[i]);
    }
    double a = den > 0 ? num / den : 1, e = 0;
    for (size_t i = 0; i < s->n; i++) {
        double d = s->value[i] / a - g[i];
        e += d * d;
    }
    free(g);
    return sqrt(e / (double)s->n) / fmax(gmax - gmin, 1e-12);
}

static size_t make_configs(config *out)
{
    static const size_t samples[] = {512, 0, 4096};
    static const size_t iterations[] = {10, 30, 100, 300, 1000};
    size_t k = 0;
    for (size_t s = 0; s < 3; s++) {
        out[k++] = (config){SC_METHOD_DIRECT, samples[s], 0};
        out[k++] = (config){SC_METHOD_WIENER, samples[s], 0};
        for (size_t i = 0; i < 5; i++)
            out[k++] = (config){SC_METHOD_TV, samples[s], iterations[i]};
    }
    return k;
}

static const char *scene_label(const char *path)
{
    const char *b = strrchr(path, '/');
    return b ? b + 1 : path;
}

/* Runs every configuration on one scene; appends to res. */
static size_t study_scene(const char *path, int runs, int seeds, const config *cfgs, size_t ncfg,
                          void *ctx, result *res)
{
    sc_error err;
    sc_scene scene;
    if (sc_scene_load(path, &scene, NULL, &err) || sc_simulate_resolve_brightness(&scene, &err))
        fail(path, &err);
    sc_simulate_options so;
    sc_simulate_options_init(&so);
    so.seed = 1;
    sc_image calimg;
    sc_render_info info;
    if (sc_simulate_calibration(&scene, &so, &calimg, &info, &err))
        fail(path, &err);
    tiff_round_trip(&calimg, info.is_uint16);
    sc_calibration cal;
    if (sc_calibrate(&calimg, NULL, path, NULL, &cal, &err))
        fail(path, &err);
    sc_image_free(&calimg);
    const sc_source *src = &scene.sources[0];
    sc_rotation rot = scene.rotation.schedule;
    rot.start_angle_deg = 0; /* estimated from the arc, as spincam flicker does by default */
    rot.drift = 0;
    sc_wave_metrics truth;
    sc_waveform_metrics(&src->waveform, rot.exposure_s, &truth);
    double photons = src->photons;
    size_t count = 0;
    for (int lv = 0; lv < LEVELS; lv++) {
        scene.sources[0].photons = photons * level_scale[lv];
        sc_image *frames = calloc((size_t)seeds, sizeof *frames);
        for (int s = 0; s < seeds; s++) {
            so.seed = 100 + (unsigned long)s;
            if (sc_simulate_frame(&scene, &so, &frames[s], &info, NULL, &err))
                fail(path, &err);
            tiff_round_trip(&frames[s], info.is_uint16);
        }
        double sx, sy;
        sc_path_position(&src->path, 0, &sx, &sy);
        for (size_t c = 0; c < ncfg; c++) {
            result *r = &res[count++];
            memset(r, 0, sizeof *r);
            r->scene = scene_label(path);
            r->level = lv;
            r->cfg = cfgs[c];
            sc_recover_options o;
            sc_recover_options_init(&o);
            o.method = cfgs[c].method;
            o.samples = cfgs[c].samples;
            if (o.method == SC_METHOD_TV) {
                o.max_iterations = cfgs[c].iterations;
                o.tolerance = 0;
            }
            size_t total = (size_t)runs * (size_t)seeds, k = 0, detected = 0;
            double *t = malloc(total * sizeof *t), *tc = malloc(total * sizeof *tc);
            for (int s = 0; s < seeds; s++)
                for (int rr = 0; rr < runs; rr++) {
                    sc_signal sig;
                    bench_outcome rep;
                    double t0 = clock_s(CLOCK_MONOTONIC), c0 = clock_s(CLOCK_THREAD_CPUTIME_ID);
                    if (sc_recover_signal(&frames[s], &cal, sx, sy, &rot, &o, &sig, &err))
                        fail(path, &err);
                    if (bench_analyse(ctx, &sig, rot.exposure_s, &rep))
                        exit(1);
                    tc[k] = clock_s(CLOCK_THREAD_CPUTIME_ID) - c0;
                    t[k++] = clock_s(CLOCK_MONOTONIC) - t0;
                    if (rr == 0) {
                        r->n = sig.n;
                        if (rep.detected && truth.fundamental_hz > 0) {
                            r->freq_rel += fabs(rep.frequency_hz - truth.fundamental_hz) /
                                           truth.fundamental_hz;
                            detected++;
                        } else {
                            r->misses++;
                        }
                        r->pf_err += rep.percent_available
                                         ? fabs(rep.percent_flicker - truth.percent_flicker)
                                         : 100.0;
                        r->nrmse += waveform_nrmse(&sig, &src->waveform);
                    }
                    sc_signal_free(&sig);
                }
            gsl_sort(t, 1, total);
            r->ms = 1e3 * gsl_stats_median_from_sorted_data(t, 1, total);
            gsl_sort(tc, 1, total);
            r->cpu_ms = 1e3 * gsl_stats_median_from_sorted_data(tc, 1, total);
            free(t);
            free(tc);
            r->freq_rel = detected ? r->freq_rel / (double)detected : NAN;
            r->pf_err /= seeds;
            r->nrmse /= seeds;
            fprintf(stderr, "%s %s %s n=%zu it=%zu: %.1f ms wall, %.1f ms CPU\n", r->scene,
                    level_name[lv], sc_method_name(o.method), r->n, cfgs[c].iterations, r->ms, r->cpu_ms);
        }
        for (int s = 0; s < seeds; s++)
            sc_image_free(&frames[s]);
        free(frames);
    }
    sc_calibration_free(&cal);
    sc_scene_free(&scene);
    return count;
}

static void write_table(FILE *fp, const result *res, size_t n)
{
    fprintf(fp, "| scene | level | method | samples | iterations | wall ms | CPU ms | CPU / baseline | "
                "freq error (rel) | Mod%% error (pts) | NRMSE |\n"
                "|---|---|---|---:|---:|---:|---:|---:|---:|---:|---:|\n");
    for (size_t i = 0; i < n; i++) {
        const result *r = &res[i];
        /* the baseline, measured in the same run: direct at auto samples, same scene and level */
        double base = NAN;
        for (size_t j = 0; j < n; j++)
            if (res[j].level == r->level && strcmp(res[j].scene, r->scene) == 0 &&
                res[j].cfg.method == SC_METHOD_DIRECT && res[j].cfg.samples == 0)
                base = res[j].cpu_ms;
        char it[16] = "-", fe[48];
        if (r->cfg.method == SC_METHOD_TV)
            snprintf(it, sizeof it, "%zu", r->cfg.iterations);
        if (isnan(r->freq_rel))
            snprintf(fe, sizeof fe, "not detected");
        else if (r->misses)
            snprintf(fe, sizeof fe, "%.2e (%d missed)", r->freq_rel, r->misses);
        else
            snprintf(fe, sizeof fe, "%.2e", r->freq_rel);
        fprintf(fp, "| %s | %s | %s | %zu%s | %s | %.1f | %.1f | %.2f | %s | %.2f | %.3f |\n", r->scene,
                level_name[r->level], sc_method_name(r->cfg.method), r->n, r->cfg.samples ? "" : " (auto)",
                it, r->ms, r->cpu_ms, r->cpu_ms / base, fe, r->pf_err, r->nrmse);
    }
}

#ifdef HAVE_CAIRO
/* Three log-log panels (frequency error, Mod% error, NRMSE against time); colour = method,
 * marker = brightness level. */
static void plot(const char *path, const result *res, size_t n)
{
    enum { PW = 420, PH = 340, ML = 70, MR = 15, MT = 40, MB = 50 };
    cairo_surface_t *surf = cairo_image_surface_create(CAIRO_FORMAT_RGB24, 3 * PW, PH + 30);
    cairo_t *cr = cairo_create(surf);
    cairo_set_source_rgb(cr, 1, 1, 1);
    cairo_paint(cr);
    static const double colour[3][3] = {{0.85, 0.4, 0.0}, {0.0, 0.45, 0.7}, {0.0, 0.6, 0.3}};
    static const char *const title[3] = {"frequency error (relative)", "percent-flicker error (points)",
                                         "waveform NRMSE"};
    double tmin = INFINITY, tmax = 0;
    for (size_t i = 0; i < n; i++) {
        tmin = fmin(tmin, res[i].cpu_ms);
        tmax = fmax(tmax, res[i].cpu_ms);
    }
    double lx0 = floor(log10(tmin)), lx1 = ceil(log10(tmax));
    for (int p = 0; p < 3; p++) {
        double emin = INFINITY, emax = 0;
        for (size_t i = 0; i < n; i++) {
            double e = p == 0 ? res[i].freq_rel : p == 1 ? res[i].pf_err : res[i].nrmse;
            if (isfinite(e) && e > 0) {
                emin = fmin(emin, e);
                emax = fmax(emax, e);
            }
        }
        if (!(emax > 0))
            emin = 1e-3, emax = 1;
        double ly0 = floor(log10(emin)), ly1 = ceil(log10(emax));
        if (ly1 <= ly0)
            ly1 = ly0 + 1;
        /* At most 4 decades: exact results (a square's Mod% of 100) sit on the floor. */
        if (ly0 < ly1 - 4)
            ly0 = ly1 - 4;
        double x0 = p * PW + ML, w = PW - ML - MR, y0 = MT, h = PH - MT - MB;
        cairo_set_source_rgb(cr, 0, 0, 0);
        cairo_set_line_width(cr, 1);
        cairo_rectangle(cr, x0, y0, w, h);
        cairo_stroke(cr);
        cairo_set_font_size(cr, 13);
        cairo_move_to(cr, x0, y0 - 12);
        cairo_show_text(cr, title[p]);
        cairo_set_font_size(cr, 11);
        char lab[32];
        for (double d = lx0; d <= lx1; d++) {
            double xx = x0 + (d - lx0) / (lx1 - lx0) * w;
            cairo_move_to(cr, xx, y0 + h);
            cairo_line_to(cr, xx, y0 + h + 5);
            cairo_stroke(cr);
            snprintf(lab, sizeof lab, "%g", pow(10, d));
            cairo_move_to(cr, xx - 8, y0 + h + 18);
            cairo_show_text(cr, lab);
        }
        cairo_move_to(cr, x0 + w / 2 - 60, y0 + h + 36);
        cairo_show_text(cr, "recover + analyse, CPU ms");
        for (double d = ly0; d <= ly1; d++) {
            double yy = y0 + h - (d - ly0) / (ly1 - ly0) * h;
            cairo_move_to(cr, x0 - 5, yy);
            cairo_line_to(cr, x0, yy);
            cairo_stroke(cr);
            snprintf(lab, sizeof lab, "1e%g", d);
            cairo_move_to(cr, x0 - 40, yy + 4);
            cairo_show_text(cr, lab);
        }
        for (size_t i = 0; i < n; i++) {
            double e = p == 0 ? res[i].freq_rel : p == 1 ? res[i].pf_err : res[i].nrmse;
            if (!isfinite(e))
                continue;
            e = fmax(e, pow(10, ly0));
            double xx = x0 + (log10(res[i].cpu_ms) - lx0) / (lx1 - lx0) * w;
            double yy = y0 + h - (log10(e) - ly0) / (ly1 - ly0) * h;
            const double *c = colour[res[i].cfg.method];
            cairo_set_source_rgb(cr, c[0], c[1], c[2]);
            if (res[i].level == 0)
                cairo_arc(cr, xx, yy, 4, 0, 2 * M_PI);
            else if (res[i].level == 1)
                cairo_rectangle(cr, xx - 3.5, yy - 3.5, 7, 7);
            else {
                cairo_move_to(cr, xx, yy - 5);
                cairo_line_to(cr, xx + 4.5, yy + 3.5);
                cairo_line_to(cr, xx - 4.5, yy + 3.5);
                cairo_close_path(cr);
            }
            cairo_fill(cr);
        }
    }
    /* Legend. */
    cairo_set_font_size(cr, 12);
    const char *mn[3] = {"direct", "wiener", "tv"};
    for (int m = 0; m < 3; m++) {
        cairo_set_source_rgb(cr, colour[m][0], colour[m][1], colour[m][2]);
        cairo_rectangle(cr, 80 + 90 * m, PH + 8, 12, 12);
        cairo_fill(cr);
        cairo_set_source_rgb(cr, 0, 0, 0);
        cairo_move_to(cr, 96 + 90 * m, PH + 19);
        cairo_show_text(cr, mn[m]);
    }
    cairo_move_to(cr, 380, PH + 19);
    cairo_show_text(cr, "circle: bright   square: medium (x0.1)   triangle: dim (x0.01)");
    cairo_destroy(cr);
    if (cairo_surface_write_to_png(surf, path) != CAIRO_STATUS_SUCCESS)
        fprintf(stderr, "bench_accuracy: %s: cannot write the PNG\n", path);
    cairo_surface_destroy(surf);
}
#endif

int main(int argc, char **argv)
{
    if (argc < 7) {
        fprintf(stderr, "usage: bench_accuracy TEMPLATE.md.in OUT.md OUT.png RUNS SEEDS SCENE.json...\n");
        return 2;
    }
    int runs = atoi(argv[4]), seeds = atoi(argv[5]);
    if (runs < 1 || seeds < 1) {
        fprintf(stderr, "bench_accuracy: RUNS and SEEDS must be >= 1\n");
        return 2;
    }
    config cfgs[32];
    size_t ncfg = make_configs(cfgs);
    size_t scenes = (size_t)argc - 6;
    result *res = calloc(scenes * LEVELS * ncfg, sizeof *res);
    void *ctx = bench_analysis_new();
    if (!ctx) {
        fprintf(stderr, "bench_accuracy: out of memory\n");
        return 1;
    }
    size_t n = 0;
    for (size_t s = 0; s < scenes; s++)
        n += study_scene(argv[6 + s], runs, seeds, cfgs, ncfg, ctx, res + n);
    FILE *in = fopen(argv[1], "r"), *fp = fopen(argv[2], "w");
    if (!in || !fp) {
        perror(in ? argv[2] : argv[1]);
        return 1;
    }
    char line[4096];
    while (fgets(line, sizeof line, in)) {
        if (!strcmp(line, "@TABLE@\n"))
            write_table(fp, res, n);
        else
            fputs(line, fp);
    }
    fclose(in);
    if (fclose(fp)) {
        perror(argv[2]);
        return 1;
    }
#ifdef HAVE_CAIRO
    plot(argv[3], res, n);
#else
    fprintf(stderr, "bench_accuracy: built without cairo, %s not drawn\n", argv[3]);
#endif
    bench_analysis_free(ctx);
    free(res);
    return 0;
}
