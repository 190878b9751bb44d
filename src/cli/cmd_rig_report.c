/* Temporal-resolution report of a rig sweep: text for people, JSON for programs (the
 * numbers come from spincam/rigsweep.h), and `spincam rig report SWEEP.csv`, which
 * reports any sweep CSV, finished or interrupted. */
#include "cli.h"
#include "cmd_rig_sweep.h"

#include <getopt.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <spincam/fileio.h>

sc_status sweep_report(const sc_rigsweep_record *recs, size_t n, double tolerance, FILE *text,
                       const char *json_path, sc_error *err)
{
    sc_rigsweep_row *rows = calloc(n ? n : 1, sizeof *rows);
    if (!rows)
        return sc_error_set(err, SC_ERR_NOMEM, "out of memory for the sweep report");
    size_t failed = 0;
    for (size_t i = 0; i < n; i++) {
        rows[i] = recs[i].row;
        failed += recs[i].failed != 0;
    }
    sc_rigsweep_summary sum;
    sc_rigsweep_summarize(rows, n, &sum);
    if (text) {
        fprintf(text, "temporal-resolution sweep: %zu steps (%zu measured, %zu failed), tolerance %.3g %%\n", n, n - failed,
               failed, tolerance * 100);
        /* The column names are the JSON report's keys, the numbers in its units. */
        fprintf(text, "%5s %14s %16s %16s %14s %18s %s\n", "step", "commanded_hz", "achieved_hz", "measured_hz",
                "relative_error", "amplitude_response", "within_tolerance");
        for (size_t i = 0; i < n; i++) {
            const sc_rigsweep_row *r = &rows[i];
            char achieved[32] = "-", measured[32] = "-", error[32] = "-", amplitude[32] = "-";
            if (isfinite(r->achieved_hz))
                snprintf(achieved, sizeof achieved, "%.6f", r->achieved_hz);
            if (!recs[i].failed && isnan(r->measured_hz))
                strcpy(measured, "none");
            if (!recs[i].failed && isfinite(r->measured_hz)) {
                snprintf(measured, sizeof measured, "%.6f", r->measured_hz);
                snprintf(error, sizeof error, "%+.6f", r->rel_error);
            }
            if (!recs[i].failed && isfinite(r->amplitude))
                snprintf(amplitude, sizeof amplitude, "%.4f", r->amplitude);
            fprintf(text, "%5zu %14.6f %16s %16s %14s %18s ", recs[i].step, r->commanded_hz, achieved, measured, error,
                    amplitude);
            if (recs[i].failed)
                fprintf(text, "failed: %s\n", recs[i].reason);
            else
                fprintf(text, "%s\n", r->within ? "yes" : "no");
        }
        if (isnan(sum.highest_within_hz))
            fprintf(text, "no frequency was measured within %.3g %%\n", tolerance * 100);
        else if (isnan(sum.contiguous_within_hz))
            fprintf(text, "highest frequency measured within %.3g %%: %.6f Hz (the lowest step, %.6f Hz, was not within it)\n",
                   tolerance * 100, sum.highest_within_hz, sum.lowest_hz);
        else
            fprintf(text, "highest frequency measured within %.3g %%: %.6f Hz (every step up to %.6f Hz)\n", tolerance * 100,
                   sum.highest_within_hz, sum.contiguous_within_hz);
    }
    free(rows);
    if (!json_path)
        return SC_OK;
    char *json;
    sc_status st = sc_rigsweep_report_json_records(recs, n, tolerance, &json, err);
    if (st != SC_OK) {
        sc_error_prefix(err, "%s", json_path);
        return st;
    }
    st = sc_atomic_write(json_path, json, strlen(json), err);
    free(json);
    return st;
}

static void print_report_help(void)
{
    printf("Usage: spincam rig report SWEEP.csv [--json FILE] [--plot FILE.png] [--max-memory B]\n\n"
           "The temporal-resolution report of a sweep CSV written by 'spincam rig sweep',\n"
           "finished or interrupted: per step the last line the CSV holds for it (a failed\n"
           "step that a resumed sweep measured counts as measured), then the highest\n"
           "frequency measured within the tolerance the sweep used.\n\n"
           "  --json FILE      the report as JSON (schema spincam-rig-sweep/1)\n"
           "  --plot FILE.png  measured vs achieved frequency and amplitude response\n"
           "  --max-memory B   refuse a CSV larger than this (bytes, or K/M/G suffix; default\n"
           "                   the smaller of 4G and half of RAM)\n"
           "  -h, --help       this help;  -V, --version  the version\n"
           "Exit status: 0 ok, 1 the CSV cannot be read, 2 bad usage.\n");
    cli_help_footer();
}

int rig_report_main(int argc, char **argv)
{
    static const char cmd[] = "rig report";
    static const struct option longopts[] = {{"json", required_argument, NULL, 'j'},
                                             {"plot", required_argument, NULL, 'P'},
                                             {"max-memory", required_argument, NULL, 'M'},
                                             {"help", no_argument, NULL, 'h'},
                                             {"version", no_argument, NULL, 'V'},
                                             {NULL, 0, NULL, 0}};
    const char *json = NULL, *plot = NULL;
    size_t max_memory = cli_default_max_memory();
    int c;
    opterr = 0;
    optind = 1;
    while ((c = getopt_long(argc, argv, ":hV", longopts, NULL)) != -1) {
        switch (c) {
        case 'j': json = optarg; break;
        case 'P': plot = optarg; break;
        case 'M':
            if (cli_max_memory(cmd, optarg, &max_memory))
                return EXIT_USAGE;
            break;
        case 'h': print_report_help(); return EXIT_OK;
        case 'V': return cli_version(cmd);
        case ':': return cli_usage_error(cmd, "option '%s' needs a value", argv[optind - 1]);
        default: return cli_unknown_option(cmd, argv[optind - 1], longopts);
        }
    }
    if (optind + 1 != argc)
        return cli_usage_error(cmd, optind == argc ? "give the sweep CSV" : "one sweep CSV at a time");
    const char *path = argv[optind];
    char *text = NULL;
    size_t size = 0, n = 0, complete = 0;
    sc_rigsweep_record *recs = NULL;
    sc_error err;
    /* The CSV's text is held whole while parsed: bounded by the memory limit. */
    if (sc_file_read_all(path, max_memory, &text, &size, &err) != SC_OK)
        return cli_data_error(cmd, &err);
    sc_status st = sc_rigsweep_csv_parse(text, size, path, &recs, &n, &complete, &err);
    free(text);
    if (st != SC_OK)
        return cli_data_error(cmd, &err);
    if (complete < size)
        cli_warn(cmd, "%s: its last line is unfinished (cut by a crash?): not reported", path);
    n = sc_rigsweep_records_latest(recs, n);
    double tolerance = n ? recs[0].tolerance : NAN;
    for (size_t i = 1; i < n; i++)
        if (!(fabs(recs[i].tolerance - tolerance) <= 1e-9)) {
            fprintf(stderr, "spincam %s: %s: step %zu was scored with tolerance %g %%, step %zu with %g %%: not one "
                    "sweep\n", cmd, path, recs[0].step, 100 * tolerance, recs[i].step, 100 * recs[i].tolerance);
            free(recs);
            return EXIT_DATA;
        }
    if (n == 0) {
        fprintf(stderr, "spincam %s: %s: no step recorded yet\n", cmd, path);
        free(recs);
        return EXIT_DATA;
    }
    if (!(tolerance > 0 && tolerance < 1)) {
        fprintf(stderr, "spincam %s: %s: tolerance %g %%: must be above 0 and below 100 %%\n", cmd, path,
                100 * tolerance);
        free(recs);
        return EXIT_DATA;
    }
    /* a JSON report on standard output replaces the text one there */
    st = sweep_report(recs, n, tolerance, json && sc_output_is_stdout(json) ? NULL : stdout, json, &err);
    if (st == SC_OK && plot)
        st = sweep_plot(recs, n, tolerance, plot, &err);
    free(recs);
    return st == SC_OK ? EXIT_OK : cli_data_error(cmd, &err);
}
