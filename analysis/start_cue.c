/* The start angle figures of analysis/video.md ("Near the period: the jump alone").
 *   start_cue cue KIND M SIGMA_DEG   the truth period video (M frames per 90 deg, 88-deg
 *       sweep) of a unit scene: the change across the cut against the largest change
 *       elsewhere, in frame lights, after a cyclic Gaussian blur of SIGMA_DEG in angle
 *       (the lobe's angular width; 0: none)
 *   start_cue search SWEEP KIND      sc_solve2d_find_start on the unit scene of
 *       tests/test_solve2d_start.c from starts 0 10 22 32 47 55 62 78: found, confidence,
 *       uncertainty per start and the CPU per search
 * KIND: 0 fast ball, 2 static, 3 there and back, 4 slow ball, 5 big ball (video_scenes.h). */
#include "../tests/video_scenes.h"

#include <stdio.h>
#include <time.h>

static double l1diff(const double *a, const double *b, size_t s)
{
    double d = 0;
    for (size_t i = 0; i < s; i++) d += fabs(a[i] - b[i]);
    return d;
}

static int cue(vt_scene_kind kind, size_t m, double sig)
{
    const double sweep = 88, period = 90;
    size_t w = 48, h = 40, s = w * h, sub = 20;
    double *v = calloc(s * m, sizeof(double)), *b = calloc(s * m, sizeof(double));
    for (size_t j = 0; j < m; j++)
        for (size_t q = 0; q < sub; q++) {
            double t = period * ((double)j + ((double)q + 0.5) / (double)sub) / (double)m / sweep;
            if (t >= 1) continue; /* the gap */
            for (size_t y = 0; y < h; y++)
                for (size_t x = 0; x < w; x++) v[j * s + y * w + x] += vt_scene_value(kind, w, h, 1, 0, t, x, y) / (double)sub;
        }
    for (size_t j = 0; j < m; j++) {
        double ws = 0;
        for (size_t k = 0; k < m; k++) {
            double d = fabs((double)j - (double)k) * period / (double)m;
            if (d > period / 2) d = period - d;
            double g = sig > 0 ? exp(-d * d / (2 * sig * sig)) : (j == k);
            ws += g;
            for (size_t i = 0; i < s; i++) b[j * s + i] += g * v[k * s + i];
        }
        for (size_t i = 0; i < s; i++) b[j * s + i] /= ws;
    }
    double light = 0, cut = 0, other = 0;
    for (size_t i = 0; i < s * m; i++) light += b[i];
    light /= (double)m;
    for (size_t bd = 0; bd < m; bd++) { /* boundary bd: frames bd - 1 and bd; the cut is at 0 */
        double c = l1diff(b + ((bd + m - 1) % m) * s, b + bd * s, s) / light;
        size_t d = bd < m / 2 ? bd : m - bd;
        if (d <= 2) cut = fmax(cut, c); /* the cut and the gap frame beside it */
        else other = fmax(other, c);
    }
    printf("kind %d, %zu frames, blur %.2f deg: across the cut %.2f L, largest elsewhere %.2f L, ratio %.2f\n",
           (int)kind, m, sig, cut, other, cut / other);
    free(v), free(b);
    return 0;
}

static int search(double sweep, vt_scene_kind kind)
{
    const double starts[8] = {0, 10, 22, 32, 47, 55, 62, 78};
    clock_t c0 = clock();
    for (int si = 0; si < 8; si++) {
        double start = starts[si];
        size_t w = 48, h = 40, n = 8;
        sc_image k, frame;
        sc_error err;
        vt_star_kernel(&k, 25, 9.0, 0.25, 0.0);
        sc_psfdict k0, dict;
        if (sc_psfdict_build(&k, 12, 12, &start, 1, 1, 4, 0, &k0, &err)) return fprintf(stderr, "%s\n", err.message), 1;
        sc_image ks = {k0.size, k0.size, k0.kernels, 32, 1};
        float *truth = malloc(w * h * n * sizeof(float));
        vt_render(kind, &ks, (double)k0.radius, w, h, n, sweep, 6, 0.002, 11, &frame, truth, &dict);
        sc_start_search_params sp;
        sc_start_search_params_init(&sp);
        sp.sweep_deg = sweep;
        sc_solve2d_params p;
        sc_solve2d_params_init(&p);
        sc_start_search r;
        if (sc_solve2d_find_start(&frame, &k, 12, 12, 1, &sp, &p, &r, &err)) return fprintf(stderr, "%s\n", err.message), 1;
        double d = fmod(fabs(r.start_angle_deg - start), 90);
        if (d > 45) d = 90 - d;
        printf("start %4.0f: found %6.2f (off %.2f) +- %.2f confidence %.3f\n", start, r.start_angle_deg, d,
               r.uncertainty_deg, r.confidence);
        sc_start_search_free(&r);
        free(k.data), free(frame.data), free(truth);
        sc_psfdict_free(&k0), sc_psfdict_free(&dict);
    }
    printf("CPU %.2f s per search\n", (double)(clock() - c0) / CLOCKS_PER_SEC / 8);
    return 0;
}

int main(int argc, char **argv)
{
    if (argc == 5 && !strcmp(argv[1], "cue"))
        return cue((vt_scene_kind)atoi(argv[2]), (size_t)atoi(argv[3]), atof(argv[4]));
    if (argc == 4 && !strcmp(argv[1], "search")) return search(atof(argv[2]), (vt_scene_kind)atoi(argv[3]));
    fprintf(stderr, "usage: start_cue cue KIND M SIGMA_DEG | start_cue search SWEEP KIND\n");
    return 2;
}
