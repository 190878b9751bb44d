/* Issue 5 item 4: a white LED lamp on rectified 60 Hz mains with a 30 % floor
 * (fixtures/scenes/mains-120hz.json, ~95 ms, cw) reports 120 Hz (within 0.1 %), the
 * IEEE 1789 verdict the truth's percent flicker gives by the table of doc/metrics.md, percent
 * flicker within 2 points and flicker index within 0.02 of the truth. */
#include "testutil.h"
#include "acc1d.h"

/* The IEEE 1789 table (doc/metrics.md), written out here independently of the library's. */
static const char *expected_verdict(double f, double mod)
{
    double low = f < 90 ? 0.025 * f : (f <= 1250 ? 0.08 * f : INFINITY);
    double none = f < 90 ? 0.01 * f : (f <= 3000 ? 0.0333 * f : INFINITY);
    if (mod < none)
        return "no observable effect";
    if (mod < low)
        return "low risk";
    return "high risk";
}

int main(void)
{
    acc_run *run = acc_prepare("fixtures/scenes/mains-120hz.json", 1);
    if (run) {
        CHECK_NEAR(acc_sim_facts(run)->truth_rotation.exposure_s, 0.095, 1e-9, "the ~95 ms capture");
        acc_result res;
        acc_recover(run, 0, NULL, &res);
        CHECK_NEAR(res.truth.fundamental_hz, 120.0, 1e-9, "truth: 120 Hz flicker");
        int pass = acc_check_case(run, &res, 1);
        const char *want = expected_verdict(res.truth.fundamental_hz, res.truth.percent_flicker);
        const char *got = res.ok ? res.an.verdict : "n/a";
        CHECK(strcmp(got, want) == 0, "IEEE 1789 verdict '%s', the truth (%.2f %% at %.0f Hz) gives '%s'", got,
              res.truth.percent_flicker, res.truth.fundamental_hz, want);
        pass &= strcmp(got, want) == 0;
        char extra[96];
        snprintf(extra, sizeof extra, "IEEE 1789 %s (truth: %s)", got, want);
        acc_table_line(run, &res, "120 Hz rectified mains, white LED, cw", extra);
        if (!pass || acc_verbose())
            acc_diagnose(run, &res, pass ? NULL : "a check failed");
        acc_result_free(&res);
    }
    acc_sim_free(run);
    return test_report("test_acc_mains");
}
