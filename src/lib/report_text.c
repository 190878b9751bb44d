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
    if (!r) {
        fprintf(fp, "%s, source %zu at (%.2f, %.2f)\n  %-30s %s\n", e->frame ? e->frame : "signal", e->source,
                e->x, e->y, "refused", e->refused ? e->refused : "");
        return ferror(fp) ? sc_error_set(err, SC_ERR_IO, "cannot write the report") : SC_OK;
    }
    const sc_fundamental *f = &r->fundamental;
    fprintf(fp, "%s, source %zu at (%.2f, %.2f)\n", e->frame ? e->frame : "signal", e->source, r->x, r->y);
    fprintf(fp, "  %-30s %.6g S/s\n", "sample rate", r->sample_rate_hz);
    fprintf(fp, "  %-30s %.6g ms (%zu samples, sweep %.2f deg)", "exposure", r->exposure_s * 1e3,
            r->samples, r->sweep_deg);
    if (e->exposure_origin && strcmp(e->exposure_origin, SC_ORIGIN_OPTION))
        fprintf(fp, ", from the %s", !strcmp(e->exposure_origin, SC_ORIGIN_EXIF) ? "frame's EXIF ExposureTime"
                                     : !strcmp(e->exposure_origin, SC_ORIGIN_CALIBRATION) ? "calibration"
                                     : e->exposure_origin);
    fputc('\n', fp);
    fprintf(fp, "  %-30s %.6g Hz (fs/2 = %.6g Hz; amplitudes within %.0f %% below it)\n",
            "resolvable limit", r->resolvable_hz, 0.5 * r->sample_rate_hz,
            100 * r->resolvable_tolerance);
    if (r->verdict && !strcmp(r->verdict, SC_VERDICT_ABOVE_LIMIT))
        fprintf(fp, "  %-30s %s\n", "verdict", r->verdict);
    fprintf(fp, "  %-30s %.6g / %.6g / %.6g\n", "min / mean / max", r->min, r->mean, r->max);
    if (!r->flicker_detected && r->unresolved_flicker) {
        fprintf(fp, "  %-30s not resolved: faster than the resolvable limit (see the notes)\n", "fundamental");
    } else if (!r->flicker_detected && r->above_limit) {
        fprintf(fp, "  %-30s n/a: flicker above the resolvable limit (see the notes)\n", "fundamental");
    } else if (!r->flicker_detected) {
        fprintf(fp, "  %-30s no flicker: nothing rises above the noise\n", "fundamental");
    } else {
        const char *tb = r->timebase_reference ? "reference" : "time base";
        fprintf(fp, "  %-30s %.6f Hz +- %.2g Hz (1 sigma: noise %.2g, %s %.2g; larger: %s)\n",
                "fundamental", f->frequency_hz, r->sigma_total_hz, r->sigma_noise_hz, tb,
                r->sigma_timebase_hz, r->sigma_noise_hz >= r->sigma_timebase_hz ? "noise" : tb);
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

static void cell(FILE *fp, const sc_metric *m, int width, int digits)
{
    if (m->available)
        fprintf(fp, "%*.*f", width, digits, m->value);
    else
        fprintf(fp, "%*s", width, "n/a");
}

sc_status sc_report_summary(FILE *fp, const sc_report_entry *entries, size_t n, sc_error *err)
{
    /* The column names are the JSON keys (and the --csv metrics table's header). */
    fprintf(fp, "%-24s %6s %9s %9s %14s %15s %13s  %s\n", "frame", "source", "x", "y", "fundamental_hz",
            "percent_flicker", "flicker_index", "ieee1789");
    for (size_t i = 0; i < n; i++) {
        const sc_flicker_report *r = entries[i].report;
        if (!r) {
            fprintf(fp, "%-24s %6zu %9.2f %9.2f %14s %15s %13s  %s\n", entries[i].frame ? entries[i].frame : "-",
                    entries[i].source, entries[i].x, entries[i].y, "refused", "n/a", "n/a", "n/a");
            continue;
        }
        fprintf(fp, "%-24s %6zu %9.2f %9.2f ", entries[i].frame ? entries[i].frame : "-", entries[i].source,
                r->x, r->y);
        if (r->flicker_detected)
            fprintf(fp, "%14.4f ", r->fundamental.frequency_hz);
        else
            fprintf(fp, "%14s ", r->unresolved_flicker ? "unresolved" : "no flicker");
        cell(fp, &r->percent_flicker, 15, 3);
        fputc(' ', fp);
        cell(fp, &r->flicker_index, 13, 4);
        fprintf(fp, "  %s\n", sc_ieee1789_name(r->ieee1789.verdict));
    }
    if (ferror(fp))
        return sc_error_set(err, SC_ERR_IO, "cannot write the summary");
    return SC_OK;
}

sc_status sc_report_text_run(FILE *fp, const sc_report_run *run, sc_error *err)
{
    fprintf(fp, "spincam %s %s, %s\n", run->command ? run->command : "", run->version ? run->version : "",
            run->timestamp_utc);
    fprintf(fp, "  %-30s %.6g rpm (%s), %s (%s), exposure %.6g ms (%s)\n", "rig", run->rpm, run->rpm_origin,
            run->direction < 0 ? "cw" : "ccw", run->direction_origin, run->exposure_s * 1e3,
            run->exposure_origin);
    if (run->calibration_file)
        fprintf(fp, "  %-30s %s (%s, sha256 %.16s...)\n", "calibration", run->calibration_file,
                run->calibration_kind ? run->calibration_kind : "", run->calibration_sha256);
    fputc('\n', fp);
    if (ferror(fp))
        return sc_error_set(err, SC_ERR_IO, "cannot write the report");
    return SC_OK;
}
