/* Issue 4 item 6: a noise-free sine (float frame, no sensor effects, continuous time)
 * gives its waveform within NRMSE 2 %, in both rotation directions. The time axis is the
 * truth's: the recovery is given the true start angle (sc_recover_options.start_angle_given;
 * the estimate's own accuracy is judged by the other tests). NRMSE as acc_sim_nrmse says:
 * RMS of (recovered - g truth) over g times the truth's mean, g the least-squares gain
 * (recovered values have an arbitrary scale). */
#include "testutil.h"
#include "acc1d.h"

static void noise_free(const char *path, const char *label)
{
    acc_run *run = acc_prepare(path, 1);
    if (!run)
        return;
    const acc_facts *f = acc_sim_facts(run);
    CHECK(!f->any_effect && f->continuous, "%s: noise-free, continuous time", f->name);
    sc_recover_options o;
    sc_recover_options_init(&o);
    o.start_angle_given = 1;
    acc_result res;
    acc_recover(run, 0, &o, &res);
    double e = res.ok ? acc_sim_nrmse(run, 0, &res.signal) : NAN;
    int pass = isfinite(e) && e <= 0.02;
    CHECK(pass, "%s: waveform NRMSE %.4f > 0.02", f->name, e);
    pass &= acc_check_f0(run, &res, 1e-3);
    pass &= acc_check_percent(run, &res, 2.0);
    char extra[64];
    snprintf(extra, sizeof extra, "waveform NRMSE %.4f", e);
    acc_table_line(run, &res, label, extra);
    if (!pass || acc_verbose())
        acc_diagnose(run, &res, pass ? NULL : "a check failed");
    acc_result_free(&res);
    acc_sim_free(run);
}

int main(void)
{
    noise_free("tests/scenes/acc-noisefree-sine.json", "noise-free 1 kHz sine 30 %, ccw");
    noise_free("tests/scenes/acc-noisefree-sine-cw.json", "noise-free 1 kHz sine 30 %, cw");
    return test_report("test_acc_waveform");
}
