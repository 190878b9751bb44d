/* Sweep window search (paper Sec. 5): reconstruct coarsely over the whole turn, then
 * keep the window of the known sweep that holds the most light. */
#include "solve2d_internal.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

sc_status sc_solve2d_find_window(const sc_image *frame, const sc_image *kernel, double cx, double cy,
                                 size_t scale, double sweep_deg, int direction, size_t coarse_count,
                                 size_t iterations, const sc_solve2d_params *pin,
                                 sc_window_search *out, sc_error *err)
{
    memset(out, 0, sizeof *out);
    if (coarse_count < 4 || coarse_count > 3600)
        return sc_error_set(err, SC_ERR_INVALID, "window search: 4..3600 coarse angles");
    if (!(sweep_deg > 0) || !(sweep_deg < 360))
        return sc_error_set(err, SC_ERR_INVALID, "window search: sweep %.3g deg must be in (0, 360)", sweep_deg);
    double step = 360.0 / (double)coarse_count;
    double *ang = malloc(coarse_count * sizeof(double));
    out->energy = calloc(coarse_count, sizeof(double));
    if (!ang || !out->energy) {
        free(ang);
        sc_window_search_free(out);
        return sc_error_set(err, SC_ERR_NOMEM, "out of memory");
    }
    for (size_t j = 0; j < coarse_count; j++) ang[j] = ((double)j + 0.5) * step;
    sc_psfdict dict;
    sc_status st = sc_psfdict_build(kernel, cx, cy, ang, coarse_count, scale, 2, 0, &dict, err);
    free(ang);
    if (st) {
        sc_window_search_free(out);
        return st;
    }
    sc_solve2d_params p = *pin;
    p.solver = SC_SOLVER_ADMM;
    p.max_iterations = iterations;
    p.tolerance = 0;
    p.progress = NULL;
    sc_solve2d_result r;
    st = sc_solve2d(frame, &dict, &p, &r, err);
    sc_psfdict_free(&dict);
    if (st) {
        sc_error_prefix(err, "coarse 360-degree reconstruction");
        sc_window_search_free(out);
        return st;
    }
    size_t s = frame->width * frame->height;
    double total = 0;
    for (size_t j = 0; j < coarse_count; j++) {
        double e = 0;
        for (size_t i = 0; i < s; i++) e += r.video[j * s + i];
        out->energy[j] = e;
        total += e;
    }
    sc_solve2d_result_free(&r);
    /* circular window of m bins (fractional edge bins weighted) */
    double m = sweep_deg / step, best = -1;
    size_t full = (size_t)floor(m), best_j = 0;
    double frac = m - (double)full;
    for (size_t j = 0; j < coarse_count; j++) {
        double e = 0;
        for (size_t q = 0; q < full; q++) e += out->energy[(j + q) % coarse_count];
        e += frac * out->energy[(j + full) % coarse_count];
        if (e > best) {
            best = e;
            best_j = j;
        }
    }
    /* ccw: theta runs from the window's low edge up; cw: from its high edge down */
    double lo = (double)best_j * step;
    double start = direction >= 0 ? lo : lo + sweep_deg;
    out->start_angle_deg = fmod(start, 360.0);
    out->window_fraction = total > 0 ? best / total : 0;
    out->coarse_count = coarse_count;
    if (!(total > 0)) {
        sc_window_search_free(out);
        return sc_error_set(err, SC_ERR_NODATA, "window search: the coarse reconstruction holds no light");
    }
    return SC_OK;
}

void sc_window_search_free(sc_window_search *w)
{
    if (!w) return;
    free(w->energy);
    memset(w, 0, sizeof *w);
}
