/* The temporal-resolution sweep of `spincam rig sweep`: printing and plotting the rows
 * and report that spincam/rigsweep.h computes. */
#ifndef SPINCAM_CMD_RIG_SWEEP_H
#define SPINCAM_CMD_RIG_SWEEP_H

#include <stddef.h>
#include <stdio.h>
#include <spincam/error.h>
#include <spincam/rigsweep.h>

/* Text report on `text` (NULL: none) of the latest record per step
 * (sc_rigsweep_records_latest); JSON report written atomically to json_path (if not NULL). */
sc_status sweep_report(const sc_rigsweep_record *recs, size_t n, double tolerance, FILE *text,
                       const char *json_path, sc_error *err);
/* PNG of measured vs commanded frequency and amplitude response; SC_ERR_UNSUPPORTED
 * without cairo. */
sc_status sweep_plot(const sc_rigsweep_record *recs, size_t n, double tolerance, const char *png_path, sc_error *err);
/* spincam rig report SWEEP.csv [--json FILE] [--plot FILE.png] */
/* The subcommands `spincam rig sweep` and `spincam rig report` (argv[0] is theirs). */
int rig_sweep_main(int argc, char **argv);
int rig_report_main(int argc, char **argv);

#endif
