/* Timing of the row-gated architectures (spincam/capture.h). */
#include <spincam/capture.h>

#include <math.h>
#include <stdlib.h>
#include <string.h>

sc_status sc_capture_gate_build(const sc_scene *sc, sc_capture_gate *g, sc_error *err)
{
    memset(g, 0, sizeof *g);
    const sc_capture *c = &sc->capture;
    if (c->arch == SC_ARCH_SPINNING_GRATING)
        return sc_error_set(err, SC_ERR_INVALID, "%s: the spinning grating reads every row over the whole exposure: "
                            "it has no row gate", sc->path);
    size_t H = sc->sensor.height;
    g->arch = c->arch;
    g->width = sc->sensor.width;
    g->sensor_height = H;
    if (c->arch == SC_ARCH_ROI_GRATING) {
        g->step_s = (double)c->roi_rows * c->row_time_s;
        g->steps = (size_t)floor(sc->rotation.schedule.exposure_s / g->step_s * (1 + 1e-9));
        g->window_steps = 1;
        g->rows_out = g->steps * c->roi_rows;
    } else {
        g->step_s = c->row_time_s;
        g->window_steps = c->exposure_rows;
        g->steps = H + c->exposure_rows - 1;
        g->rows_out = H;
    }
    if (g->steps < 1 || g->rows_out < 1)
        return sc_error_set(err, SC_ERR_INVALID, "%s: the capture reads no row within the exposure", sc->path);
    g->src_row = malloc(g->rows_out * sizeof *g->src_row);
    g->first_step = malloc(g->rows_out * sizeof *g->first_step);
    if (!g->src_row || !g->first_step) {
        sc_capture_gate_free(g);
        return sc_error_set(err, SC_ERR_NOMEM, "out of memory");
    }
    for (size_t m = 0; m < g->rows_out; m++) {
        if (c->arch == SC_ARCH_ROI_GRATING) {
            g->src_row[m] = c->roi_first_row + m % c->roi_rows;
            g->first_step[m] = m / c->roi_rows;
        } else {
            g->src_row[m] = m;
            g->first_step[m] = m;
        }
    }
    return SC_OK;
}

void sc_capture_gate_free(sc_capture_gate *g)
{
    if (!g)
        return;
    free(g->src_row);
    free(g->first_step);
    memset(g, 0, sizeof *g);
}

sc_status sc_capture_gate_weights(const sc_capture_gate *g, size_t frames, double frame_s, double **w,
                                  sc_error *err)
{
    *w = NULL;
    if (frames < 1 || !(frame_s > 0))
        return sc_error_set(err, SC_ERR_INVALID, "gate weights: no frames");
    double *v = calloc(frames * g->rows_out, sizeof *v);
    if (!v)
        return sc_error_set(err, SC_ERR_NOMEM, "out of memory");
    for (size_t m = 0; m < g->rows_out; m++) {
        double a = (double)g->first_step[m] * g->step_s, b = a + (double)g->window_steps * g->step_s;
        size_t k0 = (size_t)floor(a / frame_s);
        for (size_t k = k0 > 0 ? k0 - 1 : 0; k < frames && (double)k * frame_s < b; k++) {
            double lo = fmax(a, (double)k * frame_s), hi = fmin(b, (double)(k + 1) * frame_s);
            if (hi > lo)
                v[k * g->rows_out + m] = (hi - lo) / frame_s;
        }
    }
    *w = v;
    return SC_OK;
}
