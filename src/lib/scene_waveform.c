/* Brightness waveforms: values, exact box integrals, bandwidth and fundamental. */
#include <spincam/scene.h>

#include <gsl/gsl_interp.h>
#include <math.h>
#include <stdlib.h>

static double frac(double u)
{
    return u - floor(u);
}

/* Time spent high by a 0/1 square wave of the given duty over [0, u] cycles (u >= any). */
static double square_high_cycles(double u, double duty)
{
    return floor(u) * duty + fmin(frac(u), duty);
}

/* Integral of |sin(pi v)| dv over [0, v]. */
static double abs_sin_integral(double v)
{
    return floor(v) * (2.0 / M_PI) + (1.0 - cos(M_PI * frac(v))) / M_PI;
}

static double table_eval(const sc_waveform *w, double t)
{
    double t0 = w->t_s[0], t1 = w->t_s[w->count - 1];
    if (w->periodic)
        t = t0 + fmod(fmod(t - t0, t1 - t0) + (t1 - t0), t1 - t0);
    if (t <= t0)
        return w->values[0];
    if (t >= t1)
        return w->values[w->count - 1];
    return gsl_interp_eval((const gsl_interp *)w->interp_state, w->t_s, w->values, t, NULL);
}

/* Integral of the (non-periodic) table over [a, b] with held end values. */
static double table_integral_once(const sc_waveform *w, double a, double b)
{
    double t0 = w->t_s[0], t1 = w->t_s[w->count - 1], s = 0;
    if (a < t0) {
        s += w->values[0] * (fmin(b, t0) - a);
        a = t0;
    }
    if (b > t1) {
        s += w->values[w->count - 1] * (b - fmax(a, t1));
        b = t1;
    }
    if (b > a)
        s += gsl_interp_eval_integ((const gsl_interp *)w->interp_state, w->t_s, w->values, a, b, NULL);
    return s;
}

static double table_integral(const sc_waveform *w, double a, double b)
{
    if (!w->periodic)
        return table_integral_once(w, a, b);
    double t0 = w->t_s[0], P = w->t_s[w->count - 1] - t0;
    /* Whole periods contribute the period's integral; the two ends are folded in. */
    double ka = floor((a - t0) / P), kb = floor((b - t0) / P);
    double ua = a - ka * P, ub = b - kb * P;
    double whole = table_integral_once(w, t0, t0 + P);
    return (kb - ka) * whole + table_integral_once(w, t0, ub) - table_integral_once(w, t0, ua);
}

double sc_waveform_value(const sc_waveform *w, double t)
{
    switch (w->kind) {
    case SC_WAVE_DC:
        return w->level;
    case SC_WAVE_SINE:
        return w->mean * (1.0 + w->depth * sin(2 * M_PI * (w->freq_hz * t + w->phase_cycles)));
    case SC_WAVE_SQUARE:
        return frac(w->freq_hz * t + w->phase_cycles) < w->duty ? w->high : w->low;
    case SC_WAVE_MAINS:
        return w->floor + w->amplitude * fabs(sin(2 * M_PI * (w->freq_hz * t + w->phase_cycles)));
    case SC_WAVE_TABLE:
        return table_eval(w, t);
    case SC_WAVE_STROBE:
        for (size_t i = 0; i < w->count; i++)
            if (t >= w->flash_start_s[i] && t < w->flash_start_s[i] + w->flash_width_s[i])
                return w->high;
        return w->low;
    case SC_WAVE_SUM: {
        double s = 0;
        for (size_t i = 0; i < w->count; i++)
            s += sc_waveform_value(&w->terms[i], t);
        return s;
    }
    }
    return 0;
}

double sc_waveform_integral(const sc_waveform *w, double a, double b)
{
    if (!(b > a))
        return 0;
    switch (w->kind) {
    case SC_WAVE_DC:
        return w->level * (b - a);
    case SC_WAVE_SINE: {
        double f = w->freq_hz, p = w->phase_cycles;
        if (f == 0)
            return sc_waveform_value(w, a) * (b - a);
        double c = cos(2 * M_PI * (f * b + p)) - cos(2 * M_PI * (f * a + p));
        return w->mean * ((b - a) - w->depth * c / (2 * M_PI * f));
    }
    case SC_WAVE_SQUARE: {
        double f = w->freq_hz, p = w->phase_cycles;
        /* Relative to the start a: offsets keep the floor() arguments small and exact. */
        double ua = f * a + p, shift = floor(ua);
        double high_t = (square_high_cycles(f * b + p - shift, w->duty) -
                         square_high_cycles(ua - shift, w->duty)) / f;
        return w->low * (b - a) + (w->high - w->low) * high_t;
    }
    case SC_WAVE_MAINS: {
        double f = w->freq_hz, p = w->phase_cycles;
        /* |sin(2 pi (f t + p))| = |sin(pi v)| with v = 2 (f t + p). */
        double va = 2 * (f * a + p), shift = floor(va);
        double s = (abs_sin_integral(2 * (f * b + p) - shift) - abs_sin_integral(va - shift)) / (2 * f);
        return w->floor * (b - a) + w->amplitude * s;
    }
    case SC_WAVE_TABLE:
        return table_integral(w, a, b);
    case SC_WAVE_STROBE: {
        double on = 0;
        for (size_t i = 0; i < w->count; i++) {
            double lo = fmax(a, w->flash_start_s[i]), hi = fmin(b, w->flash_start_s[i] + w->flash_width_s[i]);
            if (hi > lo)
                on += hi - lo;
        }
        return w->low * (b - a) + (w->high - w->low) * on;
    }
    case SC_WAVE_SUM: {
        double s = 0;
        for (size_t i = 0; i < w->count; i++)
            s += sc_waveform_integral(&w->terms[i], a, b);
        return s;
    }
    }
    return 0;
}

double sc_waveform_bandwidth_hz(const sc_waveform *w)
{
    double bw = 0;
    switch (w->kind) {
    case SC_WAVE_DC:
        return 0;
    case SC_WAVE_SINE:
    case SC_WAVE_SQUARE:
        return w->freq_hz;
    case SC_WAVE_MAINS:
        return 2 * w->freq_hz; /* the flicker of rectified mains is at twice the line */
    case SC_WAVE_TABLE:
        /* The table cannot say more than its own sample spacing. */
        for (size_t i = 1; i < w->count; i++)
            bw = fmax(bw, 0.5 / (w->t_s[i] - w->t_s[i - 1]));
        return bw;
    case SC_WAVE_STROBE:
        for (size_t i = 0; i < w->count; i++)
            bw = fmax(bw, 0.5 / w->flash_width_s[i]);
        return bw;
    case SC_WAVE_SUM:
        for (size_t i = 0; i < w->count; i++)
            bw = fmax(bw, sc_waveform_bandwidth_hz(&w->terms[i]));
        return bw;
    }
    return 0;
}

/* Greatest common divisor of two frequencies, 0 when they are not commensurate within a
 * relative 1e-9 (after at most 64 Euclid steps). */
static double freq_gcd(double a, double b)
{
    double hi = fmax(a, b), lo = fmin(a, b), tol = 1e-9 * hi;
    for (int i = 0; i < 64 && lo > tol; i++) {
        double r = fmod(hi, lo);
        if (lo - r < tol)
            r = 0;
        hi = lo;
        lo = r;
    }
    return lo <= tol && hi > 1e-6 * fmax(a, b) ? hi : 0;
}

double sc_waveform_fundamental_hz(const sc_waveform *w)
{
    switch (w->kind) {
    case SC_WAVE_DC:
    case SC_WAVE_STROBE:
        return 0;
    case SC_WAVE_SINE:
        return w->depth > 0 ? w->freq_hz : 0;
    case SC_WAVE_SQUARE:
        return w->high != w->low ? w->freq_hz : 0;
    case SC_WAVE_MAINS:
        return w->amplitude > 0 ? 2 * w->freq_hz : 0;
    case SC_WAVE_TABLE:
        return w->periodic ? 1.0 / (w->t_s[w->count - 1] - w->t_s[0]) : 0;
    case SC_WAVE_SUM: {
        double g = 0;
        for (size_t i = 0; i < w->count; i++) {
            const sc_waveform *t = &w->terms[i];
            if (t->kind == SC_WAVE_DC)
                continue;
            double f = sc_waveform_fundamental_hz(t);
            if (f == 0)
                return 0;
            g = g == 0 ? f : freq_gcd(g, f);
            if (g == 0)
                return 0;
        }
        return g;
    }
    }
    return 0;
}

void sc_waveform_free(sc_waveform *w)
{
    if (!w)
        return;
    if (w->interp_state)
        gsl_interp_free((gsl_interp *)w->interp_state);
    free(w->t_s);
    free(w->values);
    free(w->flash_start_s);
    free(w->flash_width_s);
    if (w->terms) {
        for (size_t i = 0; i < w->count; i++)
            sc_waveform_free(&w->terms[i]);
        free(w->terms);
    }
    w->interp_state = NULL;
    w->t_s = w->values = w->flash_start_s = w->flash_width_s = NULL;
    w->terms = NULL;
}

/* ---- spectra ---- */

static double gauss_fwhm(double x, double centre, double fwhm)
{
    double sigma = fwhm / (2.0 * sqrt(2.0 * log(2.0)));
    double z = (x - centre) / sigma;
    return exp(-0.5 * z * z) / sigma;
}

double sc_light_spectrum_density(const sc_light_spectrum *s, double nm)
{
    switch (s->kind) {
    case SC_SPEC_NARROWBAND:
        return gauss_fwhm(nm, s->centre_nm, s->fwhm_nm);
    case SC_SPEC_WHITE_LED:
        /* Both Gaussians have unit area, so the ratio is the ratio of powers. */
        return gauss_fwhm(nm, s->centre_nm, s->fwhm_nm) +
               s->phosphor_ratio * gauss_fwhm(nm, s->phosphor_nm, s->phosphor_fwhm_nm);
    case SC_SPEC_TABLE:
        if (nm <= s->nm[0] || nm >= s->nm[s->count - 1])
            return 0;
        for (size_t i = 1; i < s->count; i++)
            if (nm <= s->nm[i]) {
                double u = (nm - s->nm[i - 1]) / (s->nm[i] - s->nm[i - 1]);
                return s->values[i - 1] + u * (s->values[i] - s->values[i - 1]);
            }
        return 0;
    }
    return 0;
}

void sc_light_spectrum_range(const sc_light_spectrum *s, double *lo, double *hi)
{
    double k = 4.0 / (2.0 * sqrt(2.0 * log(2.0))); /* 4 sigma in units of FWHM */
    switch (s->kind) {
    case SC_SPEC_NARROWBAND:
        *lo = s->centre_nm - k * s->fwhm_nm;
        *hi = s->centre_nm + k * s->fwhm_nm;
        break;
    case SC_SPEC_WHITE_LED:
        *lo = fmin(s->centre_nm - k * s->fwhm_nm, s->phosphor_nm - k * s->phosphor_fwhm_nm);
        *hi = fmax(s->centre_nm + k * s->fwhm_nm, s->phosphor_nm + k * s->phosphor_fwhm_nm);
        break;
    case SC_SPEC_TABLE:
        *lo = s->nm[0];
        *hi = s->nm[s->count - 1];
        break;
    }
    if (*lo < 1)
        *lo = 1;
}

double sc_light_spectrum_peak_nm(const sc_light_spectrum *s)
{
    if (s->kind != SC_SPEC_TABLE)
        return s->centre_nm;
    size_t best = 0;
    for (size_t i = 1; i < s->count; i++)
        if (s->values[i] > s->values[best])
            best = i;
    return s->nm[best];
}
