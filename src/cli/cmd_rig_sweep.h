/* The temporal-resolution sweep of `spincam rig sweep`: its measured rows and the
 * report made from them. */
#ifndef SPINCAM_CMD_RIG_SWEEP_H
#define SPINCAM_CMD_RIG_SWEEP_H

#include <stddef.h>
#include <spincam/error.h>

/* One sweep step. Frequencies in Hz; NaN where nothing was measured. */
typedef struct sweep_row {
    double commanded_hz;     /* what the sweep asked for */
    double achieved_hz;      /* what the rig's timer makes (its STATUS) */
    unsigned long period_cycles;
    double duty;             /* achieved duty */
    double measured_hz;      /* the flicker analysis' fundamental (NaN: no flicker found) */
    double percent_flicker;  /* measured modulation, % */
    double amplitude;        /* percent_flicker relative to the lowest-frequency step */
    double rel_error;        /* measured / achieved - 1 */
    int within;              /* |rel_error| <= tolerance */
} sweep_row;

/* Highest achieved frequency measured within tolerance (NaN if none), and the highest
 * below which every step was within tolerance. */
void sweep_summary(const sweep_row *rows, size_t n, double *highest_ok, double *contiguous_ok);
/* Text report on stdout; JSON report written atomically to json_path (if not NULL). */
sc_status sweep_report(const sweep_row *rows, size_t n, double tolerance, const char *json_path, sc_error *err);
/* PNG of measured vs commanded frequency and amplitude response; SC_ERR_UNSUPPORTED
 * without cairo. */
sc_status sweep_plot(const sweep_row *rows, size_t n, double tolerance, const char *png_path, sc_error *err);

#endif
