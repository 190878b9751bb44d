/* A scene's sources given by their brightest lobe pixel (peak_lobe_electrons) turned into
 * photons: the simulator renders each alone once. Loading a scene only parses it; this is
 * the rendering the scene's figures need. */
#include <spincam/simulate.h>

#include <string.h>

/* Photons for the sources that gave peak_lobe_electrons: each is rendered alone, without
 * sensor effects or background, and scaled so its brightest lobe pixel hits the target. */
sc_status sc_simulate_resolve_brightness(sc_scene *s, sc_error *err)
{
    for (size_t i = 0; i < s->source_count; i++) {
        sc_source *src = &s->sources[i];
        if (!(src->peak_lobe_e > 0))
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
        sc_status st = sc_simulate_frame(&alone, NULL, &img, &info, NULL, err);
        if (st)
            return st;
        sc_image_free(&img);
        if (!(info.peak_lobe_e > 0))
            return sc_error_set(err, SC_ERR_INVALID,
                                "%s: sources[%zu].peak_lobe_electrons: no light of this source lands farther than 12 px from it",
                                s->path, i);
        src->photons = src->peak_lobe_e / info.peak_lobe_e;
    }
    return SC_OK;
}

sc_status sc_simulate_scene_load(const char *path, sc_scene *scene, sc_notes *notes, sc_error *err)
{
    sc_status st = sc_scene_load(path, scene, notes, err);
    if (st == SC_OK && (st = sc_simulate_resolve_brightness(scene, err)) != SC_OK)
        sc_scene_free(scene);
    return st;
}
