/* One frame through the analyser: choose the sources, give each the kernel of its colour,
 * recover its signal, count its clipped lobe pixels, analyse it, and calibrate the frame's
 * time base on a reference source. */
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <spincam/analyser.h>

#include "internal/analyser_internal.h"
#include "internal/other_light.h"

/* A source farther than this from every calibrated lamp is a lamp the calibration did not
 * hold (sc_source_options' default re-centroiding radius). */
#define OTHER_LAMP_PX 6.0
/* A lobe radius within this fraction of the calibrated one is the same colour: the
 * kernel is used as it is. */
#define SAME_COLOUR_RADIUS 0.03
/* The reference source is the analysed source nearest the given position, within this. */
#define REFERENCE_NEAR_PX 5

void sc_frame_reports_free(sc_frame_reports *fr)
{
    for (size_t i = 0; i < fr->count; i++)
        sc_flicker_report_free(&fr->reports[i]);
    free(fr->reports);
    free(fr->source);
    free(fr->failures);
    sc_notes_free(&fr->notes);
    memset(fr, 0, sizeof *fr);
}

static void drop_reports(sc_frame_reports *fr)
{
    for (size_t i = 0; i < fr->count; i++)
        sc_flicker_report_free(&fr->reports[i]);
    fr->count = 0;
}

static sc_status add_failure(sc_frame_reports *fr, size_t source, sc_point at, const sc_error *why,
                             sc_error *err)
{
    sc_source_failure *f = realloc(fr->failures, (fr->failure_count + 1) * sizeof *f);
    if (!f)
        return sc_error_set(err, SC_ERR_NOMEM, "out of memory for the reports");
    fr->failures = f;
    f[fr->failure_count++] = (sc_source_failure){source, at.x, at.y, *why};
    return SC_OK;
}

/* The sources to analyse: the options' own, or those the frame shows. */
static sc_status choose_sources(const sc_analyser *an, const sc_image *frame, const char *name,
                                sc_point **points, size_t *count, sc_frame_reports *fr, sc_error *err)
{
    *points = NULL;
    *count = an->opts.source_count;
    if (*count)
        return SC_OK;
    sc_source_options so;
    sc_source_options_init(&so);
    so.frame_only = an->opts.find_sources;
    sc_notes notes = {0};
    sc_status st = sc_sources_select(frame, an->cal, &so, points, count, &notes, err);
    for (size_t i = 0; i < notes.count; i++)
        if (sc_notes_add(&fr->notes, "%s: %s", name, notes.items[i]) && !st)
            st = sc_error_set(err, SC_ERR_NOMEM, "out of memory");
    sc_notes_free(&notes);
    if (st) {
        free(*points);
        *points = NULL;
        sc_error_prefix(err, "%s", name);
    }
    return st;
}

/* The sources given by hand (pts, count) and the others the frame shows: the light a given
 * source's recovery masks and the arcs the frame's start angle is agreed on are the
 * frame's, not only the ones chosen for analysis. With --source 1250,330 alone in
 * multi-red-near-green nothing was masked and the green lamp's saturated DC spot on the
 * blue lamp's lobe ray counted as 37 clipped lobe pixels (levels refused), where the
 * frame's run read the same lamp. A frame whose sources cannot be found keeps pts alone
 * (*all NULL). */
static sc_status frame_sources_with(const sc_analyser *an, const sc_image *frame, const sc_point *pts,
                                    size_t count, sc_point **all, size_t *n_all, sc_error *err)
{
    *all = NULL;
    *n_all = count;
    sc_source_options so;
    sc_source_options_init(&so);
    so.frame_only = an->opts.find_sources;
    sc_point *found = NULL;
    size_t nf = 0;
    sc_error ignored;
    if (sc_sources_select(frame, an->cal, &so, &found, &nf, NULL, &ignored) || !nf) {
        free(found);
        return SC_OK;
    }
    sc_point *u = malloc((count + nf) * sizeof *u);
    if (!u) {
        free(found);
        return sc_error_set(err, SC_ERR_NOMEM, "out of memory");
    }
    memcpy(u, pts, count * sizeof *u);
    size_t n = count;
    for (size_t k = 0; k < nf; k++) {
        int given = 0;
        for (size_t i = 0; i < count && !given; i++)
            given = sci_is_self(an->cal, pts[i].x, pts[i].y, found[k].x, found[k].y);
        if (!given)
            u[n++] = found[k];
    }
    free(found);
    *all = u;
    *n_all = n;
    return SC_OK;
}

/* A lamp the calibration did not hold may be of another colour: its kernel is stretched
 * to the lobe radius the frame shows (before any consistency check of that radius), or,
 * when that cannot be measured, the source is refused. *scale is 1 when the calibration
 * is used as it is; otherwise *one (holding *scaled) is the calibration to use. */
static sc_status kernel_for_colour(const sc_image *frame, const sc_calibration *cal, sc_point at,
                                   const char *name, sc_psf *scaled, sc_calibration *one, double *scale,
                                   sc_error *err)
{
    const sc_psf *cp = sc_calibration_for(cal, at.x, at.y);
    memset(scaled, 0, sizeof *scaled);
    *one = *cal;
    *scale = 1.0;
    if (hypot(cp->x - at.x, cp->y - at.y) <= OTHER_LAMP_PX)
        return SC_OK;
    double rf = 0, rc = 0;
    int nm = 0;
    for (size_t k = 0; k < cp->lobe_count && k < SC_PSF_MAX_LOBES; k++)
        if (cp->lobe_measured[k]) {
            rc += cp->lobe_radius_px[k];
            nm++;
        }
    rc = nm ? rc / nm : 0;
    if (sc_psf_frame_lobe_radius(frame, at.x, at.y, cp, &rf, err) || !(rf > 0) || !(rc > 0))
        return sc_error_set(err, SC_ERR_NODATA, "%s: source at (%.1f, %.1f): the calibration holds no lamp "
                            "there (nearest at (%.1f, %.1f)) and the frame shows no lobe ring to scale its "
                            "kernel to (its colour may differ)", name, at.x, at.y, cp->x, cp->y);
    if (fabs(rf / rc - 1.0) <= SAME_COLOUR_RADIUS)
        return SC_OK;
    sc_status st = sc_psf_scaled(cp, rf / rc, scaled, err);
    if (st)
        return st;
    *scale = rf / rc;
    one->count = 1;
    one->psfs = scaled;
    return SC_OK;
}

/* Recovers and analyses source i of pts; a failure of that source alone is *why
 * (returned as SC_OK with *failed set), anything else an error. */
static sc_status analyse_source(sc_analyser *an, analyser_slot *slot, const sc_image *frame,
                                const char *name, const sc_point *pts, size_t i, const sc_point *all,
                                size_t n_all, double clip,
                                const double *frame_start, sc_flicker_report *report, int *failed,
                                sc_error *why)
{
    const sc_calibration *cal = an->cal;
    sc_recover_options ro = an->recover;
    ro.others = all;
    ro.n_others = n_all;
    if (frame_start) {
        ro.frame_start_given = 1;
        ro.frame_start_deg = *frame_start;
    }
    sc_psf scaled;
    sc_calibration one;
    double scale;
    *failed = 1;
    if (kernel_for_colour(frame, cal, pts[i], name, &scaled, &one, &scale, why))
        return SC_OK;
    sc_signal sig;
    memset(&sig, 0, sizeof sig);
    const sc_psf *cp = sc_calibration_for(cal, pts[i].x, pts[i].y);
    /* The kernel rows are kept for the calibration's own kernels; a kernel stretched to
     * another colour is this frame's only. */
    sc_status rst = sci_recover_signal_cached(frame, scale != 1.0 ? &one : cal, pts[i].x, pts[i].y,
                                              &an->opts.rotation, &ro, scale != 1.0 ? NULL : &slot->kernels,
                                              &sig, why);
    if (!rst && scale != 1.0)
        sc_notes_add(&sig.notes, "the calibration's lamp at (%.1f, %.1f) has another colour: its kernel was "
                     "scaled radially by %.4f to the lobe radius the frame shows (%.1f px)", cp->x, cp->y,
                     scale, scale * cp->lobe_radius_px[0]);
    if (rst) {
        sc_image_free(&scaled.kernel);
        sc_error_prefix(why, "%s: source at (%.1f, %.1f)", name, pts[i].x, pts[i].y);
        return SC_OK;
    }
    sc_flicker_options fo = an->flicker;
    fo.saturated_pixels = analyser_saturated_lobe_pixels(frame, clip, cal, sig.x, sig.y, all, n_all);
    sc_status st = sc_flicker_analyze(slot->ctx, &sig, sc_method_name(ro.method), &fo, report, why);
    sc_signal_free(&sig);
    if (!st) {
        sci_start_spread_in in = {slot->ctx, frame, scale != 1.0 ? &one : cal, pts[i], &an->opts.rotation, &ro,
                                  scale != 1.0 ? NULL : &slot->kernels, &fo, sc_method_name(ro.method)};
        sci_analyser_start_spread(&in, report);
    }
    sc_image_free(&scaled.kernel);
    if (st) {
        sc_error_prefix(why, "%s: source at (%.1f, %.1f)", name, pts[i].x, pts[i].y);
        return SC_OK;
    }
    *failed = 0;
    return SC_OK;
}

/* Each frame has its own time base: the reference is looked for among its own sources. */
static sc_status apply_reference(const sc_analyser *an, const char *name, sc_frame_reports *fr, sc_error *err)
{
    const sc_point *ref = &an->opts.reference;
    size_t best = SIZE_MAX;
    double bd = INFINITY;
    for (size_t i = 0; i < fr->count; i++) {
        double d = hypot(fr->reports[i].x - ref->x, fr->reports[i].y - ref->y);
        if (d < bd) {
            bd = d;
            best = i;
        }
    }
    if (!(bd <= REFERENCE_NEAR_PX))
        return sc_error_set(err, SC_ERR_INVALID, "%s: --reference %.1f,%.1f: no analysed source within "
                            "%d px (nearest at %.1f px)", name, ref->x, ref->y, REFERENCE_NEAR_PX, bd);
    sc_status st = sc_flicker_reference(fr->reports, fr->count, best, an->opts.reference_hz, err);
    if (st)
        sc_error_prefix(err, "%s: --reference", name);
    return st;
}

/* The grating is shared: one start angle for the frame, from every source's own estimate
 * (*have 0 when there is one source, the angle is given, or no source has an arc to
 * go by). A source that cannot be estimated is left to fail in its own recovery. */
static void frame_start_angle(sc_analyser *an, const sc_image *frame, const char *name, const sc_point *pts,
                              size_t count, double *start, int *have)
{
    *have = 0;
    if (count < 2 || an->recover.start_angle_given)
        return;
    double *a = calloc(count, sizeof *a), *w = calloc(count, sizeof *w), period = 0;
    if (!a || !w) {
        free(a);
        free(w);
        return;
    }
    sc_recover_options ro = an->recover;
    ro.others = pts;
    ro.n_others = count;
    for (size_t i = 0; i < count; i++) {
        sc_psf scaled;
        sc_calibration one;
        double scale;
        sc_error why;
        if (kernel_for_colour(frame, an->cal, pts[i], name, &scaled, &one, &scale, &why))
            continue;
        const sc_calibration *use = scale != 1.0 ? &one : an->cal;
        if (sc_estimate_start_angle(frame, use, pts[i].x, pts[i].y, &an->opts.rotation, &ro, &a[i], &w[i], &why))
            w[i] = 0;
        period = sc_calibration_for(use, pts[i].x, pts[i].y)->period_deg;
        sc_image_free(&scaled.kernel);
    }
    *have = period > 0 && sc_start_angle_combine(a, w, count, period, SC_START_ANGLE_AGREE_DEG, start) == 0;
    free(a);
    free(w);
}

/* pts (count) are analysed; all (n_all) are the frame's sources, whose light is masked and
 * whose arcs give the frame's start angle, whichever of them are analysed. */
static sc_status run_sources(sc_analyser *an, analyser_slot *slot, const sc_image *frame, const char *name,
                             const sc_point *pts, size_t count, const sc_point *all, size_t n_all,
                             sc_frame_reports *fr, sc_error *err)
{
    double start = 0;
    int have_start = 0;
    frame_start_angle(an, frame, name, all, n_all, &start, &have_start);
    fr->reports = count ? calloc(count, sizeof *fr->reports) : NULL;
    fr->source = count ? calloc(count, sizeof *fr->source) : NULL;
    if (count && (!fr->reports || !fr->source))
        return sc_error_set(err, SC_ERR_NOMEM, "out of memory for the reports");
    double clip = analyser_saturation_level(frame);
    for (size_t i = 0; i < count; i++) {
        sc_error why;
        int failed;
        sc_status st = analyse_source(an, slot, frame, name, pts, i, all, n_all, clip, have_start ? &start : NULL,
                                      &fr->reports[fr->count], &failed, &why);
        if (st)
            return st;
        if (failed) {
            if ((st = add_failure(fr, i, pts[i], &why, err)))
                return st;
            continue;
        }
        fr->source[fr->count++] = i;
    }
    return SC_OK;
}

sc_status sc_analyser_run(sc_analyser *an, const sc_image *frame, const char *name, sc_frame_reports *out,
                          sc_error *err)
{
    memset(out, 0, sizeof *out);
    if (!an || !frame || !frame->data)
        return sc_error_set(err, SC_ERR_INVALID, "no analyser or no frame");
    if (!name)
        name = "frame";
    sc_point *found;
    size_t count;
    sc_status st = choose_sources(an, frame, name, &found, &count, out, err);
    if (st)
        return st;
    analyser_slot *slot;
    if ((st = analyser_slot_take(an, &slot, err))) {
        free(found);
        return st;
    }
    const sc_point *pts = found ? found : an->sources;
    sc_point *all = NULL;
    size_t n_all = count;
    if (!found && (st = frame_sources_with(an, frame, pts, count, &all, &n_all, err))) {
        analyser_slot_give(an, slot);
        return st;
    }
    st = run_sources(an, slot, frame, name, pts, count, all ? all : pts, n_all, out, err);
    analyser_slot_give(an, slot);
    free(all);
    free(found);
    if (!st && an->opts.reference_given && out->count)
        st = apply_reference(an, name, out, err);
    if (st)
        drop_reports(out);
    return st;
}
