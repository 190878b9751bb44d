/* Pieces of the calibration shared between its files and with source finding. */
#ifndef SPINCAM_CALIB_INTERNAL_H
#define SPINCAM_CALIB_INTERNAL_H

#include <spincam/psf.h>

/* The image's background level (its densest level: the black level where the sources
 * cover most of the sensor) and robust (MAD) sigma, from a subsample (image_background.c). */
sc_status sci_image_background(const sc_image *img, double *level, double *sigma, sc_error *err);
/* The image's largest pixel (-INFINITY for no pixels; the reader refuses non-finite ones),
 * by running maxima side by side (image_background.c). */
float sci_image_max(const sc_image *img);
/* Saturation level (requested if > 0, else a plateau at the maximum, else 0 = none) and
 * the number of pixels at or above it. */
double sci_image_saturation_level(const sc_image *img, double requested, double background,
                                 double sigma, size_t *count);
/* A local maximum: value and pixel index. */
typedef struct sci_peak {
    float v;
    size_t i;
} sci_peak;
/* The pixels >= their 8 neighbours and >= thr (so a clipped plateau yields candidates),
 * brightest first, in a malloc'd array. */
sc_status sci_image_local_maxima(const sc_image *img, float thr, sci_peak **peaks, size_t *count,
                                sc_error *err);
/* The brightest pixel within rad of (x, y), into (*bx, *by) and its value *bv; 0 when no
 * pixel of the image lies there. */
int sci_brightest_near(const sc_image *f, double x, double y, double rad, size_t *bx, size_t *by, float *bv);
/* Sub-pixel centre and half-maximum radius of the spot whose brightest pixel is (px, py). */
void sci_spot_centroid(const sc_image *img, size_t px, size_t py, double background,
                      double *cx, double *cy, double *half_radius);
/* The frame's DC spot near (*cx, *cy) located by fitting the calibration's own DC spot to it
 * (shift, scale, offset; pixels at >= 0.98 frame_max left out): a saturated spot's
 * half-maximum centroid is off by up to 0.15 px (white40k_cw), which warps the time axis.
 * Returns 1 and moves (*cx, *cy) when the fit holds, else 0 and leaves them. */
int sci_spot_refine(const sc_image *frame, const sc_psf *psf, double frame_max, double *cx, double *cy);
/* The frame's DC spot of calibrated source p, from its centroid (*cx, *cy): the
 * calibration's position for a saturated frame spot within a pixel of it, else the fit
 * above (sources.c; the same for automatic sources and a snapped --source). */
void sci_source_place(const sc_image *frame, const sc_psf *p, float frame_max, double *cx, double *cy);
/* What the star test found, to guide the lobe measurement (NULL: search freely): the
 * lattice angle, the star's radius, and other sources' light to ignore (mask of the
 * image's size, 1 = another source's DC spot or orders; NULL = none). */
typedef struct sci_lobe_hint {
    double lattice_deg;
    double radius_px;
    const unsigned char *others;
    double r_lo_px, r_hi_px;    /* the star's band (0: not known) */
} sci_lobe_hint;
/* A faint lobe sought along its lattice ray (psf_lobe_match.c). */
typedef struct sci_lobe_matched {
    int present;                /* over the noise and over the control rays */
    double z;                   /* the ray's statistic, sigmas of its pixels' noise */
    double null_mean, null_sd;  /* the control rays' */
    double column_px;           /* the lobe's offset across the ray, px */
    double r_peak_px, r_lo_px, r_hi_px; /* its radial profile's peak and extent */
} sci_lobe_matched;
/* Looks for a lobe along display angle phi about (cx, cy) over radii [ra, rb] of work
 * (background bg, noise sigma; others: other sources' light, NULL none). 0 when it could
 * not be judged (out is then not present). */
int sci_lobe_match(const sc_image *work, double bg, const unsigned char *others, double cx, double cy,
                   double phi_deg, double ra, double rb, double sigma, sci_lobe_matched *out);
/* Measures the lobes of the source at (cx, cy) of `work` (dark-subtracted, background
 * p->background_dn still in it) and cuts its kernel; `raw` tells saturated pixels
 * (>= sat when sat > 0). SC_ERR_NODATA when no lobe rises min_lobe_snr over the noise. */
sc_status sci_psf_measure_lobes(const sc_image *work, const sc_image *raw, double cx, double cy,
                               double dc_half_radius, double sigma, double sat,
                               const sc_calibrate_options *opts, const sci_lobe_hint *hint,
                               sc_psf *p, const char *name, sc_error *err);

/* Replaces the lobes of p's kernel (its measured lobes' band, the radii the solver reads)
 * by their low-rank polar model and sets p->kernel_model_noise (psf_smooth.c). zeroed
 * (the kernel's size, may be NULL): pixels the kernel set to 0, which stay 0 and are not
 * read. *rank gets the largest rank kept (0: the kernel was left as it was). */
sc_status sci_psf_smooth_kernel(sc_psf *p, const unsigned char *zeroed, size_t *rank, sc_error *err);

/* Replaces the lobes of p's kernel (the radii the solver reads) by the DC spot's own
 * tangential profile times each lobe's matched-filter radial profile, and sets
 * p->kernel_model_noise (psf_separable.c). *done 0: not applicable (a saturated DC spot,
 * an unresolved one), the kernel left as it was. zeroed as above (may be NULL). */
sc_status sci_psf_separable_kernel(sc_psf *p, const unsigned char *zeroed, double dc_half_radius, int *done,
                                   sc_error *err);

/* What the colour is judged from (psf_colour.c): the mean measured lobe radius rpk, the
 * first and second orders' radii along the lobes' rays (centroids; r1 is rpk where no
 * ray shows it, r2 0 where none shows the second order) and their ratio (0: no ray
 * showed both), with the weights of their means. */
typedef struct sci_colour_radii {
    double rpk, r1, r2, r2_weight, ratio, ratio_weight;
} sci_colour_radii;
/* Measures them for p (its first orders measured) about (cx, cy), and sets
 * p->cross_order_ratio and p->second_order_ratio. others: other sources' light to avoid
 * (NULL: none). */
void sci_colour_radii_measure(const sc_image *work, const unsigned char *others, double cx, double cy,
                              double sigma, sc_psf *p, sci_colour_radii *out);
/* The lens's focal length in px the lamps' second orders agree on (0: none seen). */
double sci_colour_focal_px(const sci_colour_radii *r, size_t n);
/* p's sin_diffraction and wavelength_nm: from the optics when given, else from the second
 * orders' radius with the shared focal length (the first orders' where none is seen),
 * else, coarsely, from the cross orders' ratio. */
void sci_psf_colour_set(sc_psf *p, const sci_colour_radii *r, double shared_focal_px, const sc_calibrate_options *opts);
/* The radius about a DC spot of half-maximum radius hr inside which its own light is
 * (the lobe search starts past it). */
double sci_psf_dc_clear_radius(double dc_half_radius);
/* Looks for p's cross and second orders where the grating equation puts them (its first
 * orders, band and colour measured) and weighs one first order's light against the DC
 * spot's (within dc_radius): the orders_looked, *_order_snr and first_order_ratio fields
 * of sc_psf (psf_orders.c). others: other sources' light to avoid (NULL: none). */
void sci_psf_higher_orders(const sc_image *work, const unsigned char *others, double dc_radius, double sigma,
                           sc_psf *p);
/* Where order |(m, n)| = sqrt 2 (order 1) or 2 (order 2) may land, as multiples of the
 * first order's radius, when the colour is unknown. */
void sci_order_radius_bounds(int order, double *lo, double *hi);
/* The radius of order |(m, n)| = g of the light whose first order lands at r1 (focal
 * length f px; INFINITY when evanescent). */
double sci_order_radius(double f, double r1, double g);

/* What the grating's geometry says of a spot (psf_star.c). */
typedef struct sci_star {
    int is_dc;                  /* its own star is there: a DC spot, not an order */
    int rays_on_image;          /* most of its four lattice rays on the image at one radius */
    double radius_px;           /* radius where all its on-image rays are lit best */
    double r_lo_px, r_hi_px;    /* radial band where they stay above the noise */
    double level;               /* the dimmest ray's mean level there, DN */
    double brightest_neighbour; /* brightest on-ray value near that radius, DN */
    double order_peak;          /* brightest on-ray value in the band, DN */
} sci_star;
/* Candidates for the lattice angle (mod 90 deg, in (-45, 45]) of the orders about the n
 * brightest spots xy (the brightest first): the strongest peaks of the counts of pixels
 * 5 sigma over bg by angle about the spot they are nearest to, folded, beyond r_in, each
 * with the angle 45 deg on (the fold cannot tell the first orders' rays from the cross
 * orders'), each refined on the brightest spot's pixels; strongest first, at most max
 * (even). Returns how many; the caller's star test chooses. */
size_t sci_star_lattice_candidates(const sc_image *img, double bg, double sigma, const double (*xy)[2], size_t n,
                                   double r_in, double *cand, size_t max);
/* The star test of the spot at (cx, cy) (half-max radius hr, peak above bg `peak`,
 * clipped: that peak is the saturation level). */
sc_status sci_star_test(const sc_image *img, double bg, double sigma, double cx, double cy, double hr,
                       double peak, int clipped, double lattice_deg, sci_star *out, sc_error *err);
/* Marks the light of the source at (cx, cy) in mask (w x h): its DC spot (dc_radius) and
 * every order ray (|m|, |n| <= 2) from its first-order band's inner radius r_lo out. */
void sci_star_mask(unsigned char *mask, size_t w, size_t h, double cx, double cy, double dc_radius,
                  double lattice_deg, double r_lo, double blur_px);

#endif
