/* Internal: the render machinery shared by the frame, calibration and truth writers. */
#ifndef SPINCAM_SIMULATE_RENDER_H
#define SPINCAM_SIMULATE_RENDER_H

#include <gsl/gsl_rng.h>
#include <spincam/simulate.h>

#include "scene_text.h"

/* A source ready to render: its PSF samples and the points that make up its object
 * (offsets from its path position, weights summing to 1; a point source is one point). */
typedef struct sci_render_source {
    sc_psf_samples psf;
    size_t point_count;
    float *points; /* ox, oy, w triples */
    int blurred;   /* the lens blur follows: PSF points placed with Lanczos weights */
    double *splat_weights; /* blurred: 6 weights at each of SC_SPLAT_PHASES + 1 phases */
} sci_render_source;

/* Sub-pixel phases tabulated for the Lanczos placement (1/1024 px: its weights change by
 * < 2e-3 between neighbours). */
#define SC_SPLAT_PHASES 1024
/* Lanczos-3 weights (unit sum) of the six pixels floor(X) - 2 .. floor(X) + 3 for a point
 * at fraction t past floor(X). */
void sci_splat_weights(double t, double *w);

/* *own NULL when every source of sc has its photons; else a copy of its sources with the
 * brightness resolved (sc_simulate_resolve_brightness) in *own, *copy the scene holding
 * them (free *own after). */
sc_status sci_scene_with_brightness(const sc_scene *sc, sc_scene *copy, sc_source **own, sc_error *err);

sc_status sci_render_sources_prepare(const sc_scene *scene, sci_render_source **out, sc_error *err);
void sci_render_sources_free(const sc_scene *scene, sci_render_source *rs);

/* Adds the source's object at (x, y), its PSF turned by theta_deg, carrying `electrons`
 * in total times the PSF weights, into acc (width x height doubles). Returns splats. */
size_t sci_render_place(double *acc, size_t width, size_t height, const sci_render_source *rs, double x,
                       double y, double theta_deg, double electrons);
/* The same without the grating: the object itself (for the truth video). */
void sci_render_object(double *acc, size_t width, size_t height, const sci_render_source *rs, double x,
                      double y, double electrons);
/* Separable Gaussian blur in place (zero outside the image). */
sc_status sci_render_blur(double *acc, size_t width, size_t height, double sigma, sc_error *err);

/* A generated diffuser caustic (simulate_diffuser.c): size x size doubles summing to 1,
 * the PSF's origin at (size / 2, size / 2). */
sc_status sci_caustic_image(size_t size, double corr_px, double spread_px, unsigned long seed, double **out,
                           sc_error *err);
/* The row-gated render of sc_simulate_frame (rolling shutter, ROI): out is rows_out x width. */
sc_status sci_simulate_gated_frame(const sc_scene *scene, const sc_simulate_options *opts, sc_image *out,
                                  sc_render_info *info, sc_notes *notes, sc_error *err);
/* The sensor model (shot noise ... quantisation, as the scene names them) on n electrons,
 * the average of `frames` exposures. */
void sci_render_apply_sensor(const sc_sensor *s, const double *acc, float *out, size_t n, size_t frames,
                            gsl_rng *rng);
/* Brightest value farther than guard px from every source (simulate.c). */
double sci_render_peak_outside(const sc_scene *scene, const double *acc, double guard);

#endif
