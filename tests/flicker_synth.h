/* Synthetic recovered signals for the spectrum and flicker tests: known waveforms on a
 * sample grid, optional white Gaussian noise (GSL) and a Gaussian temporal blur. */
#ifndef SPINCAM_FLICKER_SYNTH_H
#define SPINCAM_FLICKER_SYNTH_H

#include <gsl/gsl_randist.h>
#include <gsl/gsl_rng.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <spincam/solve1d.h>

typedef double (*synth_wave)(double t, const double *p);

/* 1 + p[0] sin(2 pi p[1] t + p[2]) */
static inline double wave_sine(double t, const double *p)
{
    return 1.0 + p[0] * sin(2.0 * M_PI * p[1] * t + p[2]);
}
/* p[3] + p[4] * (frac(p[1] t + p[2]) < p[0]): pulse of duty p[0] at p[1] Hz */
static inline double wave_pulse(double t, const double *p)
{
    double ph = p[1] * t + p[2];
    ph -= floor(ph);
    return p[3] + p[4] * (ph < p[0] ? 1.0 : 0.0);
}
/* |sin(2 pi p[0] t)|: full-wave rectified mains at line frequency p[0] */
static inline double wave_rectified(double t, const double *p)
{
    return fabs(sin(2.0 * M_PI * p[0] * t));
}
/* 1 + p[0] sin(2 pi p[1] t) + p[2] sin(2 pi p[3] t) */
static inline double wave_two_tones(double t, const double *p)
{
    return 1.0 + p[0] * sin(2.0 * M_PI * p[1] * t) + p[2] * sin(2.0 * M_PI * p[3] * t);
}

/* A signal of n samples at fs; sub > 1 makes each sample the mean of the wave over its
 * sample interval (sub sub-samples), as a sensor integrates light, so pulse edges are not
 * quantised to the grid; rng may be NULL (no noise). Free with synth_free. */
static inline void synth_make_sub(sc_signal *s, size_t n, double fs, synth_wave wave,
                                  const double *p, double sigma, gsl_rng *rng, int sub)
{
    memset(s, 0, sizeof *s);
    s->n = n;
    s->sample_rate_hz = fs;
    s->sweep_deg = 88.0;
    s->t_s = malloc(n * sizeof *s->t_s);
    s->value = malloc(n * sizeof *s->value);
    for (size_t i = 0; i < n; i++) {
        s->t_s[i] = (double)i / fs;
        double acc = 0;
        for (int j = 0; j < sub; j++)
            acc += wave(s->t_s[i] + (sub > 1 ? ((j + 0.5) / sub - 0.5) / fs : 0.0), p);
        s->value[i] = acc / sub + (rng && sigma > 0 ? gsl_ran_gaussian(rng, sigma) : 0.0);
    }
    s->noise_sigma = sigma;
    s->stop_reason = "closed form";
}

/* Point samples of the wave. */
static inline void synth_make(sc_signal *s, size_t n, double fs, synth_wave wave, const double *p,
                              double sigma, gsl_rng *rng)
{
    synth_make_sub(s, n, fs, wave, p, sigma, rng, 1);
}

/* Samples integrated over their interval (for pulse waves). */
static inline void synth_make_avg(sc_signal *s, size_t n, double fs, synth_wave wave,
                                  const double *p, double sigma, gsl_rng *rng)
{
    synth_make_sub(s, n, fs, wave, p, sigma, rng, 32);
}

/* Gaussian impulse of std width_samples, unit sum, peak at index impulse_n / 2. */
static inline void synth_gaussian_impulse(sc_signal *s, double width_samples)
{
    size_t half = (size_t)ceil(5 * width_samples);
    s->impulse_n = 2 * half + 1;
    s->impulse = malloc(s->impulse_n * sizeof *s->impulse);
    double sum = 0;
    for (size_t k = 0; k < s->impulse_n; k++) {
        double d = ((double)k - (double)half) / width_samples;
        s->impulse[k] = exp(-0.5 * d * d);
        sum += s->impulse[k];
    }
    for (size_t k = 0; k < s->impulse_n; k++)
        s->impulse[k] /= sum;
}

/* Blurs the samples with the impulse response (zero-phase, edges clamped). */
static inline void synth_blur(sc_signal *s)
{
    double *out = malloc(s->n * sizeof *out);
    long half = (long)(s->impulse_n / 2);
    for (long i = 0; i < (long)s->n; i++) {
        double acc = 0;
        for (long k = 0; k < (long)s->impulse_n; k++) {
            long j = i + k - half;
            j = j < 0 ? 0 : j >= (long)s->n ? (long)s->n - 1 : j;
            acc += s->impulse[k] * s->value[j];
        }
        out[i] = acc;
    }
    free(s->value);
    s->value = out;
}

static inline void synth_free(sc_signal *s)
{
    free(s->t_s);
    free(s->value);
    free(s->impulse);
    sc_notes_free(&s->notes);
    memset(s, 0, sizeof *s);
}

#endif
