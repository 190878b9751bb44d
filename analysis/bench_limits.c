/* Honest limits (issue 12): on the simulated paper rig (SCENE, a white LED), full-depth
 * sines and 50 % squares from 10 kHz to 1 MHz, each frame calibrated, recovered with
 * direct, wiener and tv and analysed like `spincam flicker`: true against reported
 * percent flicker and flicker index, the fundamental, the verdict and the stated
 * resolvable limit. Writes the table to OUT.md and, with cairo, the plot to OUT.png.
 * Usage: bench_limits SCENE.json OUT.md OUT.png */
/* M_PI is X/Open. */
#define _XOPEN_SOURCE 700
#include "config.h"
#include <spincam/flicker.h>
#include <spincam/simulate.h>
#include <spincam/solve1d.h>

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#ifdef HAVE_CAIRO
#include <cairo.h>
#endif

enum { NF = 12, NM = 3, NW = 2 };
static const double freqs_khz[NF] = {10, 30, 96, 150, 190, 250, 300, 375, 450, 600, 850, 1000};
static const sc_method methods[NM] = {SC_METHOD_DIRECT, SC_METHOD_WIENER, SC_METHOD_TV};
static const char *const wave_name[NW] = {"sine", "square"};

typedef struct row {
    double limit_hz, f0_hz, pf, fi, transfer;
    int detected, above;
} row;

static row results[NW][NF][NM];

static double truth_pf(int w)
{
    (void)w;
    return 100.0; /* full-depth sine, 0/1 square */
}

static double truth_fi(int w)
{
    return w == 0 ? 1.0 / M_PI : 0.5;
}

static void set_wave(sc_waveform *wf, int w, double f_hz)
{
    if (w == 0) {
        wf->kind = SC_WAVE_SINE;
        wf->mean = 1.0;
        wf->depth = 1.0;
    } else {
        wf->kind = SC_WAVE_SQUARE;
        wf->duty = 0.5;
        wf->low = 0.0;
        wf->high = 1.0;
    }
    wf->freq_hz = f_hz;
    wf->phase_cycles = 0.1;
}

static void print_cell(FILE *md, double v, int decimals)
{
    if (isfinite(v))
        fprintf(md, "%.*f", decimals, v);
    else
        fprintf(md, "n/a");
}

#ifdef HAVE_CAIRO
/* Two panels: reported percent flicker of the sines and flicker index of the squares
 * against frequency (log), one colour per method, the truth as a grey line and each
 * method's median stated limit as a dashed vertical line of its colour. */
static void plot(const char *path)
{
    enum { PW = 520, PH = 360, ML = 60, MR = 15, MT = 40, MB = 50 };
    cairo_surface_t *surf = cairo_image_surface_create(CAIRO_FORMAT_RGB24, 2 * PW, PH + 30);
    cairo_t *cr = cairo_create(surf);
    cairo_set_source_rgb(cr, 1, 1, 1);
    cairo_paint(cr);
    static const double colour[NM][3] = {{0.85, 0.4, 0.0}, {0.0, 0.45, 0.7}, {0.0, 0.6, 0.3}};
    static const char *const title[NW] = {"full-depth sines: reported percent flicker (true 100)",
                                          "50 % squares: reported flicker index (true 0.5)"};
    double lx0 = 1, lx1 = 3; /* log10 kHz */
    for (int w = 0; w < NW; w++) {
        double ymax = w == 0 ? 110 : 0.6, x0 = w * PW + ML, wd = PW - ML - MR, y0 = MT,
               h = PH - MT - MB;
#define PX(fk) (x0 + (log10(fk) - lx0) / (lx1 - lx0) * wd)
#define PY(v) (y0 + h - (v) / ymax * h)
        cairo_set_source_rgb(cr, 0, 0, 0);
        cairo_set_line_width(cr, 1);
        cairo_rectangle(cr, x0, y0, wd, h);
        cairo_stroke(cr);
        cairo_set_font_size(cr, 13);
        cairo_move_to(cr, x0, y0 - 12);
        cairo_show_text(cr, title[w]);
        cairo_set_font_size(cr, 11);
        char lab[32];
        for (double d = lx0; d <= lx1; d++) {
            cairo_move_to(cr, PX(pow(10, d)) - 10, y0 + h + 16);
            snprintf(lab, sizeof lab, "%g kHz", pow(10, d));
            cairo_show_text(cr, lab);
        }
        for (int k = 0; k <= 5; k++) {
            double v = ymax * k / 5.5;
            cairo_move_to(cr, x0 - 40, PY(v) + 4);
            snprintf(lab, sizeof lab, "%.*f", w == 0 ? 0 : 2, v);
            cairo_show_text(cr, lab);
        }
        cairo_set_source_rgb(cr, 0.6, 0.6, 0.6);
        double tv = w == 0 ? truth_pf(w) : truth_fi(w);
        cairo_move_to(cr, x0, PY(tv));
        cairo_line_to(cr, x0 + wd, PY(tv));
        cairo_stroke(cr);
        for (int m = 0; m < NM; m++) {
            cairo_set_source_rgb(cr, colour[m][0], colour[m][1], colour[m][2]);
            int started = 0;
            double lims[NF];
            size_t nl = 0;
            for (int i = 0; i < NF; i++) {
                const row *r = &results[w][i][m];
                if (isfinite(r->limit_hz))
                    lims[nl++] = r->limit_hz;
                double v = w == 0 ? r->pf : r->fi;
                if (!isfinite(v)) {
                    started = 0;
                    continue;
                }
                double X = PX(freqs_khz[i]), Y = PY(fmin(v, ymax));
                if (started)
                    cairo_line_to(cr, X, Y);
                else
                    cairo_move_to(cr, X, Y);
                started = 1;
            }
            cairo_stroke(cr);
            for (int i = 0; i < NF; i++) {
                const row *r = &results[w][i][m];
                double v = w == 0 ? r->pf : r->fi;
                if (isfinite(v)) {
                    cairo_arc(cr, PX(freqs_khz[i]), PY(fmin(v, ymax)), 3, 0, 2 * M_PI);
                    cairo_fill(cr);
                }
            }
            if (nl) {
                for (size_t a = 1; a < nl; a++)
                    for (size_t b = a; b > 0 && lims[b] < lims[b - 1]; b--) {
                        double t = lims[b];
                        lims[b] = lims[b - 1];
                        lims[b - 1] = t;
                    }
                double lk = lims[nl / 2] / 1e3;
                if (lk > pow(10, lx0) && lk < pow(10, lx1)) {
                    double dash[] = {5, 4};
                    cairo_set_dash(cr, dash, 2, 0);
                    cairo_move_to(cr, PX(lk), y0);
                    cairo_line_to(cr, PX(lk), y0 + h);
                    cairo_stroke(cr);
                    cairo_set_dash(cr, NULL, 0, 0);
                }
            }
            cairo_move_to(cr, x0 + 10 + 80 * m, y0 + h + 34);
            cairo_show_text(cr, sc_method_name(methods[m]));
        }
#undef PX
#undef PY
    }
    cairo_set_source_rgb(cr, 0, 0, 0);
    cairo_move_to(cr, 10, PH + 22);
    cairo_show_text(cr, "points: reported value (missing: n/a, above the stated limit); dashed: the "
                        "method's median stated resolvable limit; grey: truth");
    cairo_surface_write_to_png(surf, path);
    cairo_destroy(cr);
    cairo_surface_destroy(surf);
}
#endif

int main(int argc, char **argv)
{
    if (argc != 4) {
        fprintf(stderr, "usage: bench_limits SCENE.json OUT.md OUT.png\n");
        return 2;
    }
    sc_error err;
    sc_scene scene;
    if (sc_scene_load(argv[1], &scene, NULL, &err) || sc_simulate_resolve_brightness(&scene, &err)) {
        fprintf(stderr, "%s\n", err.message);
        return 1;
    }
    sc_simulate_options so;
    sc_simulate_options_init(&so);
    so.seed = 1212;
    sc_image calimg;
    sc_calibration cal;
    if (sc_simulate_calibration(&scene, &so, &calimg, NULL, &err) ||
        sc_calibrate(&calimg, NULL, "calibration", NULL, &cal, &err)) {
        fprintf(stderr, "%s\n", err.message);
        return 1;
    }
    sc_image_free(&calimg);
    double x, y;
    sc_path_position(&scene.sources[0].path, 0, &x, &y);
    FILE *md = fopen(argv[2], "w");
    if (!md) {
        perror(argv[2]);
        return 1;
    }
    fprintf(md, "| wave | true f (kHz) | method | stated limit (kHz) | verdict | fundamental (Hz) | "
                "transfer at f0 | PF true | PF reported | FI true | FI reported |\n");
    fprintf(md, "|---|---:|---|---:|---|---:|---:|---:|---:|---:|---:|\n");
    for (int w = 0; w < NW; w++)
        for (int i = 0; i < NF; i++) {
            set_wave(&scene.sources[0].waveform, w, freqs_khz[i] * 1e3);
            sc_image frame;
            so.seed = 100 + 10 * (unsigned long)i + (unsigned long)w;
            if (sc_simulate_frame(&scene, &so, &frame, NULL, NULL, &err)) {
                fprintf(stderr, "%s\n", err.message);
                return 1;
            }
            for (int m = 0; m < NM; m++) {
                row *r = &results[w][i][m];
                *r = (row){NAN, NAN, NAN, NAN, NAN, 0, 0};
                sc_recover_options ro;
                sc_recover_options_init(&ro);
                ro.method = methods[m];
                sc_flicker_options fo;
                sc_flicker_options_init(&fo);
                fo.exposure_s = scene.rotation.schedule.exposure_s;
                sc_signal sig;
                sc_flicker_report rep;
                if (sc_recover_signal(&frame, &cal, x, y, &scene.rotation.schedule, &ro, &sig, &err) ||
                    sc_flicker_analyze(NULL, &sig, sc_method_name(ro.method), &fo, &rep, &err)) {
                    fprintf(stderr, "%s %g kHz %s: %s\n", wave_name[w], freqs_khz[i],
                            sc_method_name(methods[m]), err.message);
                    continue;
                }
                r->limit_hz = rep.resolvable_hz;
                r->detected = rep.flicker_detected;
                r->above = rep.above_limit;
                r->f0_hz = rep.flicker_detected ? rep.fundamental.frequency_hz : NAN;
                r->pf = rep.percent_flicker.available ? rep.percent_flicker.value : NAN;
                r->fi = rep.flicker_index.available ? rep.flicker_index.value : NAN;
                r->transfer = rep.transfer_fundamental;
                fprintf(md, "| %s | %g | %s | %.0f | %s | ", wave_name[w], freqs_khz[i],
                        sc_method_name(methods[m]), r->limit_hz / 1e3, rep.verdict ? rep.verdict : "");
                print_cell(md, r->f0_hz, 1);
                fprintf(md, " | ");
                print_cell(md, r->transfer, 3);
                fprintf(md, " | %.1f | ", truth_pf(w));
                print_cell(md, r->pf, 1);
                fprintf(md, " | %.3f | ", truth_fi(w));
                print_cell(md, r->fi, 3);
                fprintf(md, " |\n");
                fflush(md);
                sc_flicker_report_free(&rep);
                sc_signal_free(&sig);
            }
            sc_image_free(&frame);
            fprintf(stderr, "%s %g kHz done\n", wave_name[w], freqs_khz[i]);
        }
    fclose(md);
#ifdef HAVE_CAIRO
    plot(argv[3]);
#endif
    sc_calibration_free(&cal);
    sc_scene_free(&scene);
    return 0;
}
