/* Construction of the polar problem (internal). */
#ifndef SPINCAM_SOLVE1D_SETUP_H
#define SPINCAM_SOLVE1D_SETUP_H

#include <spincam/solve1d.h>

#include "solve1d_internal.h"

typedef struct polar_setup_options {
    size_t samples;        /* 0 = one per pixel of arc */
    int start_angle_given;
    double background;     /* frame background level, DN */
    double row_weight;     /* 1 / noise variance of one frame sample */
    const sc_point *others;        /* the frame's other sources (this one is skipped) whose */
    size_t n_others;               /* DC spots and swept orders get zero weight here, */
    const sc_calibration *cal;     /* each with the calibration at its position */
    size_t max_bytes;      /* refuse a problem whose arrays need more; 0 = no limit */
    int frame_start_given; /* the frame's start angle replaces this source's estimate */
    double frame_start_deg;
    int window_only;       /* stop once the start angle is estimated (no rows built) */
    struct sci_kernel_cache *kernels; /* the kernel rows kept across frames; NULL = none */
} polar_setup_options;

typedef struct polar_setup_info {
    double start_angle_deg;          /* theta0 modulo the period */
    double own_start_angle_deg;      /* this source's own estimate (= start_angle_deg unless
                                        the frame's replaced it) */
    int frame_start_used;
    double arc_contrast;             /* mean profile inside the window minus outside, DN */
    double lit_arc_deg;              /* extent of the lit arc on the frame (0: none seen) */
    int lit_arc_crossed;             /* 0 because an end lies on other sources' light */
    int start_ambiguous;             /* the light is off inside the arc for as long as the
                                        gap between the sweep's ends */
    sc_start_cuts start_search;      /* an ambiguous start's cuts (solve1d_start.c); when
                                        found, start_ambiguous is cleared */
    double speed_scale;              /* measured mean speed / nominal (1 unless the lit arc
                                        shows a faster motor) */
    size_t lobes_used;
    double best_lobe_valid_fraction; /* of the window on the sensor, best lobe */
    double window_lo_deg;            /* lower angle of the whole sweep window */
    size_t window_n;                 /* its length in samples */
    double usable_fraction;          /* of the window recovered (< 1: the arc leaves the sensor) */
    int sweep_exceeds_period;
    double crossed_fraction;         /* of this source's on-sensor lobe samples in the
                                        window, those on another source's light */
    size_t lobe_samples, crossed_samples; /* the counts of that fraction */
    double crossed_weighted_fraction; /* those left with zero weight: the light stands out */
    size_t crossed_rows_dropped;     /* rows left out: wholly clear ones read the sweep */
    size_t crossed_rows;             /* (lobe, radius) rows with samples on it (zero weight) */
    double crossing_unseen_fraction; /* of the window, signal samples no clear sample sees */
    double crossing_kept_fraction;   /* of the window, the longest run they leave (kept) */
    int crossing_refused;            /* that run is too short to analyse */
    double crossing_needed_fraction; /* the shortest run analysed */
    size_t crossing_iterations;      /* conjugate-gradient steps of the masked fit */
    size_t faint_rows;               /* rows left out: their kernel row is too noisy */
} polar_setup_info;

sc_status polar_problem_build(const sc_image *frame, double fx, double fy, const sc_psf *psf,
                              const sc_rotation *rot, const polar_setup_options *o,
                              polar_problem *p, polar_setup_info *info, sc_error *err);
void polar_problem_free(polar_problem *p);

#endif
