/* Scene files for the simulator: what is in front of the spinning grating, and how the
 * camera records it. The JSON format is described in spincam-scene(5).
 *
 * Units: positions and sizes in pixels of the sensor, angles in degrees, times in
 * seconds, wavelengths in nanometres, lengths in metres. A source's brightness is
 * `photons`: the photons it sends to the sensor over the whole exposure when its waveform
 * is at level 1 throughout, counted before the grating (the grating's order efficiencies
 * and the sensor's quantum efficiency then decide how many electrons each pixel gets).
 * With the default quantum efficiency 1 and gain 1 e-/DN a noise-free float frame is in
 * electrons and sums to photons x mean level x (efficiencies of the orders that land).
 *
 * Effects are opt-in: a scene that does not name noise, saturation, quantisation, blur,
 * background, drift or wobble gets none of them (sensor presets only supply values).
 *
 * A source may instead give `peak_lobe_electrons`, the level of its brightest noise-free
 * pixel farther than 12 px from it (its lobes), as the sample captures do; sc_scene_load
 * only parses it (photons stay 0) and the simulator renders the source alone once and
 * sets photons to match (the image is linear in photons): sc_simulate_resolve_brightness
 * (spincam/simulate.h), which every render does on a copy of a scene not resolved.
 *
 * Ownership: sc_scene_load fills a sc_scene that owns every array in it; release it
 * with sc_scene_free. */
#ifndef SPINCAM_SCENE_H
#define SPINCAM_SCENE_H
#include <spincam/export.h>

#include <stddef.h>
#include <spincam/error.h>
#include <spincam/image.h>
#include <spincam/rotation.h>

#ifdef __cplusplus
extern "C" {
#endif

#define SC_SCENE_MAX_ORDER_EFF 8
/* Scene rotation limits: a motor speed and a sweep per exposure nothing real exceeds. */
#define SC_SCENE_MAX_RPM 1e6
#define SC_SCENE_MAX_SWEEP_DEG 3600.0

/* ---- Brightness waveforms L(t) >= 0, t in seconds from the start of the exposure ---- */
typedef enum sc_wave_kind {
    SC_WAVE_DC,     /* L = level */
    SC_WAVE_SINE,   /* L = mean (1 + depth sin(2 pi (f t + phase))) */
    SC_WAVE_SQUARE, /* L = high while frac(f t + phase) < duty, else low (PWM) */
    SC_WAVE_MAINS,  /* L = floor + amplitude |sin(2 pi (f t + phase))|, f = line frequency */
    SC_WAVE_TABLE,  /* L = interpolated (t_s, value) table; held at the end values outside
                       unless periodic (then repeated with period = last t - first t) */
    SC_WAVE_STROBE, /* L = high during flashes [start, start + width), else low */
    SC_WAVE_SUM     /* L = sum of terms */
} sc_wave_kind;

typedef enum sc_interp_kind { SC_INTERP_LINEAR, SC_INTERP_STEFFEN, SC_INTERP_CUBIC } sc_interp_kind;

typedef struct sc_waveform {
    sc_wave_kind kind;
    double level;               /* dc */
    double mean, depth;         /* sine; depth = (max - min) / (max + min), in [0, 1] */
    double freq_hz;             /* sine, square; line frequency for mains */
    double phase_cycles;        /* sine, square, mains: phase in cycles of freq_hz */
    double duty, low, high;     /* square; strobe uses low, high */
    double amplitude, floor;    /* mains */
    size_t count;               /* table: samples; strobe: flashes; sum: terms */
    double *t_s, *values;       /* table samples (t strictly increasing) */
    int periodic;               /* table */
    sc_interp_kind interp;      /* table */
    void *interp_state;         /* table: gsl_interp (opaque here) */
    double *flash_start_s, *flash_width_s; /* strobe */
    struct sc_waveform *terms;  /* sum */
} sc_waveform;

/* L(t). */
SC_API double sc_waveform_value(const sc_waveform *w, double t_s);
/* Integral of L over [a, b] (closed form except table, which integrates its interpolant
 * exactly, piece by piece). */
SC_API double sc_waveform_integral(const sc_waveform *w, double a_s, double b_s);
/* The highest frequency the sub-step rule must follow (0 for dc); see spincam-scene(5). */
SC_API double sc_waveform_bandwidth_hz(const sc_waveform *w);
/* The fundamental frequency, 0 when the waveform is not periodic (dc, strobe, table not
 * periodic, sums of incommensurate terms). */
SC_API double sc_waveform_fundamental_hz(const sc_waveform *w);
SC_API void sc_waveform_free(sc_waveform *w);

/* ---- Emission spectra (for the physical grating) ---- */
typedef enum sc_light_spectrum_kind { SC_SPEC_NARROWBAND, SC_SPEC_WHITE_LED, SC_SPEC_TABLE } sc_light_spectrum_kind;

typedef struct sc_light_spectrum {
    sc_light_spectrum_kind kind;
    double centre_nm, fwhm_nm;           /* narrowband: Gaussian; white: the blue peak */
    double phosphor_nm, phosphor_fwhm_nm; /* white LED phosphor (Gaussian) */
    double phosphor_ratio;               /* phosphor power / blue power */
    size_t count;                        /* table */
    double *nm, *values;                 /* table, nm strictly increasing, linear between */
} sc_light_spectrum;

/* Relative spectral power density at lambda (any scale). */
SC_API double sc_light_spectrum_density(const sc_light_spectrum *s, double nm);
/* Wavelength range holding the spectrum's power (Gaussians to +-4 sigma). */
SC_API void sc_light_spectrum_range(const sc_light_spectrum *s, double *lo_nm, double *hi_nm);
/* The wavelength of the strongest peak (the blue peak of a white LED). */
SC_API double sc_light_spectrum_peak_nm(const sc_light_spectrum *s);

/* ---- Optics ---- */
typedef enum sc_psf_kind {
    SC_PSF_GRATING,  /* physical double-axis grating */
    SC_PSF_MEASURED, /* pixels of a TIFF above a threshold */
    SC_PSF_POINT,    /* DC only */
    SC_PSF_LINE,     /* a uniform line through the source, along display angle 0 at theta 0 */
    SC_PSF_STAR      /* DC spot plus n Gaussian lobes at a radius */
} sc_psf_kind;

typedef struct sc_optics {
    sc_psf_kind kind;
    /* grating */
    double lines_per_mm;
    double focal_length_m;
    size_t eff_count;                        /* efficiencies of |order| 0, 1, 2... */
    double eff[SC_SCENE_MAX_ORDER_EFF];      /* per axis: e(m, n) = eff[|m|] eff[|n|] */
    int max_order;                           /* orders |m|, |n| <= max_order */
    /* measured */
    char *psf_path;                          /* resolved against the scene's folder */
    double threshold;                        /* fraction of the PSF's maximum */
    double centre[2];                        /* DC position in the TIFF; NaN = brightest pixel */
    double efficiency;                       /* total efficiency of analytic/measured PSFs */
    /* line, star */
    double length_px;                        /* line */
    int lobes;                               /* star */
    double radius_px, width_px;              /* star: lobe radius and Gaussian sigma */
    double dc_fraction;                      /* star: share of the light in the DC spot */
    double angle_offset_deg;                 /* star: display angle of lobe 0 at theta 0 */
    double blur_sigma_px;                    /* lens blur; 0 = none (opt-in) */
} sc_optics;

/* ---- Rotation ---- */
typedef struct sc_scene_rotation {
    sc_rotation schedule;           /* rpm, exposure, direction, theta0, drift (opt-in) */
    double wobble_amplitude_deg;    /* theta += A sin(2 pi (f t) + phase); 0 = none */
    double wobble_hz, wobble_phase_deg;
} sc_scene_rotation;

typedef enum sc_time_model { SC_TIME_CONTINUOUS, SC_TIME_DISCRETE } sc_time_model;

/* ---- Sources ---- */
typedef enum sc_source_kind { SC_SRC_POINT, SC_SRC_DISK, SC_SRC_SPRITE, SC_SRC_TEXT } sc_source_kind;
typedef enum sc_path_kind { SC_PATH_STATIC, SC_PATH_LINEAR, SC_PATH_BOUNCE, SC_PATH_CIRCLE } sc_path_kind;

/* Where a source is at time t: static at start; linear start + v t; bouncing inside
 * box [x0, y0, x1, y1] (mirror reflections); circle about centre, radius, period. */
typedef struct sc_path {
    sc_path_kind kind;
    double start[2];
    double velocity[2];   /* px/s */
    double box[4];        /* bounce: x0, y0, x1, y1 */
    double centre[2], radius_px, period_s, phase_deg; /* circle; phase = display angle at t 0 */
} sc_path;

typedef struct sc_source {
    sc_source_kind kind;
    sc_path path;
    double photons;          /* at level 1 over the whole exposure, see top */
    double peak_lobe_e;      /* > 0: the scene gave the brightest noise-free lobe pixel
                                (electrons, > 12 px from the source) instead of photons;
                                sc_simulate_resolve_brightness turns it into photons */
    sc_light_spectrum spectrum;
    sc_waveform waveform;
    double radius_px;        /* disk */
    sc_image sprite;         /* sprite: pixel values as relative weights */
    char *text;              /* text: the characters (built-in 5x7 font), copied */
    double dot_px;           /* text: size of one font dot, pixels */
    char *name;              /* optional label (copied) */
} sc_source;

/* ---- Sensor ---- */
enum {
    SC_EFFECT_SHOT_NOISE = 1 << 0,
    SC_EFFECT_READ_NOISE = 1 << 1,
    SC_EFFECT_DARK_OFFSET = 1 << 2,
    SC_EFFECT_QUANTISATION = 1 << 3,
    SC_EFFECT_SATURATION = 1 << 4
};

typedef struct sc_sensor {
    size_t width, height;
    double pixel_pitch_m;
    int bit_depth;           /* for quantisation */
    double gain_e_per_dn;    /* electrons per DN (default 1) */
    double full_well_e;      /* saturation level */
    double read_noise_e;     /* Gaussian sigma */
    double dark_offset_dn;   /* black level */
    double quantum_efficiency;
    unsigned effects;        /* SC_EFFECT_* named in the scene */
} sc_sensor;

/* How --psf-out exposes the calibration image. */
typedef enum sc_calib_exposure {
    SC_CALIB_SCALE,         /* photons x scale (default scale 1) */
    SC_CALIB_PEAK_FRACTION, /* brightest pixel at `fraction` of full scale */
    SC_CALIB_LOBE_FRACTION  /* brightest lobe pixel (outside the DC spot) at `fraction`:
                               the DC spot saturates when the scene has saturation */
} sc_calib_exposure;

typedef struct sc_calibration_spec {
    sc_calib_exposure exposure;
    double value;            /* the scale or the fraction */
    size_t frames_averaged;  /* noisy frames averaged (1 = none) */
} sc_calibration_spec;

/* ---- Capture architecture (opt-in; spincam-scene(5), CAPTURE) ----
 * How the camera turns the light into a frame. The spinning grating (default) integrates
 * the whole sensor over the exposure while the PSF turns. The others gate rows in time:
 * a rolling shutter exposes row r over [r, r + exposure_rows) row times; an ROI reads
 * `roi_rows` rows again and again, each readout exposed for one frame time. Every
 * architecture sees the same scene, photons (per the scene's exposure E), sensor and
 * noise; the time axis runs from 0 with the photon rate photons / E. */
typedef enum sc_architecture {
    SC_ARCH_SPINNING_GRATING, /* the scene's optics turning with the rotation (today's model) */
    SC_ARCH_RS_DIFFUSER,      /* rolling shutter behind a diffuser (a caustic PSF), no rotation */
    SC_ARCH_ROI_GRATING,      /* a few rows read fast through the scene's optics held still */
    SC_ARCH_RS_BANDING        /* rolling shutter, no optics: a defocused disk of the lamp */
} sc_architecture;

typedef struct sc_capture {
    sc_architecture arch;
    double row_time_s;        /* rolling shutter: one row time; ROI: the time to read one
                                 row (a readout of roi_rows rows takes roi_rows of them) */
    size_t exposure_rows;     /* rolling shutter: each row's exposure, in row times */
    size_t roi_rows, roi_first_row; /* ROI: rows read, first of them */
    double defocus_radius_px; /* banding: radius of the lamp's blur disk */
    char *diffuser_path;      /* diffuser from a TIFF (resolved), else a generated caustic */
    double diffuser_centre[2];/* the PSF's origin in that TIFF; NaN = its centre */
    size_t caustic_size_px;   /* generated caustic: square extent, pixels */
    double caustic_corr_px;   /* correlation length of the diffuser's random surface */
    double caustic_spread_px; /* rms ray deflection at the sensor */
    unsigned long caustic_seed;
    double diffuser_efficiency; /* light the diffuser passes (default 1) */
} sc_capture;

/* Name of an architecture as the scene file spells it. */
SC_API const char *sc_architecture_name(sc_architecture a);

typedef struct sc_scene {
    char *path;              /* the scene file (copied), for messages */
    sc_capture capture;      /* default: the spinning grating */
    sc_optics optics;
    sc_scene_rotation rotation;
    sc_time_model time_model;
    size_t time_steps;       /* N_E for the discrete model (and truth video pages) */
    size_t source_count;
    sc_source *sources;
    sc_sensor sensor;
    double background_e;     /* uniform electrons per pixel over the exposure; 0 = none */
    sc_calibration_spec calibration;
    double substep_px;       /* sub-step rule: max motion per sub-step (default 0.5 px) */
    size_t video_frames;     /* truth video pages for extended scenes */
    sc_image_read_options image_limits; /* the loader's caller's limits on the images the scene
                                           names (sprites, a measured PSF), read at load or
                                           at render time */
} sc_scene;

/* Sensor presets by name ("canon-5d3-iso800", "mv-2056x1542"); SC_ERR_INVALID if unknown.
 * Presets fill values only; effects stay off. */
SC_API sc_status sc_sensor_preset(const char *name, sc_sensor *out, sc_error *err);

/* Reads and checks a scene file. Errors name the file and the field path. Notes (a sweep
 * longer than the PSF's rotational period) are appended to notes (may be NULL). */
SC_API sc_status sc_scene_load(const char *path, sc_scene *scene, sc_notes *notes, sc_error *err);
/* The same within the caller's limits (NULL: the library's defaults, as sc_scene_load): the
 * images the scene names (sprites, a measured PSF) are read within limits->max_pixels and
 * limits->max_bytes. The scene keeps them (scene->image_limits): the renders that later
 * turn peak_lobe_electrons into photons (sc_simulate_resolve_brightness, one
 * sensor-sized image each) are refused before they start when they need more than
 * limits->max_bytes (0: no limit). Loading renders nothing. */
SC_API sc_status sc_scene_load_limited(const char *path, const sc_image_read_options *limits, sc_scene *scene,
                                sc_notes *notes, sc_error *err);
SC_API void sc_scene_free(sc_scene *scene);

/* Position of a source's path at time t. */
SC_API void sc_path_position(const sc_path *p, double t_s, double *x, double *y);
/* Grating angle including wobble, degrees. */
SC_API double sc_scene_angle_at(const sc_scene_rotation *r, double t_s);
/* 1 when the scene has extended or moving sources (then a truth video is written). */
SC_API int sc_scene_is_video(const sc_scene *scene);

#ifdef __cplusplus
}
#endif
#endif
