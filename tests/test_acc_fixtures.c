/* Issue 4 item 6 and issue 5 item 4 on the other fixture scenes (paper sensor, 12-bit,
 * shot and read noise, continuous time): the 1 kHz sine of 30 % depth gives its depth
 * (percent flicker) within 2 points; every flickering fixture its fundamental within
 * 0.1 %, percent flicker within 2 points, flicker index within 0.02 (and a square's duty
 * within 3 points); the steady lamp reports no flicker (percent flicker below 1).
 * two-leds.json is judged in test_acc_colours.c. */
#include "testutil.h"
#include "acc1d.h"

static void flickering(const char *path, const char *label)
{
    acc_run *run = acc_prepare(path, 1);
    if (!run)
        return;
    for (size_t i = 0; i < acc_sim_facts(run)->source_count; i++) {
        acc_result res;
        acc_recover(run, i, NULL, &res);
        int pass = acc_check_case(run, &res, 1);
        acc_table_line(run, &res, label, NULL);
        if (!pass || acc_verbose())
            acc_diagnose(run, &res, pass ? NULL : "a check failed");
        acc_result_free(&res);
    }
    acc_sim_free(run);
}

static void steady(const char *path)
{
    acc_run *run = acc_prepare(path, 1);
    if (!run)
        return;
    acc_result res;
    acc_recover(run, 0, NULL, &res);
    int pass = res.ok && !res.an.detected;
    CHECK(pass, "%s: a steady lamp must report no flicker", acc_sim_facts(run)->name);
    /* a percent flicker, when the report gives one, must be below 1 */
    int pf_ok = res.ok && (isnan(res.an.percent) || res.an.percent < 1.0);
    CHECK(pf_ok, "%s: steady lamp percent flicker %.3f, must be below 1", acc_sim_facts(run)->name, res.an.percent);
    pass &= pf_ok;
    acc_table_line(run, &res, "steady DC lamp (must be no flicker, < 1 %)", res.ok && !res.an.detected ? "no flicker" : "flicker detected");
    if (!pass || acc_verbose())
        acc_diagnose(run, &res, pass ? NULL : "a check failed");
    acc_result_free(&res);
    acc_sim_free(run);
}

int main(void)
{
    flickering("fixtures/scenes/sine-1khz.json", "1 kHz sine, 30 % depth");
    flickering("fixtures/scenes/pwm-dimming.json", "2 kHz PWM, 20 % duty");
    steady("fixtures/scenes/dc-lamp.json");
    return test_report("test_acc_fixtures");
}
