/* The grating geometry this library models, checked wherever a calibration enters it. */
#include <math.h>
#include <spincam/psf.h>

/* A lobe may sit this far (degrees), or two angular widths when wider, from where the
 * period puts it: the calibrations of the independent samples hold theirs within 0.006. */
#define LOBE_ANGLE_TOLERANCE_DEG 1.0

sc_status sc_psf_check_geometry(const sc_psf *p, const char *where, sc_error *err)
{
    if (!where)
        where = "calibration";
    if (p->period_deg != SC_PSF_PERIOD_DEG)
        return sc_error_set(err, SC_ERR_UNSUPPORTED, "%s: period_deg is %g: spincam models a double-axis "
                            "grating, whose first-order lobes repeat every %g deg (%d lobes); a PSF of another "
                            "period cannot be analysed", where, p->period_deg, SC_PSF_PERIOD_DEG,
                            SC_PSF_GRATING_LOBES);
    if (p->lobe_count == 0 || p->lobe_count > SC_PSF_GRATING_LOBES)
        return sc_error_set(err, SC_ERR_UNSUPPORTED, "%s: %zu lobes: a double-axis grating has 1 to %d "
                            "first-order lobes (one per %g deg)", where, p->lobe_count, SC_PSF_GRATING_LOBES,
                            SC_PSF_PERIOD_DEG);
    double tol = fmax(LOBE_ANGLE_TOLERANCE_DEG, 2.0 * p->angular_fwhm_deg);
    for (size_t k = 1; k < p->lobe_count; k++) {
        double dev = remainder(p->lobe_angle_deg[k] - p->lobe_angle_deg[0] - (double)k * p->period_deg, 360.0);
        if (fabs(dev) > tol)
            return sc_error_set(err, SC_ERR_INVALID, "%s: lobe %zu at %.3f deg is %.2f deg from where lobe 0 "
                                "(%.3f deg) and the period (%g deg) put it, more than %.2f deg: lobe k must lie "
                                "k periods from lobe 0", where, k, p->lobe_angle_deg[k], dev,
                                p->lobe_angle_deg[0], p->period_deg, tol);
    }
    return SC_OK;
}
