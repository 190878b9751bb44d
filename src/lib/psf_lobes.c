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

/* The coarse search starts clear of the DC spot: this many of its half radii and px out
 * (6 px at least), and reads no farther than MAX_SEARCH_RADIUS_PX. */
#define DC_CLEAR_HALF_RADII 3.0
#define DC_CLEAR_PX 4.0
#define MIN_SEARCH_RADIUS_PX 6.0
#define MAX_SEARCH_RADIUS_PX 6000.0
/* Light this many sigmas over the background counts towards a direction's energy. */
#define DIRECTION_SIGMAS 3.0
/* Bins either side of the star test's lattice directions summed to pick the strongest. */
#define LATTICE_HALF_BINS 2
/* Lobes after the first (the same order) are searched within this share of its radius. */
#define RADIUS_SEARCH_SHARE 0.25
/* A lobe's radial profile: the mean over +-this many bins (+-2 deg). */
#define PROFILE_HALF_BINS 4
/* The lobe's radial extent: where its profile stands this many sigmas of a mean of 9
 * samples over the noise, gaps of up to EXTENT_GAP_STEPS radial steps bridged, within
 * EXTENT_MIN..EXTENT_MAX times its peak radius (inside the DC wings, short of the second
 * orders). */
#define EXTENT_SIGMAS 3.0
#define EXTENT_GAP_STEPS 4
#define EXTENT_MIN 0.55
#define EXTENT_MAX 1.75
/* A lobe is on the image when this share of its band's samples is. */
#define ON_IMAGE_SHARE 0.98
/* The kernel crop reaches this far past the band's outer radius, px. */
#define KERNEL_MARGIN_PX 8.0
/* The kernel's lobes are modelled when the brightest lobe pixel stands under this many
 * sigmas of the calibration's noise (psf_separable.c, or psf_smooth.c for a saturated DC
 * spot); the figures below are the low-rank model's (psf_smooth.c), the first one. Measured on the white40k_cw rig
 * (tests/scenes/acc-faintcal5.json, 40 kHz sine of 60 %): lobe SNR 10 and 15, percent
 * flicker off by +30 points with the raw crop, within 1.6 with the model; at 26 and 79 the
 * raw crop is the better (+3.9 and +3.1 points against +8.4 and +4.3 modelled: the model's
 * rank misses some of a white LED's broad lobe). */
#define KERNEL_MODEL_MAX_SNR 20.0
/* Periods round the circle (the double-axis grating's four first-order lobes). */
#define LOBES SC_PSF_GRATING_LOBES

/* The coarse polar view of the calibration image about one source. */
typedef struct coarse_polar {
    double r_in;          /* the first radius */
    size_t nr;            /* radii, DR apart */
    double *P;            /* nr x NPHI: background-subtracted light, 0 where not this source's */
    unsigned char *valid; /* 1 this source's to read, 2 on the image but another source's light, 0 off */
    double *A;            /* NPHI: each direction's light over DIRECTION_SIGMAS sigmas */
} coarse_polar;

static void coarse_polar_free(coarse_polar *c)
{
    free(c->P);
    free(c->valid);
    free(c->A);
}

static size_t bin_wrap(long j)
{
    return (size_t)((j % NPHI + NPHI) % NPHI);
}

/* Reads the coarse polar view; SC_ERR_NODATA (no message) when the image leaves no room
 * past the DC spot. */
static sc_status coarse_polar_read(const sc_image *work, double cx, double cy, double hr, double bg, double sigma,
                                   const sci_lobe_hint *hint, coarse_polar *c, const char *name, sc_error *err)
{
    memset(c, 0, sizeof *c);
    double r_in = fmax(MIN_SEARCH_RADIUS_PX, DC_CLEAR_HALF_RADII * hr + DC_CLEAR_PX);
    double W = (double)work->width - 1, H = (double)work->height - 1;
    double r_out = fmax(fmax(hypot(cx, cy), hypot(W - cx, cy)), fmax(hypot(cx, H - cy), hypot(W - cx, H - cy)));
    r_out = fmin(r_out, MAX_SEARCH_RADIUS_PX);
    if (r_out <= r_in + 4)
        return SC_ERR_NODATA;
    size_t nr = (size_t)((r_out - r_in) / DR);
    c->r_in = r_in;
    c->nr = nr;
    c->P = sci_alloc_large(nr * NPHI, sizeof *c->P);
    c->valid = sci_alloc_large(nr * NPHI, 1);
    c->A = calloc(NPHI, sizeof *c->A);
    if (!c->P || !c->valid || !c->A) {
        coarse_polar_free(c);
        return sc_error_set(err, SC_ERR_NOMEM, "%s: out of memory", name);
    }
    double *P = c->P;
    unsigned char *valid = c->valid;
    sci_polar_resample(work, cx, cy, r_in, DR, nr, 0.0, 360.0 / NPHI, NPHI, P, valid);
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
    double thr = DIRECTION_SIGMAS * sigma;
    for (size_t i = 0; i < nr; i++)
        for (size_t j = 0; j < NPHI; j++) {
            double v = P[i * NPHI + j] - bg;
            P[i * NPHI + j] = valid[i * NPHI + j] == 1 ? v : 0;
            if (valid[i * NPHI + j] == 1 && v > thr)
                c->A[j] += v - thr;
        }
    return SC_OK;
}

/* The brightest direction *phi, deg: the brightest bin, or, with the star test's
 * lattice, the strongest of its four directions. 0 when no direction has light. */
static int strongest_direction(const double *A, const sci_lobe_hint *hint, double *phi)
{
    size_t j1 = 0;
    for (size_t j = 1; j < NPHI; j++)
        if (A[j] > A[j1])
            j1 = j;
    if (!(A[j1] > 0))
        return 0;
    double phi1 = (double)j1 * 360.0 / NPHI;
    *phi = phi1;
    if (!hint)
        return 1;
    size_t jb = 0;
    double ab = -INFINITY;
    for (int k = 0; k < LOBES; k++) {
        long jc = lround((hint->lattice_deg + 90.0 * k) / (360.0 / NPHI));
        double s = 0;
        for (int dj = -LATTICE_HALF_BINS; dj <= LATTICE_HALF_BINS; dj++)
            s += A[bin_wrap(jc + dj)];
        if (s > ab) {
            ab = s;
            jb = bin_wrap(jc);
        }
    }
    phi1 = hint->lattice_deg + 90.0 * lround(((double)jb * 360.0 / NPHI - hint->lattice_deg) / 90.0);
    *phi = fmod(phi1 + 360.0, 360.0);
    return 1;
}

/* The lobes measured so far. */
typedef struct lobe_search {
    double phi1;       /* lobe 0's coarse angle, within 45 deg of 0 */
    double r_ref;      /* the first-order radius the first lobe set (or the hint's) */
    size_t measured;
    double offset_sum; /* of the measured lobes' angles from phi1 + 90 k */
    double best_snr;
} lobe_search;

/* The radial profile R (nr) of direction bin jc (mean over +-PROFILE_HALF_BINS of this
 * source's samples) and its peak in [ilo, ihi); *nvalid counts the samples read. */
static void radial_profile(const coarse_polar *c, int jc, size_t ilo, size_t ihi, double *R, size_t *ipk,
                           double *best, size_t *nvalid)
{
    *best = -INFINITY;
    *ipk = 0;
    *nvalid = 0;
    for (size_t i = 0; i < c->nr; i++) {
        double s = 0;
        int n = 0;
        for (int dj = -PROFILE_HALF_BINS; dj <= PROFILE_HALF_BINS; dj++) {
            size_t j = bin_wrap(jc + dj);
            if (c->valid[i * NPHI + j] == 1) {
                s += c->P[i * NPHI + j];
                n++;
                (*nvalid)++;
            }
        }
        R[i] = n ? s / n : 0;
        if (i >= ilo && i < ihi && R[i] > *best) {
            *best = R[i];
            *ipk = i;
        }
    }
}

/* The run of radii about the peak ipk where the profile stands over floor_level, gaps of
 * up to EXTENT_GAP_STEPS bridged, within EXTENT_MIN..EXTENT_MAX of rpk. */
static void profile_extent(const coarse_polar *c, const double *R, size_t ipk, double rpk, double floor_level,
                           size_t *lo, size_t *hi)
{
    *lo = *hi = ipk;
    for (size_t i = ipk, gap = 0; i-- > 0 && c->r_in + DR * (double)i > EXTENT_MIN * rpk;) {
        if (R[i] > floor_level) {
            *lo = i;
            gap = 0;
        } else if (++gap > EXTENT_GAP_STEPS) {
            break;
        }
    }
    for (size_t i = ipk + 1, gap = 0; i < c->nr && c->r_in + DR * (double)i < EXTENT_MAX * rpk; i++) {
        if (R[i] > floor_level) {
            *hi = i;
            gap = 0;
        } else if (++gap > EXTENT_GAP_STEPS) {
            break;
        }
    }
}

/* Peak pixel over noise inside the lobe band [lo, hi] about bin jc, and how much of the
 * band lies on the image (masked or not). */
static double band_peak(const coarse_polar *c, int jc, size_t lo, size_t hi, size_t *band_valid, size_t *band_total)
{
    double peakpix = 0;
    *band_valid = *band_total = 0;
    for (size_t i = lo; i <= hi; i++)
        for (int dj = -PROFILE_HALF_BINS; dj <= PROFILE_HALF_BINS; dj++) {
            size_t j = bin_wrap(jc + dj);
            (*band_total)++;
            if (c->valid[i * NPHI + j]) {
                (*band_valid)++;
                if (c->P[i * NPHI + j] > peakpix)
                    peakpix = c->P[i * NPHI + j];
            }
        }
    return peakpix;
}

/* Lobe k, the pass-th measured (the strongest first: it sets the radius the others are
 * sought at). */
static sc_status lobe_measure(const sc_image *work, const coarse_polar *c, double cx, double cy, double sigma,
                              const sc_calibrate_options *opts, const sci_lobe_hint *hint, int k, int pass,
                              lobe_search *ls, sc_psf *p, const char *name, sc_error *err)
{
    double bg = p->background_dn;
    double phi = ls->phi1 + 90.0 * k;
    int jc = (int)lround(phi / (360.0 / NPHI));
    double *R = calloc(c->nr, sizeof *R);
    if (!R)
        return sc_error_set(err, SC_ERR_NOMEM, "%s: out of memory", name);
    /* The first lobe (the strongest direction) sets the first-order radius; the others,
     * of the same order, are searched within RADIUS_SEARCH_SHARE of it so that the DC
     * spot's wings or another source's light cannot pose as a lobe. */
    size_t ilo = 0, ihi = c->nr;
    if (hint && hint->radius_px > 0 && ls->r_ref == 0)
        ls->r_ref = hint->radius_px;
    if ((pass > 0 || hint) && ls->r_ref > 0) {
        double a = ((1.0 - RADIUS_SEARCH_SHARE) * ls->r_ref - c->r_in) / DR;
        double b = ((1.0 + RADIUS_SEARCH_SHARE) * ls->r_ref - c->r_in) / DR;
        ilo = a > 0 ? (size_t)a : 0;
        ihi = b < (double)c->nr ? (size_t)b : c->nr;
        if (ihi <= ilo)
            ihi = ilo + 1 < c->nr ? ilo + 1 : c->nr;
    }
    size_t ipk, nvalid;
    double best;
    radial_profile(c, jc, ilo, ihi, R, &ipk, &best, &nvalid);
    /* The lobe's radial extent: where its profile stands out of the image noise, not a
     * fraction of its peak, so that a phosphor LED's lobe spans its blue line and its
     * broad band; gaps of a few px are bridged (the dip between the two). */
    double noise_mean = EXTENT_SIGMAS * sigma / sqrt(9.0);
    double rpk = c->r_in + DR * (double)ipk;
    if (pass == 0)
        ls->r_ref = rpk;
    size_t lo, hi;
    profile_extent(c, R, ipk, rpk, noise_mean, &lo, &hi);
    free(R);
    size_t band_valid, band_total;
    double peakpix = band_peak(c, jc, lo, hi, &band_valid, &band_total);
    double snr = peakpix / fmax(sigma, 1e-30);
    int on_image = band_total && (double)band_valid >= ON_IMAGE_SHARE * (double)band_total && nvalid > 0;
    int present = on_image && snr >= opts->min_lobe_snr && best > noise_mean;
    /* A faint calibration's lobe the coarse bins dilute: sought along its lattice ray
     * over the star's band (psf_lobe_match.c). Only while no lobe, nor this one's band,
     * stands out brightly, so that a bright calibration is measured as it was. */
    sci_lobe_matched mt = {0};
    if (!present && nvalid > 0 && hint && ls->r_ref > 0 && ls->best_snr < KERNEL_MODEL_MAX_SNR &&
        snr < KERNEL_MODEL_MAX_SNR) {
        double ra = hint->r_lo_px > 0 ? hint->r_lo_px : (1.0 - RADIUS_SEARCH_SHARE) * ls->r_ref;
        double rb = hint->r_hi_px > ra ? hint->r_hi_px : (1.0 + RADIUS_SEARCH_SHARE) * ls->r_ref;
        if (sci_lobe_match(work, bg, hint->others, cx, cy, phi, ra, rb, sigma, &mt) && mt.present) {
            rpk = mt.r_peak_px;
            if (pass == 0)
                ls->r_ref = rpk;
            double a = (mt.r_lo_px - c->r_in) / DR, b = (mt.r_hi_px - c->r_in) / DR;
            lo = a > 0 ? (size_t)a : 0;
            hi = b > 0 ? (size_t)b : 0;
            hi = hi < c->nr ? hi : c->nr - 1;
            lo = lo < hi ? lo : hi;
            peakpix = band_peak(c, jc, lo, hi, &band_valid, &band_total);
            snr = peakpix / fmax(sigma, 1e-30);
            /* on the image judged on the lobe's own band (the coarse extent of a faint
             * lobe follows the noise, off the sensor too) */
            on_image = band_total && (double)band_valid >= ON_IMAGE_SHARE * (double)band_total;
            present = on_image && snr >= opts->min_lobe_snr;
        } else {
            mt.present = 0;
        }
    }
    p->lobe_measured[k] = present;
    p->lobe_angle_deg[k] = wrap180(phi);
    p->lobe_radius_px[k] = rpk;
    if (!present)
        return SC_OK;
    double ang, fwhm;
    fine_lobe(work, bg, cx, cy, rpk, phi, &ang, &fwhm);
    p->lobe_angle_deg[k] = wrap180(ang);
    ls->offset_sum += wrap180(ang - 90.0 * k - ls->phi1);
    if (ls->measured == 0 || snr > ls->best_snr)
        p->angular_fwhm_deg = fwhm;
    if (snr > ls->best_snr)
        ls->best_snr = snr;
    double rlo = mt.present ? mt.r_lo_px : c->r_in + DR * (double)lo;
    double rhi = mt.present ? mt.r_hi_px : c->r_in + DR * (double)hi;
    thin_extent(work, bg, hint ? hint->others : NULL, cx, cy, ang, rpk, sigma, &rlo, &rhi);
    if (ls->measured == 0 || rlo < p->r_min_px)
        p->r_min_px = rlo;
    if (ls->measured == 0 || rhi > p->r_max_px)
        p->r_max_px = rhi;
    ls->measured++;
    return SC_OK;
}

/* The lobes off the image: their angles from the measured ones' mean offset, their radius
 * the first measured lobe's. */
static void lobes_infer(const lobe_search *ls, sc_psf *p)
{
    double off = ls->offset_sum / (double)ls->measured;
    for (int k = 0; k < LOBES; k++)
        if (!p->lobe_measured[k]) {
            p->lobe_angle_deg[k] = wrap180(ls->phi1 + off + 90.0 * k);
            p->lobe_radius_px[k] = 0;
        }
    for (int k = 0; k < LOBES; k++)
        if (!p->lobe_measured[k])
            for (int q = 0; q < LOBES; q++)
                if (p->lobe_measured[q]) {
                    p->lobe_radius_px[k] = p->lobe_radius_px[q];
                    break;
                }
}

/* Kernel: background-subtracted crop, other sources' light and saturated pixels zeroed,
 * band sum 1. SC_ERR_NODATA (no message) when the band holds no light. */
static sc_status kernel_extract(const sc_image *work, const sc_image *raw, double cx, double cy, double hr,
                                double sat, const sci_lobe_hint *hint, sc_psf *p, sc_error *err)
{
    double bg = p->background_dn;
    double R = p->r_max_px + KERNEL_MARGIN_PX;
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
    sc_status st = sc_image_alloc(&p->kernel, kw, kh, err);
    if (st)
        return st;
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
                if (hypot((double)x - p->kernel_cx, (double)y - p->kernel_cy) <= DC_CLEAR_HALF_RADII * hr + DC_CLEAR_PX)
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
        return SC_ERR_NODATA;
    }
    for (size_t i = 0; i < kw * kh; i++)
        p->kernel.data[i] = (float)(p->kernel.data[i] / band_sum);
    return SC_OK;
}

/* Faint lobes: the kernel's lobes are replaced by their low-rank model (psf_smooth.c), so
 * the kernel does not carry the calibration's noise into every recovery (issue 12 point
 * 6). The pixels kernel_extract zeroed (other sources' light, saturated pixels) are the
 * model's holes. */
static sc_status kernel_model(const sc_image *work, const sc_image *raw, double cx, double cy, double hr,
                              double sat, const sci_lobe_hint *hint, sc_psf *p, sc_error *err)
{
    if (!(p->lobe_snr < KERNEL_MODEL_MAX_SNR))
        return SC_OK;
    size_t kw = p->kernel.width, kh = p->kernel.height, x0 = (size_t)lround(cx - p->kernel_cx),
           y0 = (size_t)lround(cy - p->kernel_cy);
    unsigned char *zeroed = calloc(kw * kh, 1);
    if (!zeroed)
        return sc_error_set(err, SC_ERR_NOMEM, "out of memory for the kernel's model");
    for (size_t y = 0; y < kh; y++)
        for (size_t x = 0; x < kw; x++) {
            size_t src = (y + y0) * work->width + x + x0;
            zeroed[y * kw + x] = (hint && hint->others && hint->others[src]) || (sat > 0 && raw->data[src] >= sat);
        }
    /* the DC spot's profile when it is there to read (psf_separable.c), else the
     * lobes' low-rank model */
    int done = 0;
    sc_status st = sci_psf_separable_kernel(p, zeroed, hr, &done, err);
    size_t rank;
    if (!st && !done)
        st = sci_psf_smooth_kernel(p, zeroed, &rank, err);
    free(zeroed);
    return st;
}

sc_status sci_psf_measure_lobes(const sc_image *work, const sc_image *raw, double cx, double cy,
                               double hr, double sigma, double sat,
                               const sc_calibrate_options *opts, const sci_lobe_hint *hint,
                               sc_psf *p, const char *name, sc_error *err)
{
    coarse_polar c;
    sc_status result = coarse_polar_read(work, cx, cy, hr, p->background_dn, sigma, hint, &c, name, err);
    if (result)
        return result;
    double strongest;
    if (!strongest_direction(c.A, hint, &strongest)) {
        coarse_polar_free(&c);
        return SC_ERR_NODATA;
    }
    /* Lobe 0 is order (1, 0): the first-order lobe within 45 deg of display angle 0. */
    lobe_search ls = {strongest - 90.0 * floor(strongest / 90.0 + 0.5), 0, 0, 0, 0};
    /* Measure the strongest lobe first: it sets the radius the others are sought at. The
     * first-order lobes of a double-axis grating sit 90 deg apart. */
    int k_strong = (int)(((long)lround((strongest - ls.phi1) / 90.0) % LOBES + LOBES) % LOBES);
    for (int pass = 0; pass < LOBES && !result; pass++)
        result = lobe_measure(work, &c, cx, cy, sigma, opts, hint, (k_strong + pass) % LOBES, pass, &ls, p, name, err);
    coarse_polar_free(&c);
    if (result)
        return result;
    if (ls.measured == 0)
        return SC_ERR_NODATA;
    p->lobe_count = LOBES;
    p->period_deg = SC_PSF_PERIOD_DEG;
    p->lobe_snr = ls.best_snr;
    lobes_infer(&ls, p);
    if ((result = kernel_extract(work, raw, cx, cy, hr, sat, hint, p, err)) ||
        (result = kernel_model(work, raw, cx, cy, hr, sat, hint, p, err)))
        return result;
    /* the colour and the higher orders come once every source is measured (the lens is
     * one: psf_colour.c, psf_orders.c, called by psf_calibrate.c) */
    return SC_OK;
}

double sci_psf_dc_clear_radius(double dc_half_radius)
{
    return fmax(MIN_SEARCH_RADIUS_PX, DC_CLEAR_HALF_RADII * dc_half_radius + DC_CLEAR_PX);
}
