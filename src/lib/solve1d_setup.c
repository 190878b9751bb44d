/* Building the polar problem of one source: resampling the frame and the calibrated
 * kernel about their DC spots, estimating the rotation window from the lit arc, and
 * accumulating the diagonal normal equations over the usable (lobe, radius) rows. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "polar.h"
#include "solve1d_setup.h"

void polar_apply_normal(polar_problem *p, const double *x, double *out)
{
    memcpy(p->buf, x, p->n * sizeof *x);
    fftw_execute_dft_r2c(p->fwd, p->buf, p->spec);
    for (size_t m = 0; m < p->nf; m++)
        p->spec[m] *= p->G[m] / (double)p->n;
    fftw_execute_dft_c2r(p->inv, p->spec, out);
}

void polar_filter_b(polar_problem *p, const double *H, double *out)
{
    for (size_t m = 0; m < p->nf; m++)
        p->spec[m] = p->b[m] * (H ? H[m] : 1.0) / (double)p->n;
    fftw_execute_dft_c2r(p->inv, p->spec, out);
}

void polar_problem_free(polar_problem *p)
{
    if (p->fwd)
        fftw_destroy_plan(p->fwd);
    if (p->inv)
        fftw_destroy_plan(p->inv);
    fftw_free(p->buf);
    fftw_free(p->spec);
    fftw_free(p->b);
    free(p->G);
    free(p->h);
    memset(p, 0, sizeof *p);
}

static size_t wrap_index(long i, size_t n)
{
    long m = i % (long)n;
    return (size_t)(m < 0 ? m + (long)n : m);
}

/* The window of nwin samples whose circular sum of profile F is largest. */
static size_t best_window(const double *F, size_t n, size_t nwin)
{
    double s = 0;
    for (size_t j = 0; j < nwin; j++)
        s += F[j % n];
    double best = s;
    size_t arg = 0;
    for (size_t j = 1; j < n; j++) {
        s += F[(j + nwin - 1) % n] - F[j - 1];
        if (s > best) {
            best = s;
            arg = j;
        }
    }
    return arg;
}

sc_status polar_problem_build(const sc_image *frame, double fx, double fy, const sc_psf *psf,
                              const sc_rotation *rot, const polar_setup_options *o,
                              polar_problem *p, polar_setup_info *info, sc_error *err)
{
    memset(p, 0, sizeof *p);
    memset(info, 0, sizeof *info);
    const double P = psf->period_deg;
    double sweep = sc_rotation_sweep_deg(rot);
    double rpk = 0;
    int nmeas = 0, qref = -1;
    for (size_t q = 0; q < psf->lobe_count && q < 4; q++)
        if (psf->lobe_measured[q]) {
            rpk += psf->lobe_radius_px[q];
            nmeas++;
            if (qref < 0)
                qref = (int)q;
        }
    if (nmeas == 0)
        return sc_error_set(err, SC_ERR_NODATA, "the calibration has no measured lobe");
    rpk /= nmeas;
    /* Default angular step: one pixel of arc at the lobes' peak radius. */
    double dphi = o->samples ? sweep / (double)o->samples : (180.0 / M_PI) / rpk;
    size_t n = (size_t)lround(P / dphi);
    if (n < 8)
        n = 8;
    n += n & 1;
    dphi = P / (double)n;
    size_t nwin = (size_t)lround(fmin(sweep, P) / dphi);
    if (nwin < 2)
        nwin = 2;
    if (nwin > n)
        nwin = n;
    p->n = n;
    p->nf = n / 2 + 1;
    p->dphi_deg = dphi;
    p->nwin = nwin;
    info->sweep_exceeds_period = sweep > P;

    size_t r0 = (size_t)floor(psf->r_min_px), r1 = (size_t)ceil(psf->r_max_px);
    size_t nr = r1 - r0 + 1, nfull = 4 * n;
    double a0 = psf->lobe_angle_deg[qref] - (double)qref * P; /* lobe 0's angle */
    double *F = malloc(nr * nfull * sizeof *F);
    unsigned char *Fv = malloc(nr * nfull);
    double *prof = calloc(n, sizeof *prof);
    size_t *profc = calloc(n, sizeof *profc);
    if (!F || !Fv || !prof || !profc) {
        free(F);
        free(Fv);
        free(prof);
        free(profc);
        return sc_error_set(err, SC_ERR_NOMEM, "out of memory");
    }
    /* The frame over the full circle: lobe q's sector starts at index q n. */
    sc_polar_resample(frame, fx, fy, (double)r0, 1.0, nr, a0, dphi, nfull, F, Fv);
    for (size_t i = 0; i < nr * nfull; i++)
        F[i] = Fv[i] ? F[i] - o->background : 0;
    for (size_t i = 0; i < nr; i++)
        for (size_t j = 0; j < nfull; j++)
            if (Fv[i * nfull + j]) {
                prof[j % n] += F[i * nfull + j];
                profc[j % n]++;
            }
    for (size_t j = 0; j < n; j++)
        prof[j] = profc[j] ? prof[j] / (double)profc[j] : 0;
    /* Rotation window: the lit arc on the folded profile, unless the start is given.
     * x[m] is the light at grating angle a_rel = m dphi relative to lobe 0 at angle 0. */
    size_t win0;
    if (o->start_angle_given) {
        double lo = rot->direction == SC_CCW ? rot->start_angle_deg : rot->start_angle_deg - fmin(sweep, P);
        win0 = wrap_index(lround(lo / dphi), n);
    } else {
        win0 = best_window(prof, n, nwin);
    }
    double lo_deg = (double)win0 * dphi;
    info->start_angle_deg = rot->direction == SC_CCW ? lo_deg : lo_deg + (double)nwin * dphi;
    info->start_angle_deg = fmod(info->start_angle_deg + 180.0 * P, P);
    if (info->start_angle_deg > P / 2)
        info->start_angle_deg -= P;
    /* Lit fraction: how much of the window holds light above the noise, a check that the
     * arc was found at all. */
    double inside = 0, outside = 0;
    for (size_t j = 0; j < n; j++) {
        int in = ((j + n - win0) % n) < nwin;
        if (in)
            inside += prof[j];
        else
            outside += prof[j];
    }
    info->arc_contrast = inside / (double)nwin - (n > nwin ? outside / (double)(n - nwin) : 0);

    /* Put the window in the middle of the circle, its edges on sample boundaries: x[m]
     * is the light of the bin [psi_ref + m dphi, psi_ref + (m + 1) dphi), and the frame is
     * read again at the bin centres. */
    if (o->start_angle_given)
        lo_deg = rot->direction == SC_CCW ? rot->start_angle_deg : rot->start_angle_deg - (double)nwin * dphi;
    p->win0 = (n - nwin) / 2;
    p->psi_ref_deg = lo_deg - (double)p->win0 * dphi;
    sc_polar_resample(frame, fx, fy, (double)r0, 1.0, nr, a0 + p->psi_ref_deg + 0.5 * dphi, dphi, nfull, F, Fv);
    for (size_t i = 0; i < nr * nfull; i++)
        F[i] = Fv[i] ? F[i] - o->background : 0;

    p->G = calloc(p->nf, sizeof *p->G);
    p->h = calloc(n, sizeof *p->h);
    p->b = fftw_alloc_complex(p->nf);
    p->buf = fftw_alloc_real(n);
    p->spec = fftw_alloc_complex(p->nf);
    double *K = malloc(nr * n * sizeof *K);
    unsigned char *Kv = malloc(nr * n);
    fftw_complex *Kh = fftw_alloc_complex(p->nf);
    double *kb = fftw_alloc_real(n);
    if (!p->G || !p->h || !p->b || !p->buf || !p->spec || !K || !Kv || !Kh || !kb) {
        free(F);
        free(Fv);
        free(prof);
        free(profc);
        free(K);
        free(Kv);
        fftw_free(Kh);
        fftw_free(kb);
        polar_problem_free(p);
        return sc_error_set(err, SC_ERR_NOMEM, "out of memory");
    }
    memset(p->b, 0, p->nf * sizeof *p->b);
    p->fwd = fftw_plan_dft_r2c_1d((int)n, p->buf, p->spec, FFTW_ESTIMATE);
    p->inv = fftw_plan_dft_c2r_1d((int)n, p->spec, p->buf, FFTW_ESTIMATE);

    size_t margin = (size_t)ceil(3.0 * psf->angular_fwhm_deg / dphi) + 2;
    double wsum = 0;
    size_t usable_lobes = 0;
    for (size_t q = 0; q < 4; q++) {
        /* The kernel of lobe q, or of the nearest measured lobe (the PSF's symmetry). */
        size_t qk = q;
        if (q >= psf->lobe_count || !psf->lobe_measured[q])
            qk = (size_t)qref;
        double kc = psf->lobe_angle_deg[qk];
        /* k[d] at angle offset d dphi, d in (-n/2, n/2]: sample from kc - n/2 dphi. */
        sc_polar_resample(&psf->kernel, psf->kernel_cx, psf->kernel_cy, (double)r0, 1.0, nr,
                          kc - (double)(n / 2) * dphi, dphi, n, K, Kv);
        int any_row = 0;
        for (size_t i = 0; i < nr; i++) {
            /* Frame row: sector q, circle index j at full index q n + j. */
            const double *Fr = F + i * nfull;
            const unsigned char *Fvr = Fv + i * nfull;
            size_t bad = 0;
            for (size_t j = 0; j < nwin + 2 * margin; j++) {
                size_t jj = wrap_index((long)(q * n) + (long)p->win0 - (long)margin + (long)j, nfull);
                bad += !Fvr[jj];
            }
            if (bad)
                continue;
            double ksum = 0;
            for (size_t j = 0; j < n; j++) {
                /* circular kernel index: offset d = j - n/2 -> position (d mod n) */
                size_t pos = wrap_index((long)j - (long)(n / 2), n);
                kb[pos] = K[i * n + j];
                ksum += K[i * n + j];
            }
            if (!(ksum > 0))
                continue;
            for (size_t j = 0; j < n; j++) {
                size_t jj = wrap_index((long)(q * n) + (long)j, nfull);
                p->buf[j] = Fr[jj];
            }
            double w = o->row_weight;
            fftw_execute_dft_r2c(p->fwd, kb, Kh);
            fftw_execute_dft_r2c(p->fwd, p->buf, p->spec);
            for (size_t m = 0; m < p->nf; m++) {
                double a = creal(Kh[m]), c = cimag(Kh[m]);
                p->G[m] += w * (a * a + c * c);
                p->b[m] += w * conj(Kh[m]) * p->spec[m];
            }
            for (size_t j = 0; j < n; j++)
                p->h[j] += w * ksum * kb[j];
            wsum += w * ksum * ksum;
            p->rows++;
            any_row = 1;
        }
        usable_lobes += (size_t)any_row;
        if (q == 0 || info->best_lobe_valid_fraction < 1.0) {
            /* Coverage of this lobe's arc at its peak radius, for the fallback message. */
            size_t ipk = (size_t)fmax(0.0, fmin((double)nr - 1, psf->lobe_radius_px[qk] - (double)r0));
            size_t ok = 0;
            for (size_t j = 0; j < nwin; j++)
                ok += Fv[ipk * nfull + wrap_index((long)(q * n) + (long)p->win0 + (long)j, nfull)];
            double frac = (double)ok / (double)nwin;
            if (frac > info->best_lobe_valid_fraction)
                info->best_lobe_valid_fraction = frac;
        }
    }
    info->lobes_used = usable_lobes;
    if (wsum > 0)
        for (size_t j = 0; j < n; j++)
            p->h[j] /= wsum;
    free(F);
    free(Fv);
    free(prof);
    free(profc);
    free(K);
    free(Kv);
    fftw_free(Kh);
    fftw_free(kb);
    return SC_OK;
}
