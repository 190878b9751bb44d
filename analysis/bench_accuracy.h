/* The analysis half of bench_accuracy, in its own file (split when spincam/scene.h and
 * spincam/spectrum.h both defined struct sc_light_spectrum; tests/headers_cxx.sh now
 * compiles every public header in one file). */
#ifndef BENCH_ACCURACY_H
#define BENCH_ACCURACY_H

#include <spincam/solve1d.h>

/* What the flicker report said about one recovered signal. */
typedef struct bench_outcome {
    int detected;             /* flicker detected */
    double frequency_hz;      /* fundamental, NaN when not detected */
    int percent_available;
    double percent_flicker;   /* NaN when not available */
} bench_outcome;

/* Creates / frees the analysis state (an FFTW plan cache). NULL on failure. */
void *bench_analysis_new(void);
void bench_analysis_free(void *state);
/* Runs sc_flicker_analyze; 0 on success, else prints the error and returns -1. */
int bench_analyse(void *state, const sc_signal *sig, double exposure_s, bench_outcome *out);

#endif
