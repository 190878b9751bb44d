/* Helpers of the end-to-end accuracy tests (issue 4 item 6, issue 5 item 4): a scene file
 * goes through the library exactly as a user's capture would, scene -> frame and
 * calibration image (sc_simulate_frame / sc_simulate_calibration) -> sc_calibrate ->
 * sc_sources_find -> sc_recover_signal -> sc_flicker_analyze, and each recovered source is
 * judged against the scene's truth (sc_waveform_metrics). When a check fails,
 * acc_diagnose prints what the pipeline saw (sources found, the calibration used, start
 * angle and sweep against the truth, the analysis, notes) so the failure names its cause.
 * ACC_VERBOSE=1 prints the diagnosis of every source.
 *
 * The simulator half lives in acc1d_sim.c and the analysis half in acc1d_flicker.c:
 * spincam/scene.h and spincam/spectrum.h both define a type sc_light_spectrum, so no file can
 * include both. The inline functions below do the checks (testutil.h's counters are per
 * translation unit, so only the test's own file may CHECK). */
#ifndef SPINCAM_ACC1D_H
#define SPINCAM_ACC1D_H

#include <spincam/psf.h>
#include <spincam/rotation.h>
#include <spincam/solve1d.h>

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* ---- acc1d_sim.c ---- */
typedef struct acc_run acc_run; /* a scene with its frame, calibration and sources found */

/* What a test needs to know about the scene's setup (to check the case is the one named). */
typedef struct acc_facts {
    char name[64];                 /* scene file name */
    size_t width, height;          /* frame */
    int bit_depth, shot_noise, read_noise, quantised, any_effect;
    int continuous;                /* continuous time model */
    size_t frames_averaged;        /* calibration exposures averaged */
    double calib_lobe_peak_dn;     /* brightest noise-free calibration lobe pixel above black, DN,
                                      when the scene exposes the calibration on its lobes (else NaN) */
    double clip_dn;                /* the sensor's clip level, DN */
    size_t source_count;
    sc_rotation truth_rotation;    /* the scene's (with its drift) */
    sc_rotation user_rotation;     /* what a user states: the same without drift */
} acc_facts;

typedef struct acc_truth {
    double x, y;                   /* source position at t = 0 */
    double fundamental_hz, percent_flicker, flicker_index, duty; /* duty NaN unless square */
    double wavelength_nm;          /* the peak of its spectrum (a white LED's: its blue line) */
} acc_truth;

/* Loads tests' scene `rel_path` (relative to $top_srcdir), renders the frame (seed) and an
 * independent calibration image (seed + 1000), calibrates and finds the sources. Returns 0,
 * or -1 with msg set (*out may then be non-NULL and must be freed). */
int acc_sim_prepare(const char *rel_path, unsigned long seed, acc_run **out, char *msg, size_t msg_size);
const acc_facts *acc_sim_facts(const acc_run *r);
const sc_image *acc_sim_frame(const acc_run *r);
/* The calibration image (grating stopped, sources steady): a frame of stationary lobes. */
const sc_image *acc_sim_calibration_image(const acc_run *r);
const sc_calibration *acc_sim_calibration(const acc_run *r);
const sc_point *acc_sim_points(const acc_run *r, size_t *count);
/* The frame's source at (x, y) recovered with psf as the whole calibration, under the
 * rotation a user states (a kernel under study against the calibration's own). */
sc_status acc_sim_recover_with(const acc_run *r, const sc_psf *psf, double x, double y, sc_signal *s,
                               sc_error *err);
void acc_sim_truth(const acc_run *r, size_t index, acc_truth *t);
/* RMS of (recovered - g truth) over g times the truth's mean, g the least-squares gain;
 * the truth of a sample is the waveform's average over the sample's interval. */
double acc_sim_nrmse(const acc_run *r, size_t index, const sc_signal *s);
/* Chooses the sources again as `spincam flicker` does (frame_only 0: the calibration's,
 * re-centroided; 1: --find-sources); msg gets the first note or the error. */
int acc_sim_select_sources(acc_run *r, int frame_only, char *msg, size_t msg_size);
void acc_sim_free(acc_run *r);

/* ---- acc1d_flicker.c ---- */
#define ACC_MAX_NOTES 8
#define ACC_REASON 160
typedef struct acc_analysis {
    int detected;                  /* flicker detected */
    double f0;                     /* fundamental, Hz (NaN: none) */
    double percent, index, duty;   /* NaN when n/a, with the reason */
    char percent_reason[ACC_REASON], index_reason[ACC_REASON], duty_reason[ACC_REASON];
    const char *verdict;           /* IEEE 1789 verdict name */
    double robust_low, robust_high, min, mean, max, resolvable_hz;
    size_t note_count;
    char notes[ACC_MAX_NOTES][256];
} acc_analysis;

int acc_analyze(const sc_signal *sig, double exposure_s, acc_analysis *out, char *msg, size_t msg_size);

/* ---- checks, in the test's translation unit ---- */
#ifdef SPINCAM_TESTUTIL_H

/* One source's recovery and analysis with its truth. */
typedef struct acc_result {
    size_t source;
    acc_truth truth;
    int found;                     /* sc_sources_find gave a point within 2 px */
    double x, y;                   /* the point used (found, else the truth) */
    sc_signal signal;
    acc_analysis an;
    int recovered;                 /* sc_recover_signal succeeded (signal is set) */
    int ok;                        /* and so did the analysis (an is set) */
} acc_result;

static inline acc_run *acc_prepare(const char *rel_path, unsigned long seed)
{
    acc_run *r = NULL;
    char msg[1024];
    int rc = acc_sim_prepare(rel_path, seed, &r, msg, sizeof msg);
    CHECK(rc == 0, "%s", msg);
    if (r && !acc_sim_calibration(r)->psfs) {
        acc_sim_free(r);
        return NULL;
    }
    return r;
}

static inline int acc_verbose(void)
{
    const char *v = getenv("ACC_VERBOSE");
    return v && *v && strcmp(v, "0") != 0;
}

/* Recovers and analyses source `index` at the point sc_sources_find gave for it (at the
 * truth position when none was found within 2 px, so the recovery is still judged). */
static inline void acc_recover(const acc_run *r, size_t index, const sc_recover_options *opts, acc_result *res)
{
    const acc_facts *f = acc_sim_facts(r);
    memset(res, 0, sizeof *res);
    res->source = index;
    acc_sim_truth(r, index, &res->truth);
    res->x = res->truth.x;
    res->y = res->truth.y;
    size_t n;
    const sc_point *p = acc_sim_points(r, &n);
    double best = 2.0;
    for (size_t i = 0; i < n; i++) {
        double d = hypot(p[i].x - res->truth.x, p[i].y - res->truth.y);
        if (d <= best) {
            best = d;
            res->found = 1;
            res->x = p[i].x;
            res->y = p[i].y;
        }
    }
    CHECK(res->found, "%s: source %zu at (%.1f, %.1f) not found by sc_sources_find (%zu found)", f->name, index,
          res->truth.x, res->truth.y, n);
    sc_error err = {0};
    sc_status st = sc_recover_signal(acc_sim_frame(r), acc_sim_calibration(r), res->x, res->y, &f->user_rotation,
                                     opts, &res->signal, &err);
    CHECK(st == SC_OK, "%s: source %zu: sc_recover_signal: %s", f->name, index, err.message);
    if (st)
        return;
    char msg[512];
    int rc = acc_analyze(&res->signal, f->user_rotation.exposure_s, &res->an, msg, sizeof msg);
    res->recovered = 1;
    CHECK(rc == 0, "%s: source %zu: %s", f->name, index, msg);
    if (rc)
        return;
    res->ok = 1;
}

static inline void acc_result_free(acc_result *res)
{
    if (res->recovered)
        sc_signal_free(&res->signal);
    res->ok = res->recovered = 0;
}

/* The start-angle error modulo the PSF's rotational period (a 90-degree-periodic PSF
 * cannot tell theta0 from theta0 + 90: both give the same frame). */
static inline double acc_start_error(const acc_run *r, const acc_result *res)
{
    const sc_psf *p = sc_calibration_for(acc_sim_calibration(r), res->x, res->y);
    double period = p && p->period_deg > 0 ? p->period_deg : 360.0;
    return remainder(res->signal.start_angle_deg - acc_sim_facts(r)->truth_rotation.start_angle_deg, period);
}

/* The control run of a diagnosis: the same frame and calibration recovered with the true
 * rotation (start angle given, the motor's drift included), so a failure can be laid on the
 * start-angle / sweep estimate (the control passes) or on the recovery itself (it fails
 * too). Prints only; counts no check. */
static inline void acc_control(const acc_run *r, const acc_result *res)
{
    const acc_facts *f = acc_sim_facts(r);
    sc_recover_options o;
    sc_recover_options_init(&o);
    o.start_angle_given = 1;
    sc_signal s;
    sc_error err = {0};
    if (sc_recover_signal(acc_sim_frame(r), acc_sim_calibration(r), res->x, res->y, &f->truth_rotation, &o, &s,
                          &err)) {
        fprintf(stderr, "  control (true start angle and drift): sc_recover_signal: %s\n", err.message);
        return;
    }
    acc_analysis a;
    char msg[512];
    if (acc_analyze(&s, f->truth_rotation.exposure_s, &a, msg, sizeof msg)) {
        fprintf(stderr, "  control (true start angle and drift): %s\n", msg);
    } else {
        fprintf(stderr,
                "  control (true start angle and drift): f0 error %+.4f %%, percent flicker error %+.3f points, flicker "
                "index error %+.4f, duty error %+.2f points, waveform NRMSE %.4f\n",
                100 * (a.f0 / res->truth.fundamental_hz - 1), a.percent - res->truth.percent_flicker,
                a.index - res->truth.flicker_index, 100 * (a.duty - res->truth.duty), acc_sim_nrmse(r, res->source, &s));
    }
    if (s.n >= 2) /* a drifting motor needs a non-uniform time axis */
        fprintf(stderr, "    its time axis: first step %.6g s, last step %.6g s, 1/sample rate %.6g s\n", s.t_s[1] - s.t_s[0],
                s.t_s[s.n - 1] - s.t_s[s.n - 2], 1.0 / s.sample_rate_hz);
    sc_signal_free(&s);
}

/* What the pipeline saw for one source, to tell a solver fault from a calibration fault
 * or a setup fault. */
static inline void acc_diagnose(const acc_run *r, const acc_result *res, const char *why)
{
    const acc_facts *f = acc_sim_facts(r);
    const sc_rotation *truth = &f->truth_rotation;
    size_t n;
    const sc_point *pts = acc_sim_points(r, &n);
    fprintf(stderr, "---- diagnosis %s source %zu%s%s\n", f->name, res->source, why ? ": " : "", why ? why : "");
    fprintf(stderr, "  sources found: %zu;", n);
    for (size_t i = 0; i < n && i < 6; i++)
        fprintf(stderr, " (%.2f, %.2f)", pts[i].x, pts[i].y);
    fprintf(stderr, "\n  truth position (%.2f, %.2f), used (%.2f, %.2f)%s\n", res->truth.x, res->truth.y, res->x,
            res->y, res->found ? "" : " NOT FOUND");
    const sc_calibration *cal = acc_sim_calibration(r);
    const sc_psf *p = sc_calibration_for(cal, res->x, res->y);
    fprintf(stderr, "  calibration: %zu sources\n", cal->count);
    if (p) {
        fprintf(stderr,
                "  calibration used: DC (%.2f, %.2f)%s, %zu lobes, period %.1f deg, r %.0f..%.0f px, lobe SNR %.1f, "
                "noise %.3f DN, lobe peak ~%.1f DN, angular FWHM %.3f deg\n",
                p->x, p->y, p->dc_saturated ? " saturated" : "", p->lobe_count, p->period_deg, p->r_min_px,
                p->r_max_px, p->lobe_snr, p->noise_dn, p->lobe_snr * p->noise_dn, p->angular_fwhm_deg);
        for (size_t k = 0; k < p->lobe_count; k++)
            fprintf(stderr, "    lobe %zu: angle %.2f deg, radius %.1f px%s\n", k, p->lobe_angle_deg[k],
                    p->lobe_radius_px[k], p->lobe_measured[k] ? "" : " (inferred)");
    }
    for (size_t i = 0; i < cal->notes.count; i++)
        fprintf(stderr, "  calibration note: %s\n", cal->notes.items[i]);
    fprintf(stderr,
            "  truth: start angle %.3f deg, sweep %.3f deg, %s, drift %.4f; f0 %.3f Hz, percent flicker %.3f, flicker "
            "index %.4f, duty %.4f\n",
            truth->start_angle_deg, sc_rotation_sweep_deg(truth), truth->direction == SC_CCW ? "ccw" : "cw",
            truth->drift, res->truth.fundamental_hz, res->truth.percent_flicker, res->truth.flicker_index,
            res->truth.duty);
    if (!res->recovered) {
        fprintf(stderr, "  (no recovery)\n");
        acc_control(r, res);
        return;
    }
    const sc_signal *s = &res->signal;
    double smin = INFINITY, smax = -INFINITY;
    size_t imin = 0, imax = 0;
    for (size_t i = 0; i < s->n; i++) {
        if (s->value[i] < smin)
            smin = s->value[i], imin = i;
        if (s->value[i] > smax)
            smax = s->value[i], imax = i;
    }
    fprintf(stderr,
            "  recovery: start angle %.3f deg (%s, error %+.3f deg modulo the period), sweep %.3f deg (error %+.3f), %zu samples at "
            "%.6g S/s, usable %.3f, noise %.4g, impulse FWHM %.3g s, %s after %zu iterations\n",
            s->start_angle_deg, s->start_angle_estimated ? "estimated" : "given",
            acc_start_error(r, res), s->sweep_deg, s->sweep_deg - sc_rotation_sweep_deg(truth),
            s->n, s->sample_rate_hz, s->usable_fraction, s->noise_sigma, s->impulse_fwhm_s,
            s->stop_reason ? s->stop_reason : "?", s->iterations);
    fprintf(stderr,
            "  recovered values %.5g (sample %zu of %zu) .. %.5g (sample %zu); waveform NRMSE against the truth on the "
            "recovered time axis %.4f\n",
            smin, imin, s->n, smax, imax, acc_sim_nrmse(r, res->source, s));
    for (size_t i = 0; i < s->notes.count; i++)
        fprintf(stderr, "  recovery note: %s\n", s->notes.items[i]);
    if (!res->ok) {
        fprintf(stderr, "  (no analysis)\n");
        acc_control(r, res);
        return;
    }
    const acc_analysis *a = &res->an;
    fprintf(stderr,
            "  analysis: detected %d, f0 %.4f Hz (error %+.4f %%), percent flicker %.3f (error %+.3f points; robust "
            "low %.5g high %.5g; raw min %.5g mean %.5g max %.5g), flicker index %.4f (error %+.4f), duty %.4f "
            "(error %+.2f points), IEEE 1789 %s, resolvable %.4g Hz\n",
            a->detected, a->f0, 100 * (a->f0 / res->truth.fundamental_hz - 1), a->percent,
            a->percent - res->truth.percent_flicker, a->robust_low, a->robust_high, a->min, a->mean, a->max, a->index,
            a->index - res->truth.flicker_index, a->duty, 100 * (a->duty - res->truth.duty), a->verdict,
            a->resolvable_hz);
    if (a->percent_reason[0])
        fprintf(stderr, "    percent flicker %s\n", a->percent_reason);
    if (a->index_reason[0])
        fprintf(stderr, "    flicker index %s\n", a->index_reason);
    if (a->duty_reason[0])
        fprintf(stderr, "    duty %s\n", a->duty_reason);
    for (size_t i = 0; i < a->note_count; i++)
        fprintf(stderr, "  analysis note: %s\n", a->notes[i]);
    acc_control(r, res);
}

/* One row of the measured-errors table of analysis/accuracy-1d.md (on stdout, in the
 * test's .log): case | scene | f0 error % | percent flicker error (points) | flicker index
 * error | duty error (points) | start angle error (deg, modulo the PSF period) | extra. */
static inline void acc_table_line(const acc_run *r, const acc_result *res, const char *label, const char *extra)
{
    const acc_facts *f = acc_sim_facts(r);
    if (!res->ok) {
        printf("| %s | %s | recovery failed | | | | | |\n", label, f->name);
        return;
    }
    const acc_analysis *a = &res->an;
    printf("| %s | %s source %zu | %+.4f | %+.3f | %+.4f | %+.2f | %+.3f | %s |\n", label, f->name, res->source,
           100 * (a->f0 / res->truth.fundamental_hz - 1), a->percent - res->truth.percent_flicker,
           a->index - res->truth.flicker_index, 100 * (a->duty - res->truth.duty),
           acc_start_error(r, res), extra ? extra : "");
    fflush(stdout);
}

/* Each check returns 1 when it passed, so a test can print the diagnosis on a failure. */
static inline int acc_check_f0(const acc_run *r, const acc_result *res, double rel_tol)
{
    double fz = res->ok ? res->an.f0 : NAN, rel = fabs(fz / res->truth.fundamental_hz - 1);
    int pass = isfinite(fz) && rel <= rel_tol;
    CHECK(pass, "%s source %zu: fundamental %.4f Hz, truth %.4f Hz: error %.4f %% > %.3f %%", acc_sim_facts(r)->name,
          res->source, fz, res->truth.fundamental_hz, 100 * rel, 100 * rel_tol);
    return pass;
}

static inline int acc_check_percent(const acc_run *r, const acc_result *res, double tol_points)
{
    double pf = res->ok ? res->an.percent : NAN;
    int pass = isfinite(pf) && fabs(pf - res->truth.percent_flicker) <= tol_points;
    CHECK(pass, "%s source %zu: percent flicker %.3f, truth %.3f: off by %+.3f points (tolerance %.1f)",
          acc_sim_facts(r)->name, res->source, pf, res->truth.percent_flicker, pf - res->truth.percent_flicker,
          tol_points);
    return pass;
}

static inline int acc_check_index(const acc_run *r, const acc_result *res, double tol)
{
    double fi = res->ok ? res->an.index : NAN;
    int pass = isfinite(fi) && fabs(fi - res->truth.flicker_index) <= tol;
    CHECK(pass, "%s source %zu: flicker index %.4f, truth %.4f: off by %+.4f (tolerance %.3f)", acc_sim_facts(r)->name,
          res->source, fi, res->truth.flicker_index, fi - res->truth.flicker_index, tol);
    return pass;
}

static inline int acc_check_duty(const acc_run *r, const acc_result *res, double tol_points)
{
    double d = res->ok ? res->an.duty : NAN;
    int pass = isfinite(d) && fabs(100 * (d - res->truth.duty)) <= tol_points;
    CHECK(pass, "%s source %zu: duty %.2f %%, truth %.2f %%: off by %+.2f points (tolerance %.1f)",
          acc_sim_facts(r)->name, res->source, 100 * d, 100 * res->truth.duty, 100 * (d - res->truth.duty), tol_points);
    return pass;
}

/* The checks a fixture or rig case is judged by: the fundamental within 0.1 %, a square's
 * duty within 3 points, percent flicker within 2 points; with_index adds the flicker index
 * within 0.02 (issue 5 item 4). */
static inline int acc_check_case(const acc_run *r, const acc_result *res, int with_index)
{
    int pass = acc_check_f0(r, res, 1e-3);
    if (isfinite(res->truth.duty))
        pass &= acc_check_duty(r, res, 3.0);
    pass &= acc_check_percent(r, res, 2.0);
    if (with_index)
        pass &= acc_check_index(r, res, 0.02);
    return pass;
}

#endif /* SPINCAM_TESTUTIL_H */
#endif
