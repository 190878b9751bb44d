/* The cut of an ambiguous start: each dark run that can hold the sweep's gap, scored by how
 * well one periodic signal fits the record it leaves (see internal/solve1d_start.h). */
#include <complex.h> /* before fftw3.h: fftw_complex is then double complex */
#include <fftw3.h>
#include <gsl/gsl_linalg.h>

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "internal/lib_init.h"
#include "internal/solve1d_start.h"

/* A record must hold this many periods of the comb's fundamental: any record is one
 * period of a signal as long as itself, and a few periods are what makes a periodic
 * fit a test of continuity. */
#define MIN_PERIODS 3.0
/* Harmonics of the comb at most (its cost is N H per fit). */
#define MAX_HARMONICS 48
/* The coarse fundamental: the periodogram zero-padded to this many times the record, its
 * comb mean over at most COMB_HARMONICS harmonics, the best COARSE_PICKS peaks refined. */
#define ZERO_PAD 4
#define COMB_HARMONICS 12
#define COARSE_PICKS 3
/* Refinement: each coarse pick scanned in REFINE_SCAN steps over +-1 padded bin, then
 * REFINE_GOLDEN golden-section steps about the best point of all. */
#define REFINE_SCAN 6
#define REFINE_GOLDEN 12

static size_t wrap(long i, size_t n)
{
    long m = i % (long)n;
    return (size_t)(m < 0 ? m + (long)n : m);
}

/* sum over t = j - (N - 1) / 2, j < N, of cos(theta t) (the sine sum is 0). */
static double dirichlet(double theta, size_t N)
{
    double s = sin(0.5 * theta);
    if (fabs(s) < 1e-12) {
        long k = lround(theta / (2.0 * M_PI));
        return (double)N * (((k * (long)(N - 1)) % 2 == 0) ? 1.0 : -1.0);
    }
    return sin(0.5 * (double)N * theta) / s;
}

typedef struct comb_work {
    size_t N, hmax;
    double *c, *s;       /* hmax + 1: the record's projections on cos and sin */
    double *Gc, *Gs;     /* the two Gram blocks */
    double *D;           /* 2 hmax + 1: the Dirichlet sums at multiples of the fundamental */
    double *pad;         /* M: the zero-padded record */
    fftw_complex *spec;  /* M / 2 + 1 */
    double *power;       /* M / 2 + 1 */
    size_t M;
    fftw_plan plan;
} comb_work;

/* x^T G^-1 x for the k x k block G (its copy destroyed); -1 when not positive definite. */
static double quad_form(double *G, const double *x, size_t k)
{
    if (k == 0)
        return 0;
    gsl_matrix_view m = gsl_matrix_view_array(G, k, k);
    double *y = malloc(k * sizeof *y);
    if (!y)
        return -1;
    memcpy(y, x, k * sizeof *y);
    gsl_vector_view v = gsl_vector_view_array(y, k);
    double q = -1;
    if (gsl_linalg_cholesky_decomp1(&m.matrix) == GSL_SUCCESS &&
        gsl_linalg_cholesky_svx(&m.matrix, &v.vector) == GSL_SUCCESS) {
        q = 0;
        for (size_t i = 0; i < k; i++)
            q += x[i] * y[i];
    }
    free(y);
    return q;
}

#define COMB_BLOCK 8

/* The residual variance of the least-squares comb at fundamental f (cycles per sample)
 * with h harmonics and a constant; *rss its sum of squares. The centred time makes the
 * cosine and sine blocks of the Gram matrix independent, each in closed form. */
static double comb_residual(const double *x, double xx, double f, size_t h, comb_work *w, double *rss)
{
    size_t N = w->N;
    double om = 2.0 * M_PI * f;
    memset(w->c, 0, (h + 1) * sizeof *w->c);
    memset(w->s, 0, (h + 1) * sizeof *w->s);
    /* e^(i om t) by recurrence over the samples (rounding ~1e-13 over them) */
    double complex z = cexp(-I * om * 0.5 * (double)(N - 1)), step = cexp(I * om);
    /* COMB_BLOCK samples side by side: each one's chain of harmonic products is serial,
     * the samples' chains independent; every sum still adds the samples in order, so the
     * sums are a sample-by-sample loop's, bit for bit */
    for (size_t j0 = 0; j0 < N; j0 += COMB_BLOCK) {
        size_t nb = N - j0 < COMB_BLOCK ? N - j0 : COMB_BLOCK;
        double complex zb[COMB_BLOCK], zh[COMB_BLOCK];
        for (size_t b = 0; b < nb; b++, z *= step) {
            zb[b] = zh[b] = z;
            w->c[0] += x[j0 + b];
        }
        for (size_t a = 1; a <= h; a++) {
            double ca = w->c[a], sa = w->s[a];
            for (size_t b = 0; b < nb; b++) {
                ca += x[j0 + b] * creal(zh[b]);
                sa += x[j0 + b] * cimag(zh[b]);
                zh[b] *= zb[b];
            }
            w->c[a] = ca;
            w->s[a] = sa;
        }
    }
    /* the Gram entries take D at 2 h + 1 multiples of om only (D is even) */
    for (size_t k = 0; k <= 2 * h; k++)
        w->D[k] = dirichlet((double)k * om, N);
    for (size_t a = 0; a <= h; a++)
        for (size_t b = 0; b <= h; b++) {
            double dm = w->D[a > b ? a - b : b - a], dp = w->D[a + b];
            w->Gc[a * (h + 1) + b] = 0.5 * (dm + dp);
            if (a >= 1 && b >= 1)
                w->Gs[(a - 1) * h + (b - 1)] = 0.5 * (dm - dp);
        }
    double qc = quad_form(w->Gc, w->c, h + 1), qs = quad_form(w->Gs, w->s + 1, h);
    if (qc < 0 || qs < 0)
        return INFINITY;
    *rss = fmax(xx - qc - qs, 0.0);
    size_t p = 2 * h + 1;
    return N > p ? *rss / (double)(N - p) : INFINITY;
}

static size_t harmonics_at(double f, double f_lim, size_t hmax)
{
    size_t h = (size_t)floor(f_lim / f);
    return h < 1 ? 1 : (h > hmax ? hmax : h);
}

/* The periodogram of the record less its mean, zero-padded to M, into w->power. */
static void record_power(const double *x, double mean, comb_work *w)
{
    size_t N = w->N, M = w->M;
    memset(w->pad, 0, M * sizeof *w->pad);
    for (size_t j = 0; j < N; j++)
        w->pad[j] = x[j] - mean;
    fftw_execute_dft_r2c(w->plan, w->pad, w->spec);
    for (size_t k = 0; k < M / 2 + 1; k++)
        w->power[k] = creal(w->spec[k]) * creal(w->spec[k]) + cimag(w->spec[k]) * cimag(w->spec[k]);
}

/* The COARSE_PICKS bins in [kmin, kmax] whose comb mean of the periodogram (the peak
 * within one bin of each harmonic) is highest, no two within one record bin. */
static void coarse_picks(const comb_work *w, size_t kmin, size_t kmax, size_t *picks)
{
    size_t nb = w->M / 2 + 1;
    double pick_v[COARSE_PICKS] = {0};
    size_t sep = (size_t)(ZERO_PAD) + 1; /* one record bin: peaks closer are one */
    for (size_t k = kmin; k <= kmax; k++) {
        size_t hk = harmonics_at((double)k, (double)kmax, COMB_HARMONICS);
        double cm = 0;
        for (size_t a = 1; a <= hk; a++) {
            size_t b = a * k;
            double pm = 0;
            for (size_t d = b - 1; d <= b + 1 && d < nb; d++)
                pm = fmax(pm, w->power[d]);
            cm += pm / (double)hk;
        }
        /* keep the best picks that lie apart */
        size_t near = COARSE_PICKS;
        for (size_t i = 0; i < COARSE_PICKS; i++)
            if (picks[i] && (k > picks[i] ? k - picks[i] : picks[i] - k) <= sep)
                near = i;
        if (near < COARSE_PICKS) {
            if (cm > pick_v[near]) {
                pick_v[near] = cm;
                picks[near] = k;
            }
            continue;
        }
        size_t worst = 0;
        for (size_t i = 1; i < COARSE_PICKS; i++)
            if (pick_v[i] < pick_v[worst])
                worst = i;
        if (cm > pick_v[worst]) {
            pick_v[worst] = cm;
            picks[worst] = k;
        }
    }
}

/* Golden section of the comb residual on [fb - step, fb + step] with h harmonics;
 * returns the better of its end point and fb (whose residual is rb). */
static double golden_refine(const double *x, double xx, double fb, double rb, double step, size_t h, comb_work *w)
{
    const double gr = 0.5 * (sqrt(5.0) - 1.0);
    double rss;
    double a = fb - step, b = fb + step, c = b - gr * (b - a), d = a + gr * (b - a);
    double rc = comb_residual(x, xx, c, h, w, &rss), rd = comb_residual(x, xx, d, h, w, &rss);
    for (int it = 0; it < REFINE_GOLDEN; it++) {
        if (rc < rd) {
            b = d;
            d = c;
            rd = rc;
            c = b - gr * (b - a);
            rc = comb_residual(x, xx, c, h, w, &rss);
        } else {
            a = c;
            c = d;
            rc = rd;
            d = a + gr * (b - a);
            rd = comb_residual(x, xx, d, h, w, &rss);
        }
    }
    double fm = rc < rd ? c : d;
    return fmin(rc, rd) < rb ? fm : fb;
}

/* The best comb for one record: coarse fundamentals from the periodogram's comb mean,
 * each refined on the least-squares residual itself. */
static double record_fit(const double *x, double f_lim, comb_work *w, double *f_best, double *rel)
{
    size_t N = w->N, M = w->M;
    double mean = 0, xx = 0, var = 0;
    for (size_t j = 0; j < N; j++)
        mean += x[j] / (double)N;
    for (size_t j = 0; j < N; j++) {
        xx += x[j] * x[j];
        var += (x[j] - mean) * (x[j] - mean);
    }
    record_power(x, mean, w);
    size_t nb = M / 2 + 1;
    size_t kmin = (size_t)ceil(MIN_PERIODS * (double)M / (double)N), kmax = (size_t)floor(f_lim * (double)M);
    if (kmax >= nb)
        kmax = nb - 1;
    size_t picks[COARSE_PICKS] = {0};
    coarse_picks(w, kmin, kmax, picks);
    /* each pick scanned, the best scanned point refined */
    double rss = 0, fb = 0, rb = INFINITY, step = 2.0 / (double)M / REFINE_SCAN;
    size_t h = 1;
    for (size_t i = 0; i < COARSE_PICKS; i++) {
        if (!picks[i])
            continue;
        double fc = (double)picks[i] / (double)M;
        size_t hc = harmonics_at(fc, f_lim, w->hmax);
        for (int s = -REFINE_SCAN / 2; s <= REFINE_SCAN / 2; s++) {
            double f = fc + s * step, r = comb_residual(x, xx, f, hc, w, &rss);
            if (r < rb) {
                rb = r;
                fb = f;
                h = hc;
            }
        }
    }
    *f_best = 0;
    if (!(rb < INFINITY)) {
        *rel = 1;
        return INFINITY;
    }
    double fm = golden_refine(x, xx, fb, rb, step, h, w);
    double best = comb_residual(x, xx, fm, h, w, &rss), best_rss = rss;
    *f_best = fm;
    *rel = var > 0 ? best_rss / var : 0;
    return best;
}

static void comb_work_free(comb_work *w)
{
    sci_fftw_lock();
    if (w->plan)
        fftw_destroy_plan(w->plan);
    sci_fftw_unlock();
    free(w->c);
    free(w->s);
    free(w->Gc);
    free(w->Gs);
    free(w->D);
    fftw_free(w->pad);
    fftw_free(w->spec);
    free(w->power);
}

static int comb_work_alloc(comb_work *w, size_t N)
{
    memset(w, 0, sizeof *w);
    w->N = N;
    w->hmax = MAX_HARMONICS;
    size_t M = 1;
    while (M < ZERO_PAD * N)
        M <<= 1;
    w->M = M;
    size_t h1 = w->hmax + 1;
    w->c = malloc(h1 * sizeof *w->c);
    w->s = malloc(h1 * sizeof *w->s);
    w->Gc = malloc(h1 * h1 * sizeof *w->Gc);
    w->Gs = malloc(h1 * h1 * sizeof *w->Gs);
    w->D = malloc((2 * w->hmax + 1) * sizeof *w->D);
    w->pad = fftw_alloc_real(M);
    w->spec = fftw_alloc_complex(M / 2 + 1);
    w->power = malloc((M / 2 + 1) * sizeof *w->power);
    if (!w->c || !w->s || !w->Gc || !w->Gs || !w->D || !w->pad || !w->spec || !w->power)
        return 0;
    sci_fftw_lock();
    w->plan = fftw_plan_dft_r2c_1d((int)M, w->pad, w->spec, FFTW_ESTIMATE);
    sci_fftw_unlock();
    return w->plan != NULL;
}

static int cut_cmp(const void *a, const void *b)
{
    double ra = ((const sci_start_cut *)a)->residual, rb = ((const sci_start_cut *)b)->residual;
    return (ra > rb) - (ra < rb);
}

size_t sci_start_cuts(const double *prof, const size_t *count_in_bin, size_t n, size_t nwin, double level,
                      double slack, size_t trim, double f_lim, sci_start_cut *cuts, size_t max)
{
    if (nwin >= n || 2 * trim + 8 >= nwin || !(f_lim > 0))
        return 0;
    size_t lit = n;
    for (size_t j = 0; j < n; j++)
        if (prof[j] >= level) {
            lit = j;
            break;
        }
    if (lit == n)
        return 0;
    size_t N = nwin - 2 * trim, count = 0;
    double gap = (double)(n - nwin);
    comb_work w;
    double *rec = malloc(N * sizeof *rec);
    if (!rec || !comb_work_alloc(&w, N)) {
        free(rec);
        if (rec)
            comb_work_free(&w);
        return 0;
    }
    /* the dark runs, scanned once round the circle from a lit sample */
    for (long j = (long)lit + 1; j <= (long)(lit + n) && count < max; j++) {
        if (prof[wrap(j, n)] >= level)
            continue;
        long st = j;
        while (j < (long)(lit + n) && prof[wrap(j + 1, n)] < level)
            j++;
        long last = j;
        /* half-level crossings bound the run (the blur is symmetric) */
        double pf = prof[wrap(st - 1, n)], pd = prof[wrap(st, n)];
        double qd = prof[wrap(last, n)], ql = prof[wrap(last + 1, n)];
        double x_fall = (double)(st - 1) + (pf - level) / fmax(pf - pd, 1e-300);
        double x_rise = (double)last + (level - qd) / fmax(ql - qd, 1e-300);
        double len = x_rise - x_fall;
        if (len < gap - slack)
            continue;
        sci_start_cut *c = &cuts[count++];
        /* the gap in the middle of its run: the error is at most half the run's slack */
        double mid = 0.5 * (x_fall + x_rise);
        c->lo = fmod(mid + 0.5 * gap, (double)n);
        c->run_lo = x_fall + gap;
        c->run_hi = x_rise;
        c->halfwidth = fmax(0.0, 0.5 * (len - gap));
        c->unseen = 0;
        for (long q = st; q <= last && count_in_bin; q++)
            c->unseen |= count_in_bin[wrap(q, n)] == 0;
        long w0 = lround(c->lo + 0.5);
        for (size_t k = 0; k < N; k++)
            rec[k] = prof[wrap(w0 + (long)(trim + k), n)];
        c->residual = record_fit(rec, f_lim, &w, &c->f0, &c->relative);
    }
    qsort(cuts, count, sizeof *cuts, cut_cmp);
    free(rec);
    comb_work_free(&w);
    return count;
}
