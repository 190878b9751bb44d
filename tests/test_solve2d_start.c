/* The start angle search on rendered bouncing-ball scenes: sweeps of 45, 80, 84 and 88 deg
 * (period 90) and starts across the period. A start is either found (within 4 deg modulo
 * 90, confidence at or above the search's min_confidence) or refused (below it);
 * a wrong start is never passed as confident. A static scene, and a time-symmetric one
 * (across and back), whose sweep nearly covers the period hold no cue and must be refused. */
#include "testutil.h"
#include "video_scenes.h"

#include <spincam/solve2d.h>

static double mod_dist(double a, double b, double period)
{
    double d = fmod(fabs(a - b), period);
    return d > period / 2 ? period - d : d;
}

/* Renders the scene seen from `start` deg over `sweep` deg, then searches. Returns the
 * search's confidence; *found its start, *need its threshold, *jump whether it used the
 * jump cue. */
static double last_uncertainty; /* the last search's stated uncertainty, deg */

static double search(double sweep, double start, vt_scene_kind kind, double *found, double *need, int *jump)
{
    size_t w = 48, h = 40, n = 8;
    sc_image k, frame;
    vt_star_kernel(&k, 25, 9.0, 0.25, 0.0);
    sc_psfdict k0;
    sc_error err;
    CHECK(sc_psfdict_build(&k, 12, 12, &start, 1, 1, 4, 0, &k0, &err) == SC_OK, "%s", err.message);
    sc_image ks = {k0.size, k0.size, k0.kernels, 32, 1};
    float *truth = malloc(w * h * n * sizeof(float));
    sc_psfdict dict;
    vt_render(kind, &ks, (double)k0.radius, w, h, n, sweep, 6, 0.002, 11, &frame,
              truth, &dict);
    sc_start_search_params sp;
    sc_start_search_params_init(&sp);
    sp.sweep_deg = sweep;
    sc_solve2d_params p;
    sc_solve2d_params_init(&p);
    sc_start_search s;
    double conf = -1;
    *need = 1, *jump = -1; /* the threshold and cue of the search (one cue, one threshold) */
    if (sc_solve2d_find_start(&frame, &k, 12, 12, 1, &sp, &p, &s, &err) == SC_OK) {
        *found = s.start_angle_deg;
        conf = s.confidence;
        last_uncertainty = s.uncertainty_deg;
        *need = SC_START_MIN_CONFIDENCE;
        *jump = 0;
        CHECK(conf >= 0 && conf <= 1, "confidence %g outside [0, 1]", conf);
        sc_start_search_free(&s);
    } else {
        CHECK(0, "search: %s", err.message);
    }
    free(k.data), free(frame.data), free(truth);
    sc_psfdict_free(&k0);
    sc_psfdict_free(&dict);
    return conf;
}

int main(void)
{
    const double sweeps[3] = {45, 80, 84}, starts[4] = {10, 32, 55, 78};
    double found, need;
    int jump;
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 4; j++) {
            found = -1;
            double conf = search(sweeps[i], starts[j], VT_BALL, &found, &need, &jump);
            double err = mod_dist(found, starts[j], 90);
            if (getenv("VT_VERBOSE"))
                fprintf(stderr, "sweep %g start %g: found %.2f (off %.2f) confidence %.3f (needs %.3f)\n", sweeps[i],
                        starts[j], found, err, conf, need);
            /* a gap of 10 deg or more is a clear cue: the gap cue's threshold, found right */
            CHECK(jump == 0 && need == SC_START_MIN_CONFIDENCE, "sweep %g: jump cue %d, threshold %g", sweeps[i],
                  jump, need);
            CHECK(conf >= need, "sweep %g start %g refused (confidence %.3f)", sweeps[i], starts[j], conf);
            CHECK(err <= 4.0, "sweep %g start %g: found %.2f deg (off by %.2f) with confidence %.3f", sweeps[i],
                  starts[j], found, err, conf);
            /* a moving scene's cut is sharp: the stated bound is tight (a 90-degree period
             * in 24 steps of 3.75 deg: at most a step and a half either side) and holds */
            CHECK(last_uncertainty <= 3.75 * 2.5 + 1e-9 && err <= last_uncertainty,
                  "sweep %g start %g: off by %.2f deg, stated +- %.2f", sweeps[i], starts[j], err, last_uncertainty);
        }
    /* A static scene over 80-84 deg: only the sweep's ends place the cut, its light smeared
     * over +-22 deg of the lobes by the object's size, so the start is found 1-8 deg off.
     * The search must say so: the truth within the stated bound, the bound loose (over the
     * 8 deg the CLI flags; a moving scene's is 5.6 at most here). */
    const double still_sweeps[2] = {80, 84};
    for (int i = 0; i < 2; i++)
        for (int j = 0; j < 4; j++) {
            double conf = search(still_sweeps[i], starts[j], VT_STILL, &found, &need, &jump);
            double err = mod_dist(found, starts[j], 90);
            if (getenv("VT_VERBOSE"))
                fprintf(stderr, "static %g start %g: found %.2f (off %.2f) +- %.2f confidence %.3f\n",
                        still_sweeps[i], starts[j], found, err, last_uncertainty, conf);
            if (conf < need)
                continue;
            CHECK(err <= last_uncertainty, "static scene, sweep %g start %g: off by %.2f deg, stated +- %.2f",
                  still_sweeps[i], starts[j], err, last_uncertainty);
            CHECK(last_uncertainty > 8.0, "static scene, sweep %g start %g: stated +- %.2f deg, not flagged loose",
                  still_sweeps[i], starts[j], last_uncertainty);
        }
    /* 88 deg, a gap of half a period frame: no dark frame, only the jump between the last
     * state and the first tells the cut. Where the ball's end is clear of its start and it
     * moves slower than the jump's smear (the slow ball, 13.6 px; the big ball of radius
     * 5.5, 19 px), found and confident from every start, within the stated bound (measured
     * 0.21-0.62, off at most 5.0 deg, +- 7.5: analysis/video.md, "Start angle"). The
     * fast ball (40 px) moves its own diameter within the smear (cut jump 1.48 frame lights
     * against up to 1.15 for its own motion): it may be refused, but never confidently
     * placed outside its bound. */
    const double s88[8] = {0, 10, 22, 32, 47, 55, 62, 78};
    const vt_scene_kind moving[3] = {VT_SLOW, VT_BIG, VT_BALL};
    const char *moving_name[3] = {"slow ball", "big ball", "fast ball"};
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 8; j++) {
            found = -1;
            double conf = search(88, s88[j], moving[i], &found, &need, &jump);
            double err = mod_dist(found, s88[j], 90);
            if (getenv("VT_VERBOSE"))
                fprintf(stderr, "sweep 88 %s start %g: found %.2f (off %.2f) +- %.2f confidence %.3f (needs %.3f)\n",
                        moving_name[i], s88[j], found, err, last_uncertainty, conf, need);
            if (moving[i] != VT_BALL)
                CHECK(conf >= need, "sweep 88 %s start %g refused (confidence %.3f, found %.2f)", moving_name[i],
                      s88[j], conf, found);
            if (conf >= need)
                CHECK(err <= last_uncertainty, "sweep 88 %s start %g: found %.2f deg (off by %.2f, stated +- %.2f) "
                      "with confidence %.3f", moving_name[i], s88[j], found, err, last_uncertainty, conf);
        }
    /* a static scene over 88 deg holds no cue: refused from any start */
    const double sstill[3] = {0, 30, 62};
    for (int j = 0; j < 3; j++) {
        double conf = search(88, sstill[j], VT_STILL, &found, &need, &jump);
        if (getenv("VT_VERBOSE"))
            fprintf(stderr, "static 88 start %g: found %.2f confidence %.3f\n", sstill[j], found, conf);
        CHECK(conf < need, "static scene, sweep 88 start %g: confidence %.3f (found %.1f) not refused", sstill[j],
              conf, found);
    }
    /* time-symmetric (across and back, ending where it began): no jump to find, two mirror
     * cuts; refused, or else found right; over 88 deg refused */
    const double rsweep[4] = {88, 88, 88, 80}, rstart[4] = {7, 30, 60, 30};
    for (int i = 0; i < 4; i++) {
        double conf = search(rsweep[i], rstart[i], VT_RETURN, &found, &need, &jump);
        if (getenv("VT_VERBOSE"))
            fprintf(stderr, "there and back, sweep %g start %g: found %.2f confidence %.3f\n", rsweep[i], rstart[i],
                    found, conf);
        CHECK(conf < need || mod_dist(found, rstart[i], 90) <= 4.0,
              "there and back, sweep %g start %g: found %.2f with confidence %.3f", rsweep[i], rstart[i], found, conf);
        if (rsweep[i] > 80.5)
            CHECK(conf < need, "there and back, sweep %g start %g: confidence %.3f not refused", rsweep[i], rstart[i],
                  conf);
    }
    return test_report("test_solve2d_start");
}
