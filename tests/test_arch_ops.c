/* The gated video operator of the row-gated architectures (rolling shutter behind a
 * diffuser or a defocused lens, ROI behind a grating): the double-precision direct M and
 * M^T satisfy <Mx, y> = <x, M^T y> to 1e-10; the float FFT operator matches them to 1e-5;
 * the Lipschitz bound holds against a power iteration and is not loose by more than 3x;
 * and M applied to the true light of a static point source, with the calibration image as
 * kernel, gives the simulator's frame of the same scene (energy and timing conserved). */
#include <config.h>

#include <spincam/capture.h>
#include <spincam/solve2d.h>

#include "sim_testutil.h"
#include "testutil.h"

#define W 48
#define H 32
#define R 12 /* kernel radius */

static char text[2048];

static void load(const char *capture, const char *optics, sc_scene *s)
{
    snprintf(text, sizeof text,
             "{\"sensor\": {\"width\": %d, \"height\": %d}, \"optics\": %s,"
             " \"rotation\": {\"rpm\": 14000, \"exposure\": \"1ms\"}, \"capture\": %s,"
             " \"sources\": [{\"position\": [24, 16], \"photons\": 1e5,"
             " \"waveform\": {\"type\": \"sine\", \"frequency\": \"9kHz\", \"depth\": 0.7}}]}",
             W, H, optics, capture);
    load_scene_text(text, s);
}

static double urand(unsigned *state)
{
    *state = *state * 1664525u + 1013904223u;
    return (double)(*state >> 8) / 16777216.0;
}

static void check_arch(const char *name, const char *capture, const char *optics)
{
    sc_scene s;
    load(capture, optics, &s);
    sc_capture_gate g;
    sc_error err = {0};
    CHECK(sc_capture_gate_build(&s, &g, &err) == SC_OK, "%s: gate: %s", name, err.message);
    /* video frames = gate steps: every frame is exactly one step */
    size_t N = g.steps, mh = g.rows_out;
    double *wts;
    CHECK(sc_capture_gate_weights(&g, N, g.step_s, &wts, &err) == SC_OK, "%s", err.message);
    /* the calibration image (steady source, stationary PSF) cut around the source */
    sc_image cal;
    CHECK(sc_simulate_calibration(&s, NULL, &cal, NULL, &err) == SC_OK, "%s", err.message);
    double E = 1e-3, mean = sc_waveform_integral(&s.sources[0].waveform, 0, E) / E;
    size_t ks = 2 * R + 1;
    sc_psfdict d = {N, R, ks, malloc(N * ks * ks * sizeof(float)), NULL};
    double kin = 0, ctot = image_sum(&cal);
    for (size_t j = 0; j < ks; j++)
        for (size_t i = 0; i < ks; i++) {
            long y = 16 + (long)j - R, x = 24 + (long)i - R;
            float v = y >= 0 && y < H && x >= 0 && x < W ? (float)(cal.data[y * W + x] / (1e5 * mean)) : 0.0f;
            d.kernels[j * ks + i] = v;
            kin += v * 1e5 * mean;
        }
    CHECK(kin > 0.999 * ctot, "%s: the kernel holds %g of the calibration's %g", name, kin, ctot);
    for (size_t k = 1; k < N; k++) memcpy(d.kernels + k * ks * ks, d.kernels, ks * ks * sizeof(float));
    sc_video_gate vg = {H, mh, g.src_row, wts};

    /* adjoint identity of the direct double operator on random data */
    size_t nx = N * W * H, ny = mh * W;
    double *x = malloc(nx * sizeof *x), *y = malloc(ny * sizeof *y), *mx = malloc(ny * sizeof *mx);
    double *mty = malloc(nx * sizeof *mty), *scratch = malloc(W * H * sizeof *scratch);
    unsigned st = 12345;
    for (size_t i = 0; i < nx; i++) x[i] = urand(&st) - 0.3;
    for (size_t i = 0; i < ny; i++) y[i] = urand(&st) - 0.5;
    sc_video_direct_forward_gated(&d, W, &vg, x, mx, scratch);
    sc_video_direct_adjoint_gated(&d, W, &vg, y, mty, scratch);
    double l = 0, r = 0;
    for (size_t i = 0; i < ny; i++) l += mx[i] * y[i];
    for (size_t i = 0; i < nx; i++) r += x[i] * mty[i];
    CHECK(fabs(l - r) <= 1e-10 * fabs(l), "%s: <Mx,y> %.15g vs <x,M'y> %.15g", name, l, r);
    CHECK(fabs(l) > 1e-3, "%s: <Mx,y> = %g: the operator is (nearly) zero", name, l);

    /* the float FFT operator against it */
    sc_video_op *op;
    CHECK(sc_video_op_create_gated(W, &d, &vg, 1, &op, &err) == SC_OK, "%s: %s", name, err.message);
    float *xf = malloc(nx * sizeof *xf), *yf = malloc(ny * sizeof *yf), *mf = malloc(ny * sizeof *mf);
    float *af = malloc(nx * sizeof *af);
    for (size_t i = 0; i < nx; i++) xf[i] = (float)x[i];
    for (size_t i = 0; i < ny; i++) yf[i] = (float)y[i];
    sc_video_op_forward(op, xf, mf);
    sc_video_op_adjoint(op, yf, af);
    double ef = 0, fb = 0, ea = 0, ab = 0;
    for (size_t i = 0; i < ny; i++) {
        ef = fmax(ef, fabs(mf[i] - mx[i]));
        fb = fmax(fb, fabs(mx[i]));
    }
    for (size_t i = 0; i < nx; i++) {
        ea = fmax(ea, fabs(af[i] - mty[i]));
        ab = fmax(ab, fabs(mty[i]));
    }
    CHECK(ef <= 1e-5 * fb, "%s: FFT forward vs direct: %g of %g", name, ef, fb);
    CHECK(ea <= 1e-5 * ab, "%s: FFT adjoint vs direct: %g of %g", name, ea, ab);

    /* the Lipschitz bound against ||M||^2 from a power iteration (double, direct) */
    for (size_t i = 0; i < nx; i++) x[i] = urand(&st);
    double lam = 0;
    for (int it = 0; it < 60; it++) {
        double nrm = 0;
        for (size_t i = 0; i < nx; i++) nrm += x[i] * x[i];
        nrm = sqrt(nrm);
        for (size_t i = 0; i < nx; i++) x[i] /= nrm;
        sc_video_direct_forward_gated(&d, W, &vg, x, mx, scratch);
        sc_video_direct_adjoint_gated(&d, W, &vg, mx, x, scratch);
        lam = 0;
        for (size_t i = 0; i < nx; i++) lam += x[i] * x[i];
        lam = sqrt(lam);
    }
    double L2 = sc_video_op_lipschitz(op) / 2;
    CHECK(L2 >= lam * (1 - 1e-6), "%s: Lipschitz bound %g below ||M||^2 %g", name, L2, lam);
    CHECK(L2 <= 3 * lam, "%s: Lipschitz bound %g loose against ||M||^2 %g", name, L2, lam);

    /* M x_true equals the simulator's frame: x_k = the light of step k at the source */
    memset(xf, 0, nx * sizeof *xf);
    for (size_t k = 0; k < N; k++)
        xf[(k * H + 16) * W + 24] =
            (float)(1e5 / E * sc_waveform_integral(&s.sources[0].waveform, (double)k * g.step_s, (double)(k + 1) * g.step_s));
    sc_video_op_forward(op, xf, mf);
    sc_image sim = render_scene(&s, 1, NULL);
    CHECK(sim.height == mh && sim.width == W, "%s: simulated frame %zux%zu", name, sim.width, sim.height);
    double em = 0, sb = 0;
    for (size_t i = 0; i < ny && sim.height == mh; i++) {
        em = fmax(em, fabs(mf[i] - sim.data[i]));
        sb = fmax(sb, fabs(sim.data[i]));
    }
    CHECK(sb > 0 && em <= 1e-4 * sb, "%s: M x_true vs the simulator: %g of %g", name, em, sb);
    CHECK_NEAR(image_sum(&sim), 0, 1e30, "finite");

    sc_image_free(&sim);
    sc_video_op_free(op);
    free(xf), free(yf), free(mf), free(af);
    free(x), free(y), free(mx), free(mty), free(scratch);
    free(d.kernels);
    free(wts);
    sc_image_free(&cal);
    sc_capture_gate_free(&g);
    sc_scene_free(&s);
}

int main(void)
{
    check_arch("rolling-shutter-diffuser",
               "{\"architecture\": \"rolling-shutter-diffuser\", \"exposure_rows\": 3,"
               " \"diffuser\": {\"caustic\": {\"size_px\": 18, \"correlation_px\": 2, \"spread_px\": 2}}}",
               "{\"psf\": \"point\"}");
    check_arch("roi-grating", "{\"architecture\": \"roi-grating\", \"rows\": 2}",
               "{\"psf\": \"star\", \"radius_px\": 8, \"width_px\": 1}");
    check_arch("rolling-shutter-banding", "{\"architecture\": \"rolling-shutter-banding\", \"defocus_radius_px\": 6}",
               "{\"psf\": \"point\"}");
    return test_report("test_arch_ops");
}
