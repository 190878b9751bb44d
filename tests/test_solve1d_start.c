/* The cut of an ambiguous start (issue 12) on synthetic folded profiles: a PWM recorded
 * over nwin samples of an n-sample period, its gap (n - nwin samples, dark) where the
 * record's time wraps, blurred like a lobe and with noise. The dark runs of a low duty are
 * longer than the gap; only the true cut leaves the record one periodic signal. Expected
 * values come from the construction: the true window's lower edge, and whether the PSF
 * period's samples hold a whole number of PWM periods (then every cut is as good). */
#include <gsl/gsl_randist.h>
#include <gsl/gsl_rng.h>

#include "testutil.h"
#include "internal/solve1d_start.h"

#define N 1440     /* samples per PSF period (90 deg at 1/16 deg) */
#define NWIN 1368  /* the sweep: 85.5 deg */
#define FWHM 3.0   /* the lobe blur, samples */
#define TRIM 4
#define NOISE 0.01 /* of the on level, per sample */

/* The folded profile of a PWM of period T samples, duty D, phase ph (samples: on for
 * [ph, ph + D T) of each period), its record starting at sample w0, blurred and noisy. */
static void make_profile(double T, double D, double ph, size_t w0, gsl_rng *rng, double *prof)
{
    double raw[N], sig = FWHM / (2.0 * sqrt(2.0 * log(2.0)));
    for (size_t j = 0; j < N; j++)
        raw[j] = 0;
    /* each record sample the light's average over its interval (16 sub-samples) */
    for (size_t k = 0; k < NWIN; k++) {
        double on = 0;
        for (int s = 0; s < 16; s++) {
            double t = (double)k + (s + 0.5) / 16.0 - ph, p = t / T - floor(t / T);
            on += p < D ? 1.0 / 16.0 : 0.0;
        }
        raw[(w0 + k) % N] = on;
    }
    for (size_t j = 0; j < N; j++) {
        double acc = 0, wsum = 0;
        for (int d = -8; d <= 8; d++) {
            double w = exp(-0.5 * d * d / (sig * sig));
            acc += w * raw[(j + N + (size_t)(d + 8) - 8) % N];
            wsum += w;
        }
        prof[j] = acc / wsum + gsl_ran_gaussian(rng, NOISE);
    }
}

/* The circular distance between a cut's lower edge and the true one (w0 - 1/2). */
static double edge_error(const sci_start_cut *c, size_t w0)
{
    double d = fmod(c->lo - ((double)w0 - 0.5) + 1.5 * N, (double)N) - 0.5 * N;
    return d;
}

int main(void)
{
    gsl_rng *rng = gsl_rng_alloc(gsl_rng_mt19937);
    gsl_rng_set(rng, 12);
    static double prof[N];
    sci_start_cut cuts[SCI_START_CUTS_MAX];
    const double f_lim = 0.8 / FWHM;
    /* 1 kHz on the 1425 rpm rig: 8.55 deg = 136.8 samples; the gap (72 samples, 0.526 of
     * a period) splices a wrong cut's record with a jump of half a period */
    const double duties[] = {0.1, 0.2, 0.5};
    const size_t starts[] = {0, 250, 500, 750, 1000, 1250};
    for (size_t di = 0; di < 3; di++)
        for (size_t si = 0; si < 6; si++) {
            double D = duties[di], ph = 0.37 * 136.8;
            size_t w0 = starts[si];
            make_profile(136.8, D, ph, w0, rng, prof);
            size_t k = sci_start_cuts(prof, NULL, N, NWIN, 0.5, 2.0, TRIM, f_lim, cuts, SCI_START_CUTS_MAX);
            /* every dark run of the record that can hold the gap, and the gap's own */
            size_t want_min = D < 0.45 ? 8 : 1;
            CHECK(k >= want_min, "duty %.1f start %zu: %zu cuts, want >= %zu", D, w0, k, want_min);
            if (k == 0)
                continue;
            double e = edge_error(&cuts[0], w0);
            CHECK(fabs(e) <= cuts[0].halfwidth + 1.0, "duty %.1f start %zu: best cut %.1f samples off (room %.1f)",
                  D, w0, e, cuts[0].halfwidth);
            if (k > 1)
                CHECK(cuts[1].residual >= 10.0 * SCI_START_CLEAR_RATIO * cuts[0].residual,
                      "duty %.1f start %zu: runner-up residual %.3g, best %.3g: not told apart", D, w0,
                      cuts[1].residual, cuts[0].residual);
            /* the comb's fundamental: the PWM's, or half of it (a comb of twice the
             * harmonics holds the same lines) */
            double m = cuts[0].f0 * 136.8;
            CHECK(fabs(m - 1.0) < 1e-3 || fabs(m - 0.5) < 0.5e-3, "duty %.1f start %zu: comb at %.5f of the PWM's "
                  "frequency", D, w0, m);
        }
    /* 144 samples: ten periods per PSF period, every cut leaves the same record */
    for (size_t si = 0; si < 3; si++) {
        size_t w0 = starts[si];
        make_profile(144.0, 0.2, 10.0, w0, rng, prof);
        size_t k = sci_start_cuts(prof, NULL, N, NWIN, 0.5, 2.0, TRIM, f_lim, cuts, SCI_START_CUTS_MAX);
        CHECK(k >= 8, "whole periods, start %zu: %zu cuts", w0, k);
        if (k > 1)
            CHECK(cuts[1].residual < SCI_START_CLEAR_RATIO * cuts[0].residual,
                  "whole periods, start %zu: runner-up %.3g vs best %.3g told apart where nothing can", w0,
                  cuts[1].residual, cuts[0].residual);
    }
    /* a steady light: no dark run but the gap, no ambiguity to resolve */
    for (size_t j = 0; j < N; j++)
        prof[j] = (j + N - 100) % N < NWIN ? 1.0 : 0.0;
    size_t k = sci_start_cuts(prof, NULL, N, NWIN, 0.5, 2.0, TRIM, f_lim, cuts, SCI_START_CUTS_MAX);
    CHECK(k == 1 && fabs(edge_error(&cuts[0], 100)) <= 1.0, "steady light: %zu cuts, edge %.2f off", k,
          k ? edge_error(&cuts[0], 100) : NAN);
    gsl_rng_free(rng);
    return test_report("test_solve1d_start");
}
