/* A source's brightness given as its brightest lobe pixel (peak_lobe_electrons) becomes
 * photons by a render: the simulator's job, not the scene loader's (which only parses). */
#include "internal/simulate_render.h"

#include <stdlib.h>
#include <string.h>

/* A source that gave peak_lobe_electrons and has no photons yet. */
static int needs_brightness(const sc_source *src)
{
    return src->peak_lobe_e > 0 && !(src->photons > 0);
}

/* Each such source is rendered alone, without sensor effects or background, and scaled so
 * its brightest lobe pixel hits the target (the image is linear in photons). */
sc_status sc_simulate_resolve_brightness(sc_scene *s, sc_error *err)
{
    for (size_t i = 0; i < s->source_count; i++) {
        sc_source *src = &s->sources[i];
        if (!needs_brightness(src))
            continue;
        sc_scene alone = *s;
        sc_source one = *src;
        one.photons = 1;
        alone.sources = &one;
        alone.source_count = 1;
        alone.sensor.effects = 0;
        alone.background_e = 0;
        sc_image img;
        sc_render_info info;
        /* the render is sensor-sized: bounded by the loader's caller's memory limit before
         * it starts */
        sc_simulate_options so;
        sc_simulate_options_init(&so);
        so.max_memory_bytes = s->image_limits.max_bytes;
        sc_status st = sc_simulate_frame(&alone, &so, &img, &info, NULL, err);
        if (st != SC_OK) {
            sc_error_prefix(err, "sources[%zu].peak_lobe_electrons (a render sets its brightness)", i);
            return st;
        }
        sc_image_free(&img);
        if (!(info.peak_lobe_e > 0))
            return sc_error_set(err, SC_ERR_INVALID,
                                "%s: sources[%zu].peak_lobe_electrons: no light of this source lands farther than 12 px from it",
                                s->path, i);
        src->photons = src->peak_lobe_e / info.peak_lobe_e;
    }
    return SC_OK;
}

sc_status sci_scene_with_brightness(const sc_scene *sc, sc_scene *copy, sc_source **own, sc_error *err)
{
    *own = NULL;
    size_t need = 0;
    for (size_t i = 0; i < sc->source_count; i++)
        need += (size_t)needs_brightness(&sc->sources[i]);
    if (!need)
        return SC_OK;
    *own = malloc(sc->source_count * sizeof **own);
    if (!*own)
        return sc_error_set(err, SC_ERR_NOMEM, "out of memory");
    memcpy(*own, sc->sources, sc->source_count * sizeof **own);
    *copy = *sc;
    copy->sources = *own;
    sc_status st = sc_simulate_resolve_brightness(copy, err);
    if (st) {
        free(*own);
        *own = NULL;
    }
    return st;
}
