/* Temporal-resolution report of a rig sweep: text for people, JSON for programs (the
 * numbers come from spincam/rigsweep.h). */
#include "cmd_rig_sweep.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <spincam/fileio.h>

static void print_report(const sc_rigsweep_row *rows, size_t n, double tolerance)
{
    sc_rigsweep_summary sum;
    sc_rigsweep_summarize(rows, n, &sum);
    printf("temporal-resolution sweep: %zu steps, tolerance %.3g %%\n", n, tolerance * 100);
    printf("%14s %16s %16s %10s %10s %s\n", "commanded_hz", "achieved_hz", "measured_hz", "error_%", "amplitude",
           "ok");
    for (size_t i = 0; i < n; i++) {
        const sc_rigsweep_row *r = &rows[i];
        if (isnan(r->measured_hz))
            printf("%14.6f %16.6f %16s %10s %10s %s\n", r->commanded_hz, r->achieved_hz, "none", "-", "-", "no");
        else if (isnan(r->amplitude))
            printf("%14.6f %16.6f %16.6f %10.4f %10s %s\n", r->commanded_hz, r->achieved_hz, r->measured_hz,
                   r->rel_error * 100, "-", r->within ? "yes" : "no");
        else
            printf("%14.6f %16.6f %16.6f %10.4f %10.4f %s\n", r->commanded_hz, r->achieved_hz, r->measured_hz,
                   r->rel_error * 100, r->amplitude, r->within ? "yes" : "no");
    }
    if (isnan(sum.highest_within_hz))
        printf("no frequency was measured within %.3g %%\n", tolerance * 100);
    else
        printf("highest frequency measured within %.3g %%: %.6f Hz (every step up to %.6f Hz)\n", tolerance * 100,
               sum.highest_within_hz, sum.contiguous_within_hz);
}

sc_status sweep_report(const sc_rigsweep_row *rows, size_t n, double tolerance, int print_table,
                       const char *json_path, sc_error *err)
{
    if (print_table)
        print_report(rows, n, tolerance);
    if (!json_path)
        return SC_OK;
    char *text;
    sc_status st = sc_rigsweep_report_json(rows, n, tolerance, &text, err);
    if (st != SC_OK) {
        sc_error_prefix(err, "%s", json_path);
        return st;
    }
    st = sc_atomic_write(json_path, text, strlen(text), err);
    free(text);
    return st;
}
