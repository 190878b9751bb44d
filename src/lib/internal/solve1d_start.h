/* The cut of an ambiguous start (internal, issue 12).
 *
 * The folded profile of a source's lobes holds the sweep on one PSF period with a dark gap
 * of n - nwin samples where the record's time wraps. When the light is off inside the arc
 * for as long as that gap (a low-duty PWM), darkness alone does not say which dark run is
 * the gap. Only the right cut leaves the record continuous in time: any other splices it
 * with a jump of the gap's duration. So every dark run that can hold the gap is tried, and
 * the record it leaves is fitted by one periodic signal (a harmonic comb, its fundamental
 * searched); the cut whose record the comb fits best is the start. */
#ifndef SPINCAM_SOLVE1D_START_H
#define SPINCAM_SOLVE1D_START_H

#include <stddef.h>

/* The best cut is the start when the runner-up's residual is at least this many times
 * its own: a wrong cut splices the record with a jump of the gap's duration, which a
 * periodic fit cannot follow (on the 1 kHz PWM rig the runner-up leaves 400 times the
 * best's residual); cuts equally good by the physics (a period dividing the PSF period's
 * time) differ by the noise alone, some per cent (analysis/start-angle-1d.md). */
#define SCI_START_CLEAR_RATIO 2.0

/* The most candidate cuts kept (best first). */
#define SCI_START_CUTS_MAX 64

typedef struct sci_start_cut {
    double lo;        /* the window's lower edge, in samples (sample j centred at j) */
    double halfwidth; /* the gap may sit this far either side in its dark run, samples */
    double run_lo, run_hi; /* the window's lower edges that keep the gap in the run */
    int unseen;       /* the run holds bins with no sample (off the sensor or on other light):
                         its true extent is not known */
    double residual;  /* the comb fit's residual variance (per degree of freedom) */
    double relative;  /* its residual sum of squares over the record's variance sum */
    double f0;        /* the comb's fundamental, cycles per sample (0: no fit) */
} sci_start_cut;

/* The cuts of profile prof (n samples round one period, circular; count_in_bin, may be
 * NULL, the samples each bin averages, 0 where none was seen, which counts as dark) whose
 * gap of n - nwin samples fits in a run darker than level (within slack samples), each with its record's
 * periodic fit: the record is the nwin - 2 trim samples after the gap, the comb's
 * harmonics reach f_lim cycles per sample. Sorted by residual, best first; returns the
 * count (at most max), 0 when none or out of memory. */
size_t sci_start_cuts(const double *prof, const size_t *count_in_bin, size_t n, size_t nwin, double level,
                      double slack, size_t trim, double f_lim, sci_start_cut *cuts, size_t max);

#endif
