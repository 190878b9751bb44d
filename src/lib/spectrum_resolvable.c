/* The resolvable frequency limit from the temporal impulse response and the noise. */
/* M_PI and M_LN2 are X/Open. */
#define _XOPEN_SOURCE 700
#include <spincam/spectrum.h>

#include <math.h>

double sc_spectrum_transfer(const double *impulse, size_t impulse_n, double fs, double f_hz)
{
    if (!impulse || impulse_n == 0)
        return 1.0;
    double re = 0, im = 0, sum = 0;
    double step = 2.0 * M_PI * f_hz / fs;
    for (size_t k = 0; k < impulse_n; k++) {
        re += impulse[k] * cos(step * (double)k);
        im -= impulse[k] * sin(step * (double)k);
        sum += impulse[k];
    }
    return sum != 0 ? hypot(re, im) / fabs(sum) : 0.0;
}

/* A full-depth component at f carries amplitude mean * |H(f)| after the blur. It passes
 * while that stays >= factor * noise amplitude and |H| >= SC_SPECTRUM_MIN_TRANSFER. The
 * limit is the first failure on a fine grid from 0 up (so every frequency below it
 * passes), refined by linear interpolation of the margin between grid points. */
sc_status sc_spectrum_resolvable(const double *impulse, size_t impulse_n, double fs, double mean,
                                 double noise_amplitude, double factor, double *limit_hz,
                                 sc_error *err)
{
    enum { GRID = 2048 };
    if (!(fs > 0) || !isfinite(fs))
        return sc_error_set(err, SC_ERR_INVALID, "sample rate must be positive and finite");
    double nyquist = 0.5 * fs;
    double need = noise_amplitude > 0 && mean > 0 ? factor * noise_amplitude / mean : 0;
    if (need < SC_SPECTRUM_MIN_TRANSFER)
        need = SC_SPECTRUM_MIN_TRANSFER;
    if (need >= 1.0) {
        *limit_hz = 0;
        return SC_OK; /* even an unblurred full-depth component would be lost */
    }
    double prev_f = 0, prev_margin = 1.0 - need;
    for (int i = 1; i <= GRID; i++) {
        double f = nyquist * i / GRID;
        double margin = sc_spectrum_transfer(impulse, impulse_n, fs, f) - need;
        if (margin < 0) {
            double u = prev_margin / (prev_margin - margin);
            *limit_hz = prev_f + u * (f - prev_f);
            return SC_OK;
        }
        prev_f = f;
        prev_margin = margin;
    }
    *limit_hz = nyquist;
    return SC_OK;
}
