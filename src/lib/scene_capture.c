/* The scene's "capture" object: which camera architecture records the scene. */
#include "internal/scene_parse.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

static const char *const arch_names[] = {"spinning-grating", "rolling-shutter-diffuser", "roi-grating",
                                         "rolling-shutter-banding", NULL};

const char *sc_architecture_name(sc_architecture a)
{
    return a <= SC_ARCH_RS_BANDING ? arch_names[a] : "unknown";
}

static sc_status parse_diffuser(const sc_json_field *obj, const char *dir, sc_capture *c, sc_error *err)
{
    static const char *const keys[] = {"file", "centre", "caustic", "efficiency", NULL};
    static const char *const ckeys[] = {"size_px", "correlation_px", "spread_px", "seed", NULL};
    sc_json_field f, g;
    SC_TRY(sc_json_check_object(obj, keys, err));
    SC_TRY(sc_json_opt_number_in(obj, "efficiency", 0, 1, 1, 0, &c->diffuser_efficiency, err));
    SC_TRY(sc_json_member(obj, "file", 0, &f, err));
    SC_TRY(sc_json_member(obj, "caustic", 0, &g, err));
    if (f.node && g.node)
        return sci_scene_fail(err, obj, "give a diffuser \"file\" or a generated \"caustic\", not both");
    if (f.node) {
        const char *name;
        SC_TRY(sc_json_string(&f, &name, err));
        c->diffuser_path = sci_scene_join_path(dir, name);
        if (!c->diffuser_path)
            return sc_error_set(err, SC_ERR_NOMEM, "out of memory");
        SC_TRY(sc_json_member(obj, "centre", 0, &f, err));
        if (f.node)
            SC_TRY(sc_json_numbers(&f, 2, c->diffuser_centre, err));
        return SC_OK;
    }
    if (g.node) {
        SC_TRY(sc_json_check_object(&g, ckeys, err));
        long size = (long)c->caustic_size_px, seed = (long)c->caustic_seed;
        SC_TRY(sci_scene_opt_int(&g, "size_px", 8, 4096, &size, err));
        SC_TRY(sci_scene_opt_int(&g, "seed", 0, 2147483647L, &seed, err));
        c->caustic_size_px = (size_t)size;
        c->caustic_seed = (unsigned long)seed;
        SC_TRY(sc_json_opt_number_in(&g, "correlation_px", 0.5, 0, 1e3, 0, &c->caustic_corr_px, err));
        c->caustic_spread_px = 1.5 * c->caustic_corr_px;
        SC_TRY(sc_json_opt_number_in(&g, "spread_px", 0, 1, 1e3, 0, &c->caustic_spread_px, err));
    }
    return SC_OK;
}

sc_status sci_scene_parse_capture(const sc_json_field *obj, const char *dir, sc_scene *s, sc_error *err)
{
    static const char *const keys[][8] = {
        {"architecture", NULL},
        {"architecture", "row_time", "exposure_rows", "diffuser", NULL},
        {"architecture", "row_time", "rows", "first_row", NULL},
        {"architecture", "row_time", "exposure_rows", "defocus_radius_px", NULL}};
    sc_capture *c = &s->capture;
    sc_json_field f;
    int kind;
    SC_TRY(sc_json_member(obj, "architecture", 1, &f, err));
    SC_TRY(sc_json_enum(&f, arch_names, &kind, err));
    c->arch = (sc_architecture)kind;
    SC_TRY(sc_json_check_object(obj, keys[kind], err));
    if (c->arch == SC_ARCH_SPINNING_GRATING)
        return SC_OK;
    double E = s->rotation.schedule.exposure_s, H = (double)s->sensor.height;
    long e = 1;
    if (c->arch != SC_ARCH_ROI_GRATING) {
        SC_TRY(sci_scene_opt_int(obj, "exposure_rows", 1, (long)s->sensor.height, &e, err));
        c->exposure_rows = (size_t)e;
        /* by default the last row closes at the end of the scene's exposure */
        c->row_time_s = E / (H + (double)e - 1);
    } else {
        long rows = 2, first;
        SC_TRY(sci_scene_opt_int(obj, "rows", 1, (long)s->sensor.height, &rows, err));
        c->roi_rows = (size_t)rows;
        /* default: centred on the first source's row (its DC spot and horizontal orders) */
        double y0 = s->source_count ? s->sources[0].path.start[1] : 0.5 * (H - 1);
        first = lround(y0 - 0.5 * ((double)rows - 1));
        if (first < 0) first = 0;
        if (first + rows > (long)s->sensor.height) first = (long)s->sensor.height - rows;
        SC_TRY(sci_scene_opt_int(obj, "first_row", 0, (long)s->sensor.height - rows, &first, err));
        c->roi_first_row = (size_t)first;
        /* by default the ROI has the bandwidth of one full-sensor readout per exposure */
        c->row_time_s = E / H;
    }
    SC_TRY(sc_json_opt_quantity(obj, "row_time", SC_UNIT_TIME, SC_POSITIVE, &c->row_time_s, err));
    /* a rolling shutter may run past E (the light keeps its rate); an ROI must read once */
    if (c->arch == SC_ARCH_ROI_GRATING && (double)c->roi_rows * c->row_time_s > E * (1 + 1e-9))
        return sci_scene_fail(err, obj, "roi-grating: one readout of %zu rows takes %.4g s (row_time %.4g s), "
                             "longer than the scene's exposure %.4g s", c->roi_rows,
                             (double)c->roi_rows * c->row_time_s, c->row_time_s, E);
    if (c->arch == SC_ARCH_RS_BANDING) {
        SC_TRY(sc_json_member(obj, "defocus_radius_px", 1, &f, err));
        SC_TRY(sc_json_number_in(&f, 0, 1, 1e4, 0, &c->defocus_radius_px, err));
    }
    if (c->arch == SC_ARCH_RS_DIFFUSER) {
        c->caustic_size_px = s->sensor.height / 2 > 8 ? s->sensor.height / 2 : 8;
        c->caustic_corr_px = 6;
        c->caustic_spread_px = 9;
        c->caustic_seed = 1;
        c->diffuser_efficiency = 1;
        c->diffuser_centre[0] = c->diffuser_centre[1] = NAN;
        SC_TRY(sc_json_member(obj, "diffuser", 0, &f, err));
        if (f.node)
            SC_TRY(parse_diffuser(&f, dir, c, err));
    }
    return SC_OK;
}
