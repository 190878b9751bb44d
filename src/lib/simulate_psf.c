/* PSF samples: the stationary PSF (grating angle 0) as weighted points about the source. */
#include "internal/simulate_render.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

typedef struct sample_buf {
    sc_psf_samples *s;
    size_t cap;
    double r_lo, r_hi; /* keep only samples whose radius can reach the sensor */
} sample_buf;

static sc_status push(sample_buf *b, double dx, double dy, double w, sc_error *err)
{
    double r = hypot(dx, dy);
    if (w <= 0 || r < b->r_lo || r > b->r_hi)
        return SC_OK;
    if (b->s->count == b->cap) {
        size_t cap = b->cap ? 2 * b->cap : 1024;
        sc_psf_sample *p = realloc(b->s->samples, cap * sizeof *p);
        if (!p)
            return sc_error_set(err, SC_ERR_NOMEM, "out of memory for PSF samples");
        b->s->samples = p;
        b->cap = cap;
    }
    b->s->samples[b->s->count++] = (sc_psf_sample){(float)dx, (float)dy, (float)w};
    b->s->total += w;
    if (r > b->s->r_max_px)
        b->s->r_max_px = r;
    return SC_OK;
}

static sc_status add_order(sc_psf_samples *s, int m, int n, double angle0, double radius, double r_lo,
                           double r_hi, double eff, sc_error *err)
{
    sc_order_info *o = realloc(s->orders, (s->order_count + 1) * sizeof *o);
    if (!o)
        return sc_error_set(err, SC_ERR_NOMEM, "out of memory");
    s->orders = o;
    o[s->order_count++] = (sc_order_info){m, n, angle0, radius, r_lo, r_hi, eff};
    return SC_OK;
}

/* Radius (pixels) of order direction sine t: f tan(asin t) / pitch. */
static double radius_of_sine(double F, double t)
{
    return F * t / sqrt(1.0 - t * t);
}

static sc_status grating_samples(const sc_scene *sc, const sc_light_spectrum *spec, sample_buf *b, sc_error *err)
{
    const sc_optics *o = &sc->optics;
    double F = o->focal_length_m / sc->sensor.pixel_pitch_m; /* focal length in pixels */
    double g = o->lines_per_mm * 1e3 * 1e-9;                 /* lines per nm */
    double lo, hi;
    sc_light_spectrum_range(spec, &lo, &hi);
    /* Total power by a fine midpoint rule, the reference every order's share is taken of. */
    const int nq = 20000;
    double dq = (hi - lo) / nq, power = 0;
    for (int i = 0; i < nq; i++)
        power += sc_light_spectrum_density(spec, lo + (i + 0.5) * dq) * dq;
    if (!(power > 0))
        return sc_error_set(err, SC_ERR_INVALID, "%s: a source's spectrum holds no power", sc->path);
    double peak = sc_light_spectrum_peak_nm(spec);
    int M = o->max_order;
    for (int m = -M; m <= M; m++)
        for (int n = -M; n <= M; n++) {
            double e = o->eff[abs(m)] * o->eff[abs(n)];
            if (e <= 0)
                continue;
            if (m == 0 && n == 0) {
                sc_status st = push(b, 0, 0, e, err);
                if (st == SC_OK)
                    st = add_order(b->s, 0, 0, 0, 0, 0, 0, e, err);
                if (st != SC_OK)
                    return st;
                continue;
            }
            double q = g * hypot(m, n);      /* direction sine per nm */
            double cut = 1.0 / q;            /* evanescent from here */
            double l1 = fmin(hi, cut * (1 - 1e-9));
            double ux = m / hypot(m, n), uy = n / hypot(m, n);
            double ang = atan2(-n, m) * 180 / M_PI;
            double rp = peak < cut ? radius_of_sine(F, peak * q) : INFINITY;
            if (l1 <= lo) {
                sc_status st = add_order(b->s, m, n, ang, rp, INFINITY, INFINITY, 0, err);
                if (st != SC_OK)
                    return st;
                continue;
            }
            /* Bins uniform in radius, at most 0.5 px wide, within the window that can
             * reach the sensor; the order's propagating share counts the whole range. */
            double ra = radius_of_sine(F, lo * q), rb = radius_of_sine(F, l1 * q);
            double wa = fmax(ra, b->r_lo), wb = fmin(rb, b->r_hi);
            double share = 0;
            for (int i = 0; i < nq; i++) {
                double lam = lo + (i + 0.5) * dq;
                if (lam < l1)
                    share += sc_light_spectrum_density(spec, lam) * dq;
            }
            sc_status st = add_order(b->s, m, n, ang, rp, ra, rb, e * share / power, err);
            if (st != SC_OK)
                return st;
            if (wb <= wa)
                continue;
            /* Raw bin weights over the order up to the window's outer radius, then scaled
             * so they carry exactly that part's share of the spectrum: the PSF sums to the
             * listed efficiencies, and what lies beyond the window never lands. */
            double rc = fmin(rb, b->r_hi), lc = rc / hypot(F, rc) / q, share_c = 0;
            for (int i = 0; i < nq; i++) {
                double lam = lo + (i + 0.5) * dq;
                if (lam < lc)
                    share_c += sc_light_spectrum_density(spec, lam) * dq;
            }
            rb = rc;
            size_t nb = (size_t)ceil((rb - ra) / 0.5);
            if (nb > 1000000)
                return sc_error_set(err, SC_ERR_LIMIT, "%s: order (%d, %d) would need %zu PSF samples", sc->path, m, n, nb);
            double dr = (rb - ra) / (double)nb, raw = 0;
            for (size_t i = 0; i < nb; i++) {
                double r0 = ra + (double)i * dr, r1 = r0 + dr, rm = r0 + 0.5 * dr;
                /* lambda(r) = sin(atan(r / F)) / q */
                raw += sc_light_spectrum_density(spec, rm / hypot(F, rm) / q) * (r1 / hypot(F, r1) - r0 / hypot(F, r0)) / q;
            }
            double scale = raw > 0 ? e * share_c / power / raw : 0;
            for (size_t i = 0; i < nb; i++) {
                double r0 = ra + (double)i * dr, r1 = r0 + dr, rm = r0 + 0.5 * dr;
                if (r1 < wa || r0 > wb)
                    continue;
                double w = sc_light_spectrum_density(spec, rm / hypot(F, rm) / q) * (r1 / hypot(F, r1) - r0 / hypot(F, r0)) / q;
                st = push(b, rm * ux, rm * uy, w * scale, err);
                if (st != SC_OK)
                    return st;
            }
        }
    return SC_OK;
}

/* Pixels of a TIFF above threshold x its maximum, as samples about (cx, cy) (NaN: the
 * brightest pixel, or the image centre when centre_default is 1), summing to efficiency. */
static sc_status image_samples(const sc_scene *sc, const char *path, double threshold, double cx, double cy, int centre_default,
                               double efficiency, sample_buf *b, sc_error *err)
{
    sc_image img = {0};
    /* luminance, within the limits the scene was loaded with (zero for a scene built by
     * hand: the defaults) */
    sc_image_read_options ro;
    sc_image_read_options_init(&ro);
    ro.max_pixels = sc->image_limits.max_pixels;
    ro.max_bytes = sc->image_limits.max_bytes;
    sc_status st = sc_image_read(path, &ro, 0, &img, err);
    if (st != SC_OK)
        return st;
    size_t n = img.width * img.height, best = 0;
    for (size_t i = 1; i < n; i++)
        if (img.data[i] > img.data[best])
            best = i;
    double vmax = img.data[best], thr = threshold * vmax;
    if (!(vmax > 0)) {
        sc_image_free(&img);
        return sc_error_set(err, SC_ERR_INVALID, "%s: the measured PSF is black", path);
    }
    if (!isfinite(cx) || !isfinite(cy)) {
        cx = centre_default ? 0.5 * ((double)img.width - 1) : (double)(best % img.width);
        cy = centre_default ? 0.5 * ((double)img.height - 1) : (double)(best / img.width);
    }
    double sum = 0;
    for (size_t i = 0; i < n; i++)
        if (img.data[i] > thr)
            sum += img.data[i] - thr;
    for (size_t i = 0; i < n && st == SC_OK; i++)
        if (img.data[i] > thr)
            st = push(b, (double)(i % img.width) - cx, (double)(i / img.width) - cy,
                      efficiency * (img.data[i] - thr) / sum, err);
    sc_image_free(&img);
    if (st == SC_OK)
        st = add_order(b->s, 0, 0, 0, 0, 0, b->s->r_max_px, efficiency, err);
    return st;
}

static sc_status measured_samples(const sc_scene *sc, sample_buf *b, sc_error *err)
{
    const sc_optics *o = &sc->optics;
    return image_samples(sc, o->psf_path, o->threshold, o->centre[0], o->centre[1], 0, o->efficiency, b, err);
}

/* The rolling-shutter diffuser: a TIFF (origin its centre unless given) or a caustic. */
static sc_status diffuser_samples(const sc_scene *sc, sample_buf *b, sc_error *err)
{
    const sc_capture *c = &sc->capture;
    if (c->diffuser_path)
        return image_samples(sc, c->diffuser_path, 0.001, c->diffuser_centre[0], c->diffuser_centre[1], 1,
                             c->diffuser_efficiency, b, err);
    double *img;
    size_t S = c->caustic_size_px;
    sc_status st = sci_caustic_image(S, c->caustic_corr_px, c->caustic_spread_px, c->caustic_seed, &img, err);
    double h = 0.5 * (double)S;
    for (size_t i = 0; i < S * S && st == SC_OK; i++)
        if (img[i] > 0)
            st = push(b, (double)(i % S) - h, (double)(i / S) - h, c->diffuser_efficiency * img[i], err);
    free(img);
    if (st == SC_OK)
        st = add_order(b->s, 0, 0, 0, 0, 0, b->s->r_max_px, c->diffuser_efficiency, err);
    return st;
}

/* The banding capture's lens: a uniform disk (defocus), samples on a lattice of at most
 * 1 px (finer for small disks), sharing the light equally. */
static sc_status defocus_samples(const sc_scene *sc, sample_buf *b, sc_error *err)
{
    double R = sc->capture.defocus_radius_px, hs = fmin(1.0, R / 4);
    long k = (long)ceil(R / hs);
    size_t n = 0;
    for (long j = -k; j <= k; j++)
        for (long i = -k; i <= k; i++)
            n += hypot((double)i * hs, (double)j * hs) <= R;
    sc_status st = SC_OK;
    for (long j = -k; j <= k && st == SC_OK; j++)
        for (long i = -k; i <= k && st == SC_OK; i++)
            if (hypot((double)i * hs, (double)j * hs) <= R)
                st = push(b, (double)i * hs, (double)j * hs, 1.0 / (double)n, err);
    if (st == SC_OK)
        st = add_order(b->s, 0, 0, 0, 0, 0, R, 1.0, err);
    return st;
}

static sc_status star_samples(const sc_optics *o, sample_buf *b, sc_error *err)
{
    double eff = o->efficiency, lobe_w = eff * (1 - o->dc_fraction) / o->lobes;
    sc_status st = push(b, 0, 0, eff * o->dc_fraction, err);
    if (st == SC_OK)
        st = add_order(b->s, 0, 0, 0, 0, 0, 0, eff * o->dc_fraction, err);
    double sig = o->width_px, h = fmin(0.5, sig / 2);
    int k = (int)ceil(3 * sig / h);
    /* One normalised Gaussian stencil, shared by every lobe. */
    double norm = 0;
    for (int i = -k; i <= k; i++)
        for (int j = -k; j <= k; j++)
            norm += exp(-0.5 * (i * i + j * j) * h * h / (sig * sig));
    for (int l = 0; l < o->lobes && st == SC_OK; l++) {
        double a = (o->angle_offset_deg + 360.0 * l / o->lobes) * M_PI / 180;
        double cx = o->radius_px * cos(a), cy = -o->radius_px * sin(a);
        st = add_order(b->s, l + 1, 0, a * 180 / M_PI, o->radius_px, o->radius_px - 3 * sig,
                       o->radius_px + 3 * sig, lobe_w, err);
        for (int i = -k; i <= k && st == SC_OK; i++)
            for (int j = -k; j <= k && st == SC_OK; j++)
                st = push(b, cx + i * h, cy + j * h,
                          lobe_w * exp(-0.5 * (i * i + j * j) * h * h / (sig * sig)) / norm, err);
    }
    return st;
}

/* The box [x0, x1] x [y0, y1] a source's path stays in during the exposure. */
static void path_box(const sc_path *p, double E, double b[4])
{
    switch (p->kind) {
    case SC_PATH_STATIC:
        b[0] = b[2] = p->start[0];
        b[1] = b[3] = p->start[1];
        return;
    case SC_PATH_LINEAR: {
        double x1 = p->start[0] + p->velocity[0] * E, y1 = p->start[1] + p->velocity[1] * E;
        b[0] = fmin(p->start[0], x1);
        b[2] = fmax(p->start[0], x1);
        b[1] = fmin(p->start[1], y1);
        b[3] = fmax(p->start[1], y1);
        return;
    }
    case SC_PATH_BOUNCE:
        memcpy(b, p->box, 4 * sizeof *b);
        return;
    case SC_PATH_CIRCLE:
        b[0] = p->centre[0] - p->radius_px;
        b[2] = p->centre[0] + p->radius_px;
        b[1] = p->centre[1] - p->radius_px;
        b[3] = p->centre[1] + p->radius_px;
        return;
    }
}

/* Radii a source's PSF samples must have to touch the sensor from somewhere on its path
 * (one pixel margin for the bilinear splat, plus the extent of an extended object). */
static void radius_window(const sc_scene *sc, const sc_source *src, double *lo, double *hi)
{
    double W = (double)sc->sensor.width, H = (double)sc->sensor.height;
    double b[4] = {0, 0, 0, 0};
    path_box(&src->path, sc->rotation.schedule.exposure_s, b);
    double ext = 0;
    if (src->kind == SC_SRC_DISK)
        ext = src->radius_px;
    else if (src->kind == SC_SRC_SPRITE)
        ext = 0.5 * hypot((double)src->sprite.width, (double)src->sprite.height);
    else if (src->kind == SC_SRC_TEXT)
        ext = 0.5 * hypot(6.0 * (double)strlen(src->text), 7.0) * src->dot_px;
    b[0] -= ext;
    b[1] -= ext;
    b[2] += ext;
    b[3] += ext;
    double x0 = -1, y0 = -1, x1 = W, y1 = H;
    /* Nearest: the gap between the two boxes; farthest: the widest corner-to-corner span. */
    double gx = fmax(0, fmax(x0 - b[2], b[0] - x1)), gy = fmax(0, fmax(y0 - b[3], b[1] - y1));
    *lo = hypot(gx, gy) - 1;
    *hi = hypot(fmax(x1 - b[0], b[2] - x0), fmax(y1 - b[1], b[3] - y0)) + 1;
}

sc_status sc_simulate_psf_samples(const sc_scene *sc, size_t index, sc_psf_samples *out, sc_error *err)
{
    memset(out, 0, sizeof *out);
    const sc_source *src = &sc->sources[index];
    sample_buf b = {out, 0, 0, 0};
    radius_window(sc, src, &b.r_lo, &b.r_hi);
    sc_status st = SC_OK;
    if (sc->capture.arch == SC_ARCH_RS_DIFFUSER || sc->capture.arch == SC_ARCH_RS_BANDING) {
        st = sc->capture.arch == SC_ARCH_RS_DIFFUSER ? diffuser_samples(sc, &b, err) : defocus_samples(sc, &b, err);
        if (st != SC_OK)
            sc_psf_samples_free(out);
        return st;
    }
    switch (sc->optics.kind) {
    case SC_PSF_GRATING:
        st = grating_samples(sc, &src->spectrum, &b, err);
        break;
    case SC_PSF_MEASURED:
        st = measured_samples(sc, &b, err);
        break;
    case SC_PSF_POINT:
        st = push(&b, 0, 0, sc->optics.efficiency, err);
        if (st == SC_OK)
            st = add_order(out, 0, 0, 0, 0, 0, 0, sc->optics.efficiency, err);
        break;
    case SC_PSF_LINE: {
        size_t n = (size_t)ceil(sc->optics.length_px / 0.5) + 1;
        for (size_t i = 0; i < n && st == SC_OK; i++)
            st = push(&b, -0.5 * sc->optics.length_px + sc->optics.length_px * (double)i / (double)(n - 1), 0,
                      sc->optics.efficiency / (double)n, err);
        if (st == SC_OK)
            st = add_order(out, 0, 0, 0, 0, 0, 0.5 * sc->optics.length_px, sc->optics.efficiency, err);
        break;
    }
    case SC_PSF_STAR:
        st = star_samples(&sc->optics, &b, err);
        break;
    }
    if (st != SC_OK)
        sc_psf_samples_free(out);
    return st;
}

void sc_psf_samples_free(sc_psf_samples *s)
{
    if (!s)
        return;
    free(s->samples);
    free(s->orders);
    memset(s, 0, sizeof *s);
}
