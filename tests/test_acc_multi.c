/* Issue 11 item 6: many lamps of any colour in one frame, on spincam's simulator (physical
 * grating, 12-bit sensor with shot and read noise, continuous time, calibration image of
 * the same LEDs held steady, 16 exposures averaged):
 *   (a) red, green, blue and white-phosphor LEDs in one calibration and frame, the green
 *       one's DC spot on the blue one's (1, 0) lobe ray inside its radial band;
 *   (b) a white PWM LED near a corner, its rainbow streaks leaving the sensor; and one in
 *       the middle, three times as bright (its swept arcs near full scale);
 *   (c) two green LEDs 60 px apart (their arcs lie on each other), and the same pair 90 px
 *       apart on a diagonal (the cross orders' ray) and 60 px apart at 30 deg (near the
 *       (2, 1) orders' ray): where pixel counts by angle alone lost the lattice;
 *   (d) a saturated-DC calibration image (lobes at 85 % of full scale) with three LEDs;
 *   (e) a red LED 200 px from a white one, its lobe band inside the white's: a part of
 *       its sweep is seen on none of its clear samples and is lost;
 *   (f) a green LED near a corner whose one lobe wholly on the sensor sweeps over a red
 *       LED's DC spot: the frame check must leave the red's light out of the lit arc (it
 *       called the green's lobes stationary), and, the grating stopped (the calibration
 *       image as the frame), still refuse both as stationary (as (a)'s four); the frame-only
 *       search must find the red, its clipped DC spot on the green's arcs;
 *   (g) (a) with the red LED at (440, 390): its arcs on the others' over the whole sweep
 *       (refused, which is allowed), its (1, 1) and (2, 0) orders across the blue's ring
 *       (masked: the blue keeps about a third of its sweep), recovered with the frame's
 *       start angle as the analyser gives it (the blue's own arc is 42 deg off).
 * Each: the calibration holds exactly the scene's LEDs; the sources chosen for the frame
 * (the calibration's, and --find-sources' frame-only search) are every LED within 1 px
 * and nothing else; the recovery of every LED, with the samples on the other LEDs' light
 * at zero weight, gives the fundamental within 0.5 %, percent flicker within 3 points,
 * flicker index within 0.03 and a square's duty within 3 points. Where arcs cross, the
 * crossing note is there and says how much of the sweep was read; where it says a part is
 * lost, the figures agree with each other and with the span of the signal (scene (e) must
 * produce that clause, and (a), whose masked light is faint against its rows' brightest,
 * must not; a lone LED gets no crossing note at all). Every LED's dominant wavelength in the
 * calibration is its spectrum's peak within 15 nm. */
#include "testutil.h"
#include "acc1d.h"

#include <stdint.h>

#define WAVELENGTH_TOL_NM 15.0

static void sources_are_the_leds(acc_run *run, int frame_only)
{
    const acc_facts *f = acc_sim_facts(run);
    char msg[512];
    int rc = acc_sim_select_sources(run, frame_only, msg, sizeof msg);
    CHECK(rc == 0, "%s", msg);
    size_t n;
    const sc_point *p = acc_sim_points(run, &n);
    CHECK(n == f->source_count, "%s (%s): %zu sources chosen for %zu LEDs (a phantom or a miss)", f->name,
          frame_only ? "frame only" : "from the calibration", n, f->source_count);
    for (size_t i = 0; i < f->source_count; i++) {
        acc_truth t;
        acc_sim_truth(run, i, &t);
        double best = INFINITY;
        for (size_t k = 0; k < n; k++)
            best = fmin(best, hypot(p[k].x - t.x, p[k].y - t.y));
        CHECK(best <= 1.0, "%s (%s): LED %zu at (%.1f, %.1f) found %.2f px away (tolerance 1 px)", f->name,
              frame_only ? "frame only" : "from the calibration", i, t.x, t.y, best);
    }
}

/* The crossing note's sweep-lost clause ("U % of the sweep is seen on none of the clear
 * ones, so only its longest clear part is read: L % of the sweep lost"): U is a part of
 * the sweep, L at least U and under the 75 % past which the source is refused, and the
 * signal covers the rest: its span is 100 - L % of the sweep (less the few samples the
 * recovery trims at each end). Returns 1 when the note has the clause. */
static int check_lost_clause(const acc_facts *f, size_t led, const char *note, const sc_signal *sig,
                             double exposure_s)
{
    const char *clause = strstr(note, " % of the sweep is seen on none of the clear ones");
    if (!clause)
        return 0;
    const char *u = clause, *l = strstr(note, "is read: ");
    while (u > note && (u[-1] == '.' || (u[-1] >= '0' && u[-1] <= '9')))
        u--;
    double unseen = strtod(u, NULL), lost = l ? strtod(l + 9, NULL) : NAN;
    CHECK(unseen > 0 && unseen < 75, "%s: LED %zu: %.1f %% of the sweep unseen: not a part of it", f->name, led,
          unseen);
    CHECK(lost >= unseen - 0.05 && lost < 75, "%s: LED %zu: %.1f %% lost, %.1f %% unseen", f->name, led, lost,
          unseen);
    double read = 100.0 * (double)sig->n / (sig->sample_rate_hz * exposure_s);
    CHECK(read <= 100.0 - lost + 0.5 && read >= 100.0 - lost - 5.0,
          "%s: LED %zu: the note reads %.1f %% of the sweep, the signal spans %.1f %%", f->name, led, 100.0 - lost,
          read);
    return 1;
}

/* LED i refused because its arcs lie on the others' light over most of the sweep (an
 * honest answer where they do): 1, the refusal checked; 0 when it is recovered. */
static int refused_for_crossing(acc_run *run, size_t i, const sc_recover_options *o)
{
    const acc_facts *f = acc_sim_facts(run);
    acc_truth t;
    acc_sim_truth(run, i, &t);
    sc_signal sig;
    sc_error err = {0};
    sc_status st = sc_recover_signal(acc_sim_frame(run), acc_sim_calibration(run), t.x, t.y, &f->user_rotation, o,
                                     &sig, &err);
    if (st == SC_OK) {
        sc_signal_free(&sig);
        return 0;
    }
    CHECK(strstr(err.message, "lie on other sources' DC spots or arcs") != NULL,
          "%s: LED %zu refused, not for its crossing arcs: %s", f->name, i, err.message);
    if (acc_verbose())
        printf("%s: LED %zu refused: %s\n", f->name, i, err.message);
    return 1;
}

/* The start angle the frame's sources agree on, given to every recovery as the analyser
 * (and so the CLI) does: scene (g)'s red and blue read their own arcs 45 and 42 deg off. */
static void frame_start(acc_run *run, const sc_point *pts, size_t n, sc_recover_options *o)
{
    const acc_facts *f = acc_sim_facts(run);
    const sc_calibration *cal = acc_sim_calibration(run);
    double a[16] = {0}, w[16] = {0}, start = 0;
    size_t m = n < 16 ? n : 16;
    for (size_t i = 0; i < m; i++) {
        sc_error why = {0};
        if (sc_estimate_start_angle(acc_sim_frame(run), cal, pts[i].x, pts[i].y, &f->user_rotation, o, &a[i], &w[i],
                                    &why))
            w[i] = 0;
    }
    double period = sc_calibration_for(cal, pts[0].x, pts[0].y)->period_deg;
    int rc = sc_start_angle_combine(a, w, m, period, SC_START_ANGLE_AGREE_DEG, &start);
    CHECK(rc == 0, "%s: the sources agree on no start angle", f->name);
    if (rc == 0) {
        o->frame_start_given = 1;
        o->frame_start_deg = start;
    }
}

static void multi(const char *path, unsigned long seed, int expect_crossing, int expect_lost,
                  int check_stationary, int frame_only, size_t refusable, const char *const labels[])
{
    acc_run *run = acc_prepare(path, seed);
    if (!run)
        return;
    const acc_facts *f = acc_sim_facts(run);
    const sc_calibration *cal = acc_sim_calibration(run);
    CHECK(cal->count == f->source_count, "%s: %zu sources calibrated for %zu LEDs", f->name, cal->count,
          f->source_count);
    for (size_t i = 0; i < f->source_count; i++) {
        acc_truth t;
        acc_sim_truth(run, i, &t);
        const sc_psf *p = sc_calibration_for(cal, t.x, t.y);
        CHECK(hypot(p->x - t.x, p->y - t.y) <= 1.0, "%s: LED %zu calibrated at (%.2f, %.2f), truth (%.1f, %.1f)",
              f->name, i, p->x, p->y, t.x, t.y);
        /* the colour from the orders' radii: the spectrum's peak (a white LED's blue line)
         * within 15 nm, a tenth of the blue-to-red span (the cross orders' ratio alone read
         * scene (a)'s green 550-565 nm and blue 618 nm) */
        CHECK(fabs(p->wavelength_nm - t.wavelength_nm) <= WAVELENGTH_TOL_NM,
              "%s: LED %zu's dominant wavelength %.1f nm (from %d), truth %.0f nm (tolerance %.0f nm)", f->name, i,
              p->wavelength_nm, p->colour_from, t.wavelength_nm, WAVELENGTH_TOL_NM);
        if (acc_verbose())
            printf("%s: LED %zu: %.1f nm (from %d), truth %.0f nm\n", f->name, i, p->wavelength_nm, p->colour_from,
                   t.wavelength_nm);
    }
    if (frame_only)
        sources_are_the_leds(run, 1);
    sources_are_the_leds(run, 0);
    size_t n;
    const sc_point *pts = acc_sim_points(run, &n);
    sc_recover_options o;
    sc_recover_options_init(&o);
    o.others = pts;
    o.n_others = n;
    if (refusable != SIZE_MAX)
        frame_start(run, pts, n, &o);
    int lost_clauses = 0;
    for (size_t i = 0; i < f->source_count; i++) {
        acc_result res;
        if (i == refusable && refused_for_crossing(run, i, &o))
            continue;
        acc_recover(run, i, &o, &res);
        int pass = 1, crossed = 0, whole = 0;
        for (size_t k = 0; res.recovered && k < res.signal.notes.count; k++) {
            const char *note = res.signal.notes.items[k];
            /* the sweep is the scene's: another lamp's light must not lengthen the lit arc */
            CHECK(strstr(note, "lit arc spans") == NULL, "%s: LED %zu: a false note: %s", f->name, i, note);
            crossed |= strstr(note, "crossing arcs") != NULL;
            /* the note says how much of the sweep was read: all of it, or the part lost */
            whole |= strstr(note, "crossing arcs") != NULL &&
                     (strstr(note, "(0 % of it lost)") != NULL || strstr(note, "% of the sweep lost") != NULL);
            if (strstr(note, "crossing arcs"))
                lost_clauses += check_lost_clause(f, i, note, &res.signal, f->user_rotation.exposure_s);
            /* a lamp alone has nothing to cross */
            CHECK(f->source_count > 1 || strstr(note, "crossing arcs") == NULL, "%s: the only LED: %s", f->name,
                  note);
        }
        if (res.ok) {
            pass &= acc_check_f0(run, &res, 5e-3);
            pass &= acc_check_percent(run, &res, 3.0);
            pass &= acc_check_index(run, &res, 0.03);
            if (isfinite(res.truth.duty))
                pass &= acc_check_duty(run, &res, 3.0);
        }
        if (expect_crossing && res.recovered)
            CHECK(crossed, "%s: LED %zu: no note that its arcs cross the other LEDs'", f->name, i);
        if (crossed)
            CHECK(whole, "%s: LED %zu: the crossing note does not say how much of the sweep was read", f->name, i);
        acc_table_line(run, &res, labels[i], NULL);
        if (!pass || acc_verbose())
            acc_diagnose(run, &res, pass ? NULL : "a check failed");
        acc_result_free(&res);
    }
    /* the grating stopped (the calibration image given as the frame): every LED's lobes
     * are stationary spots, with or without the other LEDs' light left out of the check */
    if (check_stationary)
        for (size_t i = 0; i < f->source_count; i++) {
            acc_truth t;
            acc_sim_truth(run, i, &t);
            sc_signal sig;
            sc_error err = {0};
            sc_status st = sc_recover_signal(acc_sim_calibration_image(run), cal, t.x, t.y, &f->user_rotation, &o,
                                             &sig, &err);
            CHECK(st != SC_OK && strstr(err.message, "stationary"),
                  "%s: LED %zu with the grating stopped: %s (expected refused as stationary)", f->name, i,
                  st ? err.message : "accepted");
            if (st == SC_OK)
                sc_signal_free(&sig);
        }
    /* the produce case of the sweep-lost clause (scene (e), where the red LED's arcs are
     * on the white's over part of the sweep on every lobe), and the cases that must read
     * the whole sweep (scene (a): the masked light there is a few percent of the rows'
     * brightest at most, once judged against it: in (a) blue and green lost 61 % and 48 %
     * when it was judged against each row's own peak) */
    if (expect_lost > 0)
        CHECK(lost_clauses > 0, "%s: no LED's crossing note says a part of the sweep is lost", f->name);
    if (expect_lost < 0)
        CHECK(lost_clauses == 0, "%s: %d LEDs lose a part of the sweep, expected none", f->name, lost_clauses);
    acc_sim_free(run);
}

int main(void)
{
    static const char *const rgbw[] = {"(a) blue, 4 kHz square 50 %", "(a) green on blue's ray, 3 kHz sine 50 %",
                                       "(a) red, 5 kHz square 30 %", "(a) white phosphor, 6 kHz sine 30 %"};
    static const char *const corner[] = {"(b) white PWM near a corner, 3 kHz square 75 %"};
    static const char *const bright[] = {"(b) bright white PWM, 3 kHz square 75 %"};
    static const char *const same[] = {"(c) green, 4 kHz sine 50 %", "(c) green 60 px away, 2.5 kHz square 30 %"};
    static const char *const satdc[] = {"(d) red, 5 kHz square 30 %", "(d) blue, 3 kHz sine 40 %",
                                        "(d) white, 2 kHz sine 30 %"};
    static const char *const diag[] = {"(c) 90 px on a diagonal: green, 4 kHz sine 50 %",
                                       "(c) 90 px on a diagonal: green, 2.5 kHz square 30 %"};
    static const char *const deg30[] = {"(c) 60 px at 30 deg: green, 4 kHz sine 50 %",
                                        "(c) 60 px at 30 deg: green, 2.5 kHz square 30 %"};
    static const char *const lost[] = {"(e) white, 2 kHz sine 30 %", "(e) red in white's band, 5 kHz square 30 %"};
    static const char *const near_green[] = {"(g) blue, 4 kHz square 50 %", "(g) green on blue's ray, 3 kHz sine 50 %",
                                             "(g) red at (440, 390), 5 kHz square 30 %",
                                             "(g) white phosphor, 6 kHz sine 30 %"};
    static const char *const corner_dc[] = {"(f) green near a corner, its one lobe over red's DC spot, 3 kHz sine 50 %",
                                            "(f) red, 5 kHz sine 40 %"};
    multi("tests/scenes/multi-rgbw.json", 5, 1, -1, 1, 1, SIZE_MAX, rgbw);
    multi("tests/scenes/multi-corner-white.json", 5, 0, 0, 0, 1, SIZE_MAX, corner);
    multi("tests/scenes/multi-bright-white.json", 7, 0, 0, 0, 1, SIZE_MAX, bright);
    multi("tests/scenes/multi-same-colour.json", 5, 1, 0, 0, 1, SIZE_MAX, same);
    multi("tests/scenes/multi-same-colour-diag.json", 5, 1, 0, 0, 1, SIZE_MAX, diag);
    multi("tests/scenes/multi-same-colour-30deg.json", 5, 1, 0, 0, 1, SIZE_MAX, deg30);
    multi("tests/scenes/multi-satdc.json", 5, 0, 0, 0, 1, SIZE_MAX, satdc);
    multi("tests/scenes/multi-lost-sweep.json", 5, 1, 1, 0, 1, SIZE_MAX, lost);
    multi("tests/scenes/multi-corner-dc.json", 5, 1, 0, 1, 1, SIZE_MAX, corner_dc);
    multi("tests/scenes/multi-red-near-green.json", 5, 1, 0, 0, 1, 2, near_green);
    return test_report("test_acc_multi");
}
