/* The Lanczos-4 read of a frame (sci_polar_sample_point_fine, the recovery's band read)
 * against the kernel written out tap by tap from its definition, with libm's sines:
 * L(x) = sinc(x) sinc(x / 4) on the 8 x 8 pixels around the point, normalised to unit sum
 * per axis. The expected values do not go through the library's weights (which drop the
 * common factor sin(pi t) and take pi t / 4's sine and cosine from a series). */
#define _XOPEN_SOURCE 700
#include <gsl/gsl_rng.h>
#include <math.h>

#include "testutil.h"
#include "internal/polar.h"

#define W 64
#define H 48
#define POINTS 2000
#define FULL_SCALE 4095.0 /* DN: pixel values uniform in [0, FULL_SCALE] */

static double lanczos4(double x)
{
    if (x == 0)
        return 1;
    return sin(M_PI * x) / (M_PI * x) * sin(M_PI * x / 4) / (M_PI * x / 4);
}

static double reference(const sc_image *img, double x, double y)
{
    long ix = (long)floor(x), iy = (long)floor(y);
    double wx[8], wy[8], sx = 0, sy = 0, v = 0;
    for (int k = 0; k < 8; k++) {
        wx[k] = lanczos4(x - (double)(ix - 3 + k));
        wy[k] = lanczos4(y - (double)(iy - 3 + k));
        sx += wx[k], sy += wy[k];
    }
    for (int j = 0; j < 8; j++)
        for (int i = 0; i < 8; i++)
            v += wx[i] / sx * wy[j] / sy * img->data[(size_t)(iy - 3 + j) * W + (size_t)(ix - 3 + i)];
    return v;
}

int main(void)
{
    sc_image img;
    sc_error err;
    if (sc_image_alloc(&img, W, H, &err) != SC_OK)
        return 1;
    gsl_rng *rng = gsl_rng_alloc(gsl_rng_mt19937);
    gsl_rng_set(rng, 17);
    for (size_t i = 0; i < (size_t)W * H; i++)
        img.data[i] = (float)(FULL_SCALE * gsl_rng_uniform(rng));
    /* anywhere the 8 x 8 taps lie on the image; 1e-12 of full scale is far above the
     * rounding of a 64-term sum (~1e-14) and far below any change of the kernel */
    double worst = 0;
    for (int p = 0; p < POINTS; p++) {
        double x = 3 + (W - 9) * gsl_rng_uniform(rng), y = 3 + (H - 9) * gsl_rng_uniform(rng), v;
        CHECK(sci_polar_sample_point_fine(&img, x, y, &v) == 1, "(%g, %g) is on the image", x, y);
        worst = fmax(worst, fabs(v - reference(&img, x, y)));
    }
    CHECK(worst <= 1e-12 * FULL_SCALE, "largest difference from the tap-by-tap kernel %.3g DN", worst);
    /* on a pixel, at and just off it (the taps' limit there is the pixel alone) */
    double v;
    sci_polar_sample_point_fine(&img, 20, 30, &v);
    CHECK(v == img.data[30 * W + 20], "on pixel (20, 30): %.17g, the pixel is %.9g", v, img.data[30 * W + 20]);
    const double off[] = {1e-11, -1e-11, 1e-6, 0.5, 1 - 1e-6};
    for (size_t i = 0; i < sizeof off / sizeof *off; i++) {
        double x = 20 + off[i], y = 30 - off[i];
        sci_polar_sample_point_fine(&img, x, y, &v);
        CHECK_NEAR(v, reference(&img, x, y), 1e-8 * FULL_SCALE, "near pixel (20, 30)");
    }
    gsl_rng_free(rng);
    sc_image_free(&img);
    return test_report("test_polar_fine");
}
