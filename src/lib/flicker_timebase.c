/* The frequency's error budget: noise (Cramer-Rao) and time base (rpm, exposure, or a
 * reference source of known frequency in the same frame). */
#include <spincam/flicker.h>

#include <math.h>

void sc_flicker_timebase(sc_flicker_report *r, double rpm_rel, double exposure_rel)
{
    double f0 = r->flicker_detected ? r->fundamental.frequency_hz : NAN;
    r->sigma_noise_hz = r->flicker_detected ? r->fundamental.sigma_hz : NAN;
    /* f = cycles per sample x fs, fs = speed / step: the speed's error is the frequency's.
     * A speed measured from the lit arc is arc / exposure: rpm drops out, exposure enters. */
    double rel = r->speed_scale != 1.0 ? exposure_rel : rpm_rel;
    r->sigma_timebase_hz = f0 * rel;
    r->sigma_total_hz = hypot(r->sigma_noise_hz, r->sigma_timebase_hz);
    r->timebase_reference = 0;
    r->timebase_scale = 1.0;
}

static void rescale(sc_flicker_report *r, double k)
{
    r->sample_rate_hz *= k;
    r->resolvable_hz *= k;
    r->spectrum_bin_hz *= k;
    r->record_s /= k;
    for (size_t i = 0; i < r->samples; i++)
        r->t_s[i] /= k;
    sc_fundamental *f = &r->fundamental;
    f->frequency_hz *= k;
    f->sigma_hz *= k;
    for (size_t h = 0; h < f->harmonic_count; h++)
        f->harmonics[h].frequency_hz *= k;
    r->timebase_scale *= k;
    if (r->flicker_detected && !r->above_limit && r->percent_flicker.available)
        sc_ieee1789_assess(f->frequency_hz, r->percent_flicker.value, &r->ieee1789);
}

sc_status sc_flicker_reference(sc_flicker_report *reports, size_t n, size_t ref, double f_true_hz,
                               sc_error *err)
{
    if (ref >= n)
        return sc_error_set(err, SC_ERR_INVALID, "no reference source among the %zu analysed", n);
    sc_flicker_report *q = &reports[ref];
    if (!(f_true_hz > 0) || !isfinite(f_true_hz))
        return sc_error_set(err, SC_ERR_INVALID, "the reference frequency must be positive");
    if (!q->flicker_detected)
        return sc_error_set(err, SC_ERR_NODATA, "the reference source at (%.1f, %.1f) shows no "
                            "fundamental: it cannot calibrate the time base", q->x, q->y);
    if (q->above_limit)
        return sc_error_set(err, SC_ERR_NODATA, "the reference source at (%.1f, %.1f) flickers above "
                            "the resolvable limit (%.6g Hz): it cannot calibrate the time base",
                            q->x, q->y, q->resolvable_hz);
    double fm = q->fundamental.frequency_hz, k = f_true_hz / fm;
    if (!(fabs(k - 1) <= 0.1))
        return sc_error_set(err, SC_ERR_INVALID, "the reference source at (%.1f, %.1f) reads %.6g Hz "
                            "against its stated %.6g Hz (%+.1f %%): check --rpm and --exposure, or "
                            "the reference's frequency", q->x, q->y, fm, f_true_hz, 100 * (1 / k - 1));
    double rel = q->fundamental.sigma_hz / fm;
    for (size_t i = 0; i < n; i++) {
        sc_flicker_report *r = &reports[i];
        rescale(r, k);
        double f0 = r->flicker_detected ? r->fundamental.frequency_hz : NAN;
        r->sigma_noise_hz = r->flicker_detected ? r->fundamental.sigma_hz : NAN;
        /* the reference's own frequency is now exact by definition; the others carry its
         * relative noise */
        r->sigma_timebase_hz = i == ref ? 0 : f0 * rel;
        r->sigma_total_hz = hypot(r->sigma_noise_hz, r->sigma_timebase_hz);
        r->timebase_reference = 1;
    }
    return SC_OK;
}
