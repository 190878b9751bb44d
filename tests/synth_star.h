/* A small star-PSF forward model for the 1D solver's tests, independent of the solver's
 * discretisation: Gaussian lobes evaluated analytically on pixels at 16 sub-steps per
 * solver sample, the light of each sub-step integrated from the waveform. */
#ifndef SPINCAM_SYNTH_STAR_H
#define SPINCAM_SYNTH_STAR_H

#include <math.h>
#include <spincam/image.h>

typedef double (*synth_wave)(double t, const void *arg);

typedef struct synth_star {
    size_t w, h;
    double cx, cy;        /* source position */
    double radius;        /* lobe radius, px */
    double sigma_r, sigma_t; /* lobe width radial / tangential, px */
    double dc;            /* DC spot peak (relative to a steady unit source's lobe peak) */
    double lobe_gain;     /* lobe peak for unit light */
    int nlobes;           /* 4 for a double-axis grating, 0 for a point PSF */
} synth_star;

static void synth_add_gauss(sc_image *img, double x0, double y0, double ux, double uy, double sr,
                            double st, double amp)
{
    long r = (long)ceil(4 * fmax(sr, st));
    for (long y = (long)y0 - r; y <= (long)y0 + r; y++) {
        if (y < 0 || y >= (long)img->height)
            continue;
        for (long x = (long)x0 - r; x <= (long)x0 + r; x++) {
            if (x < 0 || x >= (long)img->width)
                continue;
            double dx = x - x0, dy = y - y0;
            double a = dx * ux + dy * uy, b = -dx * uy + dy * ux; /* radial, tangential */
            img->data[(size_t)y * img->width + (size_t)x] +=
                (float)(amp * exp(-0.5 * (a * a / (sr * sr) + b * b / (st * st))));
        }
    }
}

/* Adds the exposure: grating angle theta0 + s w t, t in [0, E), in nsub steps. */
static void synth_expose(sc_image *img, const synth_star *s, double theta0, double deg_per_s, int dir,
                         double exposure, size_t nsub, synth_wave wave, const void *arg)
{
    double dt = exposure / (double)nsub, light_total = 0;
    for (size_t k = 0; k < nsub; k++) {
        double t = (k + 0.5) * dt;
        /* box average of the waveform over the sub-step (4-point Gauss-Legendre-ish) */
        double L = 0;
        for (int q = 0; q < 4; q++)
            L += wave(k * dt + (q + 0.5) * dt / 4, arg) / 4;
        light_total += L * dt;
        if (L <= 0)
            continue;
        double th = (theta0 + dir * deg_per_s * t) * M_PI / 180.0;
        for (int l = 0; l < s->nlobes; l++) {
            double a = th + l * M_PI / 2;
            double ux = cos(a), uy = -sin(a);
            synth_add_gauss(img, s->cx + s->radius * ux, s->cy + s->radius * uy, ux, uy, s->sigma_r,
                            s->sigma_t, s->lobe_gain * L * dt / exposure);
        }
    }
    synth_add_gauss(img, s->cx, s->cy, 1, 0, 1.5, 1.5, s->dc * light_total / exposure);
}

#endif
