/* The flicker metrics (doc/metrics.md) on a sampled light signal. */
/* M_PI and M_LN2 are X/Open. */
#define _XOPEN_SOURCE 700
#include <spincam/flicker.h>

#include <gsl/gsl_sort.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

const double sc_ja10_cutoff_hz[SC_JA10_BANDS] = {40, 90, 200, 400, 1000};

void sc_metric_na(sc_metric *m, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    m->available = 0;
    m->value = NAN;
    vsnprintf(m->reason, sizeof m->reason, fmt, ap);
    va_end(ap);
}

void sc_metric_set(sc_metric *m, double value)
{
    if (!isfinite(value)) {
        sc_metric_na(m, "the computation gave no finite value");
        return;
    }
    m->available = 1;
    m->value = value;
    m->reason[0] = '\0';
}

sc_status sc_flicker_percent(const double *x, size_t n, double *percent, double *low, double *high,
                             sc_error *err)
{
    if (n == 0)
        return sc_error_set(err, SC_ERR_NODATA, "percent flicker of an empty signal");
    double *s = malloc(n * sizeof *s);
    if (!s)
        return sc_error_set(err, SC_ERR_NOMEM, "out of memory for percent flicker");
    memcpy(s, x, n * sizeof *s);
    gsl_sort(s, 1, n);
    size_t m = (n + 99) / 100;
    double lo = 0, hi = 0;
    for (size_t i = 0; i < m; i++) {
        lo += s[i];
        hi += s[n - 1 - i];
    }
    free(s);
    lo /= (double)m;
    hi /= (double)m;
    if (lo < 0)
        lo = 0;
    if (low)
        *low = lo;
    if (high)
        *high = hi;
    if (!(hi + lo > 0))
        return sc_error_set(err, SC_ERR_INVALID, "the signal has no positive light level");
    *percent = 100.0 * (hi - lo) / (hi + lo);
    return SC_OK;
}

/* Samples in the first whole number of periods; 0 when less than one period. */
static size_t whole_period_samples(size_t n, double fs, double f0, size_t *periods)
{
    double per = (double)n * f0 / fs;
    /* A period that ends within one sample of the record end counts as whole. */
    size_t k = (size_t)floor(per + f0 / fs);
    *periods = k;
    if (k == 0)
        return 0;
    size_t m = (size_t)llround((double)k * fs / f0);
    return m > n ? n : m;
}

/* A record with this share of its samples within 15 % of the range from either level is
 * square-like: a two-level signal whose edges the sampling and the optics blur. Its duty
 * and flicker index then follow from the levels and the mean, which blurring and binning
 * preserve: D = (mean - L) / (H - L), FI = D (H - mean) / mean. Counting samples, or
 * areas of the blurred record, would bias both by the edge samples. A sine has 51 % of its
 * samples there, a rectified sine 45 %, a blurred square all but its edges': at 30 samples
 * a period a recovered 4 kHz square (scene (a) of test_acc_multi) keeps 2-3 samples on
 * each edge, 79-80 % on its levels, so the 80 % this was once left it on the edge of the
 * rule, and a change of a few samples moved its flicker index by 0.027 (0.4842 two-level,
 * 0.4575 by areas, truth 0.5) and took its duty away. */
#define SQUARE_LEVEL_SHARE 0.7
/* Below it the flicker index moves from the two-level value to the areas' linearly over
 * this much of the share (so that no sample's change jumps it), reaching the areas' at
 * 0.55, still above a sine's 51 %. */
#define SQUARE_BLEND_SHARE 0.15
/* The share of the record's plateau samples (within 15 % of the range from low or high). */
static double level_share(const double *x, size_t m, double low, double high)
{
    double range = high - low;
    size_t plateau = 0;
    for (size_t i = 0; i < m; i++)
        if (x[i] >= high - 0.15 * range || x[i] <= low + 0.15 * range)
            plateau++;
    return m ? (double)plateau / (double)m : 0;
}

/* The two levels and the duty of x[0..m) between low and high, when min_share of its
 * samples lie on them. */
static int two_level(const double *x, size_t m, double low, double high, double min_share, double *D, double *H,
                     double *L, double *mean)
{
    double range = high - low;
    if (!(range > 0))
        return 0;
    size_t nh = 0, nl = 0;
    double sh = 0, sl = 0, s = 0;
    for (size_t i = 0; i < m; i++) {
        s += x[i];
        if (x[i] >= high - 0.15 * range) {
            sh += x[i];
            nh++;
        } else if (x[i] <= low + 0.15 * range) {
            sl += x[i];
            nl++;
        }
    }
    if (nh == 0 || nl == 0 || (double)(nh + nl) < min_share * (double)m)
        return 0;
    *H = sh / (double)nh;
    *L = sl / (double)nl;
    *mean = s / (double)m;
    if (!(*H > *L))
        return 0;
    *D = fmin(1.0, fmax(0.0, (*mean - *L) / (*H - *L)));
    return 1;
}

/* Robust low and high of x[0..m): means of its lowest and highest 1 % (at least one). */
static void robust_levels(const double *x, size_t m, double *low, double *high)
{
    double *c = malloc(m * sizeof *c);
    if (!c) {
        *low = *high = 0;
        return;
    }
    memcpy(c, x, m * sizeof *c);
    gsl_sort(c, 1, m);
    size_t k = m / 100 > 0 ? m / 100 : 1;
    double lo = 0, hi = 0;
    for (size_t i = 0; i < k; i++) {
        lo += c[i];
        hi += c[m - 1 - i];
    }
    *low = lo / (double)k;
    *high = hi / (double)k;
    free(c);
}

int sc_flicker_levels(const double *x, size_t n, double *high, double *low)
{
    double lo, hi, D, mean;
    if (n < 4)
        return 0;
    robust_levels(x, n, &lo, &hi);
    /* the denoised percent flicker's test (flicker_report.c), kept at the 80 % it was
     * tuned with */
    return two_level(x, n, lo, hi, 0.8, &D, high, low, &mean);
}

void sc_flicker_index(const double *x, size_t n, double fs, double f0_hz, sc_metric *out)
{
    if (!(f0_hz > 0) || !isfinite(f0_hz)) {
        sc_metric_na(out, "no flicker fundamental to take whole periods of");
        return;
    }
    size_t periods;
    size_t m = whole_period_samples(n, fs, f0_hz, &periods);
    if (m == 0) {
        sc_metric_na(out, "the capture holds %.2f periods of %.4g Hz, needs at least one whole period",
                     (double)n * f0_hz / fs, f0_hz);
        return;
    }
    double lo, hi, D, H, L, tm;
    robust_levels(x, m, &lo, &hi);
    double share = level_share(x, m, lo, hi), w = 0;
    int square = two_level(x, m, lo, hi, SQUARE_LEVEL_SHARE - SQUARE_BLEND_SHARE, &D, &H, &L, &tm) && tm > 0;
    if (square) {
        w = fmin(1.0, (share - (SQUARE_LEVEL_SHARE - SQUARE_BLEND_SHARE)) / SQUARE_BLEND_SHARE);
        if (w >= 1.0) {
            sc_metric_set(out, D * (H - tm) / tm);
            return;
        }
    }
    double mean = 0;
    for (size_t i = 0; i < m; i++)
        mean += x[i];
    mean /= (double)m;
    double above = 0, total = 0;
    for (size_t i = 0; i < m; i++) {
        double v = x[i] > 0 ? x[i] : 0;
        if (v > mean)
            above += v - mean;
        total += v;
    }
    if (!(total > 0)) {
        sc_metric_na(out, "the signal has no positive light level");
        return;
    }
    double areas = above / total;
    sc_metric_set(out, square ? w * D * (H - tm) / tm + (1.0 - w) * areas : areas);
}

const char *sc_ieee1789_name(sc_ieee1789_verdict v)
{
    switch (v) {
    case SC_IEEE1789_NO_EFFECT:
        return "no observable effect";
    case SC_IEEE1789_LOW_RISK:
        return "low risk";
    case SC_IEEE1789_HIGH_RISK:
        return "high risk";
    default:
        return "n/a";
    }
}

void sc_ieee1789_assess(double f, double mod, sc_ieee1789 *out)
{
    memset(out, 0, sizeof *out);
    out->frequency_hz = f;
    out->percent_flicker = mod;
    out->no_effect_limit_percent = out->low_risk_limit_percent = out->margin_percent = NAN;
    if (!(f > 0) || !isfinite(f) || !isfinite(mod)) {
        out->verdict = SC_IEEE1789_NA;
        snprintf(out->reason, sizeof out->reason, "needs a flicker frequency and percent flicker");
        return;
    }
    /* Below 90 Hz the f < 90 Hz rows apply to both limits. */
    if (f < 90) {
        out->no_effect_limit_percent = 0.01 * f;
        out->low_risk_limit_percent = 0.025 * f;
    } else {
        if (f <= 3000)
            out->no_effect_limit_percent = 0.0333 * f;
        if (f <= 1250)
            out->low_risk_limit_percent = 0.08 * f;
    }
    double noe = out->no_effect_limit_percent, lr = out->low_risk_limit_percent;
    if (isnan(noe)) {
        out->verdict = SC_IEEE1789_NO_EFFECT;
        snprintf(out->reason, sizeof out->reason, "no limit above 3000 Hz");
    } else if (mod < noe) {
        out->verdict = SC_IEEE1789_NO_EFFECT;
        out->margin_percent = noe - mod;
    } else if (isnan(lr)) {
        out->verdict = SC_IEEE1789_LOW_RISK;
        snprintf(out->reason, sizeof out->reason, "no low-risk limit above 1250 Hz");
    } else if (mod < lr) {
        out->verdict = SC_IEEE1789_LOW_RISK;
        out->margin_percent = lr - mod;
    } else {
        out->verdict = SC_IEEE1789_HIGH_RISK;
        out->margin_percent = lr - mod;
    }
}

double sc_svm_threshold(double f)
{
    return 1.0 / (1.0 + exp(-0.00518 * (f - 306.6))) + 20.0 * exp(-f / 10.0);
}

double sc_svm(const double *f, const double *c, size_t n)
{
    double sum = 0;
    for (size_t i = 0; i < n; i++) {
        if (!(f[i] > 0) || f[i] > 2000 || !isfinite(c[i]))
            continue;
        sum += pow(fabs(c[i]) / sc_svm_threshold(f[i]), 3.7);
    }
    return pow(sum, 1.0 / 3.7);
}

sc_status sc_flicker_ja10(sc_spectrum_context *ctx, const double *x, size_t n, double fs,
                          sc_metric out[SC_JA10_BANDS], sc_error *err)
{
    double record = (double)n / fs;
    double *lp = malloc(n * sizeof *lp);
    if (!lp)
        return sc_error_set(err, SC_ERR_NOMEM, "out of memory for JA10 bands");
    for (size_t b = 0; b < SC_JA10_BANDS; b++) {
        double fc = sc_ja10_cutoff_hz[b];
        if (record * fc < 2.0) {
            sc_metric_na(&out[b], "the capture (%.3g ms) holds %.2f periods of %g Hz, needs 2",
                         record * 1e3, record * fc, fc);
            continue;
        }
        sc_status st = sc_spectrum_lowpass(ctx, x, n, fs, fc, lp, err);
        if (st != SC_OK) {
            free(lp);
            return st;
        }
        double mod;
        if (sc_flicker_percent(lp, n, &mod, NULL, NULL, NULL) == SC_OK)
            sc_metric_set(&out[b], mod);
        else
            sc_metric_na(&out[b], "the low-passed signal has no positive light level");
    }
    free(lp);
    return SC_OK;
}

void sc_flicker_duty(const double *x, size_t n, double fs, double f0_hz, double low, double high,
                     sc_metric *out)
{
    if (!(f0_hz > 0) || !isfinite(f0_hz)) {
        sc_metric_na(out, "no flicker fundamental");
        return;
    }
    size_t periods;
    size_t m = whole_period_samples(n, fs, f0_hz, &periods);
    if (m == 0) {
        sc_metric_na(out, "the capture holds less than one whole period");
        return;
    }
    double range = high - low;
    if (!(range > 0)) {
        sc_metric_na(out, "the signal does not vary");
        return;
    }
    double frac = level_share(x, m, low, high);
    double D, H, L, tm;
    if (frac < SQUARE_LEVEL_SHARE || !two_level(x, m, low, high, SQUARE_LEVEL_SHARE, &D, &H, &L, &tm)) {
        sc_metric_na(out, "the waveform is not square-like (%.0f %% of samples on its two levels, "
                          "needs %.0f %%)", 100.0 * frac, 100.0 * SQUARE_LEVEL_SHARE);
        return;
    }
    sc_metric_set(out, D);
}
