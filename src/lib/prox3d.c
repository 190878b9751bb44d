/* Proximal pieces on float volumes for the video solver (see <spincam/prox3d.h>). */
#include "internal/hot_loops.h" /* first: its #pragma applies to the whole file */
#include <spincam/prox3d.h>

#include <math.h>
#include <string.h>

double sc_tv3d_value_f(const float *v, size_t nx, size_t ny, size_t nz, double lx, double ly,
                       double lz)
{
    double sx = 0, sy = 0, sz = 0;
    size_t plane = nx * ny;
    for (size_t z = 0; z < nz; z++)
        for (size_t y = 0; y < ny; y++) {
            const float *row = v + z * plane + y * nx;
            for (size_t x = 0; x + 1 < nx; x++) sx += fabs((double)row[x + 1] - row[x]);
            if (y + 1 < ny)
                for (size_t x = 0; x < nx; x++) sy += fabs((double)row[x + nx] - row[x]);
            if (z + 1 < nz)
                for (size_t x = 0; x < nx; x++) sz += fabs((double)row[x + plane] - row[x]);
        }
    return lx * sx + ly * sy + lz * sz;
}

static inline float shrink(float h, float t)
{
    return h > t ? h - t : (h < -t ? h + t : 0.0f);
}

/* out += weight * W_s^T S(W_s in) along one axis (length na, stride st), both shifts s.
 * With m the pair mean and h the half difference, the Haar detail is sqrt(2) h and its
 * soft threshold by 2 D sqrt(2) lambda is sqrt(2) shrink(h, 2 D lambda): thr = 2 D lambda. */
SCI_HOT_CLONES static void haar_axis(const float *restrict in, float *restrict out, size_t total, size_t na, size_t st, float thr,
                      float weight)
{
    size_t block = na * st;
    for (size_t o = 0; o < total / block; o++) {
        const float *src = in + o * block;
        float *dst = out + o * block;
        for (size_t s = 0; s < 2; s++) {
            size_t p = s;
            if (s == 1)
                for (size_t i = 0; i < st; i++) dst[i] += weight * src[i];
            for (; p + 1 < na; p += 2) {
                const float *a = src + p * st, *b = a + st;
                float *da = dst + p * st, *db = da + st;
                for (size_t i = 0; i < st; i++) {
                    float m = 0.5f * (a[i] + b[i]), h = shrink(0.5f * (b[i] - a[i]), thr);
                    da[i] += weight * (m - h);
                    db[i] += weight * (m + h);
                }
            }
            if (p < na)
                for (size_t i = 0; i < st; i++) dst[p * st + i] += weight * src[p * st + i];
        }
    }
}

void sc_prox3d_tv_haar_f(const float *in, float *out, size_t nx, size_t ny, size_t nz, double lx,
                         double ly, double lz)
{
    size_t total = nx * ny * nz;
    double lam[3] = {lx, ly, lz};
    size_t len[3] = {nx, ny, nz}, stride[3] = {1, nx, nx * ny};
    int axes = 0;
    for (int a = 0; a < 3; a++)
        if (lam[a] > 0 && len[a] > 1) axes++;
    if (axes == 0) {
        memcpy(out, in, total * sizeof *out);
        return;
    }
    memset(out, 0, total * sizeof *out);
    float weight = (float)(1.0 / (2.0 * axes));
    for (int a = 0; a < 3; a++)
        if (lam[a] > 0 && len[a] > 1)
            haar_axis(in, out, total, len[a], stride[a], (float)(2.0 * axes * lam[a]), weight);
}

SCI_HOT_CLONES static void l1_nonneg(float *v, size_t n, float m)
{
    for (size_t i = 0; i < n; i++) {
        float t = v[i] - m;
        v[i] = t > 0 ? t : 0.0f;
    }
}

void sc_prox3d_l1_nonneg_f(float *v, size_t n, double mu)
{
    l1_nonneg(v, n, (float)mu);
}
