/* Issue 12 point 6: a calibration kernel that does not carry its noise. On the white40k_cw
 * rig (spincam's simulator: 16 mm lens, 12000 rpm, 1.15 ms, cw, a white LED near a corner,
 * a 40 kHz sine of 60 % depth), tests/scenes/acc-faintcal5.json's calibration image has its
 * brightest noise-free lobe pixel ~10 sigma of the image's dark noise over black (5.6 of
 * that pixel's own noise, shot noise and quantisation included; test_acc_faintcal5x goes to
 * 5). Its kernel is modelled (psf_separable.c: the DC spot's tangential profile times the
 * lobe's radial profile) and must still give the fundamental within 0.1 % and the percent
 * flicker within 5 points (the raw crop gives +30 points at lobe SNR 15). The same scene
 * calibrated brightly (acc-brightcal40k.json, kernel left raw) must give the same result
 * with either model (the low-rank one of psf_smooth.c, the DC-profile one) forced onto its
 * kernel: the models keep what a clean calibration shows. */
#include "testutil.h"
#include "acc1d.h"
#include "internal/calib_internal.h"

static int judge(const acc_run *run, acc_result *res, const char *label)
{
    acc_recover(run, 0, NULL, res);
    int pass = acc_check_f0(run, res, 1e-3);
    pass &= acc_check_percent(run, res, 5.0);
    acc_table_line(run, res, label, NULL);
    if (!pass || acc_verbose())
        acc_diagnose(run, res, pass ? NULL : "a check failed");
    return pass;
}

/* The run's recovery of source 0 at `at` with calibration `cal`. */
static int recover_with(const acc_run *run, const sc_calibration *cal, const acc_result *at, acc_analysis *an)
{
    const acc_facts *f = acc_sim_facts(run);
    sc_signal s;
    sc_error err = {0};
    sc_status st = sc_recover_signal(acc_sim_frame(run), cal, at->x, at->y, &f->user_rotation, NULL, &s, &err);
    CHECK(st == SC_OK, "modelled kernel: sc_recover_signal: %s", err.message);
    if (st)
        return 0;
    char msg[512];
    int rc = acc_analyze(&s, f->user_rotation.exposure_s, an, msg, sizeof msg);
    CHECK(rc == 0, "modelled kernel: %s", msg);
    sc_signal_free(&s);
    return rc == 0;
}

int main(void)
{
    acc_run *run = acc_prepare("tests/scenes/acc-faintcal5.json", 61);
    if (run) {
        const sc_psf *p = &acc_sim_calibration(run)->psfs[0];
        double peak = acc_sim_facts(run)->calib_lobe_peak_dn;
        fprintf(stderr, "faint calibration: noise-free lobe peak %.2f DN, noise %.3f DN, lobe SNR %.1f\n", peak,
                p->noise_dn, p->lobe_snr);
        CHECK(peak / p->noise_dn > 5 && peak / p->noise_dn < 15, "noise-free lobe peak %.1f sigma, want ~10",
              peak / p->noise_dn);
        CHECK(p->kernel_model_noise > 0, "a faint calibration's kernel is modelled");
        acc_result res;
        judge(run, &res, "faint calibration (lobes ~10 sigma), 40 kHz sine 60 %");
        acc_result_free(&res);
    }
    acc_sim_free(run);

    run = acc_prepare("tests/scenes/acc-brightcal40k.json", 62);
    if (run) {
        const sc_calibration *cal = acc_sim_calibration(run);
        CHECK(cal->psfs[0].kernel_model_noise == 0 && cal->psfs[0].lobe_snr > 50,
              "a bright calibration keeps the raw crop (lobe SNR %.1f)", cal->psfs[0].lobe_snr);
        acc_result res;
        judge(run, &res, "bright calibration, raw kernel, 40 kHz sine 60 %");
        /* the same calibration with its lobes modelled */
        sc_calibration c2 = *cal;
        sc_psf p2 = cal->psfs[0];
        sc_error err = {0};
        c2.count = 1;
        c2.psfs = &p2;
        size_t rank = 0;
        int ok = sc_image_alloc(&p2.kernel, cal->psfs[0].kernel.width, cal->psfs[0].kernel.height, &err) == SC_OK;
        CHECK(ok, "kernel copy: %s", err.message);
        if (ok) {
            memcpy(p2.kernel.data, cal->psfs[0].kernel.data,
                   p2.kernel.width * p2.kernel.height * sizeof *p2.kernel.data);
            CHECK(sci_psf_smooth_kernel(&p2, NULL, &rank, &err) == SC_OK && rank > 0, "model: rank %zu %s", rank,
                  err.message);
            acc_analysis an;
            if (res.ok && rank > 0 && recover_with(run, &c2, &res, &an)) {
                fprintf(stderr, "bright calibration: raw kernel f0 %.3f Hz PF %.2f %%; modelled (rank %zu) %.3f Hz "
                        "PF %.2f %%; truth %.0f Hz %.1f %%\n", res.an.f0, res.an.percent, rank, an.f0, an.percent,
                        res.truth.fundamental_hz, res.truth.percent_flicker);
                CHECK(fabs(an.f0 / res.an.f0 - 1) < 2e-4, "modelled kernel moves f0 %.3f -> %.3f Hz", res.an.f0,
                      an.f0);
                CHECK(fabs(an.percent - res.an.percent) < 2.0, "modelled kernel moves PF %.2f -> %.2f %%",
                      res.an.percent, an.percent);
                CHECK(fabs(an.f0 / res.truth.fundamental_hz - 1) < 1e-3 &&
                          fabs(an.percent - res.truth.percent_flicker) < 5.0,
                      "modelled bright kernel: %.3f Hz, PF %.2f %%", an.f0, an.percent);
            }
            /* the DC-profile model (psf_separable.c, what a faint calibration with an
             * unsaturated DC spot gets) forced onto the same bright kernel; the DC spot's
             * half-maximum radius ~1.2 px (the scene's 1 px blur), 1.5 given */
            memcpy(p2.kernel.data, cal->psfs[0].kernel.data,
                   p2.kernel.width * p2.kernel.height * sizeof *p2.kernel.data);
            p2.kernel_model_noise = 0;
            int done = 0;
            CHECK(sci_psf_separable_kernel(&p2, NULL, 1.5, &done, &err) == SC_OK && done && p2.kernel_model_noise > 0,
                  "separable model on the bright kernel: done %d %s", done, err.message);
            if (res.ok && done && recover_with(run, &c2, &res, &an)) {
                fprintf(stderr, "bright calibration: DC-profile model %.3f Hz PF %.2f %%\n", an.f0, an.percent);
                CHECK(fabs(an.f0 / res.an.f0 - 1) < 2e-4, "DC-profile model moves f0 %.3f -> %.3f Hz", res.an.f0,
                      an.f0);
                CHECK(fabs(an.percent - res.an.percent) < 2.0, "DC-profile model moves PF %.2f -> %.2f %%",
                      res.an.percent, an.percent);
            }
            sc_image_free(&p2.kernel);
        }
        acc_result_free(&res);
    }
    acc_sim_free(run);
    return test_report("test_acc_faintcal");
}
