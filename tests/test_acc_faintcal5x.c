/* Issue 12 point 6 at the issue's own level: a calibration image whose brightest lobe pixel
 * is ~5 times its noise. "5x" here: the brightest noise-free lobe pixel over the black level
 * (the scene's lobe_peak_fraction 0.00055 of the mv-2056x1542 preset's 4075 DN: 2.24 DN)
 * over the noise sd of that pixel in the 16-exposure average (read noise 2.5 e-, shot noise
 * of its own 5.6 e-, 2.5 e-/DN, then the 1 DN quantisation's 1/12 DN^2): 0.449 DN, so 4.99
 * (measured over 4 seeds on the 108 pixels within 10 % of the peak: 0.442 DN, 5.07). The
 * image's own noise estimate (the dark background's, 0.289 DN) puts the lobe at 7.8 of it.
 * tests/scenes/acc-faintcal5x.json, the white40k_cw rig with a 40 kHz sine of 60 % depth.
 *
 * Checked, over four noise seeds of the frame and of the calibration: the calibration
 * finds its lobes (psf_lobe_match.c along the lattice rays) and models its kernel
 * (psf_separable.c), and the flicker is read within 0.1 % of 40 kHz and 5 points of 60 %
 * (the scene file's waveform, below as constants). The raw crop as kernel refuses (every
 * kernel row under the solver's row SNR) or misses. Negative checks: a noise-only image and
 * a DC spot without lobes at the same noise are refused (SC_ERR_NODATA, the file named),
 * and the lobe detector finds nothing on control rays of the faint image or on any ray of
 * the noise-only image. */
#include "testutil.h"
#include "acc1d.h"
#include "raw_kernel.h"
#include "internal/calib_internal.h"

#include <gsl/gsl_randist.h>
#include <gsl/gsl_rng.h>

#define SCENE "tests/scenes/acc-faintcal5x.json"
/* the scene file's waveform: a 40 kHz sine of depth 0.6 about 1 (percent flicker = depth) */
#define TRUTH_F0_HZ 40000.0
#define TRUTH_PF 60.0
#define F0_TOL 1e-3
#define PF_TOL 5.0
/* the mv-2056x1542 preset (scene.c) and the scene's calibration, for the 5x figure */
#define GAIN_E_PER_DN 2.5
#define READ_NOISE_E 2.5
#define BLACK_DN 20.0
#define FRAMES 16.0
#define LOBE_X 150.5
#define LOBE_Y 120.2

static double pixel_noise_dn(double peak_dn)
{
    return sqrt((READ_NOISE_E * READ_NOISE_E / FRAMES + peak_dn * GAIN_E_PER_DN / FRAMES) /
                    (GAIN_E_PER_DN * GAIN_E_PER_DN) +
                1.0 / 12.0);
}

/* The seed's frame read with calibration psf (one source): 1 when within the tolerances;
 * *refused when the recovery refused. */
static int read_with(const acc_run *run, const sc_psf *psf, const acc_result *at, double *f0, double *pf, int *refused,
                     char *why, size_t why_size)
{
    const acc_facts *f = acc_sim_facts(run);
    sc_signal s;
    sc_error err = {0};
    *refused = acc_sim_recover_with(run, psf, at->x, at->y, &s, &err) != SC_OK;
    *f0 = *pf = NAN;
    snprintf(why, why_size, "%s", *refused ? err.message : "");
    if (*refused)
        return 0;
    acc_analysis an;
    char msg[256];
    int ok = acc_analyze(&s, f->user_rotation.exposure_s, &an, msg, sizeof msg) == 0;
    sc_signal_free(&s);
    if (!ok)
        return 0;
    *f0 = an.f0;
    *pf = an.percent;
    return fabs(an.f0 / TRUTH_F0_HZ - 1) < F0_TOL && fabs(an.percent - TRUTH_PF) < PF_TOL;
}

/* Rays about (LOBE_X, LOBE_Y) every 0.25 deg (those on the image: the source is near a
 * corner) where the detector calls a lobe, the lattice's rays +-2 deg left out when
 * skip_lattice. */
static int detections(const sc_image *img, double bg, double sigma, double lattice, int skip_lattice, int *rays)
{
    int found = 0;
    *rays = 0;
    for (int ia = 0; ia < 1440; ia++) {
        double a = 0.25 * ia, off = remainder(a - lattice, 90.0);
        if (skip_lattice && fabs(off) <= 2.0)
            continue;
        sci_lobe_matched m;
        if (!sci_lobe_match(img, bg, NULL, LOBE_X, LOBE_Y, a, 1100, 1190, sigma, &m))
            continue;
        (*rays)++;
        found += m.present;
    }
    return found;
}

/* A noise-only calibration image of the scene's sensor (black level, the 16-exposure
 * average's read noise, quantised), with a DC spot of peak dc_dn (Gaussian, sigma 1 px)
 * at (LOBE_X, LOBE_Y) when dc_dn > 0. */
static void noise_image(sc_image *img, gsl_rng *rng, double dc_dn)
{
    for (size_t y = 0; y < img->height; y++)
        for (size_t x = 0; x < img->width; x++) {
            double dx = (double)x - LOBE_X, dy = (double)y - LOBE_Y;
            double e = dc_dn > 0 && dx * dx + dy * dy < 400 ? dc_dn * GAIN_E_PER_DN * exp(-(dx * dx + dy * dy) / 2) : 0;
            double v = e / GAIN_E_PER_DN + BLACK_DN + gsl_ran_gaussian(rng, READ_NOISE_E / sqrt(FRAMES) / GAIN_E_PER_DN);
            img->data[y * img->width + x] = (float)nearbyint(v);
        }
    img->bits_per_sample = 16;
    img->is_float = 0;
}

static void negative_checks(const sc_image *faint, const sc_psf *p, double lattice)
{
    int rays;
    int fp = detections(faint, p->background_dn, p->noise_dn, lattice, 1, &rays);
    fprintf(stderr, "faint image: lobes called on %d of %d control rays off the lattice\n", fp, rays);
    CHECK(rays > 250 && fp == 0, "faint image: %d of %d rays off the lattice called lobes", fp, rays);
    sc_image img;
    sc_error err = {0};
    if (sc_image_alloc(&img, faint->width, faint->height, &err))
        return;
    gsl_rng *rng = gsl_rng_alloc(gsl_rng_mt19937);
    for (int k = 0; k < 2; k++) {
        gsl_rng_set(rng, 77 + (unsigned long)k);
        double dc = k ? 300.0 : 0.0;
        noise_image(&img, rng, dc);
        const char *name = k ? "dc-without-lobes.tif" : "noise-only.tif";
        sc_calibration cal;
        sc_status st = sc_calibrate(&img, NULL, name, NULL, &cal, &err);
        CHECK(st == SC_ERR_NODATA && strstr(err.message, name), "%s: refused (status %d): %s", name, (int)st,
              st ? err.message : "calibrated");
        if (st == SC_OK)
            sc_calibration_free(&cal);
        double bg, sg;
        sci_image_background(&img, &bg, &sg, &err);
        int fpn = detections(&img, bg, fmax(sg, 1 / sqrt(12.0)), lattice, 0, &rays);
        fprintf(stderr, "%s: refused: %s; lobes called on %d of %d rays\n", name, st ? err.message : "no", fpn, rays);
        CHECK(rays > 250 && fpn == 0, "%s: %d of %d rays called lobes", name, fpn, rays);
    }
    gsl_rng_free(rng);
    sc_image_free(&img);
}

int main(void)
{
    /* calibration seeds 1007, 1008 and 1012 were refused before psf_lobe_match.c (no
     * lobes found: 3 of 20 seeds), and the recovery refused 1002 ("no lobe arc") before
     * the modelled kernel's rows were judged against its own noise */
    static const unsigned long seeds[] = {2, 7, 8, 12};
    const int nseeds = (int)(sizeof seeds / sizeof *seeds);
    int raw_failed = 0, raw_runs = 0;
    for (size_t k = 0; k < sizeof seeds / sizeof *seeds; k++) {
        acc_run *run = acc_prepare(SCENE, seeds[k]);
        if (!run)
            continue;
        const sc_calibration *cal = acc_sim_calibration(run);
        const sc_psf *p = &cal->psfs[0];
        double peak = acc_sim_facts(run)->calib_lobe_peak_dn, sd = pixel_noise_dn(peak);
        if (k == 0) {
            fprintf(stderr, "5x: brightest noise-free lobe pixel %.3f DN over black, its noise sd %.3f DN: %.2f "
                    "(the image's noise estimate %.3f DN: %.1f)\n", peak, sd, peak / sd, p->noise_dn,
                    peak / p->noise_dn);
            CHECK(peak / sd > 4.5 && peak / sd < 5.5, "brightest lobe pixel %.2f sigma of its noise, want ~5",
                  peak / sd);
        }
        CHECK(cal->count == 1 && p->lobe_measured[0] && p->lobe_measured[3],
              "seed %lu: the two lobes on the sensor found (%zu sources)", seeds[k], cal->count);
        CHECK(p->kernel_model_noise > 0, "seed %lu: the faint kernel is modelled", seeds[k]);
        acc_result res;
        acc_recover(run, 0, NULL, &res);
        CHECK(fabs(res.truth.fundamental_hz - TRUTH_F0_HZ) < 1e-6 && fabs(res.truth.percent_flicker - TRUTH_PF) < 1e-6,
              "the harness's truth %.3f Hz %.3f %% is the scene file's", res.truth.fundamental_hz,
              res.truth.percent_flicker);
        int pass = res.ok && fabs(res.an.f0 / TRUTH_F0_HZ - 1) < F0_TOL && fabs(res.an.percent - TRUTH_PF) < PF_TOL;
        CHECK(pass, "seed %lu: f0 %.3f Hz (%+.4f %%), percent flicker %.2f (%+.2f points)", seeds[k], res.an.f0,
              100 * (res.an.f0 / TRUTH_F0_HZ - 1), res.an.percent, res.an.percent - TRUTH_PF);
        acc_table_line(run, &res, "calibration lobes 5x their noise, 40 kHz sine 60 %", NULL);
        if (!pass || acc_verbose())
            acc_diagnose(run, &res, pass ? NULL : "a check failed");
        /* the raw crop as kernel */
        sc_psf raw;
        if (res.ok && raw_kernel(acc_sim_calibration_image(run), p, &raw)) {
            double f0, pf;
            int refused;
            char why[512];
            int ok = read_with(run, &raw, &res, &f0, &pf, &refused, why, sizeof why);
            /* refused, it says why: the kernel rows' noise, not the sensor's edge */
            CHECK(!refused || strstr(why, "too close to the calibration's noise"), "raw crop refused: %s", why);
            fprintf(stderr, "seed %lu: modelled kernel f0 %.3f Hz PF %.2f %%; raw crop %s f0 %.3f Hz PF %.2f %%\n",
                    seeds[k], res.an.f0, res.an.percent, refused ? "refused," : "", f0, pf);
            raw_failed += !ok;
            raw_runs++;
            sc_image_free(&raw.kernel);
        }
        if (k == 0) {
            /* the lattice: lobe 0's angle */
            negative_checks(acc_sim_calibration_image(run), p, p->lobe_angle_deg[0]);
        }
        acc_result_free(&res);
        acc_sim_free(run);
    }
    CHECK(raw_runs == nseeds && raw_failed == raw_runs, "the raw crop fails the same checks on %d of %d seeds", raw_failed,
          raw_runs);
    return test_report("test_acc_faintcal5x");
}
