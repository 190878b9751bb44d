/* An unfound start angle (issue 12): the analysis repeated at every cut the record's
 * periodicity could not tell from the one used, and how far the frequency and the levels
 * differ across them, in the report and in a note. */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "internal/analyser_internal.h"
#include "internal/flicker_internal.h"

typedef struct spread {
    double lo[4], hi[4]; /* fundamental, percent flicker, flicker index, SVM */
} spread;

static void spread_add(spread *s, const sc_flicker_report *r)
{
    double v[4] = {r->fundamental.frequency_hz, r->percent_flicker.available ? r->percent_flicker.value : NAN,
                   r->flicker_index.available ? r->flicker_index.value : NAN,
                   r->svm.available ? r->svm.value : NAN};
    for (int k = 0; k < 4; k++)
        if (isfinite(v[k])) {
            s->lo[k] = fmin(s->lo[k], v[k]);
            s->hi[k] = fmax(s->hi[k], v[k]);
        }
}

static double spread_of(const spread *s, int k)
{
    return s->hi[k] >= s->lo[k] ? s->hi[k] - s->lo[k] : NAN;
}

/* "a, b and c deg" of the cuts' start angles, the one used first. */
static void cut_list(const sc_flicker_report *r, char *buf, size_t size)
{
    const sc_start_cuts *c = &r->start_search;
    size_t used = (size_t)snprintf(buf, size, "%.2f", r->start_angle_deg);
    for (size_t i = 0; i < c->alternatives && used < size; i++)
        used += (size_t)snprintf(buf + used, size - used, "%s%.2f", i + 1 == c->alternatives ? " and " : ", ",
                                 c->alternative_deg[i]);
}

/* "the fundamental differs by ..., percent flicker by ..." over the quantities some cut
 * measured (a report never prints NaN: one no cut gave is left out). */
static void spread_text(const spread *s, double f, char *buf, size_t size)
{
    static const char *const what[4] = {"the fundamental", "percent flicker", "flicker index", "SVM"};
    size_t used = 0;
    buf[0] = 0;
    for (int k = 0; k < 4 && used < size; k++) {
        double d = spread_of(s, k);
        if (!isfinite(d))
            continue;
        const char *sep = used ? ", " : "";
        if (k == 0 && isfinite(f) && f > 0)
            used += (size_t)snprintf(buf + used, size - used, "%s%s differs by %.3g Hz (%.2g %%)", sep, what[k], d,
                                     100.0 * d / f);
        else if (k == 0)
            used += (size_t)snprintf(buf + used, size - used, "%s%s differs by %.3g Hz", sep, what[k], d);
        else
            used += (size_t)snprintf(buf + used, size - used, "%s%s%s %.4g%s", sep, what[k],
                                     used ? " by" : " differs by", d, k == 1 ? " points" : "");
    }
    if (!used)
        snprintf(buf, size, "no cut gave a fundamental or a level to compare");
}

void sci_analyser_start_spread(const sci_start_spread_in *in, sc_flicker_report *report)
{
    sc_start_cuts *c = &report->start_search;
    if (!c->cuts || c->found || in->recover->start_angle_given)
        return;
    spread s;
    for (int k = 0; k < 4; k++) {
        s.lo[k] = INFINITY;
        s.hi[k] = -INFINITY;
    }
    spread_add(&s, report);
    size_t measured = 1;
    for (size_t i = 0; i < c->alternatives; i++) {
        sc_rotation rot = *in->rotation;
        rot.start_angle_deg = c->alternative_deg[i];
        sc_recover_options ro = *in->recover;
        ro.start_angle_given = 1;
        ro.frame_start_given = 0;
        sc_signal sig;
        sc_flicker_report alt;
        sc_error why;
        memset(&sig, 0, sizeof sig);
        if (sci_recover_signal_cached(in->frame, in->cal, in->at.x, in->at.y, &rot, &ro, in->kernels, &sig, &why))
            continue;
        /* the limit is the recovery's, not the cut's: the report's, not probed again */
        double limit = report->resolvable_basis && !strcmp(report->resolvable_basis, "probed recovery")
                           ? report->resolvable_hz
                           : -1.0;
        if (sci_flicker_analyze_at_limit(in->ctx, &sig, in->method, in->flicker, limit, &alt, &why) == SC_OK) {
            spread_add(&s, &alt);
            measured++;
            sc_flicker_report_free(&alt);
        }
        sc_signal_free(&sig);
    }
    c->spread_fundamental_hz = spread_of(&s, 0);
    c->spread_percent_flicker = spread_of(&s, 1);
    c->spread_flicker_index = spread_of(&s, 2);
    c->spread_svm = spread_of(&s, 3);
    char cuts[160], diff[256];
    cut_list(report, cuts, sizeof cuts);
    spread_text(&s, report->fundamental.frequency_hz, diff, sizeof diff);
    sc_notes_add(&report->notes,
                 "the start angle could not be found: the cuts starting at %s deg leave records as "
                 "periodic as each other; across the %zu analysed %s: the frequency and levels may be off by "
                 "that much; give --start-angle",
                 cuts, measured, diff);
}
