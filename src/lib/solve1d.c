/* Point-source time-signal recovery: direct, Wiener and TV on the polar problem. */
#include <spincam/consistency.h>
#include <spincam/solve1d.h>

#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "internal/calib_internal.h"
#include "internal/solve1d_kernels.h"
#include "internal/solve1d_setup.h"
#include "internal/solve1d_start.h"
#include "internal/solve1d_tv.h"
#include "internal/frame_check.h"

void sc_recover_options_init(sc_recover_options *o)
{
    memset(o, 0, sizeof *o);
    o->method = SC_METHOD_TV;
    o->lambda_tv = -1;
    o->lambda_l1 = 0;
    o->max_iterations = 200;
    o->tolerance = 1e-5;
}

const char *sc_method_name(sc_method m)
{
    switch (m) {
    case SC_METHOD_DIRECT: return "direct";
    case SC_METHOD_WIENER: return "wiener";
    case SC_METHOD_TV: return "tv";
    }
    return "?";
}

sc_status sc_method_parse(const char *text, sc_method *out, sc_error *err)
{
    static const sc_method all[] = {SC_METHOD_DIRECT, SC_METHOD_WIENER, SC_METHOD_TV};
    for (size_t i = 0; i < 3; i++)
        if (strcmp(text, sc_method_name(all[i])) == 0) {
            *out = all[i];
            return SC_OK;
        }
    return sc_error_set(err, SC_ERR_INVALID, "method '%s': expected direct, wiener or tv", text);
}

void sc_signal_free(sc_signal *s)
{
    free(s->t_s);
    free(s->value);
    free(s->linear_value);
    free(s->impulse);
    sc_notes_free(&s->notes);
    recovery_model_free(s->model);
    memset(s, 0, sizeof *s);
}

/* var(x_j) = 1/n sum_m |H(m)|^2 G(m) over the full spectrum (r2c half counted twice),
 * for rows weighted by the inverse of their noise variance. */
static double filtered_noise_var(const polar_problem *p, const double *H)
{
    double s = 0;
    for (size_t m = 0; m < p->nf; m++) {
        double mult = (m == 0 || (p->n % 2 == 0 && m == p->nf - 1)) ? 1.0 : 2.0;
        s += mult * H[m] * H[m] * p->G[m];
    }
    return s / (double)p->n;
}

/* The noise the frame itself puts on a sample: the filter of the chosen method (lambda 0
 * = the direct reading) applied to rows weighted by the frame's noise alone, so that light
 * the model cannot explain (unresolved flicker, misfit) is not counted as noise. */
static double frame_noise_sigma(const polar_problem *p, sc_method method, double lambda)
{
    double G0 = p->G[0], Gf0 = p->G_frame[0], s = 0;
    if (!(G0 > 0) || !(Gf0 > 0))
        return 0;
    /* the filter in the frame-weighted units: the same regularisation relative to G */
    double lf = lambda * Gf0 / G0;
    for (size_t m = 0; m < p->nf; m++) {
        double mult = (m == 0 || (p->n % 2 == 0 && m == p->nf - 1)) ? 1.0 : 2.0;
        double H = lambda > 0 ? 1.0 / (p->G_frame[m] + lf) : 1.0 / Gf0;
        if (method != SC_METHOD_TV)
            H *= linear_compensation(p, method, lambda, m);
        s += mult * H * H * p->G_frame[m];
    }
    return sqrt(s / (double)p->n);
}

/* The Wiener prior's variance is floored at this share of the reading's own power. */
#define MIN_PRIOR_SHARE 1e-6
/* The automatic TV weight: half the least-squares signal's per-sample noise, 1/sqrt(G0). */
#define TV_AUTO_WEIGHT 0.5
/* The impulse response is kept over this many lobe FWHM (and four samples) either side. */
#define IMPULSE_HALF_FWHM 4.0
/* A lit arc within this many noise sigmas (over the rows' averaging) is not seen. */
#define ARC_CONTRAST_SIGMAS 3.0

/* The frame's background and the noise of one sample (floored for a noise-free frame). */
static sc_status frame_noise(const sc_image *frame, double *bg, double *sigma, sc_error *err)
{
    sc_status st = sci_image_background(frame, bg, sigma, err);
    if (st)
        return st;
    double quant = (!frame->is_float && frame->bits_per_sample) ? 1.0 / sqrt(12.0) : 0.0;
    float fmaxv = sci_image_max(frame);
    /* A noise-free frame still needs a finite weight: a floor relative to its peak. */
    *sigma = fmax(fmax(*sigma, quant), 1e-6 * fabs(fmaxv - *bg));
    if (!(*sigma > 0))
        *sigma = 1.0; /* an all-constant frame: any positive weight gives the same solution */
    return SC_OK;
}

/* The inputs' checks, the frame's noise, and the source snapped to its DC spot and
 * checked against the calibration and the rotation (consistency_sweep.c): *psf is the
 * calibration at the (moved) source. */
static sc_status recover_inputs(const sc_image *frame, const sc_calibration *cal, double *x, double *y,
                                const sc_rotation *rot, const sc_recover_options *opts, const sc_psf **psf,
                                double *bg, double *sigma, sc_signal *out, sc_error *err)
{
    sc_status st = sc_rotation_check(rot, err);
    if (st)
        return st;
    if (!cal || cal->count == 0)
        return sc_error_set(err, SC_ERR_INVALID, "no calibration");
    if (opts->samples == 1 || opts->samples > (1u << 22))
        return sc_error_set(err, SC_ERR_INVALID, "samples must be from 2 to %u", 1u << 22);
    *psf = sc_calibration_for(cal, *x, *y);
    if (!(*x >= 0 && *y >= 0 && *x <= (double)frame->width - 1 && *y <= (double)frame->height - 1))
        return sc_error_set(err, SC_ERR_INVALID, "source (%.1f, %.1f) lies outside the %zux%zu frame",
                            *x, *y, frame->width, frame->height);
    if ((st = sc_calibration_check_frame_size(cal, frame, err)))
        return st;
    /* An in-memory calibration never went through the loader's checks. */
    for (size_t i = 0; i < cal->count; i++)
        if ((st = sc_psf_check_geometry(&cal->psfs[i], "calibration", err)))
            return st;
    if ((st = frame_noise(frame, bg, sigma, err)))
        return st;
    /* A DC spot must be there (snapped to), and its lobes must agree with the calibration
     * and the rotation options. */
    if (!opts->skip_checks &&
        ((st = sc_source_snap(frame, cal, *bg, *sigma, x, y, &out->notes, err)) ||
         (st = sci_frame_check_source_among(frame, *psf = sc_calibration_for(cal, *x, *y), *x, *y, rot,
                                            opts->start_angle_given, *bg, *sigma, cal, opts->others,
                                            opts->n_others, err)))) {
        sc_notes_free(&out->notes);
        return st;
    }
    return SC_OK;
}

/* The signal's geometry and time base from the problem's window, with the notes on it. */
static void window_report(const polar_problem *p, const polar_setup_info *info, const sc_psf *psf, double x,
                          double y, const sc_rotation *rot, const sc_recover_options *opts, sc_signal *out)
{
    if (info->frame_start_used) {
        double d = fmod(fmod(info->own_start_angle_deg - info->start_angle_deg, psf->period_deg) +
                        1.5 * psf->period_deg, psf->period_deg) - 0.5 * psf->period_deg;
        if (fabs(d) > SC_START_ANGLE_AGREE_DEG)
            sc_notes_add(&out->notes, "the start angle: this source's own lit arc puts it at %.2f deg, %.2f deg "
                         "from the %.2f deg the frame's sources agree on (the grating is shared); the frame's is "
                         "used", info->own_start_angle_deg, d, info->start_angle_deg);
    }
    out->start_search = info->start_search;
    if (!out->start_search.cuts)
        out->start_search.spread_fundamental_hz = out->start_search.spread_percent_flicker =
            out->start_search.spread_flicker_index = out->start_search.spread_svm = NAN;
    out->x = x;
    out->y = y;
    out->sweep_deg = sc_rotation_sweep_deg(rot);
    out->start_angle_estimated = !opts->start_angle_given;
    out->start_angle_deg = opts->start_angle_given ? rot->start_angle_deg : info->start_angle_deg;
    double w = sc_rotation_speed_deg_s(rot) * info->speed_scale;
    out->sample_rate_hz = w / p->dphi_deg;
    if (info->speed_scale != 1.0)
        sc_notes_add(&out->notes, "the lit arc (%.2f deg) is longer than the nominal sweep (%.2f deg): "
                     "the motor ran %.2f %% faster on average; the time axis uses the measured arc",
                     info->lit_arc_deg, sc_rotation_sweep_deg(rot), 100.0 * (info->speed_scale - 1.0));
    out->usable_fraction = info->usable_fraction;
    out->speed_scale = info->speed_scale;
    out->lit_arc_deg = info->lit_arc_deg;
    out->sweep_deg *= info->speed_scale;
    if (info->lit_arc_deg >= out->sweep_deg * 1.03 && !info->sweep_exceeds_period)
        sc_notes_add(&out->notes, "the lit arc spans %.2f deg, more than the sweep %.2f deg that "
                     "--rpm and --exposure give: check them (or the motor speed)",
                     info->lit_arc_deg, out->sweep_deg);
    if (p->rows > 0 && info->usable_fraction < 1.0)
        sc_notes_add(&out->notes, "the lobe arcs of (%.1f, %.1f) leave the sensor: only %.0f %% of the "
                     "sweep could be read; the signal covers that part of the exposure", x, y,
                     100.0 * info->usable_fraction);
}

/* A problem with nothing to read is refused, saying why. A sweep past the PSF's period
 * never gets here: sc_frame_check_source refuses it. */
static sc_status problem_usable(const polar_problem *p, const polar_setup_info *info, double x, double y,
                                sc_error *err)
{
    /* every row on the sensor left out for its kernel row's noise: the arc is there, the
     * calibration too faint (a raw kernel whose brightest lobe pixel is under the rows'
     * SNR; a faint one is modelled, psf_lobes.c) */
    if (p->rows == 0 && info->faint_rows > 0)
        return sc_error_set(err, SC_ERR_NODATA,
                            "source (%.1f, %.1f): every kernel row its lobe arcs need lies too close to the "
                            "calibration's noise (%zu rows left out); calibrate with brighter lobes (average "
                            "more exposures)", x, y, info->faint_rows);
    if (p->rows == 0)
        return sc_error_set(err, SC_ERR_NODATA,
                            "source (%.1f, %.1f): no lobe arc lies wholly on the sensor (at best "
                            "%.0f %% of the sweep); move the source or the camera so that one lobe's "
                            "arc stays on the frame", x, y, 100.0 * info->best_lobe_valid_fraction);
    if (info->crossing_refused)
        return sc_error_set(err, SC_ERR_NODATA,
                            "source (%.1f, %.1f): its lobe arcs lie on other sources' DC spots or arcs over "
                            "most of the sweep: at best %.0f %% of it is seen clear of them in one stretch, "
                            "under the %.0f %% needed to analyse it; move the camera so that the sources' "
                            "arcs part", x, y, 100.0 * info->crossing_kept_fraction,
                            100.0 * info->crossing_needed_fraction);
    if (!(p->G[0] > 0))
        return sc_error_set(err, SC_ERR_NODATA, "the calibrated lobes carry no light at the radii used");
    return SC_OK;
}

/* The solve's working arrays. */
typedef struct solve_work {
    double *beta; /* n: the matched filter's output b */
    double *xs;   /* n: the method's signal */
    double *H;    /* nf: the method's linear filter */
    double *lin;  /* n: TV only, the linear (Wiener) signal before the TV step */
} solve_work;

static void solve_work_free(solve_work *w)
{
    free(w->beta);
    free(w->xs);
    free(w->H);
    free(w->lin);
    memset(w, 0, sizeof *w);
}

/* The Wiener regulariser: a flat signal prior whose variance is what the direct reading
 * (the matched filter normalised at DC, so a steady source reads its own level) shows
 * beyond its noise; the regulariser is the inverse of that prior variance. */
static double wiener_lambda(polar_problem *p, solve_work *w)
{
    double G0 = p->G[0];
    for (size_t m = 0; m < p->nf; m++)
        w->H[m] = 1.0 / G0;
    double direct_var = filtered_noise_var(p, w->H);
    double mean = 0, var = 0;
    for (size_t j = 0; j < p->nwin; j++)
        mean += w->beta[p->win0 + j] / G0;
    mean /= (double)p->nwin;
    for (size_t j = 0; j < p->nwin; j++) {
        double d = w->beta[p->win0 + j] / G0 - mean;
        var += d * d;
    }
    var /= (double)p->nwin;
    double prior = fmax(var - direct_var, MIN_PRIOR_SHARE * fmax(var, mean * mean) + 1e-300);
    return 1.0 / prior;
}

/* The method's linear filter H and its signal xs. Direct and wiener are compensated by
 * their transfer (up to a gain of SC_COMPENSATION_MAX_GAIN), so that their levels are
 * not those of a blurred signal. */
static void linear_solve(polar_problem *p, sc_method method, double lambda, solve_work *w)
{
    double G0 = p->G[0];
    for (size_t m = 0; m < p->nf; m++) {
        w->H[m] = method == SC_METHOD_DIRECT ? 1.0 / G0 : 1.0 / (p->G[m] + lambda);
        if (method != SC_METHOD_TV)
            w->H[m] *= linear_compensation(p, method, lambda, m);
    }
    polar_filter_b(p, w->H, w->xs);
}

/* TV: the linear signal, clipped to the window and to >= 0, denoised by the TV step and
 * refit (the refit undoes the shrinkage of the levels); lin keeps the linear signal. */
static sc_status tv_refine(polar_problem *p, const tv_params *tp, solve_work *w, sc_signal *out, sc_error *err)
{
    size_t n = p->n;
    w->lin = malloc(n * sizeof *w->lin);
    if (!w->lin)
        return sc_error_set(err, SC_ERR_NOMEM, "out of memory");
    memcpy(w->lin, w->xs, n * sizeof *w->xs);
    for (size_t j = 0; j < n; j++) {
        int in = j >= p->win0 && j < p->win0 + p->nwin;
        w->xs[j] = in && w->xs[j] > 0 ? w->xs[j] : 0;
    }
    tv_stats ts = {0, 0, 0, NULL};
    sc_status st = tv_solve(p, w->beta, tp, w->xs, &ts, err);
    if (st == SC_OK)
        st = tv_debias(p, w->beta, w->xs, err);
    if (st)
        return st;
    out->iterations = ts.iterations;
    out->relative_change = ts.relative_change;
    out->objective = ts.objective;
    out->stop_reason = ts.stop_reason;
    return SC_OK;
}

/* Impulse response: what the method leaves of a delta, H(m) G(m), over 2 half + 1
 * samples, unit sum, and its FWHM. */
static void impulse_response(polar_problem *p, const double *H, size_t half, sc_signal *out)
{
    size_t n = p->n;
    for (size_t m = 0; m < p->nf; m++) {
        p->spec[m] = H[m] * p->G[m] / (double)n;
    }
    fftw_execute_dft_c2r(p->inv, p->spec, p->buf);
    double isum = 0, ipk = 0;
    for (size_t k = 0; k < out->impulse_n; k++) {
        long d = (long)k - (long)half;
        out->impulse[k] = p->buf[(size_t)((d % (long)n + (long)n) % (long)n)];
        isum += out->impulse[k];
        ipk = fmax(ipk, out->impulse[k]);
    }
    size_t above = 0;
    for (size_t k = 0; k < out->impulse_n; k++) {
        if (isum != 0)
            out->impulse[k] /= isum;
        above += out->impulse[k] * isum >= 0.5 * ipk;
    }
    out->impulse_fwhm_s = (double)above / out->sample_rate_hz;
}

/* Samples in time order (ccw turns through increasing angle), trim left out at either
 * end of the window; a non-finite sample, a numeric failure of the solve, is an error
 * (never hidden as a dark sample). */
static sc_status signal_samples(const polar_problem *p, const polar_setup_info *info, const sc_rotation *rot,
                                const solve_work *w, size_t trim, double x, double y, sc_signal *out,
                                sc_error *err)
{
    sc_rotation r = *rot;
    r.rpm *= info->speed_scale;
    double a_lo = info->window_lo_deg;
    double th0 = rot->direction == SC_CCW ? a_lo : a_lo + (double)info->window_n * p->dphi_deg;
    r.start_angle_deg = th0;
    for (size_t k = 0; k < out->n; k++) {
        size_t j = rot->direction == SC_CCW ? p->win0 + trim + k : p->win0 + p->nwin - 1 - trim - k;
        double ang = p->psi_ref_deg + ((double)j + 0.5) * p->dphi_deg;
        out->t_s[k] = sc_rotation_time_at(&r, ang);
        double v = w->xs[j];
        if (!isfinite(v))
            return sc_error_set(err, SC_ERR_NUMERIC, "the signal recovered at (%.1f, %.1f) has a non-finite "
                                "sample (%zu of %zu)", x, y, k, out->n);
        out->value[k] = v;
        if (w->lin)
            out->linear_value[k] = isfinite(w->lin[j]) ? w->lin[j] : 0;
    }
    return SC_OK;
}

/* The notes on what the recovery saw: an ambiguous start, crossing arcs, no lit arc. */
static void recovery_notes(const polar_problem *p, const polar_setup_info *info, double x, double y, double sigma,
                           sc_signal *out)
{
    const sc_start_cuts *c = &info->start_search;
    if (c->cuts && c->found)
        sc_notes_add(&out->notes, "the start angle was found by the record's continuity: the light is off inside "
                     "the arc for as long as the gap between the sweep's ends, and of the %zu dark runs that could "
                     "hold the gap %s; it is known to +-%.2f deg (the gap's room in its dark run: the time axis "
                     "may shift by +-%.3g ms)", c->cuts,
                     c->cuts > 1 ? "one leaves a record one periodic signal fits clearly best" : "one is long enough",
                     c->halfwidth_deg, 1e3 * c->halfwidth_deg / (out->sample_rate_hz * p->dphi_deg));
    else if (info->start_ambiguous && c->cuts)
        sc_notes_add(&out->notes, "the start angle is ambiguous: the light is off inside the arc for as long as "
                     "the gap between the sweep's ends, and %zu of the %zu dark runs that could hold the gap leave "
                     "records one periodic signal fits about as well (the runner-up's residual %.2f times the "
                     "best's, under the %.2f that tells them apart); the best is used (the signal may be shifted in "
                     "time and spliced); give --start-angle", 1 + c->alternatives, c->cuts, c->margin,
                     SCI_START_CLEAR_RATIO);
    else if (info->start_ambiguous)
        sc_notes_add(&out->notes, "the start angle is ambiguous: the light is off inside the arc for "
                     "as long as the gap between the sweep's ends; give --start-angle (the signal may "
                     "be shifted in time)");
    if (info->crossed_rows) {
        char head[320];
        if (info->crossed_rows_dropped)
            snprintf(head, sizeof head, "crossing arcs: %.1f %% of the lobe samples of (%.1f, %.1f) lie where "
                     "another source's DC spot or arcs may reach; the rows they cross get zero weight",
                     100.0 * info->crossed_fraction, x, y);
        else
            snprintf(head, sizeof head, "crossing arcs: %.1f %% of the lobe samples of (%.1f, %.1f) lie where "
                     "another source's DC spot or arcs may reach; %.1f %% carry enough of that light to get zero "
                     "weight", 100.0 * info->crossed_fraction, x, y, 100.0 * info->crossed_weighted_fraction);
        if (info->crossing_kept_fraction < 1.0)
            sc_notes_add(&out->notes, "%s; %.1f %% of the sweep is seen on none of the clear ones, so only its "
                         "longest clear part is read: %.1f %% of the sweep lost", head,
                         100.0 * info->crossing_unseen_fraction, 100.0 * (1.0 - info->crossing_kept_fraction));
        else
            sc_notes_add(&out->notes, "%s; the whole sweep is read on the clear ones (0 %% of it lost)", head);
    }
    if (info->arc_contrast <= ARC_CONTRAST_SIGMAS * sigma / sqrt((double)p->rows + 1.0))
        sc_notes_add(&out->notes, "no lit arc stands out of the noise around (%.1f, %.1f): the "
                     "start angle estimate is unreliable", x, y);
}

/* The signal from a built problem: the method's solve, its impulse response, the samples
 * and the recovery model. */
static sc_status signal_from_problem(polar_problem *p, const polar_setup_info *info, const sc_psf *psf,
                                     const sc_rotation *rot, const sc_recover_options *opts, double x, double y,
                                     double sigma, solve_work *w, sc_signal *out, sc_error *err)
{
    size_t n = p->n;
    double G0 = p->G[0];
    w->beta = calloc(n, sizeof *w->beta);
    w->xs = calloc(n, sizeof *w->xs);
    w->H = calloc(p->nf, sizeof *w->H);
    if (!w->beta || !w->xs || !w->H)
        return sc_error_set(err, SC_ERR_NOMEM, "out of memory");
    polar_filter_b(p, NULL, w->beta);
    double lambda = wiener_lambda(p, w);
    double lam_lin = opts->method == SC_METHOD_DIRECT ? 0 : lambda;
    tv_params tp = {(opts->lambda_tv >= 0 ? opts->lambda_tv : 1.0) * TV_AUTO_WEIGHT * sqrt(G0), opts->lambda_l1,
                    opts->max_iterations, opts->tolerance};
    linear_solve(p, opts->method, lambda, w);
    out->noise_sigma = frame_noise_sigma(p, opts->method, lam_lin);
    out->stop_reason = "closed form";
    sc_status st;
    if (opts->method == SC_METHOD_TV && (st = tv_refine(p, &tp, w, out, err)))
        return st;
    size_t half = (size_t)ceil(IMPULSE_HALF_FWHM * psf->angular_fwhm_deg / p->dphi_deg) + 4;
    if (2 * half + 1 > n)
        half = (n - 1) / 2;
    /* The first and last samples, within the lobe blur of the window's ends, mix the
     * sweep's edge with the blur: leave them out rather than report an edge as flicker. */
    size_t trim = (size_t)ceil(psf->angular_fwhm_deg / p->dphi_deg) + 1;
    if (trim > p->nwin / 8)
        trim = p->nwin / 8;
    out->impulse_n = 2 * half + 1;
    out->impulse = malloc(out->impulse_n * sizeof *out->impulse);
    out->n = p->nwin - 2 * trim;
    out->t_s = malloc(out->n * sizeof *out->t_s);
    out->value = malloc(out->n * sizeof *out->value);
    out->linear_value = w->lin ? malloc(out->n * sizeof *out->linear_value) : NULL;
    if (!out->impulse || !out->t_s || !out->value || (w->lin && !out->linear_value))
        return sc_error_set(err, SC_ERR_NOMEM, "out of memory");
    impulse_response(p, w->H, half, out);
    if ((st = signal_samples(p, info, rot, w, trim, x, y, out, err)))
        return st;
    recovery_notes(p, info, x, y, sigma, out);
    double level = 0;
    for (size_t k = 0; k < out->n; k++)
        level += out->value[k];
    level /= (double)out->n;
    if ((st = recovery_model_new(p, opts->method, lambda, &tp, level, trim, &out->model, err)))
        return st;
    return recovery_model_residual(out->model, w->xs, err);
}

static sc_status recover_signal(const sc_image *frame, const sc_calibration *cal, double x, double y,
                                const sc_rotation *rot, const sc_recover_options *opts,
                                sci_kernel_cache *kernels, sc_signal *out, sc_error *err)
{
    sc_recover_options defaults;
    if (!opts) {
        sc_recover_options_init(&defaults);
        opts = &defaults;
    }
    memset(out, 0, sizeof *out);
    const sc_psf *psf = NULL;
    double bg, sigma;
    sc_status st = recover_inputs(frame, cal, &x, &y, rot, opts, &psf, &bg, &sigma, out, err);
    if (st)
        return st;
    polar_setup_options so = {opts->samples, opts->start_angle_given, bg, 1.0 / (sigma * sigma),
                              opts->others, opts->n_others, cal, opts->max_memory_bytes,
                              opts->frame_start_given, opts->frame_start_deg, 0, kernels};
    polar_problem p;
    polar_setup_info info;
    if ((st = polar_problem_build(frame, x, y, psf, rot, &so, &p, &info, err)))
        return st;
    window_report(&p, &info, psf, x, y, rot, opts, out);
    solve_work w = {0};
    if (!(st = problem_usable(&p, &info, x, y, err)))
        st = signal_from_problem(&p, &info, psf, rot, opts, x, y, sigma, &w, out, err);
    solve_work_free(&w);
    polar_problem_free(&p);
    return st;
}

sc_status sc_estimate_start_angle(const sc_image *frame, const sc_calibration *cal, double x, double y,
                                  const sc_rotation *rot, const sc_recover_options *opts,
                                  double *start_deg, double *confidence, sc_error *err)
{
    *start_deg = 0;
    *confidence = 0;
    sc_status st = sc_rotation_check(rot, err);
    if (st)
        return st;
    if (!cal || cal->count == 0)
        return sc_error_set(err, SC_ERR_INVALID, "no calibration");
    if (!(x >= 0 && y >= 0 && x <= (double)frame->width - 1 && y <= (double)frame->height - 1))
        return sc_error_set(err, SC_ERR_INVALID, "source (%.1f, %.1f) lies outside the %zux%zu frame",
                            x, y, frame->width, frame->height);
    /* An in-memory calibration never went through the loader's checks. */
    for (size_t i = 0; i < cal->count; i++)
        if ((st = sc_psf_check_geometry(&cal->psfs[i], "calibration", err)))
            return st;
    double bg, sigma;
    if ((st = sci_image_background(frame, &bg, &sigma, err)))
        return st;
    sigma = fmax(sigma, 1e-6);
    sc_notes notes = {0};
    st = sc_source_snap(frame, cal, bg, sigma, &x, &y, &notes, err);
    sc_notes_free(&notes);
    if (st)
        return st;
    const sc_psf *psf = sc_calibration_for(cal, x, y);
    polar_setup_options so = {opts ? opts->samples : 0, 0, bg, 1.0 / (sigma * sigma),
                              opts ? opts->others : NULL, opts ? opts->n_others : 0, cal,
                              opts ? opts->max_memory_bytes : 0, 0, 0, 1, NULL};
    polar_problem p;
    polar_setup_info info;
    if ((st = polar_problem_build(frame, x, y, psf, rot, &so, &p, &info, err)))
        return st;
    polar_problem_free(&p);
    *start_deg = info.start_angle_deg;
    *confidence = info.speed_scale == 1.0 && !info.start_ambiguous ? fmax(info.arc_contrast, 0.0) / sigma : 0.0;
    return SC_OK;
}

int sc_start_angle_combine(const double *start_deg, const double *confidence, size_t n, double period_deg,
                           double tol_deg, double *out)
{
    size_t best = SIZE_MAX, best_count = 0;
    double best_weight = 0;
    for (size_t i = 0; i < n; i++) {
        if (!(confidence[i] > 0))
            continue;
        size_t c = 0;
        double w = 0;
        for (size_t j = 0; j < n; j++) {
            double d = fmod(fmod(start_deg[j] - start_deg[i], period_deg) + 1.5 * period_deg, period_deg) -
                       0.5 * period_deg;
            if (confidence[j] > 0 && fabs(d) <= tol_deg) {
                c++;
                w += confidence[j];
            }
        }
        if (c > best_count || (c == best_count && w > best_weight)) {
            best = i;
            best_count = c;
            best_weight = w;
        }
    }
    if (best == SIZE_MAX)
        return -1;
    double sum = 0, wsum = 0;
    for (size_t j = 0; j < n; j++) {
        double d = fmod(fmod(start_deg[j] - start_deg[best], period_deg) + 1.5 * period_deg, period_deg) -
                   0.5 * period_deg;
        if (confidence[j] > 0 && fabs(d) <= tol_deg) {
            sum += confidence[j] * d;
            wsum += confidence[j];
        }
    }
    double a = start_deg[best] + sum / wsum;
    a = fmod(fmod(a, period_deg) + period_deg, period_deg);
    *out = a > period_deg / 2 ? a - period_deg : a;
    return 0;
}

/* Notes may be added before a failure is found: on error the signal is freed here, so
 * that a caller has nothing to free (found by fuzz_flicker: a lobe arc off the sensor
 * leaked its notes). */
sc_status sci_recover_signal_cached(const sc_image *frame, const sc_calibration *cal, double x, double y,
                                    const sc_rotation *rot, const sc_recover_options *opts,
                                    sci_kernel_cache *kernels, sc_signal *out, sc_error *err)
{
    sc_status st = recover_signal(frame, cal, x, y, rot, opts, kernels, out, err);
    if (st)
        sc_signal_free(out);
    return st;
}

sc_status sc_recover_signal(const sc_image *frame, const sc_calibration *cal, double x, double y,
                            const sc_rotation *rot, const sc_recover_options *opts, sc_signal *out,
                            sc_error *err)
{
    return sci_recover_signal_cached(frame, cal, x, y, rot, opts, NULL, out, err);
}
