/* A calibration of one colour serving a source of another (issue 11 item 4): the lobe
 * radius scales with the wavelength (DESIGN.md, the grating equation; to first order in
 * the small angles, exactly so for tan(asin) over the band of one source), so the kernel
 * is stretched radially about its DC spot to the lobe radius the frame shows. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "internal/calib_internal.h"
#include "internal/polar.h"

#define NPHI 720

sc_status sc_psf_frame_lobe_radius(const sc_image *frame, double x, double y, const sc_psf *psf,
                                   double *radius, sc_error *err)
{
    *radius = 0;
    double bg, sigma;
    sc_status st = sci_image_background(frame, &bg, &sigma, err);
    if (st)
        return st;
    double rpk = 0;
    int nm = 0;
    for (size_t k = 0; k < psf->lobe_count && k < SC_PSF_MAX_LOBES; k++)
        if (psf->lobe_measured[k]) {
            rpk += psf->lobe_radius_px[k];
            nm++;
        }
    if (!nm)
        return SC_OK;
    rpk /= nm;
    /* visible light spans under a factor 2 in wavelength either way */
    double r0 = fmax(8.0, 0.5 * rpk), r1 = 2.0 * rpk;
    size_t nr = (size_t)(r1 - r0) + 1;
    double *ring = malloc(NPHI * sizeof *ring), *prof = calloc(nr, sizeof *prof);
    unsigned char *ok = malloc(NPHI);
    if (!ring || !prof || !ok) {
        free(ring);
        free(prof);
        free(ok);
        return sc_error_set(err, SC_ERR_NOMEM, "out of memory");
    }
    double best = 0;
    size_t ib = 0;
    for (size_t i = 0; i < nr; i++) {
        size_t c = sci_polar_resample(frame, x, y, r0 + (double)i, 1.0, 1, 0.0, 360.0 / NPHI, NPHI, ring, ok);
        double s = 0;
        for (size_t j = 0; j < NPHI; j++)
            if (ok[j])
                s += ring[j] - bg;
        prof[i] = c ? s / (double)c : 0;
    }
    /* 5 px smoothing, then the peak: the first orders' ring outshines the cross orders'
     * (spread over 1.4 times the circumference) */
    for (size_t i = 2; i + 2 < nr; i++) {
        double m = (prof[i - 2] + prof[i - 1] + prof[i] + prof[i + 1] + prof[i + 2]) / 5.0;
        if (m > best) {
            best = m;
            ib = i;
        }
    }
    /* a lit ring stands out of the noise of a mean over the ring's samples */
    if (best > 5.0 * sigma / sqrt(0.25 * NPHI))
        *radius = r0 + (double)ib;
    free(ring);
    free(prof);
    free(ok);
    return SC_OK;
}

sc_status sc_psf_scaled(const sc_psf *in, double scale, sc_psf *out, sc_error *err)
{
    *out = *in;
    memset(&out->kernel, 0, sizeof out->kernel);
    size_t w = (size_t)ceil((double)in->kernel.width * scale), h = (size_t)ceil((double)in->kernel.height * scale);
    sc_status st = sc_image_alloc(&out->kernel, w, h, err);
    if (st)
        return st;
    out->kernel_cx = in->kernel_cx * scale;
    out->kernel_cy = in->kernel_cy * scale;
    /* Radially stretched, tangentially not: the lobe's spot (lens blur, the source's own
     * size) keeps its size in pixels, so at the larger radius it spans fewer degrees. Each
     * point is mapped about the nearest lobe's direction: radius r / scale, angle offset
     * from that lobe times scale. */
    double P = in->period_deg > 0 ? in->period_deg : 90.0;
    double a0 = in->lobe_angle_deg[0];
    for (size_t v = 0; v < h; v++)
        for (size_t u = 0; u < w; u++) {
            double t = 0;
            double dx = (double)u - out->kernel_cx, dy = (double)v - out->kernel_cy;
            double r = hypot(dx, dy), phi = atan2(-dy, dx) * 180.0 / M_PI;
            double off = fmod(fmod(phi - a0, P) + 1.5 * P, P) - 0.5 * P; /* from the nearest lobe */
            double src_off = off * scale;
            if (fabs(src_off) < 0.5 * P) {
                double ang = (phi - off + src_off) * M_PI / 180.0, rs = r / scale;
                sci_polar_sample_point(&in->kernel, in->kernel_cx + rs * cos(ang), in->kernel_cy - rs * sin(ang), &t);
            }
            out->kernel.data[v * w + u] = (float)t;
        }
    /* the band still sums to 1 (the stretch spreads each lobe over scale^2 more pixels) */
    double band = 0, r0 = in->r_min_px * scale, r1 = in->r_max_px * scale;
    for (size_t v = 0; v < h; v++)
        for (size_t u = 0; u < w; u++) {
            double r = hypot((double)u - out->kernel_cx, (double)v - out->kernel_cy);
            if (r >= r0 && r <= r1 && out->kernel.data[v * w + u] > 0)
                band += out->kernel.data[v * w + u];
        }
    if (band > 0)
        for (size_t i = 0; i < w * h; i++)
            out->kernel.data[i] = (float)(out->kernel.data[i] / band);
    out->r_min_px = r0;
    out->r_max_px = r1;
    for (size_t k = 0; k < SC_PSF_MAX_LOBES; k++)
        out->lobe_radius_px[k] = in->lobe_radius_px[k] * scale;
    out->angular_fwhm_deg = in->angular_fwhm_deg / scale;
    if (out->wavelength_nm > 0)
        out->wavelength_nm = 0, out->sin_diffraction = 0; /* no longer measured */
    out->colour_from = SC_COLOUR_UNKNOWN;
    return SC_OK;
}
