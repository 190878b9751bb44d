/* One source's flicker report: spectrum, fundamental, resolvable limit and every metric. */
/* M_PI and M_LN2 are X/Open. */
#define _XOPEN_SOURCE 700
#include <spincam/consistency.h>
#include <spincam/flicker.h>

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

void sc_flicker_options_init(sc_flicker_options *opts)
{
    memset(opts, 0, sizeof *opts);
    opts->false_alarm = 1e-3;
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
    r->lit_arc_deg = sig->lit_arc_deg;
    r->usable_fraction = sig->usable_fraction;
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

static sc_status spectral_part(sc_spectrum_context *ctx, const sc_signal *sig,
                               const sc_flicker_options *opts, sc_flicker_report *r, sc_error *err)
{
    sc_spectrum spec;
    sc_status st = sc_spectrum_compute(ctx, r->value, r->samples, r->sample_rate_hz, r->noise_sigma,
                                       opts->false_alarm, &spec, err);
    if (st != SC_OK)
        return st;
    r->resolvable_factor = opts->resolvable_factor > 0 ? opts->resolvable_factor
                                                       : sqrt(spec.detect_threshold);
    double namp = noise_amplitude(&spec);
    st = sc_spectrum_resolvable(sig->impulse, sig->impulse_n, r->sample_rate_hz, r->mean, namp,
                                r->resolvable_factor, &r->resolvable_hz, err);
    if (st == SC_OK && !sig->impulse)
        sc_notes_add(&r->notes, "no temporal impulse response given: the resolvable limit "
                                "reflects only the noise and fs/2");
    if (st == SC_OK)
        st = sc_spectrum_fundamental(r->value, r->samples, r->sample_rate_hz, &spec,
                                     r->resolvable_hz, &r->fundamental, err);
    if (st != SC_OK) {
        sc_spectrum_free(&spec);
        return st;
    }
    r->flicker_detected = r->fundamental.detected;
    /* Aliasing: detected energy at >= 80 % of the resolvable limit. */
    double worst = 0, worst_f = 0;
    for (size_t k = SC_SPECTRUM_PAD; k < spec.bins; k++) {
        double f = (double)k * spec.bin_hz, a = spec.amplitude[k];
        if (f < 0.8 * r->resolvable_hz || !(spec.noise_power[k] > 0))
            continue;
        if (a * a / spec.noise_power[k] >= spec.detect_threshold && a > 1e-4 * fabs(spec.mean) &&
            a > worst) {
            worst = a;
            worst_f = f;
        }
    }
    if (worst > 0) {
        r->aliasing_warning = 1;
        sc_notes_add(&r->notes, "aliasing: energy at %.4g Hz sits near or above the resolvable limit "
                                "(%.4g Hz); faster components are attenuated or folded back",
                     worst_f, r->resolvable_hz);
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

/* Percent flicker "after denoising" (FLICKER.md): for a sine-like flicker (at most three
 * significant harmonics, not square-like) take the extremes over one period of the fitted
 * mean plus harmonics, not those of noisy samples, which the noise pushes outward. Square
 * waves keep the robust sample extremes (their plateaus are the levels), and so do
 * waveforms with sharp features (rectified mains cusps) that a few harmonics cannot draw. */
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
    hi = -INFINITY;
    lo = INFINITY;
    const int steps = 1024;
    for (int k = 0; k < steps; k++) {
        double t = (double)k / steps / f->frequency_hz, v = f->model_mean;
        for (size_t h = 0; h < f->harmonic_count; h++)
            if (f->harmonics[h].significant)
                v += f->harmonics[h].amplitude *
                     cos(2 * M_PI * f->harmonics[h].frequency_hz * t + f->harmonics[h].phase_deg * M_PI / 180);
        hi = fmax(hi, v);
        lo = fmin(lo, v);
    }
    if (lo < 0)
        lo = 0;
    if (hi > 0 && hi >= lo)
        sc_metric_set(&r->percent_flicker, 100.0 * (hi - lo) / (hi + lo));
}

static void periodic_metrics(sc_flicker_report *r)
{
    const char *none = "no flicker: nothing rises above the noise";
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
    sc_flicker_index(r->value, r->samples, fs, f0, &r->flicker_index);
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
        sc_notes_add(&r->notes, "SVM is an estimate that assumes a strictly periodic signal: "
                                "components below %.4g Hz (one period per capture) cannot be seen",
                     1.0 / r->record_s);
    }
}

sc_status sc_flicker_analyze(sc_spectrum_context *ctx, const sc_signal *sig, const char *method,
                             const sc_flicker_options *opts, sc_flicker_report *out, sc_error *err)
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
    if ((st = spectral_part(ctx, sig, opts, out, err)) != SC_OK)
        goto fail;
    check_unresolved(out);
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
