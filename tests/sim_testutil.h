/* Helpers of the simulator's unit tests: scenes written from strings, rendered frames. */
#ifndef SPINCAM_SIM_TESTUTIL_H
#define SPINCAM_SIM_TESTUTIL_H

#include <spincam/scene.h>
#include <spincam/simulate.h>

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

/* Writes text to a temporary scene file and loads it; exits the test on failure. */
static inline void load_scene_text(const char *text, sc_scene *scene)
{
    char path[] = "/tmp/spincam-sim-XXXXXX";
    int fd = mkstemp(path);
    if (fd < 0 || write(fd, text, strlen(text)) != (ssize_t)strlen(text)) {
        perror("scene file");
        exit(99);
    }
    close(fd);
    sc_error err = {0};
    if (sc_scene_load(path, scene, NULL, &err) != SC_OK) {
        fprintf(stderr, "scene did not load: %s\n%s\n", err.message, text);
        unlink(path);
        exit(99);
    }
    unlink(path);
}

/* Renders a scene; exits on failure. */
static inline sc_image render_scene(const sc_scene *scene, unsigned long seed, sc_render_info *info)
{
    sc_simulate_options o;
    sc_simulate_options_init(&o);
    o.seed = seed;
    sc_image img;
    sc_error err = {0};
    if (sc_simulate_frame(scene, &o, &img, info, NULL, &err) != SC_OK) {
        fprintf(stderr, "render failed: %s\n", err.message);
        exit(99);
    }
    return img;
}

static inline sc_image render_text(const char *text, unsigned long seed, sc_render_info *info)
{
    sc_scene s;
    load_scene_text(text, &s);
    sc_image img = render_scene(&s, seed, info);
    sc_scene_free(&s);
    return img;
}

static inline double image_sum(const sc_image *im)
{
    double s = 0;
    for (size_t i = 0; i < im->width * im->height; i++)
        s += im->data[i];
    return s;
}

static inline int images_identical(const sc_image *a, const sc_image *b)
{
    return a->width == b->width && a->height == b->height &&
           memcmp(a->data, b->data, a->width * a->height * sizeof(float)) == 0;
}

#endif
