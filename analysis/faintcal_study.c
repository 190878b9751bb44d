/* Issue 12 point 6's figures (analysis/limits.md): a faint calibration, measured.
 *
 *   faintcal_study noise SCENE SEEDS       the brightest noise-free lobe pixel over its own
 *                                          noise sd (measured over SEEDS calibration images
 *                                          on the pixels within 10 % of it, and the sensor
 *                                          model's value)
 *   faintcal_study detect SCENE S0 S1      calibration seeds S0..S1-1: calibrated or refused
 *   faintcal_study read SCENE SEED...      each frame seed (calibration seed + 1000, as the
 *                                          accuracy tests): f0 and percent flicker with the
 *                                          calibration's kernel, the raw crop with the lobes'
 *                                          low-rank model (psf_smooth.c) and the raw crop
 *
 * SCENE is a path (a scene of tests/scenes with its calibration's lobe_peak_fraction
 * changed, e.g. by sed). Built on demand: make -C _build analysis/faintcal_study. */
#include <spincam/scene.h>
#include <spincam/simulate.h>

#include "testutil.h"
#include "acc1d.h"
#include "raw_kernel.h"
#include "internal/calib_internal.h"

static int load(const char *path, sc_scene *sc)
{
    sc_error err = {0};
    if (sc_scene_load(path, sc, NULL, &err) || sc_simulate_resolve_brightness(sc, &err)) {
        fprintf(stderr, "%s\n", err.message);
        return 0;
    }
    return 1;
}

static int noise(const char *path, int nseeds)
{
    sc_scene sc;
    if (!load(path, &sc))
        return 1;
    unsigned fx = sc.sensor.effects;
    sc_simulate_options so;
    sc_simulate_options_init(&so);
    sc_image clean, noisy;
    sc_render_info info;
    sc_error err = {0};
    sc.sensor.effects = SC_EFFECT_DARK_OFFSET;
    if (sc_simulate_calibration(&sc, &so, &clean, &info, &err))
        return 1;
    sc.sensor.effects = fx;
    size_t w = clean.width, n = w * clean.height;
    double sx = sc.sources[0].path.start[0], sy = sc.sources[0].path.start[1], P = -1;
    for (size_t i = 0; i < n; i++)
        if (hypot((double)(i % w) - sx, (double)(i / w) - sy) > 12 && clean.data[i] > P)
            P = clean.data[i];
    P -= sc.sensor.dark_offset_dn;
    double s1 = 0, s2 = 0;
    size_t cnt = 0;
    for (int s = 0; s < nseeds; s++) {
        so.seed = 1000 + (unsigned long)s;
        if (sc_simulate_calibration(&sc, &so, &noisy, &info, &err))
            return 1;
        for (size_t i = 0; i < n; i++) {
            double c = clean.data[i] - sc.sensor.dark_offset_dn;
            if (hypot((double)(i % w) - sx, (double)(i / w) - sy) > 12 && c >= 0.9 * P) {
                double d = noisy.data[i] - clean.data[i];
                s1 += d;
                s2 += d * d;
                cnt++;
            }
        }
        sc_image_free(&noisy);
    }
    double N = (double)sc.calibration.frames_averaged, g = sc.sensor.gain_e_per_dn, rn = sc.sensor.read_noise_e;
    double model = sqrt((rn * rn / N + P * g / N) / (g * g) + 1.0 / 12.0), m = s1 / (double)cnt;
    double sd = sqrt(s2 / (double)cnt - m * m);
    printf("brightest noise-free lobe pixel %.3f DN; its noise sd %.3f DN measured (%zu samples, %d images), "
           "%.3f DN by the sensor model: %.2fx (%.2fx)\n", P, sd, cnt, nseeds, model, P / sd, P / model);
    sc_image_free(&clean);
    sc_scene_free(&sc);
    return 0;
}

static int detect(const char *path, int s0, int s1)
{
    sc_scene sc;
    if (!load(path, &sc))
        return 1;
    sc_simulate_options so;
    sc_simulate_options_init(&so);
    int ok = 0, all = 0;
    for (int s = s0; s < s1; s++, all++) {
        sc_image im;
        sc_render_info info;
        sc_error err = {0};
        so.seed = (unsigned long)s;
        if (sc_simulate_calibration(&sc, &so, &im, &info, &err))
            return 1;
        im.bits_per_sample = info.is_uint16 ? 16 : 32;
        im.is_float = !info.is_uint16;
        sc_calibration cal;
        if (sc_calibrate(&im, NULL, "calibration", NULL, &cal, &err)) {
            printf("seed %d: refused: %s\n", s, err.message);
        } else {
            const sc_psf *p = &cal.psfs[0];
            int found = 0;
            for (int k = 0; k < SC_PSF_GRATING_LOBES; k++)
                found += p->lobe_measured[k];
            printf("seed %d: %zu source, %d lobes found, lobe SNR %.2f, band %.0f-%.0f px\n", s, cal.count, found,
                   p->lobe_snr, p->r_min_px, p->r_max_px);
            ok++;
            sc_calibration_free(&cal);
        }
        sc_image_free(&im);
    }
    printf("%d of %d calibrated\n", ok, all);
    sc_scene_free(&sc);
    return 0;
}

static void read_one(const acc_run *run, const sc_psf *psf, const acc_result *at, const char *label)
{
    const acc_facts *f = acc_sim_facts(run);
    sc_signal s;
    sc_error err = {0};
    if (acc_sim_recover_with(run, psf, at->x, at->y, &s, &err)) {
        printf("  %-22s refused: %.100s\n", label, err.message);
        return;
    }
    acc_analysis an;
    char msg[256];
    if (acc_analyze(&s, f->user_rotation.exposure_s, &an, msg, sizeof msg) == 0)
        printf("  %-22s f0 %.3f Hz (%+.4f %%), PF %.2f %% (%+.2f points)\n", label, an.f0,
               100 * (an.f0 / at->truth.fundamental_hz - 1), an.percent, an.percent - at->truth.percent_flicker);
    sc_signal_free(&s);
}

static int read_seeds(const char *path, char **seeds, int n)
{
    for (int k = 0; k < n; k++) {
        unsigned long seed = strtoul(seeds[k], NULL, 10);
        acc_run *run = NULL;
        char msg[1024];
        if (acc_sim_prepare(path, seed, &run, msg, sizeof msg) || !acc_sim_calibration(run)->psfs) {
            printf("seed %lu: %s\n", seed, msg);
            acc_sim_free(run);
            continue;
        }
        const sc_psf *p = &acc_sim_calibration(run)->psfs[0];
        acc_result res;
        acc_recover(run, 0, NULL, &res);
        printf("seed %lu: lobe SNR %.2f, kernel %s\n", seed, p->lobe_snr, p->kernel_model_noise > 0 ? "modelled" : "raw");
        if (res.ok)
            printf("  %-22s f0 %.3f Hz (%+.4f %%), PF %.2f %% (%+.2f points)\n", "calibration's kernel", res.an.f0,
                   100 * (res.an.f0 / res.truth.fundamental_hz - 1), res.an.percent,
                   res.an.percent - res.truth.percent_flicker);
        else
            printf("  calibration's kernel: not read\n");
        sc_psf raw;
        if (raw_kernel(acc_sim_calibration_image(run), p, &raw)) {
            read_one(run, &raw, &res, "raw crop");
            size_t rank = 0;
            sc_error err = {0};
            if (sci_psf_smooth_kernel(&raw, NULL, &rank, &err) == SC_OK && rank > 0)
                read_one(run, &raw, &res, "low-rank model");
            sc_image_free(&raw.kernel);
        }
        acc_result_free(&res);
        acc_sim_free(run);
    }
    return 0;
}

int main(int argc, char **argv)
{
    if (argc >= 4 && !strcmp(argv[1], "noise"))
        return noise(argv[2], atoi(argv[3]));
    if (argc >= 5 && !strcmp(argv[1], "detect"))
        return detect(argv[2], atoi(argv[3]), atoi(argv[4]));
    if (argc >= 4 && !strcmp(argv[1], "read"))
        return read_seeds(argv[2], argv + 3, argc - 3);
    fprintf(stderr, "usage: faintcal_study noise SCENE SEEDS | detect SCENE S0 S1 | read SCENE SEED...\n");
    return 2;
}
