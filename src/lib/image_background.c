/* The image's background level (the sensor's black level plus any even ambient light)
 * and its noise, from a subsample of the pixels. */
#include <gsl/gsl_statistics_double.h>
#include <math.h>
#include <stdlib.h>

#include "internal/calib_internal.h"
#include "internal/sort_values.h"

/* 2^16 samples give the level to well under a DN and keep this off the hot path. */
#define BACKGROUND_SAMPLES 65536
/* The half-sample mode stops refining below this many samples. */
#define MODE_MIN_SAMPLES 64
/* Pixels within this many sigmas of the level are the background's own. */
#define BACKGROUND_CLIP_SIGMAS 3.0
#define BACKGROUND_CLIP_PASSES 5

/* The half-sample mode of sorted x (Bickel and Fruhwirth 2006): the shortest half of the
 * data, halved again until few samples are left; their median. The densest level of the
 * image, wherever its median lies. */
static double half_sample_mode(const double *x, size_t n)
{
    while (n > MODE_MIN_SAMPLES) {
        size_t h = (n + 1) / 2, best = 0;
        double w = INFINITY;
        for (size_t i = 0; i + h <= n; i++)
            if (x[i + h - 1] - x[i] < w) {
                w = x[i + h - 1] - x[i];
                best = i;
            }
        x += best;
        n = h;
    }
    return gsl_stats_median_from_sorted_data(x, 1, n);
}

/* The background's own spread about lvl, from the pixels below it (within clip): light
 * only adds, so below the level there is noise alone. The spread about the median (the
 * MAD sigma) also holds the arcs' light where the median sits on them: as the clip of
 * the mean about the mode it let that light in (a noise-free frame of the paper rig,
 * white LED in a corner: level 19.99 instead of 0, every recovered mean 3-20 % low by
 * radius, a 30 % sine read 0.312). Never under floor_s. */
static double lower_spread(const double *sorted, size_t k, double lvl, double clip, double floor_s)
{
    double s2 = 0;
    size_t c = 0;
    for (size_t i = 0; i < k && sorted[i] < lvl; i++)
        if (lvl - sorted[i] <= clip) {
            s2 += (sorted[i] - lvl) * (sorted[i] - lvl);
            c++;
        }
    return fmax(c > 0 ? sqrt(s2 / (double)c) : 0.0, floor_s);
}

/* The level is the image's densest level, not its median: a frame whose swept arcs cover
 * more than half of the sensor (a broadband lamp's lobes on a short lens: the independent
 * samples' white40k_cw has its median at 53 DN over a black level of 20 DN) would
 * otherwise have part of its sources' light taken for background, and every recovered
 * mean lowered by it (percent flicker and flicker index read high). The noise stays the
 * robust spread about the median (1.4826 MAD): what the solvers' weights and thresholds
 * were set on. */
sc_status sci_image_background(const sc_image *img, double *level, double *sigma, sc_error *err)
{
    size_t n = img->width * img->height;
    size_t step = n > BACKGROUND_SAMPLES ? n / BACKGROUND_SAMPLES : 1;
    size_t m = (n + step - 1) / step;
    double *buf = malloc(2 * m * sizeof *buf);
    if (!buf)
        return sc_error_set(err, SC_ERR_NOMEM, "out of memory");
    double *sorted = buf + m;
    size_t k = 0;
    for (size_t i = 0; i < n && k < m; i += step)
        sorted[k++] = img->data[i];
    sci_sort_values(sorted, k);
    double med = gsl_stats_median_from_sorted_data(sorted, 1, k);
    for (size_t i = 0; i < k; i++)
        buf[i] = fabs(sorted[i] - med);
    /* 1.4826 MAD estimates a Gaussian sigma (quickselect: gsl_stats_median reorders buf) */
    double sig = 1.4826 * gsl_stats_median(buf, 1, k);
    if (!(sig > 0)) {
        /* Averaged or quantised images can have more than half their pixels at one value
         * (MAD = 0): the sigma-clipped standard deviation about the median. */
        double clip = INFINITY;
        for (int pass = 0; pass < BACKGROUND_CLIP_PASSES; pass++) {
            double s2 = 0;
            size_t c = 0;
            for (size_t i = 0; i < k; i++) {
                double d = sorted[i] - med;
                if (fabs(d) <= clip) {
                    s2 += d * d;
                    c++;
                }
            }
            sig = c > 1 ? sqrt(s2 / (double)(c - 1)) : 0;
            clip = BACKGROUND_CLIP_SIGMAS * sig;
            if (!(sig > 0))
                break;
        }
    }
    /* An image of whole numbers (quantised DN, whatever container it came in) carries
     * at least the quantisation step's own noise, 1/sqrt(12) DN. */
    int integral = 1;
    for (size_t i = 0; i < k && integral; i++)
        integral = sorted[i] == floor(sorted[i]);
    if (integral)
        sig = fmax(sig, 1.0 / sqrt(12.0));
    /* The level: the mode, refined as the mean of the pixels about it (their own spread,
     * clipped, so the arcs' light is left out). */
    double lvl = half_sample_mode(sorted, k);
    if (lvl < med) {
        double floor_s = integral ? 1.0 / sqrt(12.0) : 0.0;
        double s = lower_spread(sorted, k, lvl, BACKGROUND_CLIP_SIGMAS * sig, floor_s);
        for (int pass = 0; pass < BACKGROUND_CLIP_PASSES && s > 0; pass++) {
            double sum = 0;
            size_t c = 0;
            for (size_t i = 0; i < k; i++) {
                double d = sorted[i] - lvl;
                if (fabs(d) <= BACKGROUND_CLIP_SIGMAS * s) {
                    sum += d;
                    c++;
                }
            }
            if (c < 2)
                break;
            lvl += sum / (double)c;
            s = lower_spread(sorted, k, lvl, BACKGROUND_CLIP_SIGMAS * s, floor_s);
        }
    } else {
        lvl = med; /* the median is the densest level already (or below it: keep it) */
    }
    *level = lvl;
    *sigma = sig;
    free(buf);
    return SC_OK;
}

float sci_image_max(const sc_image *img)
{
    /* A plain comparison, not fmaxf: its NaN rules made it a libm call per pixel. Eight
     * running maxima side by side (the compiler makes them maxps): one was a chain of
     * dependent compares over the 3.2 M pixels of a frame. The same maximum either way. */
    enum { LANES = 8 };
    float lane[LANES];
    for (size_t k = 0; k < LANES; k++)
        lane[k] = -INFINITY;
    size_t n = img->width * img->height, i = 0;
    for (; i + LANES <= n; i += LANES)
        for (size_t k = 0; k < LANES; k++)
            lane[k] = img->data[i + k] > lane[k] ? img->data[i + k] : lane[k];
    for (; i < n; i++)
        lane[0] = img->data[i] > lane[0] ? img->data[i] : lane[0];
    float m = lane[0];
    for (size_t k = 1; k < LANES; k++)
        m = lane[k] > m ? lane[k] : m;
    return m;
}
