/* Synthetic scenes for the video solver tests, rendered with a finer time grid than the
 * solver's (sub-steps per frame, each with its own rotated kernel) so the tests do not
 * commit the inverse crime of reusing the solver's own discretisation. */
#ifndef SPINCAM_VIDEO_SCENES_H
#define SPINCAM_VIDEO_SCENES_H

#include "video_testlib.h"

#include <gsl/gsl_randist.h>
#include <gsl/gsl_rng.h>
#include <spincam/solve2d.h>

/* VT_STILL: the ball held at its start position (a static scene); VT_RETURN: a ball
 * going across and back at constant speed, ending where it started (a time-symmetric
 * scene: no jump between its last and first states). VT_SLOW: the ball over the first 35 %
 * of its path (13.6 px, twice its diameter: its end still clear of its start); VT_BIG: a
 * ball of radius 5.5 over the first half of the path (19 px) */
typedef enum { VT_BALL, VT_STROBE, VT_STILL, VT_RETURN, VT_SLOW, VT_BIG } vt_scene_kind;

/* Truth value of frame k (of n) at pixel (x, y) at sub-time u in [0, 1) within the frame. */
static inline double vt_scene_value(vt_scene_kind kind, size_t w, size_t h, size_t n, size_t k,
                                    double u, size_t x, size_t y)
{
    double t = kind == VT_STILL ? 0 : ((double)k + u) / (double)n; /* 0..1 over the exposure */
    if (kind == VT_RETURN) {
        double there = t < 0.5 ? 2 * t : 2 - 2 * t;
        double d = hypot((double)x - (8 + there * ((double)w - 16)), (double)y - 0.5 * (double)h);
        return d < 3.0 ? 1.0 : (d < 4.0 ? 4.0 - d : 0.0);
    }
    double rad = 3.0; /* the ball's solid radius (a 1-px soft edge beyond) */
    if (kind == VT_SLOW) t *= 0.35;
    if (kind == VT_BIG) t *= 0.5, rad = 5.0;
    if (kind == VT_BALL || kind == VT_STILL || kind == VT_SLOW || kind == VT_BIG) {
        /* a ball of radius 3.5 crossing the frame, bouncing off the bottom at t = 0.6 */
        double bx = 8 + t * ((double)w - 16), floor_y = (double)h - 8, top = 8;
        double by = t < 0.6 ? top + (floor_y - top) * (t / 0.6) * (t / 0.6)
                            : floor_y - (floor_y - top) * 0.5 * (1 - ((t - 0.6) / 0.4 - 1) * ((t - 0.6) / 0.4 - 1));
        double d = hypot((double)x - bx, (double)y - by);
        return d < rad ? 1.0 : (d < rad + 1 ? rad + 1 - d : 0.0);
    }
    /* strobe: a dense bar and checker texture lit only during frames 2 and 5 */
    if (k != 2 && k != 5) return 0;
    double phase = k == 2 ? 0 : 3;
    double v = 0.5 + 0.5 * sin(((double)x + phase) * 0.7) * cos((double)y * 0.45);
    return ((x / 6 + y / 6) % 2 ? 0.8 : 0.3) * v + 0.1;
}

/* Renders the frame (w x h) and the truth video (bin means), with Gaussian noise sigma. */
static inline void vt_render(vt_scene_kind kind, const sc_image *kernel, double kc, size_t w, size_t h,
                             size_t n, double sweep, size_t sub, double sigma, unsigned long seed,
                             sc_image *frame, float *truth, sc_psfdict *dict)
{
    sc_error err;
    double *ang = malloc(n * sub * sizeof(double));
    for (size_t i = 0; i < n * sub; i++) ang[i] = sweep * ((double)i + 0.5) / (double)(n * sub);
    sc_psfdict fine;
    sc_psfdict_build(kernel, kc, kc, ang, n * sub, 1, 4, 0, &fine, &err);
    double *x = calloc(w * h * n * sub, sizeof(double)), *f = malloc(w * h * sizeof(double));
    memset(truth, 0, w * h * n * sizeof(float));
    for (size_t k = 0; k < n; k++)
        for (size_t s = 0; s < sub; s++)
            for (size_t y = 0; y < h; y++)
                for (size_t i = 0; i < w; i++) {
                    double v = vt_scene_value(kind, w, h, n, k, ((double)s + 0.5) / (double)sub, i, y);
                    x[((k * sub + s) * h + y) * w + i] = v / (double)sub;
                    truth[(k * h + y) * w + i] += (float)(v / (double)sub);
                }
    vt_forward_direct(&fine, w, h, x, f);
    gsl_rng *rng = gsl_rng_alloc(gsl_rng_mt19937);
    gsl_rng_set(rng, seed);
    frame->width = w;
    frame->height = h;
    frame->data = malloc(w * h * sizeof(float));
    frame->bits_per_sample = 32;
    frame->is_float = 1;
    for (size_t i = 0; i < w * h; i++) frame->data[i] = (float)(f[i] + gsl_ran_gaussian(rng, sigma));
    for (size_t i = 0; i < n; i++) ang[i] = sweep * ((double)i + 0.5) / (double)n;
    sc_psfdict_build(kernel, kc, kc, ang, n, 1, 4, 0, dict, &err);
    gsl_rng_free(rng);
    sc_psfdict_free(&fine);
    free(ang), free(x), free(f);
}

#endif
