/* The temporal-resolution sweep of `spincam rig sweep`: printing and plotting the rows
 * and report that spincam/rigsweep.h computes. */
#ifndef SPINCAM_CMD_RIG_SWEEP_H
#define SPINCAM_CMD_RIG_SWEEP_H

#include <stddef.h>
#include <spincam/error.h>
#include <spincam/rigsweep.h>

/* Text report on stdout (unless print_table is 0: another output is on stdout); JSON
 * report written to json_path (if not NULL; "-" is stdout, see spincam/fileio.h). */
sc_status sweep_report(const sc_rigsweep_row *rows, size_t n, double tolerance, int print_table,
                       const char *json_path, sc_error *err);
/* PNG of measured vs commanded frequency and amplitude response; SC_ERR_UNSUPPORTED
 * without cairo. */
sc_status sweep_plot(const sc_rigsweep_row *rows, size_t n, double tolerance, const char *png_path, sc_error *err);

#endif
