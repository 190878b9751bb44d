/* A simulated scene loaded from the source tree, its brightness resolved and its
 * calibration image rendered (seed 1212) and calibrated: the setup of the paper-rig
 * tests (test_limits_sim, test_levels_sim, test_above_limit_sim). Include after
 * testutil.h. */
#ifndef SPINCAM_TESTS_SIM_SCENE_SETUP_H
#define SPINCAM_TESTS_SIM_SCENE_SETUP_H

#include <spincam/psf.h>
#include <spincam/scene.h>
#include <spincam/simulate.h>

#include <stdio.h>
#include <stdlib.h>

#define SIM_SCENE_CALIBRATION_SEED 1212

/* Loads top_srcdir/rel into *loaded and calibrates it into *made; the source 0's position
 * at t = 0 in *x, *y. 1 on success; 0 after a failed CHECK (nothing left to free). */
static inline int sim_scene_calibrated(const char *rel, sc_scene *loaded, sc_calibration *made, double *x, double *y)
{
    const char *top = getenv("top_srcdir");
    char path[4096];
    snprintf(path, sizeof path, "%s/%s", top && *top ? top : ".", rel);
    sc_error err;
    if (sc_scene_load(path, loaded, NULL, &err) || sc_simulate_resolve_brightness(loaded, &err)) {
        CHECK(0, "%s", err.message);
        return 0;
    }
    sc_simulate_options so;
    sc_simulate_options_init(&so);
    so.seed = SIM_SCENE_CALIBRATION_SEED;
    sc_image calimg;
    if (sc_simulate_calibration(loaded, &so, &calimg, NULL, &err)) {
        CHECK(0, "calibration image: %s", err.message);
        sc_scene_free(loaded);
        return 0;
    }
    sc_status st = sc_calibrate(&calimg, NULL, "calibration", NULL, made, &err);
    sc_image_free(&calimg);
    if (st) {
        CHECK(0, "calibration: %s", err.message);
        sc_scene_free(loaded);
        return 0;
    }
    sc_path_position(&loaded->sources[0].path, 0, x, y);
    return 1;
}

#endif
