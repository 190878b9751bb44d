/* One source's flicker report: spectrum, fundamental, resolvable limit and every metric. */
/* M_PI and M_LN2 are X/Open. */
#define _XOPEN_SOURCE 700
#include <spincam/consistency.h>
#include <spincam/flicker.h>

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "internal/flicker_internal.h"

void sc_flicker_options_init(sc_flicker_options *opts)
{
    memset(opts, 0, sizeof *opts);
    opts->false_alarm = 1e-3;
    opts->rpm_uncertainty = SC_RPM_UNCERTAINTY_DEFAULT;
    opts->exposure_uncertainty = SC_EXPOSURE_UNCERTAINTY_DEFAULT;
}

void sc_flicker_report_free(sc_flicker_report *r)
{
    if (!r)
        return;
    free(r->spectrum_relative);
    free(r->t_s);
    free(r->value);
    free(r->impulse);
    free(r->method);
    free(r->stop_reason);
    sc_notes_free(&r->notes);
    memset(r, 0, sizeof *r);
}

static char *dup_or_null(const char *s)
{
    return s ? strdup(s) : NULL;
}

static sc_status copy_signal(const sc_signal *sig, const char *method, sc_flicker_report *r,
                             sc_error *err)
{
    r->x = sig->x;
    r->y = sig->y;
    r->sample_rate_hz = sig->sample_rate_hz;
    r->sweep_deg = sig->sweep_deg;
    r->start_angle_deg = sig->start_angle_deg;
    r->start_angle_estimated = sig->start_angle_estimated;
    r->start_search = sig->start_search;
    r->lit_arc_deg = sig->lit_arc_deg;
    r->usable_fraction = sig->usable_fraction;
    r->speed_scale = sig->speed_scale > 0 ? sig->speed_scale : 1.0;
    if (sig->impulse_n && sig->impulse) {
        r->impulse = malloc(sig->impulse_n * sizeof *r->impulse);
        if (!r->impulse)
            return sc_error_set(err, SC_ERR_NOMEM, "out of memory for the flicker report");
        memcpy(r->impulse, sig->impulse, sig->impulse_n * sizeof *r->impulse);
        r->impulse_n = sig->impulse_n;
    }
    r->samples = sig->n;
    r->noise_sigma = sig->noise_sigma > 0 && isfinite(sig->noise_sigma) ? sig->noise_sigma : 0;
    r->iterations = sig->iterations;
    r->relative_change = sig->relative_change;
    r->objective = sig->objective;
    r->value = malloc(sig->n * sizeof *r->value);
    r->t_s = malloc(sig->n * sizeof *r->t_s);
    r->method = dup_or_null(method);
    r->stop_reason = dup_or_null(sig->stop_reason);
    if (!r->value || !r->t_s || (method && !r->method) || (sig->stop_reason && !r->stop_reason))
        return sc_error_set(err, SC_ERR_NOMEM, "out of memory for the flicker report");
    memcpy(r->value, sig->value, sig->n * sizeof *r->value);
    for (size_t i = 0; i < sig->n; i++)
        r->t_s[i] = sig->t_s ? sig->t_s[i] : (double)i / sig->sample_rate_hz;
    for (size_t i = 0; i < sig->notes.count; i++)
        if (sc_notes_add(&r->notes, "%s", sig->notes.items[i]) != SC_OK)
            return sc_error_set(err, SC_ERR_NOMEM, "out of memory for the report notes");
    return SC_OK;
}

static sc_status check_signal(const sc_signal *sig, sc_error *err)
{
    if (!sig || !sig->value || sig->n < 8)
        return sc_error_set(err, SC_ERR_NODATA, "the recovered signal has %zu samples, needs at least 8",
                            sig ? sig->n : 0);
    if (!(sig->sample_rate_hz > 0) || !isfinite(sig->sample_rate_hz))
        return sc_error_set(err, SC_ERR_INVALID, "the recovered signal has no valid sample rate");
    for (size_t i = 0; i < sig->n; i++)
        if (!isfinite(sig->value[i]))
            return sc_error_set(err, SC_ERR_NUMERIC, "the recovered signal holds a non-finite sample (%zu)", i);
    return SC_OK;
}

static void min_mean_max(const double *x, size_t n, double *mn, double *mean, double *mx)
{
    double lo = x[0], hi = x[0], sum = 0;
    for (size_t i = 0; i < n; i++) {
        lo = x[i] < lo ? x[i] : lo;
        hi = x[i] > hi ? x[i] : hi;
        sum += x[i];
    }
    *mn = lo;
    *mx = hi;
    *mean = sum / (double)n;
}

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

/* Noise amplitude of a spectrum bin for the resolvable limit: the white noise of
 * noise_sigma or, when larger (coloured or unknown noise), the median measured floor. */
static double noise_amplitude(const sc_spectrum *s)
{
    double *tmp = malloc(s->bins * sizeof *tmp);
    double med = 0;
    if (tmp) {
        memcpy(tmp, s->noise_power, s->bins * sizeof *tmp);
        qsort(tmp, s->bins, sizeof *tmp, cmp_double);
        med = tmp[s->bins / 2];
        free(tmp);
    }
    double a = sqrt(med > 0 ? med : 0);
    return a > s->white_noise_amplitude ? a : s->white_noise_amplitude;
}

/* The resolvable limit. A signal from sc_recover_signal carries its recovery: the limit is
 * where a full-depth sinusoid pushed through it (same method, kernel, weights, noise)
 * comes back more than the tolerance off in amplitude; no frequency passes when twice
 * the white noise amplitude of a spectrum bin (a 2-sigma amplitude error; the linear
 * methods' probe is noise free) exceeds the tolerance of the level. The fundamental is
 * searched up to the detection band (*search_hz): the impulse response's transfer against
 * the noise. A signal without a recovery model (made by a caller) keeps that form as its
 * limit. */
static sc_status resolvable_limit(const sc_signal *sig, const sc_spectrum *spec,
                                  const sc_flicker_options *opts, double given_hz, sc_flicker_report *r,
                                  double *search_hz, sc_error *err)
{
    r->resolvable_factor = opts->resolvable_factor > 0 ? opts->resolvable_factor
                                                       : sqrt(spec->detect_threshold);
    r->resolvable_tolerance = SC_RESOLVABLE_TOLERANCE;
    /* Detection band: where a component still rises above the noise after the blur. A
     * component there carries frequency information even when its level is not kept. */
    sc_status st = sc_spectrum_resolvable(sig->impulse, sig->impulse_n, r->sample_rate_hz, r->mean,
                                          noise_amplitude(spec), r->resolvable_factor, search_hz, err);
    if (st)
        return st;
    if (!sig->model) {
        r->resolvable_basis = "impulse response";
        r->resolvable_hz = *search_hz;
        if (!sig->impulse)
            sc_notes_add(&r->notes, "no temporal impulse response given: the resolvable limit "
                                    "reflects only the noise and fs/2");
        return SC_OK;
    }
    r->resolvable_basis = "probed recovery";
    double lim = given_hz;
    if (!(given_hz >= 0) && (st = sc_signal_resolvable(sig, r->resolvable_tolerance, &lim, err)))
        return st;
    if (2.0 * spec->white_noise_amplitude > r->resolvable_tolerance * r->mean) {
        lim = 0;
        sc_notes_add(&r->notes, "the noise (%.3g of the mean per spectrum bin) is too high for any "
                                "full-depth amplitude to come back within %.0f %%: the resolvable "
                                "limit is 0 and every level is doubtful", spec->white_noise_amplitude / r->mean,
                     100 * r->resolvable_tolerance);
    }
    r->resolvable_hz = lim;
    return SC_OK;
}

/* The recovery's amplitude transfer at the fundamental and each significant harmonic,
 * probed together as the fitted waveform (each component at its own depth and phase,
 * at least 10 % deep, so that the probe's noise does not decide a weak harmonic's ratio:
 * the transfer of tv depends on the waveform). NaN where there is
 * nothing to probe. */
static sc_status probe_transfers(const sc_signal *sig, sc_flicker_report *r, sc_error *err)
{
    const sc_fundamental *f = &r->fundamental;
    r->transfer_fundamental = NAN;
    for (size_t h = 0; h < SC_SPECTRUM_MAX_HARMONICS; h++)
        r->transfer_harmonic[h] = NAN;
    if (!sig->model || !r->flicker_detected)
        return SC_OK;
    double fr[SC_SPECTRUM_MAX_HARMONICS], depth[SC_SPECTRUM_MAX_HARMONICS],
        phase[SC_SPECTRUM_MAX_HARMONICS], t[SC_SPECTRUM_MAX_HARMONICS];
    size_t idx[SC_SPECTRUM_MAX_HARMONICS], k = 0;
    for (size_t h = 0; h < f->harmonic_count; h++) {
        const sc_harmonic *hh = &f->harmonics[h];
        if (!hh->significant && hh->order != 1)
            continue;
        fr[k] = hh->frequency_hz;
        depth[k] = fmin(1.0, fmax(0.1, hh->relative_amplitude));
        phase[k] = hh->phase_deg * M_PI / 180.0;
        idx[k++] = h;
    }
    if (k == 0)
        return SC_OK;
    sc_status st = sc_signal_transfer_waveform(sig, k, fr, depth, phase, t, err);
    if (st)
        return st;
    for (size_t i = 0; i < k; i++) {
        r->transfer_harmonic[idx[i]] = t[i];
        if (f->harmonics[idx[i]].order == 1)
            r->transfer_fundamental = t[i];
    }
    return SC_OK;
}

/* The strongest detected peak at or above f_lo (amplitude 0: none). */
static void strongest_peak(const sc_spectrum *spec, double f_lo, double *amp, double *f_hz)
{
    *amp = 0;
    *f_hz = 0;
    for (size_t k = SC_SPECTRUM_PAD; k < spec->bins; k++) {
        double f = (double)k * spec->bin_hz, a = spec->amplitude[k];
        if (f < f_lo || !(spec->noise_power[k] > 0))
            continue;
        if (a * a / spec->noise_power[k] >= spec->detect_threshold && a > 1e-4 * fabs(spec->mean) &&
            a > *amp) {
            *amp = a;
            *f_hz = f;
        }
    }
}

/* Detected energy above the resolvable limit (*above at *above_f) and the in-band
 * fundamental's amplitude (*a1) in the same signal. tv removes flicker it cannot resolve,
 * so for tv both are read on the linear recovery it started from, which keeps an
 * attenuated trace of it. */
static sc_status energy_above_limit(sc_spectrum_context *ctx, const sc_signal *sig,
                                    const sc_spectrum *spec, const sc_flicker_options *opts,
                                    const sc_flicker_report *r, double *above, double *above_f,
                                    double *a1, sc_error *err)
{
    const double *x = sig->linear_value ? sig->linear_value : r->value;
    sc_spectrum own;
    const sc_spectrum *s = spec;
    if (sig->linear_value) {
        sc_status st = sc_spectrum_compute(ctx, x, r->samples, r->sample_rate_hz, r->noise_sigma,
                                           opts->false_alarm, &own, err);
        if (st)
            return st;
        s = &own;
    }
    strongest_peak(s, r->resolvable_hz * (1 + 1e-9) + s->bin_hz, above, above_f);
    *a1 = r->flicker_detected ? sc_spectrum_amplitude_at(x, r->samples, s->mean, r->sample_rate_hz,
                                                         r->fundamental.frequency_hz)
                              : 0;
    if (sig->linear_value)
        sc_spectrum_free(&own);
    return SC_OK;
}

/* Energy above the resolvable limit (amplitude `above` at above_f, 0: none detected)
 * against the in-band fundamental (amplitude a1 in the same signal): a harmonic of it is only noted; anything else at
 * least as strong as the fundamental means the light flickers faster than this capture
 * resolves, and the in-band "fundamental" (a fold-back or a recovery artefact) is not
 * reported as the flicker. */
static void judge_above_limit(sc_flicker_report *r, double above, double above_f, double a1)
{
    r->verdict = r->flicker_detected ? SC_VERDICT_FLICKER : SC_VERDICT_NONE;
    if (!(above > 0))
        return;
    const sc_fundamental *f = &r->fundamental;
    if (r->flicker_detected) {
        double f0 = f->frequency_hz, k = round(above_f / f0);
        /* a harmonic sits on a multiple of f0 and is weaker than the fundamental (any
         * frequency is near some multiple of a low f0: the amplitude decides) */
        int harmonic = k >= 1 && fabs(above_f - k * f0) <= fmax(0.01 * above_f, 3 * r->spectrum_bin_hz);
        if (harmonic && k >= 2 && f0 <= r->resolvable_hz && above < a1) {
            sc_notes_add(&r->notes, "the energy at %.4g Hz above the resolvable limit is harmonic %.0f "
                                    "of the in-band fundamental (%.4g Hz)", above_f, k, f0);
            return;
        }
        if (harmonic && k == 1) {
            /* the fundamental itself lies beyond the limit: its frequency stands, its
             * levels do not */
            r->above_limit = 1;
            r->verdict = SC_VERDICT_ABOVE_LIMIT;
            return;
        }
        if (above < a1)
            return;
        sc_notes_add(&r->notes, "flicker above the resolvable limit: %.4g Hz (amplitude %.3g of the "
                                "mean) is stronger than the in-band candidate %.4g Hz, which is not "
                                "reported as the fundamental", above_f, above / r->mean, f0);
        r->flicker_detected = 0;
        r->transfer_fundamental = NAN;
        for (size_t h = 0; h < SC_SPECTRUM_MAX_HARMONICS; h++)
            r->transfer_harmonic[h] = NAN;
    } else {
        sc_notes_add(&r->notes, "flicker above the resolvable limit: energy at %.4g Hz (amplitude "
                                "%.3g of the mean)", above_f, above / r->mean);
    }
    r->above_limit = 1;
    r->aliasing_warning = 1;
    r->verdict = SC_VERDICT_ABOVE_LIMIT;
}

/* A score of the frame's unexplained light above this is flicker the recovery cannot
 * resolve (sc_signal_residual_peak: ~1 per bin for noise alone, its maximum over the
 * band ~ln(bins) ~ 7). On the simulated paper rig (analysis/limits.md, 4 noise seeds, tv
 * and direct) a steady lamp gives at most 10.2, the in-band flickers' own distortion
 * products (harmonics of the in-band fundamental, judged as such below) up to 109 (tv's
 * fifth of 190 kHz folded to 844 kHz), and sines at 600 kHz / 850 kHz / 1 MHz (its alias
 * at 794 kHz) 1700-1940 / 1700-2410 / 182-435: 40 sits 4 x above the steady lamp and
 * 4.5 x below the weakest flagged. */
#define RESIDUAL_FLICKER_SCORE 40.0

/* f lies on harmonic k >= 1 of f0, directly or folded about a multiple of fs (a harmonic
 * above fs/2 is seen at its alias): *k gets the order. */
static int on_harmonic(double f, double f0, double fs, double tol, double *k)
{
    for (int j = 0; j <= 4; j++)
        for (int sgn = -1; sgn <= 1; sgn += 2) {
            double g = (double)j * fs + sgn * f; /* the harmonic's frequency before folding */
            if (g <= 0)
                continue;
            double kk = round(g / f0);
            if (kk >= 1 && fabs(g - kk * f0) <= tol) {
                *k = kk;
                return 1;
            }
        }
    return 0;
}

/* Light in the frame that the recovery leaves unexplained above the resolvable limit,
 * coherent across the lobes' radii (sc_signal_residual_peak): when no other rule found
 * flicker above the limit, a strong line there is flicker faster than the recovery
 * resolves (its frequency, or its alias below fs/2), unless it is a harmonic of an
 * in-band fundamental (tv's and the lobes' own distortion of a fast crest puts a little
 * light there) weaker than that fundamental. The recovered in-band "fundamental" is then
 * a residue (a steady lamp leaves the same) and is not reported. */
static sc_status judge_residual(const sc_signal *sig, sc_flicker_report *r, double a1, sc_error *err)
{
    r->residual_score = NAN;
    r->residual_hz = NAN;
    if (!sig->model || r->above_limit)
        return SC_OK;
    double score, f, depth;
    sc_status st = sc_signal_residual_peak(sig, r->resolvable_hz, &score, &f, &depth, err);
    if (st == SC_ERR_NODATA)
        return SC_OK; /* every row crossed by other light: not measured */
    if (st)
        return st;
    r->residual_score = score;
    r->residual_hz = f;
    if (!(score > RESIDUAL_FLICKER_SCORE))
        return SC_OK;
    double k = 0, bin = r->spectrum_bin_hz > 0 ? r->spectrum_bin_hz : 0;
    if (r->flicker_detected && r->fundamental.frequency_hz <= r->resolvable_hz &&
        on_harmonic(f, r->fundamental.frequency_hz, r->sample_rate_hz, fmax(0.01 * f, 3 * bin), &k) && k >= 2 &&
        depth * r->mean < a1) {
        sc_notes_add(&r->notes, "the frame holds light at %.4g Hz above the resolvable limit (%.0f times "
                                "its noise): harmonic %.0f of the in-band fundamental (%.4g Hz), which the "
                                "recovery does not resolve", f, score, k, r->fundamental.frequency_hz);
        return SC_OK;
    }
    sc_notes_add(&r->notes, "flicker above the resolvable limit: the frame's lobe arcs hold light at %.4g Hz "
                            "(or its alias about fs = %.4g Hz) that the recovery leaves unexplained, coherent "
                            "across the lobes' radii (%.0f times its noise, over the %.0f that flags it)%s",
                 f, r->sample_rate_hz, score, RESIDUAL_FLICKER_SCORE,
                 r->flicker_detected ? "; the in-band candidate is a residue of it and is not reported" : "");
    r->flicker_detected = 0;
    r->transfer_fundamental = NAN;
    for (size_t h = 0; h < SC_SPECTRUM_MAX_HARMONICS; h++)
        r->transfer_harmonic[h] = NAN;
    r->above_limit = 1;
    r->aliasing_warning = 1;
    r->verdict = SC_VERDICT_ABOVE_LIMIT;
    return SC_OK;
}

static sc_status spectral_part(sc_spectrum_context *ctx, const sc_signal *sig,
                               const sc_flicker_options *opts, double given_limit_hz, sc_flicker_report *r,
                               sc_error *err)
{
    sc_spectrum spec;
    sc_status st = sc_spectrum_compute(ctx, r->value, r->samples, r->sample_rate_hz, r->noise_sigma,
                                       opts->false_alarm, &spec, err);
    if (st != SC_OK)
        return st;
    double search_hz = 0;
    st = resolvable_limit(sig, &spec, opts, given_limit_hz, r, &search_hz, err);
    if (st == SC_OK)
        st = sc_spectrum_fundamental(r->value, r->samples, r->sample_rate_hz, &spec, search_hz,
                                     &r->fundamental, err);
    if (st != SC_OK) {
        sc_spectrum_free(&spec);
        return st;
    }
    r->flicker_detected = r->fundamental.detected;
    if ((st = probe_transfers(sig, r, err)) != SC_OK) {
        sc_spectrum_free(&spec);
        return st;
    }
    /* Aliasing: detected energy at >= 80 % of the resolvable limit. */
    double worst = 0, worst_f = 0, above = 0, above_f = 0, a1 = 0;
    strongest_peak(&spec, 0.8 * r->resolvable_hz, &worst, &worst_f);
    if ((st = energy_above_limit(ctx, sig, &spec, opts, r, &above, &above_f, &a1, err)) != SC_OK) {
        sc_spectrum_free(&spec);
        return st;
    }
    if (worst > 0) {
        r->aliasing_warning = 1;
        sc_notes_add(&r->notes, "aliasing: energy at %.4g Hz sits near or above the resolvable limit "
                                "(%.4g Hz); faster components are attenuated or folded back",
                     worst_f, r->resolvable_hz);
    }
    r->spectrum_bin_hz = spec.bin_hz;
    judge_above_limit(r, above, above_f, a1);
    if ((st = judge_residual(sig, r, a1, err)) != SC_OK) {
        sc_spectrum_free(&spec);
        return st;
    }
    if (r->flicker_detected && r->fundamental.frequency_hz > r->resolvable_hz) {
        r->aliasing_warning = 1;
        sc_notes_add(&r->notes, "the fundamental (%.4g Hz) exceeds the resolvable limit (%.4g Hz): "
                                "the flicker may be faster than this capture resolves",
                     r->fundamental.frequency_hz, r->resolvable_hz);
    }
    r->spectrum_bins = spec.bins;
    r->spectrum_bin_hz = spec.bin_hz;
    r->spectrum_relative = malloc(spec.bins * sizeof *r->spectrum_relative);
    if (!r->spectrum_relative) {
        sc_spectrum_free(&spec);
        return sc_error_set(err, SC_ERR_NOMEM, "out of memory for the report spectrum");
    }
    for (size_t k = 0; k < spec.bins; k++)
        r->spectrum_relative[k] = spec.amplitude[k] / r->mean;
    sc_spectrum_free(&spec);
    return SC_OK;
}

/* No fundamental, yet the samples vary far more than their noise: light that changes
 * faster than the resolvable limit (it averages within a sample and folds back as
 * noise-like variation), or a recovery whose model error exceeds its noise estimate (a
 * calibration that does not fit the frame; the recovery's noise estimate is then too
 * low). The report cannot tell which, so it says both and leaves the metrics as measured.
 * Sample variance over sigma^2 is ~1 +- sqrt(2/n) for noise alone; 5 of those deviations
 * and a doubled variance are required. */
static void check_unresolved(sc_flicker_report *r)
{
    if (r->flicker_detected || !(r->noise_sigma > 0) || r->samples < 8 || sc_report_light_steady(r))
        return;
    double ss = 0;
    for (size_t i = 0; i < r->samples; i++)
        ss += (r->value[i] - r->mean) * (r->value[i] - r->mean);
    double ratio = ss / (double)(r->samples - 1) / (r->noise_sigma * r->noise_sigma);
    if (!(ratio > 2.0 && ratio > 1.0 + 5.0 * sqrt(2.0 / (double)r->samples)))
        return;
    r->unresolved_flicker = 1;
    r->aliasing_warning = 1;
    r->above_limit = 1;
    r->verdict = SC_VERDICT_ABOVE_LIMIT;
    sc_notes_add(&r->notes, "unresolved flicker: the samples vary %.3g times more than their noise "
                            "but no frequency below the resolvable limit (%.4g Hz) explains it: the "
                            "light flickers faster than this capture resolves (a faster grating or "
                            "a longer focal length raises the limit), or the calibration does not "
                            "fit the frame", sqrt(ratio), r->resolvable_hz);
}

/* Clipped lobes flatten the waveform's peaks: levels and their ratios cannot be trusted. */
static void check_saturation(sc_flicker_report *r)
{
    if (!r->saturated_pixels)
        return;
    char why[SC_METRIC_REASON_MAX];
    snprintf(why, sizeof why, "%zu pixels of the lobe arcs are saturated: the waveform is clipped",
             r->saturated_pixels);
    sc_metric_na(&r->percent_flicker, "%s", why);
    sc_metric_na(&r->flicker_index, "%s", why);
    sc_metric_na(&r->duty_cycle, "%s", why);
    sc_metric_na(&r->svm, "%s", why);
    for (size_t b = 0; b < SC_JA10_BANDS; b++)
        if (r->ja10[b].available)
            sc_metric_na(&r->ja10[b], "%s", why);
    sc_ieee1789_assess(NAN, NAN, &r->ieee1789);
    snprintf(r->ieee1789.reason, sizeof r->ieee1789.reason, "%s", why);
    sc_notes_add(&r->notes, "saturated frame: %zu pixels of the lobe arcs sit at the sensor's full "
                            "scale; the levels are clipped and the frequency is doubtful (shorten "
                            "the exposure or stop down)", r->saturated_pixels);
}

/* Percent flicker "after denoising" (doc/metrics.md): for a sine-like flicker (at most three
 * significant harmonics, not square-like) take the extremes over one period of the fitted
 * mean plus harmonics, not those of noisy samples, which the noise pushes outward; each
 * harmonic below the resolvable limit is divided by the recovery's measured transfer
 * there (which lies within the tolerance of 1), so that the levels are those of the light,
 * not of its recovery. The flicker index comes from the same period (area above the mean
 * over the whole area). Square waves keep the robust sample extremes (their plateaus are
 * the levels), and so do waveforms with sharp features (rectified mains cusps) that a
 * few harmonics cannot draw. */
/* A component at f lies within the resolvable limit. The limit is found on a grid (the
 * linear methods' bins, tv's bisection), so a harmonic on it (the third of a square at a
 * third of the limit) is taken as in band within 1 % of it. */
static int within_limit(const sc_flicker_report *r, double f_hz)
{
    return f_hz <= 1.01 * r->resolvable_hz;
}

static void denoised_percent_flicker(sc_flicker_report *r)
{
    const sc_fundamental *f = &r->fundamental;
    if (!r->flicker_detected || !r->percent_flicker.available || !(f->frequency_hz > 0))
        return;
    double hi, lo;
    if (sc_flicker_levels(r->value, r->samples, &hi, &lo))
        return;
    size_t significant = 0;
    for (size_t h = 0; h < f->harmonic_count; h++)
        significant += f->harmonics[h].significant != 0;
    if (significant == 0 || significant > 3)
        return;
    double gain[SC_SPECTRUM_MAX_HARMONICS];
    for (size_t h = 0; h < f->harmonic_count; h++) {
        double t = r->transfer_harmonic[h];
        int use = isfinite(t) && within_limit(r, f->harmonics[h].frequency_hz) &&
                  fabs(t - 1) <= r->resolvable_tolerance + 1e-9;
        gain[h] = use ? 1.0 / t : 1.0;
    }
    /* A component above the resolvable limit is not one whose level the recovery returns
     * (tv's flattened troughs of a full-depth sine near the limit put a spurious third
     * "harmonic" there, which lifted the model's trough: PF 93 % for 100 %): it stays out. */
    int in_model[SC_SPECTRUM_MAX_HARMONICS];
    for (size_t h = 0; h < f->harmonic_count; h++)
        in_model[h] = f->harmonics[h].significant &&
                      (f->harmonics[h].order == 1 || within_limit(r, f->harmonics[h].frequency_hz));
    hi = -INFINITY;
    lo = INFINITY;
    enum { STEPS = 1024 };
    double v[STEPS], total = 0, above = 0;
    for (int k = 0; k < STEPS; k++) {
        double t = (double)k / STEPS / f->frequency_hz;
        v[k] = f->model_mean;
        for (size_t h = 0; h < f->harmonic_count; h++)
            if (in_model[h])
                v[k] += gain[h] * f->harmonics[h].amplitude *
                        cos(2 * M_PI * f->harmonics[h].frequency_hz * t + f->harmonics[h].phase_deg * M_PI / 180);
        v[k] = fmax(v[k], 0);
        hi = fmax(hi, v[k]);
        lo = fmin(lo, v[k]);
        total += v[k];
    }
    double mean = total / STEPS;
    for (int k = 0; k < STEPS; k++)
        above += fmax(v[k] - mean, 0);
    if (hi > 0 && hi >= lo)
        sc_metric_set(&r->percent_flicker, 100.0 * (hi - lo) / (hi + lo));
    r->model_flicker_index = total > 0 ? above / total : NAN;
}

/* SVM counts components up to 2 kHz. One within 3 sigma of its frequency's uncertainty
 * (the fundamental's times its order) of that cut could lie on either side: say what
 * SVM is with it and without it. */
static void note_svm_cut(sc_flicker_report *r, const double *f, const double *c, size_t m)
{
    double in[SC_SPECTRUM_MAX_HARMONICS], out[SC_SPECTRUM_MAX_HARMONICS];
    double s0 = isfinite(r->sigma_total_hz) ? r->sigma_total_hz : r->fundamental.sigma_hz;
    double f0 = r->fundamental.frequency_hz;
    int near = 0;
    for (size_t i = 0; i < m; i++) {
        double tol = 3.0 * s0 * f[i] / f0;
        in[i] = out[i] = f[i];
        if (fabs(f[i] - 2000.0) <= tol) {
            in[i] = fmin(f[i], 2000.0);
            out[i] = 2000.0 * (1 + 1e-12) + 1e-9;
            near = 1;
            sc_notes_add(&r->notes, "SVM: the component at %.6g Hz lies within its uncertainty "
                                    "(3 sigma = %.2g Hz) of the 2 kHz cut", f[i], tol);
        }
    }
    if (!near)
        return;
    sc_notes_add(&r->notes, "SVM is %.4g with those components and %.4g without them",
                 sc_svm(in, c, m), sc_svm(out, c, m));
}

static void periodic_metrics(sc_flicker_report *r)
{
    const char *none = r->above_limit ? "flicker above the resolvable limit: the recovery cannot "
                                        "return its levels"
                                      : "no flicker: nothing rises above the noise";
    if (r->above_limit)
        sc_metric_na(&r->percent_flicker, "%s", none);
    double mod = r->percent_flicker.available ? r->percent_flicker.value : NAN;
    if (!r->flicker_detected) {
        r->periods = NAN;
        sc_metric_na(&r->flicker_index, "%s", none);
        sc_metric_na(&r->svm, "%s", none);
        sc_metric_na(&r->duty_cycle, "%s", none);
        sc_ieee1789_assess(NAN, mod, &r->ieee1789);
        snprintf(r->ieee1789.reason, sizeof r->ieee1789.reason, "%s", none);
        return;
    }
    double f0 = r->fundamental.frequency_hz, fs = r->sample_rate_hz;
    r->periods = (double)r->samples * f0 / fs;
    r->whole_periods = (size_t)floor(r->periods + f0 / fs);
    if (r->periods < 2.0)
        sc_notes_add(&r->notes, "the fundamental (%.4g Hz) spans %.2f periods of the record: a slow "
                                "drift along the arcs (a calibration that does not quite fit) cannot be "
                                "told from flicker this slow, and flicker faster than the resolvable "
                                "limit (%.4g Hz) leaves only such a residue", f0, r->periods,
                     r->resolvable_hz);
    if (r->above_limit) {
        sc_metric_na(&r->flicker_index, "%s", none);
        sc_metric_na(&r->svm, "%s", none);
        sc_metric_na(&r->duty_cycle, "%s", none);
        sc_ieee1789_assess(NAN, NAN, &r->ieee1789);
        snprintf(r->ieee1789.reason, sizeof r->ieee1789.reason, "%s", none);
        return;
    }
    sc_flicker_index(r->value, r->samples, fs, f0, &r->flicker_index);
    if (r->flicker_index.available && isfinite(r->model_flicker_index))
        sc_metric_set(&r->flicker_index, r->model_flicker_index);
    sc_ieee1789_assess(f0, mod, &r->ieee1789);
    sc_flicker_duty(r->value, r->samples, fs, f0, r->robust_low, r->robust_high, &r->duty_cycle);
    if (r->whole_periods < 1) {
        sc_metric_na(&r->svm, "the capture holds %.2f periods of the fundamental, needs one whole period",
                     r->periods);
    } else {
        double f[SC_SPECTRUM_MAX_HARMONICS], c[SC_SPECTRUM_MAX_HARMONICS];
        size_t m = 0;
        for (size_t h = 0; h < r->fundamental.harmonic_count; h++) {
            const sc_harmonic *hh = &r->fundamental.harmonics[h];
            if (hh->significant && hh->frequency_hz <= r->resolvable_hz) {
                f[m] = hh->frequency_hz;
                c[m++] = hh->relative_amplitude;
            }
        }
        sc_metric_set(&r->svm, sc_svm(f, c, m));
        note_svm_cut(r, f, c, m);
        sc_notes_add(&r->notes, "SVM is an estimate that assumes a strictly periodic signal: "
                                "components below %.4g Hz (one period per capture) cannot be seen",
                     1.0 / r->record_s);
    }
}

sc_status sc_flicker_analyze(sc_spectrum_context *ctx, const sc_signal *sig, const char *method,
                             const sc_flicker_options *opts, sc_flicker_report *out, sc_error *err)
{
    return sci_flicker_analyze_at_limit(ctx, sig, method, opts, -1.0, out, err);
}

sc_status sci_flicker_analyze_at_limit(sc_spectrum_context *ctx, const sc_signal *sig, const char *method,
                                       const sc_flicker_options *opts, double limit_hz,
                                       sc_flicker_report *out, sc_error *err)
{
    memset(out, 0, sizeof *out);
    sc_flicker_options defaults;
    if (!opts) {
        sc_flicker_options_init(&defaults);
        opts = &defaults;
    }
    sc_status st = check_signal(sig, err);
    if (st != SC_OK)
        return st;
    sc_spectrum_context *own = NULL;
    if (!ctx) {
        if ((st = sc_spectrum_context_new(&own, err)) != SC_OK)
            return st;
        ctx = own;
    }
    if ((st = copy_signal(sig, method, out, err)) != SC_OK)
        goto fail;
    out->record_s = (double)out->samples / out->sample_rate_hz;
    out->exposure_s = opts->exposure_s > 0 ? opts->exposure_s : out->record_s;
    min_mean_max(out->value, out->samples, &out->min, &out->mean, &out->max);
    if (!(out->mean > 0)) {
        st = sc_error_set(err, SC_ERR_NODATA, "the recovered light level is not positive (mean %.3g)",
                          out->mean);
        goto fail;
    }
    double mod;
    if (sc_flicker_percent(out->value, out->samples, &mod, &out->robust_low, &out->robust_high,
                           NULL) == SC_OK)
        sc_metric_set(&out->percent_flicker, mod);
    else
        sc_metric_na(&out->percent_flicker, "the signal has no positive light level");
    if (out->min < 0)
        sc_notes_add(&out->notes, "the recovered signal dips below zero (min %.3g): noise; Lmin is "
                                  "taken as at least 0", out->min);
    if ((st = spectral_part(ctx, sig, opts, limit_hz, out, err)) != SC_OK)
        goto fail;
    check_unresolved(out);
    /* the error budget before the metrics: the SVM's 2 kHz cut needs it */
    sc_flicker_timebase(out, opts->rpm_uncertainty, opts->exposure_uncertainty);
    out->model_flicker_index = NAN;
    denoised_percent_flicker(out);
    periodic_metrics(out);
    if ((st = sc_flicker_ja10(ctx, out->value, out->samples, out->sample_rate_hz, out->ja10, err)) !=
        SC_OK)
        goto fail;
    out->saturated_pixels = opts->saturated_pixels;
    check_saturation(out);
    sc_report_reconcile(out);
    sc_metric_na(&out->pstlm, "needs a record of >= 20 s");
    sc_spectrum_context_free(own);
    return SC_OK;
fail:
    sc_spectrum_context_free(own);
    sc_flicker_report_free(out);
    return st;
}
