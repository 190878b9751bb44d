/* Lobe measurement and kernel extraction for one calibrated source. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "internal/calib_internal.h"
#include "internal/polar.h"
#include "internal/alloc_large.h"

#define NPHI 720 /* 0.5 deg bins for the coarse search */
#define DR 2.0   /* radial step of the coarse search, px */

static double wrap180(double a)
{
    a = fmod(a + 180.0, 360.0);
    if (a < 0)
        a += 360.0;
    return a - 180.0;
}

/* Fine angular centroid and FWHM of the lobe near angle phi at radius r. */
static void fine_lobe(const sc_image *work, double bg, double cx, double cy, double r, double phi,
                      double *angle, double *fwhm)
{
    enum { NF = 601 };
    double v[NF], step = 0.01, maxv = -INFINITY;
    for (int j = 0; j < NF; j++) {
        double a = (phi + (j - NF / 2) * step) * M_PI / 180.0, s = 0, t;
        /* average over 5 radii to follow a streak's core */
        for (int dr = -2; dr <= 2; dr++) {
            sci_polar_sample_point(work, cx + (r + dr) * cos(a), cy - (r + dr) * sin(a), &t);
            s += t - bg;
        }
        v[j] = s / 5.0;
        if (v[j] > maxv)
            maxv = v[j];
    }
    double half = 0.5 * maxv, sw = 0, sa = 0;
    int lo = NF, hi = -1;
    for (int j = 0; j < NF; j++)
        if (v[j] > half) {
            sw += v[j] - half;
            sa += (v[j] - half) * (phi + (j - NF / 2) * step);
            if (j < lo)
                lo = j;
            hi = j;
        }
    *angle = sw > 0 ? sa / sw : phi;
    *fwhm = hi >= lo ? (double)(hi - lo + 1) * step : 0;
}

/* The radial extent of the lobe at display angle `ang` (its fine centre) about (cx, cy):
 * the run of radii around its peak rpk where a thin across-ray mean (+-1 px, 3 radii)
 * stands 3 sigma of its noise over the background, gaps up to 8 px bridged; within
 * 0.55..1.75 rpk (inside the DC wings, short of the second orders). Widens *lo, *hi only. */
static void thin_extent(const sc_image *work, double bg, const unsigned char *others, double cx, double cy,
                        double ang, double rpk, double sigma, double *lo, double *hi)
{
    double a = ang * M_PI / 180.0, ca = cos(a), sa = sin(a);
    double thr = 3.0 * sigma / sqrt(4.5); /* 9 bilinear samples ~ 4.5 independent */
    double r0 = 0.55 * rpk, r1 = 1.75 * rpk;
    double prof_lo = rpk, prof_hi = rpk;
    for (int dir = -1; dir <= 1; dir += 2) {
        double gap = 0, last = rpk;
        for (double r = rpk; r >= r0 && r <= r1; r += dir) {
            double s = 0;
            int c = 0;
            for (int dr = -1; dr <= 1; dr++)
                for (int o = -1; o <= 1; o++) {
                    double x = cx + (r + dr) * ca + o * sa, y = cy - (r + dr) * sa + o * ca, t;
                    long ix = lround(x), iy = lround(y);
                    if (!sci_polar_sample_point(work, x, y, &t))
                        continue;
                    if (others && others[(size_t)iy * work->width + (size_t)ix])
                        continue;
                    s += t - bg;
                    c++;
                }
            if (c == 0)
                break; /* off the image */
            if (s / c > thr) {
                last = r;
                gap = 0;
            } else if (++gap > 8) {
                break;
            }
        }
        if (dir < 0)
            prof_lo = last;
        else
            prof_hi = last;
    }
    *lo = fmin(*lo, prof_lo);
    *hi = fmax(*hi, prof_hi);
}

/* The peak radius of the brightest cross order (1, 1) near 45 deg from the lobes, between
 * 1.40 and 1.75 times the first-order radius rpk (0: none 10 sigma over the noise). */
static double cross_order_radius(const sc_image *work, double bg, const unsigned char *others, double cx,
                                 double cy, double lobe0_deg, double rpk, double sigma)
{
    double best = 0, rbest = 0;
    for (int k = 0; k < 4; k++) {
        double a = (lobe0_deg + 45.0 + 90.0 * k) * M_PI / 180.0, ca = cos(a), sa = sin(a);
        for (double r = 1.40 * rpk; r <= 1.75 * rpk; r += 0.5) {
            double s = 0, t;
            int c = 0;
            for (int o = -1; o <= 1; o++) {
                double x = cx + r * ca + o * sa, y = cy - r * sa + o * ca;
                if (!sci_polar_sample_point(work, x, y, &t))
                    continue;
                if (others && others[(size_t)lround(y) * work->width + (size_t)lround(x)])
                    continue;
                s += t - bg;
                c++;
            }
            if (c == 3 && s / 3 > best) {
                best = s / 3;
                rbest = r;
            }
        }
    }
    return best > 10.0 * sigma ? rbest : 0;
}

/* sin of the diffraction angle and the wavelength of the lobe peak (see sc_psf). With the
 * focal length F in px: r = F tan(asin(alpha)). From the cross orders alone: their radius
 * ratio rho = sqrt 2 sqrt(1 - alpha^2) / sqrt(1 - 2 alpha^2), so with q = rho^2 / 2,
 * alpha^2 = (q - 1) / (2 q - 1). */
static void colour_estimate(sc_psf *p, double rpk, double r11, const sc_calibrate_options *opts)
{
    double alpha = 0;
    if (r11 > 0)
        p->cross_order_ratio = r11 / rpk;
    if (opts->focal_px > 0) {
        alpha = sin(atan(rpk / opts->focal_px));
    } else if (r11 > 0) {
        double q = 0.5 * (r11 / rpk) * (r11 / rpk);
        if (q > 1.0)
            alpha = sqrt((q - 1.0) / (2.0 * q - 1.0));
    }
    if (!(alpha > 0 && alpha < 0.7))
        return;
    p->sin_diffraction = alpha;
    if (opts->lines_per_mm > 0)
        p->wavelength_nm = alpha * 1e6 / opts->lines_per_mm;
}

sc_status sci_psf_measure_lobes(const sc_image *work, const sc_image *raw, double cx, double cy,
                               double hr, double sigma, double sat,
                               const sc_calibrate_options *opts, const sci_lobe_hint *hint,
                               sc_psf *p, const char *name, sc_error *err)
{
    double bg = p->background_dn;
    double r_in = fmax(6.0, 3.0 * hr + 4.0);
    double W = (double)work->width - 1, H = (double)work->height - 1;
    double r_out = fmax(fmax(hypot(cx, cy), hypot(W - cx, cy)), fmax(hypot(cx, H - cy), hypot(W - cx, H - cy)));
    r_out = fmin(r_out, 6000.0);
    if (r_out <= r_in + 4)
        return SC_ERR_NODATA;
    size_t nr = (size_t)((r_out - r_in) / DR);
    double *P = sci_alloc_large(nr * NPHI, sizeof *P);
    unsigned char *valid = sci_alloc_large(nr * NPHI, 1);
    double *A = calloc(NPHI, sizeof *A);
    if (!P || !valid || !A) {
        free(P);
        free(valid);
        free(A);
        return sc_error_set(err, SC_ERR_NOMEM, "%s: out of memory", name);
    }
    sci_polar_resample(work, cx, cy, r_in, DR, nr, 0.0, 360.0 / NPHI, NPHI, P, valid);
    /* valid: 1 this source's to read, 2 on the image but another source's light, 0 off. */
    if (hint && hint->others) {
        /* Other sources' DC spots and orders are not this source's light: off the image,
         * as far as this source is concerned. */
        for (size_t j = 0; j < NPHI; j++) {
            double a = (double)j * (2.0 * M_PI / NPHI), ca = cos(a), sa = sin(a);
            for (size_t i = 0; i < nr; i++) {
                double r = r_in + DR * (double)i;
                long x = lround(cx + r * ca), y = lround(cy - r * sa);
                if (x >= 0 && y >= 0 && x < (long)work->width && y < (long)work->height &&
                    hint->others[(size_t)y * work->width + (size_t)x])
                    valid[i * NPHI + j] = valid[i * NPHI + j] ? 2 : 0;
            }
        }
    }
    double thr = 3.0 * sigma;
    for (size_t i = 0; i < nr; i++)
        for (size_t j = 0; j < NPHI; j++) {
            double v = P[i * NPHI + j] - bg;
            P[i * NPHI + j] = valid[i * NPHI + j] == 1 ? v : 0;
            if (valid[i * NPHI + j] == 1 && v > thr)
                A[j] += v - thr;
        }
    size_t j1 = 0;
    for (size_t j = 1; j < NPHI; j++)
        if (A[j] > A[j1])
            j1 = j;
    sc_status result = SC_OK;
    if (!(A[j1] > 0)) {
        result = SC_ERR_NODATA;
        goto done;
    }
    double phi1 = (double)j1 * 360.0 / NPHI;
    if (hint) {
        /* The star test's lattice: the strongest of its four directions. */
        size_t jb = 0;
        double ab = -INFINITY;
        for (int k = 0; k < 4; k++) {
            long jc = lround((hint->lattice_deg + 90.0 * k) / (360.0 / NPHI));
            double s = 0;
            for (int dj = -2; dj <= 2; dj++)
                s += A[(size_t)(((jc + dj) % NPHI + NPHI) % NPHI)];
            if (s > ab) {
                ab = s;
                jb = (size_t)((jc % NPHI + NPHI) % NPHI);
            }
        }
        phi1 = hint->lattice_deg + 90.0 * lround(((double)jb * 360.0 / NPHI - hint->lattice_deg) / 90.0);
        phi1 = fmod(phi1 + 360.0, 360.0);
    }
    /* Lobe 0 is order (1, 0): the first-order lobe within 45 deg of display angle 0. */
    double phi_strong = phi1;
    phi1 -= 90.0 * floor(phi1 / 90.0 + 0.5);
    /* Measure the strongest lobe first: it sets the radius the others are sought at. */
    int k_strong = (int)(((long)lround((phi_strong - phi1) / 90.0) % 4 + 4) % 4);
    /* The first-order lobes of a double-axis grating sit 90 deg apart. */
    size_t measured = 0;
    double offset_sum = 0, best_snr = 0, r_ref = 0;
    for (int pass = 0; pass < 4; pass++) {
        int k = (k_strong + pass) % 4;
        double phi = phi1 + 90.0 * k;
        int jc = (int)lround(phi / (360.0 / NPHI));
        /* Radial profile of this direction, +-2 deg. */
        double best = -INFINITY;
        size_t ipk = 0, nvalid = 0, ntot = 0;
        double *R = calloc(nr, sizeof *R);
        if (!R) {
            result = sc_error_set(err, SC_ERR_NOMEM, "%s: out of memory", name);
            goto done;
        }
        /* The first lobe (the strongest direction) sets the first-order radius; the
         * others, of the same order, are searched within 25 % of it so that the DC
         * spot's wings or another source's light cannot pose as a lobe. */
        size_t ilo = 0, ihi = nr;
        if (hint && hint->radius_px > 0 && r_ref == 0)
            r_ref = hint->radius_px;
        if ((pass > 0 || hint) && r_ref > 0) {
            double a = (0.75 * r_ref - r_in) / DR, b = (1.25 * r_ref - r_in) / DR;
            ilo = a > 0 ? (size_t)a : 0;
            ihi = b < (double)nr ? (size_t)b : nr;
            if (ihi <= ilo)
                ihi = ilo + 1 < nr ? ilo + 1 : nr;
        }
        for (size_t i = 0; i < nr; i++) {
            double s = 0;
            int c = 0;
            for (int dj = -4; dj <= 4; dj++) {
                size_t j = (size_t)((jc + dj) % NPHI + NPHI) % NPHI;
                ntot++;
                if (valid[i * NPHI + j] == 1) {
                    s += P[i * NPHI + j];
                    c++;
                    nvalid++;
                }
            }
            R[i] = c ? s / c : 0;
            if (i >= ilo && i < ihi && R[i] > best) {
                best = R[i];
                ipk = i;
            }
        }
        /* The lobe's radial extent: where its profile stands out of the image noise (3
         * sigma of a mean of 9 samples), not a fraction of its peak, so that a phosphor
         * LED's lobe spans its blue line and its broad band; gaps of a few px are
         * bridged (the dip between the two). */
        double noise_mean = 3.0 * sigma / sqrt(9.0);
        double floor_level = noise_mean;
        size_t lo = ipk, hi = ipk;
        double rpk = r_in + DR * (double)ipk;
        if (pass == 0)
            r_ref = rpk;
        for (size_t i = ipk, gap = 0; i-- > 0 && r_in + DR * (double)i > 0.55 * rpk;) {
            if (R[i] > floor_level) {
                lo = i;
                gap = 0;
            } else if (++gap > 4) {
                break;
            }
        }
        for (size_t i = ipk + 1, gap = 0; i < nr && r_in + DR * (double)i < 1.75 * rpk; i++) {
            if (R[i] > floor_level) {
                hi = i;
                gap = 0;
            } else if (++gap > 4) {
                break;
            }
        }
        /* Peak pixel over noise inside the lobe band. */
        double peakpix = 0;
        size_t band_valid = 0, band_total = 0;
        for (size_t i = lo; i <= hi; i++)
            for (int dj = -4; dj <= 4; dj++) {
                size_t j = (size_t)((jc + dj) % NPHI + NPHI) % NPHI;
                band_total++;
                if (valid[i * NPHI + j]) {
                    band_valid++; /* on the image (masked or not) */
                    if (P[i * NPHI + j] > peakpix)
                        peakpix = P[i * NPHI + j];
                }
            }
        free(R);
        double snr = peakpix / fmax(sigma, 1e-30);
        int on_image = band_total && (double)band_valid >= 0.98 * (double)band_total && nvalid > 0;
        int present = on_image && snr >= opts->min_lobe_snr && best > noise_mean;
        p->lobe_measured[k] = present;
        p->lobe_angle_deg[k] = wrap180(phi);
        p->lobe_radius_px[k] = rpk;
        if (present) {
            double ang, fwhm;
            fine_lobe(work, bg, cx, cy, rpk, phi, &ang, &fwhm);
            p->lobe_angle_deg[k] = wrap180(ang);
            offset_sum += wrap180(ang - 90.0 * k - phi1);
            if (measured == 0 || snr > best_snr)
                p->angular_fwhm_deg = fwhm;
            if (snr > best_snr)
                best_snr = snr;
            double rlo = r_in + DR * (double)lo, rhi = r_in + DR * (double)hi;
            thin_extent(work, bg, hint ? hint->others : NULL, cx, cy, ang, rpk, sigma, &rlo, &rhi);
            if (measured == 0 || rlo < p->r_min_px)
                p->r_min_px = rlo;
            if (measured == 0 || rhi > p->r_max_px)
                p->r_max_px = rhi;
            measured++;
        }
    }
    if (measured == 0) {
        result = SC_ERR_NODATA;
        goto done;
    }
    p->lobe_count = 4;
    p->period_deg = 90.0;
    p->lobe_snr = best_snr;
    {
        double rsum = 0;
        int nm = 0;
        for (int k = 0; k < 4; k++)
            if (p->lobe_measured[k]) {
                rsum += p->lobe_radius_px[k];
                nm++;
            }
        double rpk = rsum / nm;
        double lobe0 = p->lobe_angle_deg[0];
        for (int k = 0; k < 4; k++)
            if (p->lobe_measured[k]) {
                lobe0 = p->lobe_angle_deg[k] - 90.0 * k;
                break;
            }
        double r11 = cross_order_radius(work, bg, hint ? hint->others : NULL, cx, cy, lobe0, rpk, sigma);
        colour_estimate(p, rpk, r11, opts);
    }
    double off = offset_sum / (double)measured;
    for (int k = 0; k < 4; k++)
        if (!p->lobe_measured[k]) {
            p->lobe_angle_deg[k] = wrap180(phi1 + off + 90.0 * k);
            p->lobe_radius_px[k] = 0;
        }
    for (int k = 0; k < 4; k++)
        if (!p->lobe_measured[k])
            for (int q = 0; q < 4; q++)
                if (p->lobe_measured[q]) {
                    p->lobe_radius_px[k] = p->lobe_radius_px[q];
                    break;
                }
    /* Kernel: background-subtracted crop, saturated pixels zeroed, band sum 1. */
    {
        double R = p->r_max_px + 8.0;
        long x0 = (long)floor(cx - R), x1 = (long)ceil(cx + R);
        long y0 = (long)floor(cy - R), y1 = (long)ceil(cy + R);
        if (x0 < 0)
            x0 = 0;
        if (y0 < 0)
            y0 = 0;
        if (x1 > (long)work->width - 1)
            x1 = (long)work->width - 1;
        if (y1 > (long)work->height - 1)
            y1 = (long)work->height - 1;
        size_t kw = (size_t)(x1 - x0 + 1), kh = (size_t)(y1 - y0 + 1);
        if ((result = sc_image_alloc(&p->kernel, kw, kh, err)))
            goto done;
        p->kernel_cx = cx - (double)x0;
        p->kernel_cy = cy - (double)y0;
        double band_sum = 0;
        size_t nsat = 0;
        const double rmin2 = p->r_min_px * p->r_min_px, rmax2 = p->r_max_px * p->r_max_px;
        for (size_t y = 0; y < kh; y++)
            for (size_t x = 0; x < kw; x++) {
                size_t src = (y + (size_t)y0) * work->width + x + (size_t)x0;
                double v = work->data[src] - bg;
                if (hint && hint->others && hint->others[src])
                    v = 0;
                if (sat > 0 && raw->data[src] >= sat) {
                    v = 0;
                    nsat++;
                    if (hypot((double)x - p->kernel_cx, (double)y - p->kernel_cy) <= 3.0 * hr + 4.0)
                        p->dc_saturated = 1;
                }
                p->kernel.data[y * kw + x] = (float)v;
                double ddx = (double)x - p->kernel_cx, ddy = (double)y - p->kernel_cy;
                double r2 = ddx * ddx + ddy * ddy;
                if (v > 0 && r2 >= rmin2 && r2 <= rmax2)
                    band_sum += v;
            }
        p->saturated_pixels = nsat;
        if (!(band_sum > 0)) {
            sc_image_free(&p->kernel);
            result = SC_ERR_NODATA;
            goto done;
        }
        for (size_t i = 0; i < kw * kh; i++)
            p->kernel.data[i] = (float)(p->kernel.data[i] / band_sum);
    }
    sci_psf_higher_orders(work, hint ? hint->others : NULL, r_in, sigma, p);
done:
    free(P);
    free(valid);
    free(A);
    return result;
}
