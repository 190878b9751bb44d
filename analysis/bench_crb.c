/* Frequency accuracy against the Cramer-Rao bound on Monte Carlo simulated frames
 * (issue 5, item 4; issue 12): a sine scene rendered at several brightnesses and noise
 * seeds, each frame calibrated, recovered and analysed like `spincam flicker`; per
 * brightness, the RMSE of the fundamental against the truth, for wiener and for tv (the
 * default), against the true Cramer-Rao bound of the frame: the Fisher information of
 * (frequency, phase, depth, mean) in the frame's own forward model, per-pixel expected
 * value from the noise-free simulator (central differences), variance of shot plus read
 * noise plus quantisation, the frequency's bound the (f, f) element of its inverse, so no
 * unbiased estimator from the frame can beat it. Also shown: the older bound of the
 * recovered samples, var(f) >= 12 fs^2 / ((2 pi)^2 SNR N
 * (N^2 - 1)), SNR = A^2 / (2 sigma^2), A the fitted fundamental amplitude and sigma the
 * fit's residual of the wiener recovery, whose noise is (nearly) white as the bound
 * assumes; tv's samples are denoised and correlated, so their own residual would
 * understate the noise the estimate actually carries.
 * Usage: bench_crb SCENE.json TRIALS OUT.md (BENCH_CRB_CLEAN_CALIBRATION=1: a noise-free
 * calibration image; BENCH_CRB_SCALES=0.1,0.01: only those brightnesses of the four, with
 * the seeds the full run gives them, so a row can be re-run with more trials;
 * BENCH_CRB_SECTORS="R0,R1,A0,A1;...": also print to stderr the bound of the pixels at
 * R0..R1 px from the source and A0..A1 deg (the polar read's angle: x = sx + r cos a,
 * y = sy - r sin a), e.g. the lobe, radii and window the recovery reads) */
#include <spincam/flicker.h>
#include <spincam/simulate.h>
#include <spincam/solve1d.h>

#include <gsl/gsl_linalg.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>

/* The noise-free frame (DN, no dark offset, no quantisation) of the scene. */
static double *expected_frame(sc_scene *scene, size_t *n)
{
    unsigned keep = scene->sensor.effects;
    scene->sensor.effects &= SC_EFFECT_SATURATION;
    sc_simulate_options so;
    sc_simulate_options_init(&so);
    sc_image img;
    sc_error err;
    double *out = NULL;
    if (sc_simulate_frame(scene, &so, &img, NULL, NULL, &err) == SC_OK) {
        *n = img.width * img.height;
        out = malloc(*n * sizeof *out);
        for (size_t i = 0; out && i < *n; i++)
            out[i] = img.data[i];
        sc_image_free(&img);
    } else {
        fprintf(stderr, "%s\n", err.message);
    }
    scene->sensor.effects = keep;
    return out;
}

enum { NP = 4 }; /* frequency, phase, depth, mean */

/* 1 for the pixels within a noise-free calibration's first-order radii of the source. */
static unsigned char *first_order_band(sc_scene *scene, size_t n)
{
    unsigned keep = scene->sensor.effects;
    scene->sensor.effects &= SC_EFFECT_SATURATION | SC_EFFECT_QUANTISATION;
    sc_simulate_options so;
    sc_simulate_options_init(&so);
    sc_image calimg;
    sc_calibration cal;
    sc_error err;
    unsigned char *band = NULL;
    if (sc_simulate_calibration(scene, &so, &calimg, NULL, &err) == SC_OK) {
        if (calimg.width * calimg.height == n && sc_calibrate(&calimg, NULL, "calibration", NULL, &cal, &err) == SC_OK) {
            double x, y;
            sc_path_position(&scene->sources[0].path, 0, &x, &y);
            const sc_psf *psf = &cal.psfs[0];
            band = malloc(n);
            for (size_t i = 0; band && i < n; i++) {
                double r = hypot((double)(i % calimg.width) - x, (double)(i / calimg.width) - y);
                band[i] = r >= psf->r_min_px && r <= psf->r_max_px;
            }
            sc_calibration_free(&cal);
        }
        sc_image_free(&calimg);
    }
    if (!band)
        fprintf(stderr, "%s\n", err.message);
    scene->sensor.effects = keep;
    return band;
}

static double *param(sc_waveform *w, int k)
{
    return k == 0 ? &w->freq_hz : k == 1 ? &w->phase_cycles : k == 2 ? &w->depth : &w->mean;
}

/* Derivatives of the expected frame (at base brightness) by the NP parameters, central
 * differences; mu the frame itself. Returns 0 on success. */
static int frame_derivatives(sc_scene *scene, double *mu_out[1], double *d[NP], size_t *n)
{
    sc_waveform *w = &scene->sources[0].waveform;
    const double step[NP] = {0.01 / scene->rotation.schedule.exposure_s, 1e-3, 1e-3,
                             1e-3 * w->mean};
    *mu_out = expected_frame(scene, n);
    if (!*mu_out)
        return -1;
    for (int k = 0; k < NP; k++) {
        double *p = param(w, k), keep = *p;
        *p = keep + step[k];
        double *hi = expected_frame(scene, n);
        *p = keep - step[k];
        double *lo = expected_frame(scene, n);
        *p = keep;
        if (!hi || !lo)
            return -1;
        for (size_t i = 0; i < *n; i++)
            hi[i] = (hi[i] - lo[i]) / (2 * step[k]);
        free(lo);
        d[k] = hi;
    }
    return 0;
}

/* sqrt((J^-1)_ff) for the frame (only the pixels `only` flags, when given) at brightness `scale` x base: expected value scale mu,
 * derivatives scale d, variance (scale mu gain + read^2) / gain^2 + 1/12 DN^2. */
static double true_crb(const sc_sensor *sn, const double *mu, double *const d[NP], size_t n, double scale,
                       const unsigned char *only)
{
    double J[NP * NP] = {0}, g = sn->gain_e_per_dn > 0 ? sn->gain_e_per_dn : 1;
    for (size_t i = 0; i < n; i++) {
        if (only && !only[i])
            continue;
        double var = (fmax(scale * mu[i], 0) * g + sn->read_noise_e * sn->read_noise_e) / (g * g) + 1.0 / 12;
        for (int a = 0; a < NP; a++)
            for (int b = 0; b <= a; b++)
                J[a * NP + b] += scale * d[a][i] * scale * d[b][i] / var;
    }
    for (int a = 0; a < NP; a++)
        for (int b = a + 1; b < NP; b++)
            J[a * NP + b] = J[b * NP + a];
    gsl_matrix_view M = gsl_matrix_view_array(J, NP, NP);
    gsl_vector *e0 = gsl_vector_calloc(NP), *x = gsl_vector_alloc(NP);
    gsl_vector_set(e0, 0, 1);
    double out = NAN;
    if (!gsl_linalg_cholesky_decomp1(&M.matrix) && !gsl_linalg_cholesky_solve(&M.matrix, e0, x))
        out = sqrt(gsl_vector_get(x, 0));
    gsl_vector_free(e0);
    gsl_vector_free(x);
    return out;
}

/* Whether the comma-separated list names the scale (to 0.1 %). */
static int scale_listed(const char *list, double scale)
{
    for (const char *p = list; *p;) {
        char *end;
        double v = strtod(p, &end);
        if (end == p)
            return 0;
        if (fabs(v - scale) <= 1e-3 * scale)
            return 1;
        p = *end == ',' ? end + 1 : end;
    }
    return 0;
}

int main(int argc, char **argv)
{
    if (argc != 4) {
        fprintf(stderr, "usage: bench_crb SCENE.json TRIALS OUT.md\n");
        return 2;
    }
    int trials = atoi(argv[2]);
    /* BENCH_CRB_CLEAN_CALIBRATION=1: a noise-free calibration image, to show how much of
     * the RMSE the calibration's own noise carries (the bound only sees the frame's) */
    const char *cc = getenv("BENCH_CRB_CLEAN_CALIBRATION");
    int clean_calibration = cc && *cc == '1';
    sc_error err;
    sc_scene scene;
    if (sc_scene_load(argv[1], &scene, NULL, &err) || sc_simulate_resolve_brightness(&scene, &err)) {
        fprintf(stderr, "%s\n", err.message);
        return 1;
    }
    const double f_true = scene.sources[0].waveform.freq_hz;
    const double base = scene.sources[0].photons;
    const double scales[] = {1.0, 0.1, 0.01, 0.003};
    const char *only = getenv("BENCH_CRB_SCALES");
    double *mu = NULL, *dmu[NP] = {NULL};
    size_t npix = 0;
    if (frame_derivatives(&scene, &mu, dmu, &npix)) {
        fprintf(stderr, "the noise-free frames could not be rendered\n");
        return 1;
    }
    /* The pixels of the first orders' radial band (a noise-free calibration's r_min..r_max
     * about the source): the light spincam reads. The rest of the frame's information (DC
     * spot, cross and second orders) is in the true bound but not in any first-order
     * reading, so the bound of the band alone shows what the reading could reach. */
    unsigned char *band = first_order_band(&scene, npix);
    if (!band) {
        fprintf(stderr, "the first orders' band could not be found\n");
        return 1;
    }
    FILE *md = fopen(argv[3], "w");
    if (!md) {
        perror(argv[3]);
        return 1;
    }
    fprintf(md, "| brightness | peak lobe e- | trials | SNR (dB) | N | true CRB (Hz) | first orders' CRB (Hz) | samples' bound (Hz) | wiener RMSE (Hz) | wiener / CRB | tv RMSE (Hz) | tv / CRB | tv / first orders' CRB | tv bias (Hz) |\n");
    fprintf(md, "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n");
    for (size_t si = 0; si < sizeof scales / sizeof scales[0]; si++) {
        if (only && !scale_listed(only, scales[si]))
            continue;
        scene.sources[0].photons = base * scales[si];
        double se = 0, se_tv = 0, sb = 0, crb2 = 0, snr_db = 0;
        size_t ok = 0, N = 0;
        sc_simulate_options so;
        sc_simulate_options_init(&so);
        for (int t = 0; t < trials; t++) {
            /* a calibration of its own per trial (full brightness, as a user takes it),
             * so its noise is part of the Monte Carlo */
            sc_calibration cal;
            sc_image calimg;
            double keep = scene.sources[0].photons;
            scene.sources[0].photons = base;
            so.seed = 9000 + 100 * (unsigned long)si + (unsigned long)t;
            unsigned effects = scene.sensor.effects;
            if (clean_calibration)
                scene.sensor.effects &= SC_EFFECT_SATURATION | SC_EFFECT_QUANTISATION;
            sc_status cst = sc_simulate_calibration(&scene, &so, &calimg, NULL, &err);
            scene.sensor.effects = effects;
            if (cst ||
                sc_calibrate(&calimg, NULL, "calibration", NULL, &cal, &err)) {
                fprintf(stderr, "%s\n", err.message);
                return 1;
            }
            scene.sources[0].photons = keep;
            sc_image_free(&calimg);
            sc_image frame;
            so.seed = 100 * (unsigned long)si + (unsigned long)t + 1;
            if (sc_simulate_frame(&scene, &so, &frame, NULL, NULL, &err)) {
                fprintf(stderr, "%s\n", err.message);
                return 1;
            }
            double x, y;
            sc_path_position(&scene.sources[0].path, 0, &x, &y);
            sc_flicker_options fo;
            sc_flicker_options_init(&fo);
            fo.exposure_s = scene.rotation.schedule.exposure_s;
            double fest[2], A = 0, sigma = 0, n = 0, fs = 0;
            int good = 1;
            for (int mi = 0; mi < 2 && good; mi++) {
                sc_recover_options ro;
                sc_recover_options_init(&ro);
                ro.method = mi == 0 ? SC_METHOD_WIENER : SC_METHOD_TV;
                sc_signal sig;
                sc_flicker_report rep;
                if (sc_recover_signal(&frame, &cal, x, y, &scene.rotation.schedule, &ro, &sig, &err)) {
                    fprintf(stderr, "trial %d: %s\n", t, err.message);
                    good = 0;
                    break;
                }
                if (sc_flicker_analyze(NULL, &sig, sc_method_name(ro.method), &fo, &rep, &err) ||
                    !rep.flicker_detected || rep.fundamental.harmonic_count == 0) {
                    sc_signal_free(&sig);
                    good = 0;
                    break;
                }
                fest[mi] = rep.fundamental.frequency_hz;
                if (mi == 0) {
                    A = rep.fundamental.harmonics[0].amplitude;
                    sigma = rep.fundamental.residual_sigma;
                    n = (double)rep.samples;
                    fs = rep.sample_rate_hz;
                    N = rep.samples;
                }
                sc_flicker_report_free(&rep);
                sc_signal_free(&sig);
            }
            sc_image_free(&frame);
            sc_calibration_free(&cal);
            if (!good)
                continue;
            double snr = A * A / (2 * sigma * sigma);
            crb2 += 12.0 * fs * fs / (4 * M_PI * M_PI * snr * n * (n * n - 1));
            snr_db += 10 * log10(snr);
            se += (fest[0] - f_true) * (fest[0] - f_true);
            se_tv += (fest[1] - f_true) * (fest[1] - f_true);
            sb += fest[1] - f_true;
            ok++;
        }
        if (!ok)
            continue;
        double rmse = sqrt(se / (double)ok), rtv = sqrt(se_tv / (double)ok), old = sqrt(crb2 / (double)ok);
        double crb = true_crb(&scene.sensor, mu, dmu, npix, scales[si], NULL);
        double crb1 = true_crb(&scene.sensor, mu, dmu, npix, scales[si], band);
        for (const char *sec = getenv("BENCH_CRB_SECTORS"); sec && *sec;) {
            double rlo, rhi, alo, ahi;
            int used = 0;
            if (sscanf(sec, "%lf,%lf,%lf,%lf%n", &rlo, &rhi, &alo, &ahi, &used) != 4)
                break;
            size_t wd = scene.sensor.width;
            double sx, sy;
            sc_path_position(&scene.sources[0].path, 0, &sx, &sy);
            unsigned char *m = wd ? malloc(npix) : NULL;
            if (!m)
                break;
            for (size_t i = 0; i < npix; i++) {
                double dx = (double)(i % wd) - sx, dy = -((double)(i / wd) - sy);
                double r = hypot(dx, dy), a = atan2(dy, dx) * 180 / M_PI;
                if (a < 0)
                    a += 360;
                m[i] = r >= rlo && r <= rhi && a >= alo && a <= ahi;
            }
            fprintf(stderr, "x%g: bound of r %g-%g px, %g-%g deg: %.5g Hz\n", scales[si], rlo, rhi, alo, ahi,
                    true_crb(&scene.sensor, mu, dmu, npix, scales[si], m));
            free(m);
            sec += used;
            if (*sec == ';')
                sec++;
        }
        fprintf(md, "| x%g | %.0f | %zu | %.1f | %zu | %.4g | %.4g | %.4g | %.4g | %.2f | %.4g | %.2f | %.2f | %+.3g |\n",
                scales[si], 3000.0 * scales[si], ok, snr_db / (double)ok, N, crb, crb1, old, rmse, rmse / crb, rtv,
                rtv / crb, rtv / crb1, sb / (double)ok);
        fflush(md);
        printf("x%g: %zu trials, CRB %.4g Hz, wiener %.2fx, tv %.2fx\n", scales[si], ok, crb, rmse / crb, rtv / crb);
    }
    fclose(md);
    free(band);
    free(mu);
    for (int k = 0; k < NP; k++)
        free(dmu[k]);
    sc_scene_free(&scene);
    return 0;
}
