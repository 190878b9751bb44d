/* Profiles of a lobe about a source, for comparing frames (analysis/simulate.md):
 *   lobe_profile FRAME.tif X Y A0 A1 BLACK PREFIX
 * writes PREFIX.radial (radius, mean level over display angles A0..A1 deg) and
 * PREFIX.angular (display angle, mean level over +-12 px about the radial peak), both
 * with BLACK subtracted, and prints the radial peak. Bilinear reads; 0.5 px, 0.02 deg. */
#include <spincam/image.h>

#include <math.h>
#include <stdio.h>
#include <stdlib.h>

static double at(const sc_image *im, double x, double y)
{
    long ix = (long)floor(x), iy = (long)floor(y);
    if (ix < 0 || iy < 0 || ix + 1 >= (long)im->width || iy + 1 >= (long)im->height)
        return NAN;
    double ax = x - (double)ix, ay = y - (double)iy;
    const float *p = im->data + (size_t)iy * im->width + (size_t)ix;
    return (1 - ay) * ((1 - ax) * p[0] + ax * p[1]) + ay * ((1 - ax) * p[im->width] + ax * p[im->width + 1]);
}

/* Mean of (value - black) over the points of a polar segment that fall on the image. */
static double mean_on(const sc_image *im, double x, double y, double r0, double r1, double dr, double a0,
                      double a1, double da, double black)
{
    double s = 0;
    int n = 0;
    for (double r = r0; r <= r1; r += dr)
        for (double a = a0; a <= a1; a += da) {
            double v = at(im, x + r * cos(a * M_PI / 180), y - r * sin(a * M_PI / 180));
            if (isfinite(v)) {
                s += v - black;
                n++;
            }
        }
    return n ? s / n : 0;
}

int main(int argc, char **argv)
{
    if (argc != 8) {
        fprintf(stderr, "usage: lobe_profile FRAME.tif X Y A0 A1 BLACK PREFIX\n");
        return 2;
    }
    sc_image im;
    sc_error err = {0};
    if (sc_image_read(argv[1], NULL, 0, &im, &err) != SC_OK) {
        fprintf(stderr, "lobe_profile: %s\n", err.message);
        return 1;
    }
    double x = atof(argv[2]), y = atof(argv[3]), a0 = atof(argv[4]), a1 = atof(argv[5]), black = atof(argv[6]);
    char name[4096];
    snprintf(name, sizeof name, "%s.radial", argv[7]);
    FILE *f = fopen(name, "w");
    if (!f) {
        perror(name);
        return 1;
    }
    double best = 0, rbest = 0;
    for (double r = 300; r < 1500; r += 0.5) {
        double m = mean_on(&im, x, y, r, r, 1, a0, a1, 0.02, black);
        fprintf(f, "%g %g\n", r, m);
        if (m > best) {
            best = m;
            rbest = r;
        }
    }
    fclose(f);
    printf("%s: radial peak %.1f px (mean level %.1f)\n", argv[1], rbest, best);
    snprintf(name, sizeof name, "%s.angular", argv[7]);
    if (!(f = fopen(name, "w"))) {
        perror(name);
        return 1;
    }
    for (double a = a0 - 10; a <= a1 + 10; a += 0.02)
        fprintf(f, "%.3f %g\n", a, mean_on(&im, x, y, rbest - 12, rbest + 12, 0.5, a, a, 1, black));
    fclose(f);
    sc_image_free(&im);
    return 0;
}
