/* The forward operator M of the video model in FFT form: batched r2c/c2r plans over the
 * N frames, made once per operator and reused. */
#include "internal/hot_loops.h" /* first: its #pragma applies to the whole file */
#include "internal/alloc_large.h"
#include "internal/solve2d_internal.h"

#include <complex.h>
#include <math.h>
#include <pthread.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>


double sci_now_seconds(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

size_t sci_solve2d_good_size(size_t m, int even)
{
    for (size_t n = m < 2 ? 2 : m;; n++) {
        if (even && n % 2) continue;
        size_t r = n;
        while (r % 2 == 0) r /= 2;
        while (r % 3 == 0) r /= 3;
        while (r % 5 == 0) r /= 5;
        if (r == 1) return n;
    }
}

typedef struct par_job {
    void (*fn)(size_t, size_t, void *);
    void *data;
    size_t begin, end;
} par_job;

static void *par_run(void *arg)
{
    par_job *j = arg;
    j->fn(j->begin, j->end, j->data);
    return NULL;
}

enum { MAX_THREADS = 64 };

size_t sci_parallel_parts(size_t threads, size_t count)
{
    if (threads > MAX_THREADS) threads = MAX_THREADS;
    return threads <= 1 || count < 2 * threads ? 1 : threads;
}

size_t sci_parallel_part(size_t threads, size_t count, size_t begin)
{
    size_t parts = sci_parallel_parts(threads, count);
    for (size_t i = 1; i < parts; i++)
        if (count * i / parts == begin) return i;
    return 0;
}

void sci_parallel_for(size_t threads, size_t count, void (*fn)(size_t, size_t, void *), void *data)
{
    threads = sci_parallel_parts(threads, count);
    if (threads == 1) {
        fn(0, count, data);
        return;
    }
    pthread_t tid[MAX_THREADS];
    par_job jobs[MAX_THREADS];
    size_t started = 0;
    for (size_t i = 0; i < threads; i++) {
        jobs[i] = (par_job){fn, data, count * i / threads, count * (i + 1) / threads};
        if (i == 0) continue;
        if (pthread_create(&tid[i], NULL, par_run, &jobs[i]) != 0) {
            fn(jobs[i].begin, jobs[i].end, data); /* run it here when a thread cannot start */
            jobs[i].fn = NULL;
        }
        started++;
    }
    fn(jobs[0].begin, jobs[0].end, data);
    for (size_t i = 1; i < threads; i++)
        if (jobs[i].fn) pthread_join(tid[i], NULL);
    (void)started;
}

void sci_video_pad(const sc_video_op *op, const float *x, float *vol, size_t n)
{
    for (size_t k = 0; k < n; k++) {
        float *f = vol + k * op->frame_floats;
        memset(f, 0, op->frame_floats * sizeof *f);
        for (size_t y = 0; y < op->h; y++)
            memcpy(f + y * op->wr, x + (k * op->h + y) * op->w, op->w * sizeof *f);
    }
}

void sci_video_crop(const sc_video_op *op, const float *vol, float *x, size_t n, float scale)
{
    for (size_t k = 0; k < n; k++) {
        const float *f = vol + k * op->frame_floats;
        for (size_t y = 0; y < op->h; y++) {
            float *dst = x + (k * op->h + y) * op->w;
            const float *src = f + y * op->wr;
            for (size_t i = 0; i < op->w; i++) dst[i] = scale * src[i];
        }
    }
}

/* Places kernel k, centre at the origin, into a padded frame (circularly). Offsets that
 * cannot join two sensor pixels are dropped: kept, they would wrap onto valid ones. */
static void place_kernel(const sc_video_op *op, const sc_psfdict *d, size_t k, float *f)
{
    long r = (long)d->radius, s = (long)d->size;
    long wmax = (long)op->w - 1, hmax = (long)op->h - 1;
    const float *kern = d->kernels + k * d->size * d->size;
    memset(f, 0, op->frame_floats * sizeof *f);
    for (long j = 0; j < s; j++) {
        long dy = j - r;
        if (dy > hmax || -dy > hmax) continue;
        size_t py = (size_t)((dy + (long)op->hp) % (long)op->hp);
        for (long i = 0; i < s; i++) {
            long dx = i - r;
            if (dx > wmax || -dx > wmax) continue;
            size_t px = (size_t)((dx + (long)op->wp) % (long)op->wp);
            f[py * op->wr + px] += kern[j * s + i];
        }
    }
}

static fftwf_plan plan_many(sc_video_op *op, float *buf, int howmany, int forward, unsigned flags)
{
    int n[2] = {(int)op->hp, (int)op->wp};
    int rembed[2] = {(int)op->hp, (int)op->wr};
    int cembed[2] = {(int)op->hp, (int)(op->wp / 2 + 1)};
    int rdist = (int)op->frame_floats, cdist = (int)op->fc;
    if (forward)
        return fftwf_plan_many_dft_r2c(2, n, howmany, buf, rembed, 1, rdist, (fftwf_complex *)buf,
                                       cembed, 1, cdist, flags);
    return fftwf_plan_many_dft_c2r(2, n, howmany, (fftwf_complex *)buf, cembed, 1, cdist, buf,
                                   rembed, 1, rdist, flags);
}

sc_status sc_video_op_create(size_t width, size_t height, const sc_psfdict *dict, size_t threads,
                             sc_video_op **out, sc_error *err)
{
    *out = NULL;
    if (width < 1 || height < 1 || !dict || dict->count < 1 || !dict->kernels)
        return sc_error_set(err, SC_ERR_INVALID, "video operator: empty frame or dictionary");
    if (width > 1 << 15 || height > 1 << 15 || dict->count > 1 << 16)
        return sc_error_set(err, SC_ERR_LIMIT, "video operator: %zu x %zu x %zu is too large",
                            width, height, dict->count);
    sc_video_op *op = calloc(1, sizeof *op);
    if (!op) return sc_error_set(err, SC_ERR_NOMEM, "out of memory");
    size_t r = dict->radius;
    op->w = width;
    op->h = height;
    op->mh = height;
    op->n = dict->count;
    op->threads = threads < 1 ? 1 : threads;
    op->wp = sci_solve2d_good_size(width + (r < width ? r : width - 1), 1);
    op->hp = sci_solve2d_good_size(height + (r < height ? r : height - 1), 0);
    op->wr = 2 * (op->wp / 2 + 1);
    op->fc = op->hp * (op->wp / 2 + 1);
    op->frame_floats = op->hp * op->wr;
    size_t vol = op->n * op->frame_floats;
    /* volumes in huge pages where offered: a solve touches them first, and 4 KiB faults
     * were a tenth of a short solve (analysis/video.md "Speed") */
    op->table = sci_alloc_large(vol, sizeof(float));
    op->work = sci_alloc_large(vol, sizeof(float));
    op->frame = fftwf_malloc(op->frame_floats * sizeof(float));
    if (!op->table || !op->work || !op->frame) {
        sc_video_op_free(op);
        return sc_error_set(err, SC_ERR_NOMEM, "video operator: cannot allocate %zu MB",
                            (2 * vol * sizeof(float)) >> 20);
    }
    int fftw_threads_ok = sci_lib_fftwf_threads();
    sci_fftw_lock();
    if (fftw_threads_ok) fftwf_plan_with_nthreads((int)op->threads);
    unsigned flags = FFTW_ESTIMATE;
    op->r2c_many = plan_many(op, op->work, (int)op->n, 1, flags);
    op->c2r_many = plan_many(op, op->work, (int)op->n, 0, flags);
    fftwf_plan r2c_table = plan_many(op, op->table, (int)op->n, 1, flags);
    op->r2c_frame = plan_many(op, op->frame, 1, 1, flags);
    op->c2r_frame = plan_many(op, op->frame, 1, 0, flags);
    if (fftw_threads_ok) fftwf_plan_with_nthreads(1);
    sci_fftw_unlock();
    if (!op->r2c_many || !op->c2r_many || !r2c_table || !op->r2c_frame || !op->c2r_frame) {
        sci_fftw_lock();
        if (r2c_table) fftwf_destroy_plan(r2c_table);
        sci_fftw_unlock();
        sc_video_op_free(op);
        return sc_error_set(err, SC_ERR_NUMERIC, "video operator: FFTW could not make a plan");
    }
    for (size_t k = 0; k < op->n; k++) place_kernel(op, dict, k, op->table + k * op->frame_floats);
    fftwf_execute(r2c_table);
    sci_fftw_lock();
    fftwf_destroy_plan(r2c_table);
    sci_fftw_unlock();
    /* Scale so that c2r(H X) is the convolution, and find L and the temporal spread. */
    float scale = (float)(1.0 / ((double)op->wp * (double)op->hp));
    for (size_t i = 0; i < vol; i++) op->table[i] *= scale;
    double lmax = 0, var_sum = 0, energy = 0, pp = (double)op->wp * (double)op->hp;
    for (size_t f = 0; f < op->fc; f++) {
        double sum2 = 0;
        double complex mean = 0;
        for (size_t k = 0; k < op->n; k++) {
            const float *c = op->table + k * op->frame_floats + 2 * f;
            double complex hk = c[0] + I * c[1];
            sum2 += creal(hk * conj(hk));
            op->kernel_gain2 = fmax(op->kernel_gain2, creal(hk * conj(hk)) * pp * pp);
            mean += hk;
        }
        mean /= (double)op->n;
        double var = sum2 - (double)op->n * creal(mean * conj(mean));
        if (sum2 * pp * pp > lmax) lmax = sum2 * pp * pp;
        var_sum += var;
        energy += sum2;
    }
    op->lipschitz = 2.0 * lmax;
    op->temporal_spread = energy > 0 ? var_sum / energy : 0;
    *out = op;
    return SC_OK;
}

typedef struct apply_job {
    sc_video_op *op;
} apply_job;

/* acc(w) = sum_k H_k X_k. */
SCI_HOT_CLONES static void apply_range(size_t begin, size_t end, void *data)
{
    sc_video_op *op = ((apply_job *)data)->op;
    float *acc = op->frame;
    for (size_t f = begin; f < end; f++) acc[2 * f] = acc[2 * f + 1] = 0;
    for (size_t k = 0; k < op->n; k++) {
        const float *t = op->table + k * op->frame_floats;
        const float *x = op->work + k * op->frame_floats;
        for (size_t f = begin; f < end; f++) {
            float hr = t[2 * f], hi = t[2 * f + 1], xr = x[2 * f], xi = x[2 * f + 1];
            acc[2 * f] += hr * xr - hi * xi;
            acc[2 * f + 1] += hr * xi + hi * xr;
        }
    }
}

void sci_video_op_apply_spectra(sc_video_op *op)
{
    apply_job job = {op};
    sci_parallel_for(op->threads, op->fc, apply_range, &job);
    fftwf_execute(op->c2r_frame);
}

sc_status sc_video_op_create_gated(size_t width, const sc_psfdict *dict, const sc_video_gate *gate,
                                   size_t threads, sc_video_op **out, sc_error *err)
{
    *out = NULL;
    if (!gate || gate->rows_out < 1 || gate->height < 1 || !gate->src_row || !gate->weights)
        return sc_error_set(err, SC_ERR_INVALID, "gated video operator: empty gate");
    for (size_t m = 0; m < gate->rows_out; m++)
        if (gate->src_row[m] >= gate->height)
            return sc_error_set(err, SC_ERR_INVALID, "gated video operator: row %zu reads sensor row %zu of %zu",
                                m, gate->src_row[m], gate->height);
    sc_video_op *op;
    sc_status st = sc_video_op_create(width, gate->height, dict, threads, &op, err);
    if (st) return st;
    size_t n = op->n, mh = gate->rows_out;
    op->mh = mh;
    op->src_row = malloc(mh * sizeof *op->src_row);
    op->gate_w = malloc(n * mh * sizeof *op->gate_w);
    if (!op->src_row || !op->gate_w) {
        sc_video_op_free(op);
        return sc_error_set(err, SC_ERR_NOMEM, "out of memory");
    }
    memcpy(op->src_row, gate->src_row, mh * sizeof *op->src_row);
    for (size_t i = 0; i < n * mh; i++) op->gate_w[i] = (float)gate->weights[i];
    /* Gershgorin on M M^T: entry ((m, c), (m', c')) is sum_k w_km w_km' A_k(src m - src m',
     * c - c') with A_k the kernel's autocorrelation, and sum over c' of |A_k(dr, .)| is at
     * most B_k(dr), the autocorrelation of the kernel's |row sums|. So
     *   ||M||^2 <= max_m sum_k w_km sum_m' w_km' B_k(src m - src m'),
     * tight for kernels spread over rows (where ||C_k||^2 max_m sum_k w_km^2 is not). */
    size_t ks = dict->size, nb = 2 * ks - 1;
    double *g = calloc(mh, sizeof *g), *rs = malloc(ks * sizeof *rs), *B = malloc(nb * sizeof *B);
    size_t *nz = malloc(mh * sizeof *nz);
    if (!g || !rs || !B || !nz) {
        free(g), free(rs), free(B), free(nz);
        sc_video_op_free(op);
        return sc_error_set(err, SC_ERR_NOMEM, "out of memory");
    }
    for (size_t k = 0; k < n; k++) {
        const float *kern = dict->kernels + k * ks * ks;
        for (size_t j = 0; j < ks; j++) {
            rs[j] = 0;
            for (size_t i = 0; i < ks; i++) rs[j] += fabs((double)kern[j * ks + i]);
        }
        for (size_t d = 0; d < nb; d++) {
            long dr = (long)d - (long)(ks - 1);
            B[d] = 0;
            for (long j = 0; j < (long)ks; j++)
                if (j + dr >= 0 && j + dr < (long)ks) B[d] += rs[j] * rs[j + dr];
        }
        const double *wk = gate->weights + k * mh;
        size_t cnt = 0;
        for (size_t m = 0; m < mh; m++)
            if (wk[m] != 0) nz[cnt++] = m;
        for (size_t a = 0; a < cnt; a++) {
            double acc = 0;
            for (size_t b = 0; b < cnt; b++) {
                long dr = (long)gate->src_row[nz[a]] - (long)gate->src_row[nz[b]];
                if (dr > -(long)ks && dr < (long)ks) acc += fabs(wk[nz[b]]) * B[dr + (long)(ks - 1)];
            }
            g[nz[a]] += fabs(wk[nz[a]]) * acc;
        }
    }
    double gmax = 0;
    for (size_t m = 0; m < mh; m++) gmax = fmax(gmax, g[m]);
    free(g), free(rs), free(B), free(nz);
    op->lipschitz = 2.0 * gmax;
    /* the time information is the gate's, whatever the kernels */
    op->temporal_spread = 1.0;
    *out = op;
    return SC_OK;
}

/* Multiplies the n spectra in op->work by H_k (conj = 0) or conj(H_k) (plain table). */
static void multiply_spectra(sc_video_op *op, int conj_h)
{
    float sgn = conj_h ? -1.0f : 1.0f;
    for (size_t k = 0; k < op->n; k++) {
        const float *t = op->table + k * op->frame_floats;
        float *x = op->work + k * op->frame_floats;
        for (size_t f = 0; f < op->fc; f++) {
            float hr = t[2 * f], hi = sgn * t[2 * f + 1], xr = x[2 * f], xi = x[2 * f + 1];
            x[2 * f] = hr * xr - hi * xi;
            x[2 * f + 1] = hr * xi + hi * xr;
        }
    }
}

/* Gated M: convolve every frame, then each measured row gathers its sensor row over k. */
static void gated_forward(sc_video_op *op, const float *x, float *frame)
{
    sci_video_pad(op, x, op->work, op->n);
    fftwf_execute_dft_r2c(op->r2c_many, op->work, (fftwf_complex *)op->work);
    multiply_spectra(op, 0);
    fftwf_execute_dft_c2r(op->c2r_many, (fftwf_complex *)op->work, op->work);
    memset(frame, 0, op->mh * op->w * sizeof *frame);
    for (size_t k = 0; k < op->n; k++) {
        const float *wk = op->gate_w + k * op->mh, *vk = op->work + k * op->frame_floats;
        for (size_t m = 0; m < op->mh; m++) {
            if (wk[m] == 0) continue;
            const float *src = vk + op->src_row[m] * op->wr;
            float *dst = frame + m * op->w;
            for (size_t i = 0; i < op->w; i++) dst[i] += wk[m] * src[i];
        }
    }
}

/* Gated M^T: scatter each measured row back to its sensor row per frame, then correlate. */
static void gated_adjoint(sc_video_op *op, const float *frame, float *x)
{
    memset(op->work, 0, op->n * op->frame_floats * sizeof *op->work);
    for (size_t k = 0; k < op->n; k++) {
        const float *wk = op->gate_w + k * op->mh;
        float *vk = op->work + k * op->frame_floats;
        for (size_t m = 0; m < op->mh; m++) {
            if (wk[m] == 0) continue;
            const float *src = frame + m * op->w;
            float *dst = vk + op->src_row[m] * op->wr;
            for (size_t i = 0; i < op->w; i++) dst[i] += wk[m] * src[i];
        }
    }
    fftwf_execute_dft_r2c(op->r2c_many, op->work, (fftwf_complex *)op->work);
    multiply_spectra(op, 1);
    fftwf_execute_dft_c2r(op->c2r_many, (fftwf_complex *)op->work, op->work);
    sci_video_crop(op, op->work, x, op->n, 1.0f);
}

void sc_video_op_forward(sc_video_op *op, const float *x, float *frame)
{
    if (op->src_row) {
        gated_forward(op, x, frame);
        return;
    }
    sci_video_pad(op, x, op->work, op->n);
    fftwf_execute_dft_r2c(op->r2c_many, op->work, (fftwf_complex *)op->work);
    sci_video_op_apply_spectra(op);
    sci_video_crop(op, op->frame, frame, 1, 1.0f);
}

typedef struct adjoint_job {
    sc_video_op *op;
} adjoint_job;

/* X_k = conj(H_k) R. */
SCI_HOT_CLONES static void adjoint_range(size_t begin, size_t end, void *data)
{
    sc_video_op *op = ((adjoint_job *)data)->op;
    const float *r = op->frame;
    for (size_t k = 0; k < op->n; k++) {
        const float *t = op->table + k * op->frame_floats;
        float *x = op->work + k * op->frame_floats;
        for (size_t f = begin; f < end; f++) {
            float hr = t[2 * f], hi = -t[2 * f + 1], rr = r[2 * f], ri = r[2 * f + 1];
            x[2 * f] = hr * rr - hi * ri;
            x[2 * f + 1] = hr * ri + hi * rr;
        }
    }
}

void sc_video_op_adjoint(sc_video_op *op, const float *frame, float *x)
{
    if (op->src_row) {
        gated_adjoint(op, frame, x);
        return;
    }
    sci_video_pad(op, frame, op->frame, 1);
    fftwf_execute(op->r2c_frame);
    adjoint_job job = {op};
    sci_parallel_for(op->threads, op->fc, adjoint_range, &job);
    fftwf_execute_dft_c2r(op->c2r_many, (fftwf_complex *)op->work, op->work);
    sci_video_crop(op, op->work, x, op->n, 1.0f);
}

double sc_video_op_lipschitz(const sc_video_op *op)
{
    return op->lipschitz;
}

void sc_video_op_free(sc_video_op *op)
{
    if (!op) return;
    sci_fftw_lock();
    fftwf_plan plans[] = {op->r2c_many, op->c2r_many, op->r2c_frame, op->c2r_frame};
    for (size_t i = 0; i < sizeof plans / sizeof plans[0]; i++)
        if (plans[i]) fftwf_destroy_plan(plans[i]);
    sci_fftw_unlock();
    free(op->table);
    free(op->work);
    fftwf_free(op->frame);
    free(op->src_row);
    free(op->gate_w);
    free(op);
}
