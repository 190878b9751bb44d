#include <spincam/rotation.h>

#include <math.h>
#include <string.h>

sc_status sc_rotation_check(const sc_rotation *r, sc_error *err)
{
    if (!(r->rpm > 0) || !isfinite(r->rpm))
        return sc_error_set(err, SC_ERR_INVALID, "motor speed must be a positive number of rpm");
    if (!(r->exposure_s > 0) || !isfinite(r->exposure_s))
        return sc_error_set(err, SC_ERR_INVALID, "exposure must be a positive time");
    if (!(fabs(r->drift) < 0.5))
        return sc_error_set(err, SC_ERR_INVALID, "speed drift must be within (-0.5, 0.5)");
    if (!isfinite(r->start_angle_deg))
        return sc_error_set(err, SC_ERR_INVALID, "start angle must be finite");
    if (r->direction != SC_CCW && r->direction != SC_CW)
        return sc_error_set(err, SC_ERR_INVALID, "direction must be ccw or cw");
    return SC_OK;
}

double sc_rotation_speed_deg_s(const sc_rotation *r)
{
    return r->rpm * 6.0;
}

double sc_rotation_sweep_deg(const sc_rotation *r)
{
    return sc_rotation_speed_deg_s(r) * r->exposure_s * (1.0 + 0.5 * r->drift);
}

double sc_rotation_angle_at(const sc_rotation *r, double t)
{
    double w = sc_rotation_speed_deg_s(r);
    return r->start_angle_deg + (double)r->direction * w * (t + r->drift * t * t / (2.0 * r->exposure_s));
}

double sc_rotation_time_at(const sc_rotation *r, double theta)
{
    double w = sc_rotation_speed_deg_s(r), E = r->exposure_s;
    double u = (double)r->direction * (theta - r->start_angle_deg) / w; /* = t + a t^2 */
    double t;
    if (fabs(r->drift) < 1e-12) {
        t = u;
    } else {
        double a = r->drift / (2.0 * E);
        /* Stable root of a t^2 + t - u = 0 near t = u. */
        t = 2.0 * u / (1.0 + sqrt(fmax(0.0, 1.0 + 4.0 * a * u)));
    }
    if (t < 0)
        t = 0;
    if (t > E)
        t = E;
    return t;
}

sc_status sc_direction_parse(const char *text, sc_direction *out, sc_error *err)
{
    if (strcmp(text, "ccw") == 0)
        *out = SC_CCW;
    else if (strcmp(text, "cw") == 0)
        *out = SC_CW;
    else
        return sc_error_set(err, SC_ERR_INVALID, "direction '%s': expected ccw or cw", text);
    return SC_OK;
}
