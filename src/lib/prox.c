#include <spincam/prox.h>


/* Condat's direct algorithm (IEEE SPL 2013). It scans left to right keeping the range
 * [vmin, vmax] of values the current segment may take and the running dual sums
 * umin/umax; when a bound is violated the segment is emitted and the scan restarts after
 * it. Linear in practice; no inner iterations, exact up to rounding. */
static void tv1d_scan(const double *y, size_t n, double lambda, double *x)
{
    size_t k = 0, k0 = 0, kminus = 0, kplus = 0;
    double vmin = y[0] - lambda, vmax = y[0] + lambda;
    double umin = lambda, umax = -lambda;
    for (;;) {
        while (k == n - 1) {
            /* At the end: close the segment with the bound that is violated, or with
             * the mean of the feasible range. */
            if (umin < 0.0) {
                do
                    x[k0++] = vmin;
                while (k0 <= kminus);
                k = kminus = k0;
                vmin = y[k];
                umin = lambda;
                umax = vmin + umin - vmax;
            } else if (umax > 0.0) {
                do
                    x[k0++] = vmax;
                while (k0 <= kplus);
                k = kplus = k0;
                vmax = y[k];
                umax = -lambda;
                umin = vmax + umax - vmin;
            } else {
                vmin += umin / (double)(k - k0 + 1);
                do
                    x[k0++] = vmin;
                while (k0 <= k);
                return;
            }
        }
        umin += y[k + 1] - vmin;
        if (umin < -lambda) {
            /* A jump down: the segment ends at kminus with value vmin. */
            do
                x[k0++] = vmin;
            while (k0 <= kminus);
            k = kminus = kplus = k0;
            vmin = y[k];
            vmax = vmin + 2.0 * lambda;
            umin = lambda;
            umax = -lambda;
            continue;
        }
        umax += y[k + 1] - vmax;
        if (umax > lambda) {
            /* A jump up: the segment ends at kplus with value vmax. */
            do
                x[k0++] = vmax;
            while (k0 <= kplus);
            k = kminus = kplus = k0;
            vmax = y[k];
            vmin = vmax - 2.0 * lambda;
            umin = lambda;
            umax = -lambda;
            continue;
        }
        k++;
        if (umin >= lambda) {
            kminus = k;
            vmin += (umin - lambda) / (double)(kminus - k0 + 1);
            umin = lambda;
        }
        if (umax <= -lambda) {
            kplus = k;
            vmax += (umax + lambda) / (double)(kplus - k0 + 1);
            umax = -lambda;
        }
    }
}

void sc_prox_tv1d(const double *in, size_t n, double lambda, double *out)
{
    if (n == 0)
        return;
    if (n == 1 || !(lambda > 0)) {
        if (out != in)
            for (size_t i = 0; i < n; i++)
                out[i] = in[i];
        return;
    }
    /* In place is safe: the scan only reads y at or after k0 and writes x before it. */
    tv1d_scan(in, n, lambda, out);
}

void sc_prox_tv1d_strided_f(float *data, size_t n, ptrdiff_t stride, double lambda, double *work)
{
    if (n < 2 || !(lambda > 0))
        return;
    for (size_t i = 0; i < n; i++)
        work[i] = data[(ptrdiff_t)i * stride];
    tv1d_scan(work, n, lambda, work);
    for (size_t i = 0; i < n; i++)
        data[(ptrdiff_t)i * stride] = (float)work[i];
}

void sc_prox_l1(const double *in, size_t n, double mu, double *out)
{
    for (size_t i = 0; i < n; i++) {
        double v = in[i];
        out[i] = v > mu ? v - mu : (v < -mu ? v + mu : 0.0);
    }
}

void sc_prox_nonneg(const double *in, size_t n, double *out)
{
    for (size_t i = 0; i < n; i++)
        out[i] = in[i] > 0.0 ? in[i] : 0.0;
}

void sc_prox_tv1d_l1_nonneg(const double *in, size_t n, double lambda, double mu, double *out)
{
    sc_prox_tv1d(in, n, lambda, out);
    for (size_t i = 0; i < n; i++) {
        double v = out[i] - mu;
        out[i] = v > 0.0 ? v : 0.0;
    }
}
