/* The series CSV (--series) of signals, impulse responses and spectra ("frame,source,series,index,x,y"),
 * written atomically: signal rows are (t_s, value), impulse rows (time offset s, weight),
 * spectrum rows (frequency Hz, amplitude relative to the mean). */
#include <spincam/report.h>
#include <spincam/fileio.h>

#include <string.h>

/* Frame names are quoted, with embedded quotes doubled (RFC 4180). */
static void quoted(FILE *fp, const char *s)
{
    fputc('"', fp);
    for (; s && *s; s++) {
        if (*s == '"')
            fputc('"', fp);
        fputc(*s, fp);
    }
    fputc('"', fp);
}

sc_status sc_report_write_series(const char *path, const sc_report_entry *entries, size_t n,
                              sc_error *err)
{
    sc_atomic_file af;
    sc_status st = sc_atomic_begin(&af, path, SC_OUTPUT_TEXT, err);
    if (st != SC_OK)
        return st;
    FILE *fp = af.fp;
    fprintf(fp, "frame,source,series,index,x,y\n");
    for (size_t e = 0; e < n; e++) {
        const sc_flicker_report *r = entries[e].report;
        for (size_t i = 0; i < r->samples; i++) {
            quoted(fp, entries[e].frame);
            fprintf(fp, ",%zu,signal,%zu,%.10g,%.10g\n", entries[e].source, i, r->t_s[i], r->value[i]);
        }
        for (size_t k = 0; k < r->impulse_n; k++) {
            quoted(fp, entries[e].frame);
            fprintf(fp, ",%zu,impulse,%zu,%.10g,%.10g\n", entries[e].source, k,
                    ((double)k - (double)(r->impulse_n / 2)) / r->sample_rate_hz, r->impulse[k]);
        }
        for (size_t k = 0; k < r->spectrum_bins; k++) {
            quoted(fp, entries[e].frame);
            fprintf(fp, ",%zu,spectrum,%zu,%.10g,%.10g\n", entries[e].source, k,
                    (double)k * r->spectrum_bin_hz, r->spectrum_relative[k]);
        }
    }
    if (ferror(fp)) {
        sc_atomic_abort(&af);
        return sc_error_set(err, SC_ERR_IO, "%s: write failed", path);
    }
    return sc_atomic_commit(&af, err);
}
