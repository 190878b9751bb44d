/* PSF calibration: find each point source's DC spot in a stationary image, measure its
 * lobes (angles, radial band, angular width, SNR), and cut out a normalised kernel. */
#include <spincam/psf.h>

#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <stdio.h>

#include <spincam/consistency.h>

#include "internal/calib_internal.h"
#include "internal/polar.h"
#include "internal/alloc_large.h"

#define MAX_CANDIDATES 256 /* bright spots judged */
#define MAX_SOURCES 64

/* A spot the star test calls a DC spot. */
typedef struct dc_spot {
    double x, y, hr, dc_r, peak;
    sci_star star;
} dc_spot;

/* The other sources' DC spots and order rays as source d's measurements must leave them
 * out, in mask (the image's size): NULL when d is alone. */
static const unsigned char *others_mask(unsigned char *mask, const sc_image *wk, const dc_spot *dcs, size_t ndc,
                                        size_t d, double lattice)
{
    if (ndc < 2)
        return NULL;
    memset(mask, 0, wk->width * wk->height);
    for (size_t o = 0; o < ndc; o++)
        if (o != d)
            sci_star_mask(mask, wk->width, wk->height, dcs[o].x, dcs[o].y, dcs[o].dc_r, lattice, dcs[o].star.r_lo_px,
                          1.0);
    return mask;
}

void sc_calibrate_options_init(sc_calibrate_options *opts)
{
    opts->saturation_dn = 0;
    opts->max_sources = 0;
    opts->min_lobe_snr = 3.0;
    opts->lines_per_mm = 531.0;
    opts->focal_px = 0;
}

double sci_image_saturation_level(const sc_image *img, double requested, double background,
                                 double sigma, size_t *count)
{
    size_t n = img->width * img->height;
    float maxv = sci_image_max(img);
    double level = requested;
    if (!(level > 0)) {
        /* A plateau of several pixels at exactly the maximum, well above the noise, is
         * clipping: a real optical peak is never flat to the last bit. */
        size_t at = 0;
        for (size_t i = 0; i < n; i++)
            at += img->data[i] == maxv;
        level = (at >= 3 && maxv > background + 50.0 * sigma + 1e-9) ? maxv : 0;
    }
    size_t c = 0;
    if (level > 0)
        for (size_t i = 0; i < n; i++)
            c += img->data[i] >= level;
    *count = c;
    return level;
}

static int by_value_desc(const void *a, const void *b)
{
    float x = ((const sci_peak *)a)->v, y = ((const sci_peak *)b)->v;
    return (x < y) - (x > y);
}

sc_status sci_image_local_maxima(const sc_image *img, float thr, sci_peak **peaks, size_t *count,
                                sc_error *err)
{
    size_t w = img->width, h = img->height, cap = 1024, np = 0;
    const float *d = img->data;
    sci_peak *pk = malloc(cap * sizeof *pk);
    if (!pk)
        return sc_error_set(err, SC_ERR_NOMEM, "out of memory");
    for (size_t y = 1; y + 1 < h; y++)
        for (size_t x = 1; x + 1 < w; x++) {
            size_t i = y * w + x;
            float v = d[i];
            if (v < thr || v < d[i - 1] || v < d[i + 1] || v < d[i - w] || v < d[i + w] ||
                v < d[i - w - 1] || v < d[i - w + 1] || v < d[i + w - 1] || v < d[i + w + 1])
                continue;
            if (np == cap) {
                sci_peak *grown = realloc(pk, 2 * cap * sizeof *pk);
                if (!grown) {
                    free(pk);
                    return sc_error_set(err, SC_ERR_NOMEM, "out of memory");
                }
                pk = grown;
                cap *= 2;
            }
            pk[np++] = (sci_peak){v, i};
        }
    qsort(pk, np, sizeof *pk, by_value_desc);
    *peaks = pk;
    *count = np;
    return SC_OK;
}

static void mask_disk(unsigned char *mask, size_t w, size_t h, double cx, double cy, double r)
{
    long x0 = (long)floor(cx - r), x1 = (long)ceil(cx + r);
    long y0 = (long)floor(cy - r), y1 = (long)ceil(cy + r);
    for (long y = y0 < 0 ? 0 : y0; y <= y1 && y < (long)h; y++)
        for (long x = x0 < 0 ? 0 : x0; x <= x1 && x < (long)w; x++)
            if ((x - cx) * (x - cx) + (y - cy) * (y - cy) <= r * r)
                mask[(size_t)y * w + (size_t)x] = 1;
}

void sci_spot_centroid(const sc_image *img, size_t px, size_t py, double background,
                      double *cx, double *cy, double *half_radius)
{
    /* Centroid of the pixels above half the peak within a window: sub-pixel for a
     * blurred spot, and the plateau's centre for a saturated one. */
    double peak = img->data[py * img->width + px] - background;
    double half = background + 0.5 * peak;
    const long win = 24;
    double sw = 0, sx = 0, sy = 0;
    size_t count = 0;
    for (long y = (long)py - win; y <= (long)py + win; y++) {
        if (y < 0 || y >= (long)img->height)
            continue;
        for (long x = (long)px - win; x <= (long)px + win; x++) {
            if (x < 0 || x >= (long)img->width)
                continue;
            double v = img->data[(size_t)y * img->width + (size_t)x];
            if (v > half) {
                double wgt = v - half;
                sw += wgt;
                sx += wgt * (double)x;
                sy += wgt * (double)y;
                count++;
            }
        }
    }
    *cx = sw > 0 ? sx / sw : (double)px;
    *cy = sw > 0 ? sy / sw : (double)py;
    *half_radius = sqrt((double)count / M_PI);
}

/* A calibration in progress: the working image, its background and noise, the bright
 * spots, the DC spots found, and what was rejected; calib_free releases it. */
typedef struct calib_run {
    const sc_image *image;  /* as given (saturation is the raw image's) */
    const sc_image *wk;     /* the image less the dark frame, or the image itself */
    sc_image owned;         /* the dark-subtracted copy, when there is one */
    const char *name;
    const sc_calibrate_options *opts;
    double bg, sigma, floor_sigma, sat;
    unsigned char *mask;    /* spots already judged */
    unsigned char *orders;  /* order rays of the DC spots found (then others' masks) */
    sci_peak *peaks;
    size_t npeaks;
    dc_spot *dcs;
    size_t ndc;
    double lattice;         /* the grating's orientation in the image */
    size_t rejected_no_lobes, rejected_orders;
    sci_colour_radii *colour;
    size_t *which;          /* the DC spot of each calibrated source */
} calib_run;

static void calib_free(calib_run *c)
{
    free(c->dcs);
    free(c->orders);
    free(c->colour);
    free(c->which);
    free(c->mask);
    free(c->peaks);
    sc_image_free(&c->owned);
}

/* The working image (less the dark frame), its background, noise and saturation, the
 * bright spots to judge, and the working masks. */
static sc_status calib_prepare(calib_run *c, const sc_image *dark, sc_calibration *out, sc_error *err)
{
    const sc_image *image = c->image;
    size_t n = image->width * image->height;
    sc_status st;
    c->wk = image;
    if (dark) {
        if (dark->width != image->width || dark->height != image->height)
            return sc_error_set(err, SC_ERR_INVALID, "%s: dark frame is %zux%zu, image is %zux%zu",
                                c->name, dark->width, dark->height, image->width, image->height);
        if ((st = sc_image_alloc(&c->owned, image->width, image->height, err)))
            return st;
        for (size_t i = 0; i < n; i++)
            c->owned.data[i] = image->data[i] - dark->data[i];
        c->wk = &c->owned;
    }
    const sc_image *wk = c->wk;
    if ((st = sci_image_background(wk, &c->bg, &c->sigma, err)))
        return st;
    size_t nsat = 0;
    /* Saturation is a property of the raw image, before any dark subtraction. */
    c->sat = sci_image_saturation_level(image, c->opts->saturation_dn, c->bg, c->sigma, &nsat);
    out->saturation_dn = c->sat;
    out->image_width = image->width;
    out->image_height = image->height;
    c->mask = sci_calloc_large(n, 1);
    out->psfs = calloc(MAX_SOURCES, sizeof *out->psfs);
    c->dcs = calloc(MAX_SOURCES, sizeof *c->dcs);
    c->orders = sci_calloc_large(n, 1);
    if (!c->mask || !out->psfs || !c->dcs || !c->orders)
        return sc_error_set(err, SC_ERR_NOMEM, "%s: out of memory", c->name);
    float global_max = -INFINITY;
    for (size_t i = 0; i < n; i++)
        if (wk->data[i] > global_max)
            global_max = wk->data[i];
    /* Noise below the quantisation step (averaged integer images) still leaves the
     * step's own uniform noise, 1/sqrt(12) DN; noise-free float images get a floor
     * relative to the peak so thresholds stay meaningful. */
    double quant = (!image->is_float && image->bits_per_sample) ? 1.0 / sqrt(12.0) : 0.0;
    c->floor_sigma = fmax(fmax(c->sigma, quant), 1e-6 * fabs(global_max - c->bg) + 1e-30);
    return sci_image_local_maxima(wk, (float)(c->bg + 30.0 * c->floor_sigma), &c->peaks, &c->npeaks, err);
}

/* The grating's orientation, from the brightest spot (cx, cy): of the lattices the
 * bright spots suggest, the one whose star about it lies nearest. Counted pixels cannot
 * always tell the first orders' rays from another order's: the cross orders' (45 deg on:
 * farther out, but dispersed over more pixels) or, with two lamps on a diagonal or at 30
 * deg, whose light smears each other's first orders, the (2, 1) orders' (then the lattice
 * was lost and the (2, 1) orders became phantom sources). The first orders are the nearest
 * star (another order's lies at sqrt 2 times or more). */
static sc_status calib_lattice(calib_run *c, double cx, double cy, double hr, double dc_r, double peak, int clipped,
                               sc_error *err)
{
    const sc_image *wk = c->wk;
    /* the spots within half the brightest's level (clipped: the other clipped spots;
     * well-exposed lobes of a saturated image reach 85 % of full scale): each may be a
     * DC spot */
    double xy[8][2];
    size_t nb = 0;
    double level = clipped ? 0.98 * peak : 0.5 * peak;
    for (size_t k = 0; k < c->npeaks && nb < 8 && c->peaks[k].v - c->bg >= level; k++) {
        double kx = (double)(c->peaks[k].i % wk->width), ky = (double)(c->peaks[k].i / wk->width);
        int dup = 0;
        for (size_t o = 0; o < nb && !dup; o++)
            dup = hypot(kx - xy[o][0], ky - xy[o][1]) < dc_r;
        if (!dup) {
            xy[nb][0] = nb ? kx : cx;
            xy[nb][1] = nb ? ky : cy;
            nb++;
        }
    }
    double lat[6];
    size_t nc = sci_star_lattice_candidates(wk, c->bg, c->floor_sigma, (const double (*)[2])xy, nb, dc_r, lat, 6);
    double best_r = 0;
    c->lattice = lat[0];
    for (size_t k = 0; k < nc; k++) {
        sci_star sk;
        sc_status st = sci_star_test(wk, c->bg, c->floor_sigma, cx, cy, hr, peak, clipped, lat[k], &sk, err);
        if (st)
            return st;
        if (sk.radius_px > 0 && (!(best_r > 0) || sk.radius_px < 0.85 * best_r)) {
            best_r = sk.radius_px;
            c->lattice = lat[k];
        }
    }
    return SC_OK;
}

/* Pass 1: which spots are DC spots. Brightest first (a source's DC spot outshines its own
 * orders); each spot is judged by its own star (psf_star.c). A spot on the order rays of
 * a source already found and no brighter than a few times that source's orders is one of
 * them, without the cost of its own star test. */
static sc_status calib_find_dc_spots(calib_run *c, sc_error *err)
{
    const sc_image *wk = c->wk;
    size_t max_sources = c->opts->max_sources ? c->opts->max_sources : MAX_SOURCES;
    size_t next = 0;
    sc_status st;
    for (int cand = 0; cand < MAX_CANDIDATES && c->ndc < max_sources; cand++) {
        while (next < c->npeaks && c->mask[c->peaks[next].i])
            next++;
        if (next == c->npeaks)
            break;
        size_t px = c->peaks[next].i % wk->width, py = c->peaks[next].i / wk->width;
        double peak = c->peaks[next].v - c->bg;
        double cx, cy, hr;
        sci_spot_centroid(wk, px, py, c->bg, &cx, &cy, &hr);
        double dc_r = fmax(3.0 * hr + 6.0, 10.0);
        /* Mask the peak itself too: a centroid can land away from a lone hot pixel. */
        mask_disk(c->mask, wk->width, wk->height, (double)px, (double)py, dc_r);
        mask_disk(c->mask, wk->width, wk->height, cx, cy, dc_r);
        /* a clipped spot's brightness says nothing: its star decides */
        int clipped = c->sat > 0 && c->image->data[c->peaks[next].i] >= c->sat;
        if (c->ndc == 0 && cand == 0 && (st = calib_lattice(c, cx, cy, hr, dc_r, peak, clipped, err)))
            return st;
        int order_of_found = 0;
        if (c->orders[py * wk->width + px] && !clipped)
            for (size_t s = 0; s < c->ndc && !order_of_found; s++)
                order_of_found = peak <= 3.0 * c->dcs[s].star.order_peak;
        if (order_of_found) {
            c->rejected_orders++;
            continue;
        }
        sci_star star;
        if ((st = sci_star_test(wk, c->bg, c->floor_sigma, cx, cy, hr, peak, clipped, c->lattice, &star, err)))
            return st;
        if (!star.is_dc) {
            if (star.radius_px > 0)
                c->rejected_orders++;
            else
                c->rejected_no_lobes++;
            continue;
        }
        c->dcs[c->ndc] = (dc_spot){cx, cy, hr, dc_r, peak, star};
        sci_star_mask(c->orders, wk->width, wk->height, cx, cy, dc_r, c->lattice, star.r_lo_px, 1.0);
        c->ndc++;
    }
    return SC_OK;
}

/* Pass 2: each source's lobes along its own rays, every other source's DC spot and orders
 * masked out, and the radii of its orders its colour is judged from. */
static sc_status calib_measure_sources(calib_run *c, sc_calibration *out, sc_error *err)
{
    const sc_image *wk = c->wk;
    c->colour = calloc(c->ndc ? c->ndc : 1, sizeof *c->colour);
    c->which = calloc(c->ndc ? c->ndc : 1, sizeof *c->which);
    if (!c->colour || !c->which)
        return sc_error_set(err, SC_ERR_NOMEM, "%s: out of memory", c->name);
    for (size_t d = 0; d < c->ndc; d++) {
        const dc_spot *dc = &c->dcs[d];
        sci_lobe_hint hint = {c->lattice, dc->star.radius_px, others_mask(c->orders, wk, c->dcs, c->ndc, d, c->lattice),
                             dc->star.r_lo_px, dc->star.r_hi_px};
        sc_psf *p = &out->psfs[out->count];
        memset(p, 0, sizeof *p);
        p->x = dc->x;
        p->y = dc->y;
        p->background_dn = c->bg;
        p->noise_dn = c->floor_sigma;
        p->dc_peak_dn = dc->peak;
        double edge = fmin(fmin(dc->x, dc->y),
                           fmin((double)c->image->width - 1 - dc->x, (double)c->image->height - 1 - dc->y));
        sc_status lst = sci_psf_measure_lobes(wk, c->image, dc->x, dc->y, dc->hr, c->floor_sigma, c->sat, c->opts,
                                              &hint, p, c->name, err);
        if (lst == SC_ERR_NODATA) {
            c->rejected_no_lobes++;
            continue;
        }
        if (lst)
            return lst;
        if (edge < dc->hr + 2.0)
            sc_notes_add(&out->notes, "source at (%.1f, %.1f): its DC spot touches the image border; "
                         "its centre may be biased", dc->x, dc->y);
        sci_colour_radii_measure(wk, hint.others, dc->x, dc->y, c->floor_sigma, p, &c->colour[out->count]);
        c->which[out->count++] = d;
    }
    return SC_OK;
}

/* Pass 3: the colours, with the one lens's focal length the lamps' second orders agree on
 * (a lamp whose own first or second order another lamp's light hides still shows the
 * other), then the higher orders where each colour puts them. */
static void calib_colours(calib_run *c, sc_calibration *out)
{
    double focal = sci_colour_focal_px(c->colour, out->count);
    for (size_t i = 0; i < out->count; i++) {
        sc_psf *p = &out->psfs[i];
        const dc_spot *dc = &c->dcs[c->which[i]];
        sci_psf_colour_set(p, &c->colour[i], focal, c->opts);
        sci_psf_higher_orders(c->wk, others_mask(c->orders, c->wk, c->dcs, c->ndc, c->which[i], c->lattice),
                              sci_psf_dc_clear_radius(dc->hr), c->floor_sigma, p);
    }
}

sc_status sc_calibrate(const sc_image *image, const sc_image *dark, const char *name,
                       const sc_calibrate_options *opts, sc_calibration *out, sc_error *err)
{
    sc_calibrate_options defaults;
    if (!opts) {
        sc_calibrate_options_init(&defaults);
        opts = &defaults;
    }
    memset(out, 0, sizeof *out);
    if (!name)
        name = "calibration image";
    if (image->width < 8 || image->height < 8)
        return sc_error_set(err, SC_ERR_INVALID, "%s: image is too small (%zux%zu) to hold a PSF",
                            name, image->width, image->height);
    calib_run c = {0};
    c.image = image;
    c.name = name;
    c.opts = opts;
    sc_status st;
    if ((st = calib_prepare(&c, dark, out, err)) || (st = calib_find_dc_spots(&c, err)) ||
        (st = calib_measure_sources(&c, out, err))) {
        calib_free(&c);
        sc_calibration_free(out);
        return st;
    }
    calib_colours(&c, out);
    if (out->count > 1 || c.rejected_no_lobes)
        sc_notes_add(&out->notes, "%zu source%s calibrated; %zu bright spot%s rejected as diffraction orders "
                     "of another source, %zu without a star of lobes of their own", out->count,
                     out->count == 1 ? "" : "s", c.rejected_orders, c.rejected_orders == 1 ? "" : "s",
                     c.rejected_no_lobes);
    calib_free(&c);
    if (out->count == 0) {
        sc_calibration_free(out);
        if (c.rejected_no_lobes)
            return sc_error_set(err, SC_ERR_NODATA,
                                "%s: no spot with diffraction lobes above the noise: either a "
                                "point PSF (no time information) or a source off the image, only "
                                "its lobes seen (a calibration needs the DC spot and its lobes)", name);
        return sc_error_set(err, SC_ERR_NODATA, "%s: no point source found (nothing rises 30 sigma "
                            "above the background %.4g +- %.3g)", name, c.bg, c.sigma);
    }
    if ((st = sc_calibration_check_stationary(out, name, err))) {
        sc_calibration_free(out);
        return st;
    }
    return SC_OK;
}
