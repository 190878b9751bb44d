/* Issue 4 item 6 under what real rigs give (12-bit sensor with shot and read noise, the
 * mv-2056x1542 values on a 1024x900 crop; continuous time, never the solver's own
 * discretisation): a DC spot saturated in the frame (clockwise rotation), a calibration
 * image whose lobes sit ~6 DN above black (16 exposures averaged), and a motor that
 * speeds up 0.5 % over the exposure unknown to the recovery (told the nominal rpm). Each
 * gives its fundamental within 0.1 %, percent flicker (a sine's depth) within 2 points and
 * a square's duty within 3 points. */
#include "testutil.h"
#include "acc1d.h"

/* Frame pixels within 3 px of (x, y) at the sensor's clip level. */
static size_t clipped_near(const acc_run *r, double x, double y)
{
    const sc_image *im = acc_sim_frame(r);
    double clip = acc_sim_facts(r)->clip_dn;
    size_t n = 0;
    for (long j = (long)y - 3; j <= (long)y + 3; j++)
        for (long i = (long)x - 3; i <= (long)x + 3; i++)
            if (i >= 0 && j >= 0 && (size_t)i < im->width && (size_t)j < im->height &&
                im->data[(size_t)j * im->width + (size_t)i] >= clip - 0.5)
                n++;
    return n;
}

static void rig_preconditions(const acc_run *r)
{
    const acc_facts *f = acc_sim_facts(r);
    CHECK(f->continuous, "%s: continuous time model", f->name);
    CHECK(f->bit_depth == 12 && f->shot_noise && f->read_noise && f->quantised,
          "%s: 12-bit sensor with shot and read noise", f->name);
}

static void judge(const acc_run *run, const char *label, const char *extra)
{
    acc_result res;
    acc_recover(run, 0, NULL, &res);
    int pass = acc_check_case(run, &res, 0);
    acc_table_line(run, &res, label, extra);
    if (!pass || acc_verbose())
        acc_diagnose(run, &res, pass ? NULL : "a check failed");
    acc_result_free(&res);
}

int main(void)
{
    char extra[96];
    acc_run *run = acc_prepare("tests/scenes/acc-satdc-cw.json", 11);
    if (run) {
        rig_preconditions(run);
        CHECK(acc_sim_facts(run)->truth_rotation.direction == SC_CW, "clockwise case");
        acc_truth t;
        acc_sim_truth(run, 0, &t);
        size_t n = clipped_near(run, t.x, t.y);
        CHECK(n >= 1, "the DC spot must be saturated in the frame (%zu clipped pixels)", n);
        snprintf(extra, sizeof extra, "%zu clipped DC pixels", n);
        judge(run, "DC saturated in the frame, cw, 2 kHz sine 40 %", extra);
    }
    acc_sim_free(run);

    run = acc_prepare("tests/scenes/acc-faintcal.json", 12);
    if (run) {
        rig_preconditions(run);
        double lobe_dn = acc_sim_facts(run)->calib_lobe_peak_dn;
        CHECK(lobe_dn > 2 && lobe_dn < 10, "calibration lobes %.1f DN above black, want a few", lobe_dn);
        CHECK(acc_sim_facts(run)->frames_averaged >= 8, "several calibration exposures averaged");
        snprintf(extra, sizeof extra, "calibration lobes %.1f DN, %zu averaged", lobe_dn,
                 acc_sim_facts(run)->frames_averaged);
        judge(run, "faint calibration, 5 kHz square 30 %", extra);
    }
    acc_sim_free(run);

    run = acc_prepare("tests/scenes/acc-drift.json", 13);
    if (run) {
        rig_preconditions(run);
        CHECK_NEAR(acc_sim_facts(run)->truth_rotation.drift, 0.005, 1e-12, "0.5 % speed drift over the exposure");
        judge(run, "0.5 % motor-speed drift (unknown), 1 kHz sine 30 %", NULL);
    }
    acc_sim_free(run);
    return test_report("test_acc_rigs");
}
