/* PSF calibration from a stationary point-source image (grating at angle 0).
 *
 * The calibration image may hold one or several point sources, be a full frame or a crop,
 * have an unsaturated DC spot with faint lobes (several exposures averaged) or a saturated
 * DC spot with well-exposed lobes. Each source found becomes one sc_psf. */
#ifndef SPINCAM_PSF_H
#define SPINCAM_PSF_H
#include <spincam/export.h>

#include <stddef.h>
#include <spincam/error.h>
#include <spincam/image.h>

#ifdef __cplusplus
extern "C" {
#endif

#define SC_PSF_MAX_LOBES 8
/* The grating spincam models: a double-axis grating, first-order lobes every 90 deg. */
#define SC_PSF_PERIOD_DEG 90.0
#define SC_PSF_GRATING_LOBES 4

/* Where a calibrated source's colour (sc_psf's sin_diffraction) came from. */
enum {
    SC_COLOUR_UNKNOWN = 0,
    SC_COLOUR_OPTICS,        /* the focal length and pixel pitch given */
    SC_COLOUR_SECOND_ORDERS, /* its second orders' radius and the focal length the lamps'
                                second orders agree on (first and second seen somewhere) */
    SC_COLOUR_FIRST_ORDERS,  /* its first orders' radius and that focal length (its own
                                second orders hidden) */
    SC_COLOUR_CROSS_ORDERS   /* its cross orders' ratio alone: coarse (the ratio moves 3 %
                                from blue to red) */
};

/* One calibrated point source. Positions in pixels of the calibration image, levels in
 * the image's DN after background subtraction. */
typedef struct sc_psf {
    double x, y;              /* DC spot centre, sub-pixel */
    double background_dn;     /* background level that was subtracted */
    double noise_dn;          /* per-pixel noise sigma of the background-subtracted image */
    double dc_peak_dn;        /* brightest DC-spot pixel above background */
    int dc_saturated;         /* the DC spot holds saturated pixels (masked out) */
    size_t saturated_pixels;  /* pixels at the image's saturation level near this source */
    double period_deg;        /* rotational period of the PSF: 90 for a double-axis grating */
    size_t lobe_count;        /* first-order lobes found */
    double lobe_angle_deg[SC_PSF_MAX_LOBES];  /* their display angles at grating angle 0 */
    double lobe_radius_px[SC_PSF_MAX_LOBES];  /* radius of each lobe's intensity peak */
    int lobe_measured[SC_PSF_MAX_LOBES];      /* 1: on the image; 0: off it, angle inferred
                                                 from the period, shape taken from another */
    double r_min_px, r_max_px;                /* usable radial range (lobes above noise) */
    double angular_fwhm_deg;  /* angular width of the lobes at their peak radius */
    double lobe_snr;          /* peak lobe level over noise_dn */
    sc_image kernel;          /* background-subtracted crop centred on the source, lobes sum
                                 to 1 (saturated pixels set to 0), float */
    double kernel_cx, kernel_cy; /* the DC spot centre inside the kernel image */
    /* Colour (DESIGN.md's grating equation): sin of the first order's diffraction angle at
     * the lobe peak, lambda / d, and the dominant wavelength it gives; both 0 when unknown.
     * From the focal length in pixels when the optics are given, else from the radius of
     * the second orders (2, 0) over that of the first orders (second_order_ratio, below),
     * else from that of the cross orders (1, 1) (cross_order_ratio, 0 when they could not
     * be measured: their ratio, sqrt 2 and a little more, sets lambda / d, coarsely). */
    double sin_diffraction;
    double wavelength_nm;
    double cross_order_ratio;
    /* The higher orders as the calibration saw them, so that other lamps' crossing masks
     * cover only the orders this lamp has: orders_looked bit 0 (cross orders (1, 1)) and
     * bit 1 (second orders (2, 0)) say that one of their rays lay wholly on the image,
     * clear of other lamps' light (or that the order is evanescent); cross_order_snr and
     * second_order_snr are then the brightest across-ray mean there over the noise.
     * first_order_ratio is one first-order lobe's light over the DC spot's (the grating's
     * e1 / e0; 0 when unknown, e.g. a clipped DC spot): where an order could not be
     * looked for, lobe_snr times it bounds the order's level over the noise. */
    int orders_looked;
    double cross_order_snr, second_order_snr;
    double first_order_ratio;
    /* 0: the kernel is the raw crop (the solver measures its noise). > 0: its lobes are the
     * low-rank model of psf_smooth.c, and this is the per-sample noise (kernel units) the
     * model still carries, white along the arc and common to all radii (issue 12). */
    double kernel_model_noise;
    /* The radius of the second orders (2, 0) over that of the first orders, each the
     * centroid of its half-maximum run along the lobes' rays (0 when not seen 10 sigma over
     * the noise, whole): 2.23 (465 nm) to 2.52 (625 nm) through a 4 mm lens, eight times as
     * sensitive to the colour as cross_order_ratio, so it sets sin_diffraction when seen. */
    double second_order_ratio;
    /* Where sin_diffraction came from (SC_COLOUR_*; calib.json's "colour_from"). */
    int colour_from;
} sc_psf;

/* The rig settings a calibration may carry (calibrate --rpm --direction --exposure), so
 * that a frame taken on that rig needs no more options; 0 = not given. */
typedef struct sc_rig_defaults {
    double rpm;               /* grating speed, rpm */
    double exposure_s;        /* the camera's exposure, s */
    int direction;            /* +1 ccw, -1 cw (sc_direction) */
} sc_rig_defaults;

typedef struct sc_calibration {
    size_t count;             /* number of sources */
    sc_psf *psfs;
    size_t image_width, image_height; /* of the calibration image */
    double saturation_dn;     /* level treated as saturated (0 = unknown) */
    sc_notes notes;           /* warnings (lobes cut by the border, saturation...) */
    sc_rig_defaults rig;      /* the "rig" block of calib.json (all 0 when absent) */
} sc_calibration;

typedef struct sc_calibrate_options {
    double saturation_dn;     /* <= 0: the image's maximum, if it forms a plateau */
    size_t max_sources;       /* 0 = no limit */
    double min_lobe_snr;      /* lobes weaker than this over the noise are not lobes (default 3) */
    double lines_per_mm;      /* grating, for the wavelength estimate (default 531; <= 0 none) */
    double focal_px;          /* focal length over pixel pitch (0 = unknown: the cross orders
                                 give the scale) */
} sc_calibrate_options;

SC_API void sc_calibrate_options_init(sc_calibrate_options *opts);
/* Calibrates every source in image (dark may be NULL; when given it is subtracted first).
 * `name` names the image in messages. SC_ERR_NODATA when no source with lobes is found. */
SC_API sc_status sc_calibrate(const sc_image *image, const sc_image *dark, const char *name,
                       const sc_calibrate_options *opts, sc_calibration *out, sc_error *err);
/* Writes calib.json and, beside it, one float32 kernel TIFF per source
 * ("<json without .json>.kernel<i>.tif"), all atomically. */
SC_API sc_status sc_calibration_save(const sc_calibration *cal, const char *json_path, sc_error *err);
/* Reads what sc_calibration_save wrote (kernel paths relative to the JSON's directory). */
SC_API sc_status sc_calibration_load(const char *json_path, sc_calibration *cal, sc_error *err);
/* The same, reading the kernels within the caller's pixel and memory limits (limits NULL:
 * the library's defaults, as sc_calibration_load). Both refuse a calibration whose lobes
 * are not stationary (sc_calibration_check_stationary, spincam/consistency.h). */
SC_API sc_status sc_calibration_load_limited(const char *json_path, const sc_image_read_options *limits,
                                      sc_calibration *cal, sc_error *err);
/* The calibration to use for a source at (x, y) of a frame: the nearest calibrated
 * source, or the only one. */
SC_API const sc_psf *sc_calibration_for(const sc_calibration *cal, double x, double y);
SC_API void sc_calibration_free(sc_calibration *cal);
/* Refuses a PSF whose geometry the solvers do not model: a period other than
 * SC_PSF_PERIOD_DEG (SC_ERR_UNSUPPORTED), more lobes than SC_PSF_GRATING_LOBES, or lobe k
 * not k periods from lobe 0 (SC_ERR_INVALID). `where` starts the message. */
SC_API sc_status sc_psf_check_geometry(const sc_psf *psf, const char *where, sc_error *err);

/* A calibration of one colour for a source of another: the first-order lobe radius the
 * frame shows about (x, y) (peak of the ring mean over 0.5 to 2 times psf's lobe radius;
 * 0 when no ring stands out of the noise), and a copy of `in` stretched radially by
 * `scale` about its DC spot (the lobe radius scales with the wavelength). *out owns a new
 * kernel: free it with sc_image_free(&out->kernel). */
SC_API sc_status sc_psf_frame_lobe_radius(const sc_image *frame, double x, double y, const sc_psf *psf,
                                   double *radius, sc_error *err);
SC_API sc_status sc_psf_scaled(const sc_psf *in, double scale, sc_psf *out, sc_error *err);

#ifdef __cplusplus
}
#endif
#endif
