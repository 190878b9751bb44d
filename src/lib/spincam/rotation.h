/* The grating's rotation schedule during one exposure.
 *
 * theta(t) = theta0 + s * omega0 * (t + drift * t^2 / (2 E)),  t in [0, E]
 * with omega0 = rpm * 6 deg/s, s = +1 (ccw as displayed) or -1 (cw), and `drift` the
 * fractional change of speed over the exposure (0.005 = 0.5 % faster at the end).
 * Angles in degrees, times in seconds, t = 0 at the start of the exposure. */
#ifndef SPINCAM_ROTATION_H
#define SPINCAM_ROTATION_H
#include <spincam/export.h>

#include <spincam/error.h>

#ifdef __cplusplus
extern "C" {
#endif

typedef enum sc_direction { SC_CCW = 1, SC_CW = -1 } sc_direction;

typedef struct sc_rotation {
    double rpm;             /* motor speed at t = 0 */
    double exposure_s;      /* E */
    sc_direction direction;
    double start_angle_deg; /* theta0: grating angle at t = 0 (calibration image = 0) */
    double drift;           /* fractional speed change over the exposure */
} sc_rotation;

/* Checks rpm > 0, exposure > 0, |drift| < 0.5, finite angle. */
SC_API sc_status sc_rotation_check(const sc_rotation *r, sc_error *err);
/* omega0 in deg/s (unsigned). */
SC_API double sc_rotation_speed_deg_s(const sc_rotation *r);
/* Unsigned angle swept over the whole exposure, degrees. */
SC_API double sc_rotation_sweep_deg(const sc_rotation *r);
/* theta(t), degrees (not wrapped). */
SC_API double sc_rotation_angle_at(const sc_rotation *r, double t_s);
/* The t in [0, E] with theta(t) = theta (unwrapped angle); clamps outside the window. */
SC_API double sc_rotation_time_at(const sc_rotation *r, double theta_deg);
/* Parses "ccw" / "cw". */
SC_API sc_status sc_direction_parse(const char *text, sc_direction *out, sc_error *err);

#ifdef __cplusplus
}
#endif
#endif
