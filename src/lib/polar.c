#include "polar.h"

#include <math.h>

int sc_polar_sample_point(const sc_image *img, double x, double y, double *v)
{
    double w1 = (double)img->width - 1, h1 = (double)img->height - 1;
    if (!(x >= 0 && y >= 0 && x <= w1 && y <= h1)) {
        *v = 0;
        return 0;
    }
    size_t ix = (size_t)x, iy = (size_t)y;
    if (ix >= img->width - 1 && img->width > 1)
        ix = img->width - 2;
    if (iy >= img->height - 1 && img->height > 1)
        iy = img->height - 2;
    double fx = x - (double)ix, fy = y - (double)iy;
    const float *p = img->data + iy * img->width + ix;
    size_t sx = img->width > 1 ? 1 : 0, sy = img->height > 1 ? img->width : 0;
    double top = p[0] + fx * (p[sx] - p[0]);
    double bot = p[sy] + fx * (p[sy + sx] - p[sy]);
    *v = top + fy * (bot - top);
    return 1;
}

size_t sc_polar_resample(const sc_image *img, double cx, double cy, double r0, double dr,
                         size_t nr, double phi0_deg, double dphi_deg, size_t nphi,
                         double *out, unsigned char *valid)
{
    const double d2r = M_PI / 180.0;
    size_t count = 0;
    for (size_t j = 0; j < nphi; j++) {
        double phi = (phi0_deg + (double)j * dphi_deg) * d2r;
        double c = cos(phi), s = sin(phi);
        for (size_t i = 0; i < nr; i++) {
            double r = r0 + (double)i * dr;
            double v;
            int ok = sc_polar_sample_point(img, cx + r * c, cy - r * s, &v);
            out[i * nphi + j] = v;
            if (valid)
                valid[i * nphi + j] = (unsigned char)ok;
            count += (size_t)ok;
        }
    }
    return count;
}
