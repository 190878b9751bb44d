/* The forward model: scene -> frame, calibration image and ground truth.
 *
 * Point sources are rendered by placing rotated PSF samples (bilinear splats), one pass
 * per time sub-step, so the cost is sources x PSF samples x sub-steps; sub-steps in which
 * every source is dark are skipped; lens blur is applied once to the noise-free image;
 * then the sensor (shot noise, read noise, saturation, gain, dark offset, quantisation,
 * each only when the scene names it). The continuous time model chooses sub-steps so
 * that no PSF sample moves more than scene->substep_px per sub-step and the waveform's
 * bandwidth is followed (see spincam-scene(5)); the discrete model uses the solver's N_E
 * steps (brightness at the step centres, PSF at the step-centre angle).
 *
 * Ownership: every sc_image and array filled here is the caller's to free. */
#ifndef SPINCAM_SIMULATE_H
#define SPINCAM_SIMULATE_H
#include <spincam/export.h>

#include <stddef.h>
#include <spincam/error.h>
#include <spincam/image.h>
#include <spincam/scene.h>

/* One PSF sample at grating angle 0: offset from the source's image point (pixels) and
 * the fraction of the source's light it carries (order efficiency x spectral weight). */
#ifdef __cplusplus
extern "C" {
#endif

typedef struct sc_psf_sample {
    float dx, dy, weight;
} sc_psf_sample;

/* A grating order (or a lobe of an analytic star) as the truth reports it. */
typedef struct sc_order_info {
    int m, n;           /* grating order; star lobe k = 1..lobes is (k, 0); the DC spot (0, 0) */
    double angle0_deg;  /* display angle at grating angle 0: atan2(-n, m) for a grating */
    double radius_px;   /* of the peak wavelength (lobe centre for a star); 0 for DC */
    double r_lo_px, r_hi_px; /* radial extent of the samples */
    double efficiency;  /* e(m, n) x the fraction of the spectrum that propagates */
} sc_order_info;

typedef struct sc_psf_samples {
    size_t count;
    sc_psf_sample *samples;
    double r_max_px;    /* largest |offset| */
    double total;       /* sum of weights */
    size_t order_count;
    sc_order_info *orders;
} sc_psf_samples;

/* The PSF samples of source `index` (its spectrum matters for the physical grating). */
SC_API sc_status sc_simulate_psf_samples(const sc_scene *scene, size_t index, sc_psf_samples *out,
                                  sc_error *err);
SC_API void sc_psf_samples_free(sc_psf_samples *s);

typedef struct sc_simulate_options {
    unsigned long seed;       /* GSL RNG seed (only noise uses it) */
    int time_model;           /* -1 = the scene's, else SC_TIME_CONTINUOUS / DISCRETE */
    size_t time_steps;        /* N_E override for the discrete model (0 = the scene's) */
    size_t max_memory_bytes;  /* refuse (SC_ERR_LIMIT) a frame or truth video needing more;
                                 0 = no limit */
    /* Called (when not NULL) about every 1 % of the frame's time steps and at the end,
     * with the steps done and their total: a long render can show where it is. */
    void (*progress)(void *data, size_t done, size_t total);
    void *progress_data;
    sc_tiff_compression compression; /* of every TIFF written (frame, calibration, truth
                                        video); float32 pages without a predictor, so that
                                        readers without extra codecs open them */
} sc_simulate_options;

/* How the simulator's TIFFs are encoded under opts (NULL: the defaults). */
SC_API void sc_simulate_write_options(const sc_simulate_options *opts, sc_image_write_options *wo);

SC_API void sc_simulate_options_init(sc_simulate_options *opts);

/* What a render produced besides the image. */
typedef struct sc_render_info {
    size_t substeps;          /* time steps used */
    size_t lit_substeps;      /* of which rendered (not dark) */
    size_t splats;            /* PSF samples placed */
    double energy_e;          /* electrons that landed before the sensor model */
    double peak_lobe_e;       /* brightest noise-free pixel farther than 12 px from every
                                 source's DC spot (its lobes), electrons */
    int is_uint16;            /* the image holds DN to be written as uint16 */
} sc_render_info;

/* Sets the photons of the sources that gave peak_lobe_electrons (sc_scene_load leaves
 * them 0): each is rendered alone, without sensor effects or background, within the
 * memory limit the scene was loaded with (scene->image_limits.max_bytes), and scaled so
 * its brightest lobe pixel hits the target. The renders below do the same on a copy of
 * a scene that was not resolved, on every call: a caller rendering a scene more than
 * once, or reading its photons, resolves it once after loading. */
SC_API sc_status sc_simulate_resolve_brightness(sc_scene *scene, sc_error *err);

/* Renders the frame. out is allocated (sensor size). info may be NULL. */
SC_API sc_status sc_simulate_frame(const sc_scene *scene, const sc_simulate_options *opts,
                            sc_image *out, sc_render_info *info, sc_notes *notes, sc_error *err);
/* Renders the stationary calibration image (grating at 0, each source steady at its
 * mean level, exposure and averaging from scene->calibration, the scene's noise). */
SC_API sc_status sc_simulate_calibration(const sc_scene *scene, const sc_simulate_options *opts,
                                  sc_image *out, sc_render_info *info, sc_error *err);
/* The number of sub-steps the continuous model uses for this scene. */
SC_API size_t sc_simulate_substeps(const sc_scene *scene);

/* Writes the truth JSON (and for video scenes the truth video "<base>.video.tif" beside
 * it, N pages of the scene without the grating, float32, electrons per step). */
SC_API sc_status sc_simulate_write_truth(const sc_scene *scene, const sc_simulate_options *opts,
                                  const char *json_path, sc_error *err);
struct sc_atomic_file;
/* The same as outputs of a caller's transaction (spincam/fileio.h): begins json_out on
 * json_path and, for a video scene, video_out on the video beside it (zeroed otherwise),
 * writes both and commits neither. On failure both are aborted. */
SC_API sc_status sc_simulate_truth_write_to(const sc_scene *scene, const sc_simulate_options *opts,
                                     const char *json_path, struct sc_atomic_file *json_out,
                                     struct sc_atomic_file *video_out, sc_error *err);

/* Flicker metrics of a waveform over [0, E], computed as the truth writes them. */
typedef struct sc_wave_metrics {
    double fundamental_hz;    /* 0 = not periodic */
    double mean, min, max;
    double percent_flicker;   /* 100 (max - min) / (max + min) */
    double flicker_index;     /* area above mean / total area over whole periods */
    double duty;              /* square waves; NaN otherwise */
} sc_wave_metrics;

SC_API void sc_waveform_metrics(const sc_waveform *w, double exposure_s, sc_wave_metrics *out);

#ifdef __cplusplus
}
#endif
#endif
