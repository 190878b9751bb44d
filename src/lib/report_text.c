/* The text report of a source and the summary table of several. */
#include <spincam/report.h>

#include <math.h>
#include <string.h>

static void metric_line(FILE *fp, const char *name, const sc_metric *m, int digits,
                        double scale, const char *unit)
{
    fprintf(fp, "  %-30s ", name);
    if (m->available) {
        fprintf(fp, "%.*f%s\n", digits, m->value * scale, unit);
    } else {
        fprintf(fp, "n/a: %s\n", m->reason);
    }
}

sc_status sc_report_text(FILE *fp, const sc_report_entry *e, sc_error *err)
{
    const sc_flicker_report *r = e->report;
    const sc_fundamental *f = &r->fundamental;
    fprintf(fp, "%s, source %zu at (%.2f, %.2f)\n", e->frame ? e->frame : "signal", e->source, r->x, r->y);
    fprintf(fp, "  %-30s %.6g S/s\n", "sample rate", r->sample_rate_hz);
    fprintf(fp, "  %-30s %.6g ms (%zu samples, sweep %.2f deg)\n", "exposure", r->exposure_s * 1e3,
            r->samples, r->sweep_deg);
    fprintf(fp, "  %-30s %.6g Hz (fs/2 = %.6g Hz)\n", "resolvable limit", r->resolvable_hz,
            0.5 * r->sample_rate_hz);
    fprintf(fp, "  %-30s %.6g / %.6g / %.6g\n", "min / mean / max", r->min, r->mean, r->max);
    if (!r->flicker_detected && r->unresolved_flicker) {
        fprintf(fp, "  %-30s not resolved: faster than the resolvable limit (see the notes)\n", "fundamental");
    } else if (!r->flicker_detected) {
        fprintf(fp, "  %-30s no flicker: nothing rises above the noise\n", "fundamental");
    } else {
        fprintf(fp, "  %-30s %.6f Hz +- %.2g Hz (1 sigma, Cramer-Rao)\n", "fundamental",
                f->frequency_hz, f->sigma_hz);
        fprintf(fp, "  %-30s %.2f (%zu whole)\n", "periods captured", r->periods, r->whole_periods);
        fprintf(fp, "  %-30s", "harmonics (amplitude/mean)");
        for (size_t h = 0; h < f->harmonic_count; h++)
            if (f->harmonics[h].significant)
                fprintf(fp, " %u: %.4g", f->harmonics[h].order, f->harmonics[h].relative_amplitude);
        fprintf(fp, "\n");
    }
    metric_line(fp, "percent flicker", &r->percent_flicker, 3, 1, " %");
    metric_line(fp, "flicker index", &r->flicker_index, 4, 1, "");
    fprintf(fp, "  %-30s %s", "IEEE 1789-2015", sc_ieee1789_name(r->ieee1789.verdict));
    if (r->ieee1789.verdict == SC_IEEE1789_NA) {
        fprintf(fp, ": %s\n", r->ieee1789.reason);
    } else {
        if (isfinite(r->ieee1789.no_effect_limit_percent))
            fprintf(fp, " (no-effect limit %.3g %%", r->ieee1789.no_effect_limit_percent);
        else
            fprintf(fp, " (no limit");
        if (isfinite(r->ieee1789.low_risk_limit_percent))
            fprintf(fp, ", low-risk limit %.3g %%", r->ieee1789.low_risk_limit_percent);
        if (isfinite(r->ieee1789.margin_percent))
            fprintf(fp, ", margin %+.3g points", r->ieee1789.margin_percent);
        if (r->ieee1789.reason[0])
            fprintf(fp, "; %s", r->ieee1789.reason);
        fprintf(fp, ")\n");
    }
    metric_line(fp, "SVM (estimate)", &r->svm, 4, 1, "");
    metric_line(fp, "PstLM", &r->pstlm, 3, 1, "");
    for (size_t b = 0; b < SC_JA10_BANDS; b++) {
        char name[64];
        snprintf(name, sizeof name, "JA10 percent flicker <%g Hz", sc_ja10_cutoff_hz[b]);
        metric_line(fp, name, &r->ja10[b], 3, 1, " %");
    }
    metric_line(fp, "duty cycle", &r->duty_cycle, 2, 100, " %");
    fprintf(fp, "  %-30s %s", "recovery", r->method ? r->method : "?");
    if (r->stop_reason)
        fprintf(fp, ", %s after %zu iterations", r->stop_reason, r->iterations);
    fprintf(fp, "\n");
    for (size_t i = 0; i < r->notes.count; i++)
        fprintf(fp, "  note: %s\n", r->notes.items[i]);
    if (ferror(fp))
        return sc_error_set(err, SC_ERR_IO, "cannot write the report");
    return SC_OK;
}

static void cell(FILE *fp, const sc_metric *m, int digits)
{
    if (m->available)
        fprintf(fp, "%9.*f", digits, m->value);
    else
        fprintf(fp, "%9s", "n/a");
}

sc_status sc_report_summary(FILE *fp, const sc_report_entry *entries, size_t n, sc_error *err)
{
    fprintf(fp, "%-24s %3s %17s %13s %9s %9s  %s\n", "frame", "src", "position", "fundamental_hz",
            "mod_pct", "fi", "ieee1789");
    for (size_t i = 0; i < n; i++) {
        const sc_flicker_report *r = entries[i].report;
        char pos[40];
        snprintf(pos, sizeof pos, "(%.1f, %.1f)", r->x, r->y);
        fprintf(fp, "%-24s %3zu %17s ", entries[i].frame ? entries[i].frame : "-", entries[i].source, pos);
        if (r->flicker_detected)
            fprintf(fp, "%14.4f ", r->fundamental.frequency_hz);
        else
            fprintf(fp, "%14s ", r->unresolved_flicker ? "unresolved" : "no flicker");
        cell(fp, &r->percent_flicker, 3);
        fputc(' ', fp);
        cell(fp, &r->flicker_index, 4);
        fprintf(fp, "  %s\n", sc_ieee1789_name(r->ieee1789.verdict));
    }
    if (ferror(fp))
        return sc_error_set(err, SC_ERR_IO, "cannot write the summary");
    return SC_OK;
}
