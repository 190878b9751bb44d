/* The image's background level (sci_image_background) where the median lies on the
 * light: a share of the pixels is background alone, the rest carries light spread over
 * hundreds of DN, as the swept arcs of a broadband lamp near a corner give it (the paper
 * rig's white LED: 34 % of the noise-free frame at 0, its median ~30 DN). Expected levels
 * come from the construction: the background that was put in. */
#include <gsl/gsl_randist.h>
#include <gsl/gsl_rng.h>
#include <math.h>

#include "testutil.h"
#include "internal/calib_internal.h"
#include "internal/sort_values.h"

#include <gsl/gsl_sort.h>
#include <stdlib.h>
#include <string.h>

#define W 512
#define H 512
#define BLACK 20.0     /* DN */
#define LIGHT_MAX 600.0 /* DN: the lit pixels' light, uniform over [0, LIGHT_MAX] */

/* A frame with the share `bg_share` of pixels background alone, the others lit; noise
 * sigma (0: none) on every pixel; whole DN when quantised. */
static void make(sc_image *img, double bg_share, double black, double noise, int quantise, gsl_rng *rng)
{
    for (size_t i = 0; i < (size_t)W * H; i++) {
        double v = black;
        if (gsl_rng_uniform(rng) >= bg_share)
            v += LIGHT_MAX * gsl_rng_uniform(rng);
        if (noise > 0)
            v += gsl_ran_gaussian(rng, noise);
        if (quantise)
            v = nearbyint(v);
        img->data[i] = (float)v;
    }
}

static void check_level(const char *what, double bg_share, double black, double noise, int quantise, double tol,
                        gsl_rng *rng)
{
    sc_image img;
    sc_error err;
    if (sc_image_alloc(&img, W, H, &err)) {
        CHECK(0, "%s: alloc: %s", what, err.message);
        return;
    }
    make(&img, bg_share, black, noise, quantise, rng);
    double level = NAN, sigma = NAN;
    CHECK(sci_image_background(&img, &level, &sigma, &err) == SC_OK, "%s: %s", what, err.message);
    /* tolerance: the pixels of light within the clip of the mean (a few sigma of ~600 DN
     * spread) move it by well under tol; the bug this guards let in ~300 DN of it */
    CHECK_NEAR(level, black, tol, what);
    fprintf(stderr, "  %s: level %.4f (put in %.1f), sigma %.3g\n", what, level, black, sigma);
    sc_image_free(&img);
}

/* sci_sort_values returns gsl_sort's array, bit for bit: whole DN (counted), the same with
 * one fraction, one -0.0 or one negative value (compared), and too few to count. */
static void check_sort(gsl_rng *rng)
{
    enum { N = 5000 };
    double *a = malloc(N * sizeof *a), *b = malloc(N * sizeof *b);
    if (!a || !b) {
        CHECK(0, "sort: alloc");
        free(a), free(b);
        return;
    }
    const double odd[] = {0, 0.5, -0.0, -3.0};
    const char *what[] = {"whole DN", "one fraction", "one -0.0", "one negative"};
    for (size_t c = 0; c < 4; c++)
        for (size_t n = 100; n <= N; n += N - 100) {
            for (size_t i = 0; i < n; i++)
                a[i] = b[i] = (double)gsl_rng_uniform_int(rng, 4096);
            if (c)
                a[n / 2] = b[n / 2] = odd[c];
            sci_sort_values(a, n);
            gsl_sort(b, 1, n);
            CHECK(memcmp(a, b, n * sizeof *a) == 0, "sort of %zu values, %s: not gsl_sort's", n, what[c]);
        }
    free(a), free(b);
}

/* sci_image_max against a plain scan: random pixels, the maximum placed in the middle, in
 * the tail past the last whole group of eight, and in the first pixel. */
static void check_max(gsl_rng *rng)
{
    const size_t widths[] = {1, 7, 13, 64};
    for (size_t wi = 0; wi < sizeof widths / sizeof *widths; wi++) {
        sc_image img;
        sc_error err;
        if (sc_image_alloc(&img, widths[wi], 3, &err) != SC_OK)
            continue;
        size_t n = img.width * img.height;
        const size_t at[] = {n / 2, n - 1, 0};
        for (size_t a = 0; a < 3; a++) {
            for (size_t i = 0; i < n; i++)
                img.data[i] = (float)(LIGHT_MAX * gsl_rng_uniform(rng) - 100.0);
            img.data[at[a]] = (float)(2 * LIGHT_MAX);
            CHECK(sci_image_max(&img) == (float)(2 * LIGHT_MAX), "max of %zu x 3 with the peak at %zu: %g",
                  img.width, at[a], sci_image_max(&img));
        }
        sc_image_free(&img);
    }
}

int main(void)
{
    gsl_rng *rng = gsl_rng_alloc(gsl_rng_mt19937);
    gsl_rng_set(rng, 5);
    /* the median on the light (background 34-45 % of the pixels) */
    check_level("noise-free, 34 % background at 0", 0.34, 0.0, 0.0, 0, 0.01, rng);
    check_level("noise-free, 45 % background at 20 DN", 0.45, BLACK, 0.0, 0, 0.01, rng);
    check_level("noise 1 DN, 40 % background", 0.40, BLACK, 1.0, 0, 0.1, rng);
    check_level("noise 1 DN, quantised, 40 % background", 0.40, BLACK, 1.0, 1, 0.15, rng);
    /* the median on the background: unchanged */
    check_level("noise 1 DN, 80 % background", 0.80, BLACK, 1.0, 0, 0.05, rng);
    check_level("noise 2.5 DN, quantised, 95 % background", 0.95, BLACK, 2.5, 1, 0.1, rng);
    check_sort(rng);
    check_max(rng);
    gsl_rng_free(rng);
    return test_report("test_image_background");
}
