/* Internal: the render machinery shared by the frame, calibration and truth writers. */
#ifndef SPINCAM_SIMULATE_RENDER_H
#define SPINCAM_SIMULATE_RENDER_H

#include <spincam/simulate.h>

#include "scene_text.h"

/* A source ready to render: its PSF samples and the points that make up its object
 * (offsets from its path position, weights summing to 1; a point source is one point). */
typedef struct sc_render_source {
    sc_psf_samples psf;
    size_t point_count;
    float *points; /* ox, oy, w triples */
} sc_render_source;

sc_status sc_render_sources_prepare(const sc_scene *scene, sc_render_source **out, sc_error *err);
void sc_render_sources_free(const sc_scene *scene, sc_render_source *rs);

/* Adds the source's object at (x, y), its PSF turned by theta_deg, carrying `electrons`
 * in total times the PSF weights, into acc (width x height doubles). Returns splats. */
size_t sc_render_place(double *acc, size_t width, size_t height, const sc_render_source *rs, double x,
                       double y, double theta_deg, double electrons);
/* The same without the grating: the object itself (for the truth video). */
void sc_render_object(double *acc, size_t width, size_t height, const sc_render_source *rs, double x,
                      double y, double electrons);
/* Separable Gaussian blur in place (zero outside the image). */
sc_status sc_render_blur(double *acc, size_t width, size_t height, double sigma, sc_error *err);

#endif
