/* Start angle search. With a PSF of rotational period P the start angle theta0 only
 * matters modulo P. A "period video" of M frames spanning one whole period (frame j at
 * angle c0 + s P (j + 0.5) / M, s the direction) holds the light of each grating angle
 * in time order, except that the sweep's cut sits somewhere inside it. Both cues of the
 * data show where: a sweep short of P leaves a gap of dark frames, and a sweep near P
 * puts the scene's last state next to its first, a jump in time that a moving scene
 * makes nowhere else. The cost of cutting at boundary b (start = that boundary) is the
 * light outside the sweep window [b, b + S M / P) plus the temporal variation inside it
 * (sum of |y_{j+1} - y_j| over its boundaries): the true cut leaves the gap's darkness
 * and the jump outside. Temporal TV is not penalised across a video's own first/last
 * boundary, which could bias the jump there, so two period videos are made, offset by
 * P / 2, and each boundary's jump is read from the one where it lies farther from the
 * ends. When the gap is under one period frame only the jump is left, and the default
 * video smears it into the scene's own motion: there the videos get more frames and
 * iterations (SC_START_NEAR_PERIOD_*, measured in analysis/video.md). */
#include "internal/solve2d_internal.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

sc_status sc_solve2d_bin_frame(const sc_image *in, size_t k, sc_image *out, sc_error *err)
{
    memset(out, 0, sizeof *out);
    if (k < 1) return sc_error_set(err, SC_ERR_INVALID, "binning factor must be >= 1");
    size_t w = in->width / k, h = in->height / k;
    if (w < 2 || h < 2)
        return sc_error_set(err, SC_ERR_INVALID, "binning %zux%zu by %zu leaves nothing", in->width,
                            in->height, k);
    sc_status st = sc_image_alloc(out, w, h, err);
    if (st) return st;
    for (size_t y = 0; y < h * k; y++)
        for (size_t x = 0; x < w * k; x++) out->data[(y / k) * w + x / k] += in->data[y * in->width + x];
    for (size_t i = 0; i < w * h; i++) out->data[i] /= (float)(k * k);
    return SC_OK;
}

void sc_start_search_params_init(sc_start_search_params *sp)
{
    memset(sp, 0, sizeof *sp);
    sp->period_deg = 90;
    sp->direction = 1;
    sp->candidates = 24;
    sp->iterations = 40;
}

static double wrap(double a, double period)
{
    a = fmod(a, period);
    return a < 0 ? a + period : a;
}

/* The period video of m frames starting at angle c0: light[j] = L1 norm of frame j,
 * jump[j] = L1 norm of frame j + 1 - frame j (j = 0..m-2; jump[m-1], across the video's
 * own ends, is left unset). */
static sc_status period_video(const sc_image *frame, const sc_image *kernel, double cx, double cy,
                              size_t scale, const sc_start_search_params *sp, size_t m, const sc_solve2d_params *p,
                              double c0, double *light, double *jump, sc_error *err)
{
    double *ang = malloc(m * sizeof(double));
    if (!ang) return sc_error_set(err, SC_ERR_NOMEM, "out of memory");
    for (size_t k = 0; k < m; k++)
        ang[k] = c0 + (double)sp->direction * sp->period_deg * ((double)k + 0.5) / (double)m;
    sc_psfdict dict;
    sc_status st = sc_psfdict_build(kernel, cx, cy, ang, m, scale, 2, 0, &dict, err);
    free(ang);
    if (st) return st;
    sc_solve2d_result r;
    st = sc_solve2d(frame, &dict, p, &r, err);
    sc_psfdict_free(&dict);
    if (st) return st;
    size_t s = r.width * r.height;
    for (size_t k = 0; k < m; k++) {
        double e = 0, d = 0;
        for (size_t i = 0; i < s; i++) {
            e += fabs((double)r.video[k * s + i]);
            if (k + 1 < m) d += fabs((double)r.video[(k + 1) * s + i] - (double)r.video[k * s + i]);
        }
        light[k] = e;
        if (k + 1 < m) jump[k] = d;
    }
    sc_solve2d_result_free(&r);
    return SC_OK;
}

/* Cost of cutting before frame b of the period video (light, jump over m frames), for a
 * window of `win` frames: light outside the window + temporal variation inside it. */
static double cut_cost(const double *light, const double *jump, size_t m, double total, double win, size_t b)
{
    size_t full = (size_t)floor(win);
    double frac = win - (double)full, in = 0, tv = 0;
    for (size_t q = 0; q < full; q++) in += light[(b + q) % m];
    if (full < m) in += frac * light[(b + full) % m];
    for (size_t q = 0; q + 1 < full; q++) tv += jump[(b + q) % m];
    if (full >= 1 && full < m) tv += frac * jump[(b + full - 1) % m];
    return (total - in) + tv;
}

/* The start's uncertainty in candidate steps: the cuts next to the best whose cost stays
 * within SC_START_BASIN_SHARE of the way to the best cut > P/4 away, on the wider side,
 * plus half a step (the grid's own). On the tests' scenes (tests/test_solve2d_start) a
 * moving ball's basin is 1 step either side (5.6 deg at 24 per 90 deg) and holds the true
 * start; a static scene's is 2-4 steps wide (9-17 deg): only the sweep's ends bound it. */
static double basin_half_width(const double *cost, size_t m, size_t best, double f0, double second)
{
    if (!isfinite(second))
        return 0.5 * (double)m; /* nothing far away to compare: no bound within the period */
    double tol = f0 + SC_START_BASIN_SHARE * (second - f0);
    size_t lo = 0, hi = 0;
    while (lo < m / 2 && cost[(best + m - lo - 1) % m] <= tol)
        lo++;
    while (hi < m / 2 && cost[(best + hi + 1) % m] <= tol)
        hi++;
    return (double)(lo > hi ? lo : hi) + 0.5;
}

/* The search's parameters in range: period, sweep, candidates and iterations. */
static sc_status check_search_params(const sc_start_search_params *sp, sc_error *err)
{
    if (!(sp->period_deg > 0) || !(sp->period_deg <= 360))
        return sc_error_set(err, SC_ERR_INVALID, "start search: PSF period %.3g deg must be in (0, 360]",
                            sp->period_deg);
    if (!(sp->sweep_deg > 0) || !isfinite(sp->sweep_deg))
        return sc_error_set(err, SC_ERR_INVALID, "start search: sweep %.3g deg must be > 0", sp->sweep_deg);
    size_t m = sp->candidates;
    if (m < 8 || m > 720 || m % 2 || sp->iterations < 1)
        return sc_error_set(err, SC_ERR_INVALID,
                            "start search: need an even 8..720 frames per period and >= 1 iteration");
    return SC_OK;
}

/* The cut's cost at each of the m boundaries from the two period videos (B offset by
 * m / 2 frames), the best cut refined by a parabola, its confidence and uncertainty. */
static void score_cuts(const sc_start_search_params *sp, size_t m, int near_period, const double *light_a,
                       const double *jump_a, const double *light_b, const double *jump_b, double *light,
                       double *jump, sc_start_search *out)
{
    /* in A's numbering (B's frame j is A's frame j + m/2): light averaged, each jump read
     * from the video where it lies at least m/4 frames from the ends */
    double total = 0;
    for (size_t j = 0; j < m; j++) {
        light[j] = 0.5 * (light_a[j] + light_b[(j + m / 2) % m]);
        total += light[j];
        size_t from_end = j + 1 < m - 1 - j ? j + 1 : m - 1 - j;
        jump[j] = 4 * from_end >= m ? jump_a[j] : jump_b[(j + m / 2) % m];
    }
    double win = fmin(sp->sweep_deg / sp->period_deg, 1.0) * (double)m;
    size_t best = 0;
    for (size_t b = 0; b < m; b++) {
        out->objective[b] = cut_cost(light, jump, m, total, win, b);
        out->angles_deg[b] = wrap((double)sp->direction * sp->period_deg * (double)b / (double)m, sp->period_deg);
        if (out->objective[b] < out->objective[best]) best = b;
    }
    double fm = out->objective[(best + m - 1) % m], f0 = out->objective[best], fp = out->objective[(best + 1) % m];
    double den = fm - 2 * f0 + fp, delta = den > 0 ? 0.5 * (fm - fp) / den : 0;
    delta = fmax(-0.5, fmin(0.5, delta));
    out->start_angle_deg =
        wrap((double)sp->direction * sp->period_deg * ((double)best + delta) / (double)m, sp->period_deg);
    /* the best start more than P/4 away, against twice the light of one frame (the jump
     * of a scene whose last and first states do not overlap) */
    double second = INFINITY;
    for (size_t j = 0; j < m; j++) {
        size_t d = j > best ? j - best : best - j;
        if (m - d < d) d = m - d;
        if (4 * d > m) second = fmin(second, out->objective[j]);
    }
    double frame_light = win > 0 ? total / win : 0;
    double conf = frame_light > 0 && isfinite(second) ? (second - f0) / (2 * frame_light) : 0;
    out->confidence = fmax(0, fmin(1, conf));
    out->uncertainty_deg = basin_half_width(out->objective, m, best, f0, second) * sp->period_deg / (double)m;
    if (near_period) /* the cut read from a jump the period video smears over a few frames */
        out->uncertainty_deg = fmax(out->uncertainty_deg, SC_START_JUMP_SMEAR * sp->period_deg);
}

sc_status sc_solve2d_find_start(const sc_image *frame0, const sc_image *kernel, double cx, double cy,
                                size_t scale, const sc_start_search_params *sp, const sc_solve2d_params *pin,
                                sc_start_search *out, sc_error *err)
{
    memset(out, 0, sizeof *out);
    sc_status vst = check_search_params(sp, err);
    if (vst)
        return vst;
    size_t m = sp->candidates, iterations = sp->iterations;
    /* A gap under one period frame leaves no dark frame: only the jump tells the cut, and
     * the jump needs a finer, better converged period video (see SC_START_NEAR_PERIOD_*) */
    int near_period = sp->period_deg - sp->sweep_deg < sp->period_deg / (double)m;
    if (near_period) {
        m = m * SC_START_NEAR_PERIOD_FRAMES > 720 ? 720 : m * SC_START_NEAR_PERIOD_FRAMES;
        iterations *= SC_START_NEAR_PERIOD_ITERATIONS;
    }
    size_t bin = sp->bin;
    if (bin == 0) { /* about 128 px on the longer side: the search only needs the coarse light */
        size_t longer = frame0->width > frame0->height ? frame0->width : frame0->height;
        bin = longer > 160 ? (longer + 127) / 128 : 1;
    }
    sc_image binned = {0};
    const sc_image *frame = frame0;
    if (bin > 1) {
        sc_status st = sc_solve2d_bin_frame(frame0, bin, &binned, err);
        if (st) return st;
        frame = &binned;
    }
    out->angles_deg = malloc(m * sizeof(double));
    out->objective = malloc(m * sizeof(double));
    double *buf = malloc(6 * m * sizeof(double));
    if (!out->angles_deg || !out->objective || !buf) {
        free(buf);
        sc_image_free(&binned);
        sc_start_search_free(out);
        return sc_error_set(err, SC_ERR_NOMEM, "out of memory");
    }
    double *light_a = buf, *jump_a = buf + m, *light_b = buf + 2 * m, *jump_b = buf + 3 * m;
    double *light = buf + 4 * m, *jump = buf + 5 * m;
    out->candidates = m;
    out->bin = bin;
    sc_solve2d_params p = *pin;
    p.solver = SC_SOLVER_ADMM;
    p.max_iterations = iterations;
    p.relaxation = 1; /* plain ADMM: the confidence threshold was set on its period videos */
    p.tolerance = 0;
    p.max_memory_bytes = 0;
    p.progress = NULL;
    double half = (double)sp->direction * sp->period_deg / 2, t0 = sci_now_seconds();
    sc_status st = period_video(frame, kernel, cx, cy, scale * bin, sp, m, &p, 0, light_a, jump_a, err);
    if (!st && pin->progress) pin->progress(pin->progress_data, 1, 2, 0, sci_now_seconds() - t0);
    if (!st) st = period_video(frame, kernel, cx, cy, scale * bin, sp, m, &p, half, light_b, jump_b, err);
    if (!st && pin->progress) pin->progress(pin->progress_data, 2, 2, 0, sci_now_seconds() - t0);
    sc_image_free(&binned);
    if (st) {
        free(buf);
        sc_error_prefix(err, "start angle search");
        sc_start_search_free(out);
        return st;
    }
    score_cuts(sp, m, near_period, light_a, jump_a, light_b, jump_b, light, jump, out);
    free(buf);
    return SC_OK;
}

void sc_start_search_free(sc_start_search *s)
{
    if (!s) return;
    free(s->angles_deg);
    free(s->objective);
    memset(s, 0, sizeof *s);
}
