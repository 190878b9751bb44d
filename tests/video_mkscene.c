/* Writes a synthetic spinning-grating frame (bouncing ball, rendered with 6 time sub-steps
 * per frame), its stationary PSF image and the truth video, for the CLI tests:
 *   video_mkscene FRAME.tif PSF.tif TRUTH.tif N SWEEP_DEG START_DEG [still]
 * ("still": the ball held at its start, a static scene). */
#include "video_scenes.h"

#include <stdio.h>

int main(int argc, char **argv)
{
    if (argc != 7 && !(argc == 8 && strcmp(argv[7], "still") == 0)) {
        fprintf(stderr, "usage: video_mkscene FRAME.tif PSF.tif TRUTH.tif N SWEEP_DEG START_DEG [still]\n");
        return 2;
    }
    size_t w = 48, h = 40, n = (size_t)atoi(argv[4]);
    double sweep = atof(argv[5]), start = atof(argv[6]);
    sc_image k, frame, psf;
    vt_star_kernel(&k, 25, 9.0, 0.25, 0.0);
    /* rotate the kernel to the start angle: the frame's schedule begins there */
    sc_psfdict k0;
    sc_error err;
    if (sc_psfdict_build(&k, 12, 12, &start, 1, 1, 4, 0, &k0, &err)) return 1;
    sc_image ks = {k0.size, k0.size, k0.kernels, 32, 1};
    float *truth = malloc(w * h * n * sizeof(float));
    sc_psfdict dict;
    vt_render(argc == 8 ? VT_STILL : VT_BALL, &ks, (double)k0.radius, w, h, n, sweep, 6, 0.002, 11, &frame, truth, &dict);
    /* PSF image: the kernel at grating angle 0 on a 64x64 dark background, 1000 DN of light */
    if (sc_image_alloc(&psf, 64, 64, &err)) return 1;
    for (size_t y = 0; y < 25; y++)
        for (size_t x = 0; x < 25; x++) psf.data[(y + 20) * 64 + x + 20] = 10.0f + 1000.0f * k.data[y * 25 + x];
    for (size_t i = 0; i < 64 * 64; i++)
        if (psf.data[i] == 0) psf.data[i] = 10.0f;
    sc_image *pages = calloc(n, sizeof *pages);
    for (size_t j = 0; j < n; j++) pages[j] = (sc_image){w, h, truth + j * w * h, 32, 1};
    int rc = sc_image_write(argv[1], &frame, 1, SC_SAMPLE_FLOAT32, &err) ||
             sc_image_write(argv[2], &psf, 1, SC_SAMPLE_FLOAT32, &err) ||
             sc_image_write(argv[3], pages, n, SC_SAMPLE_FLOAT32, &err);
    if (rc) fprintf(stderr, "video_mkscene: %s\n", err.message);
    free(pages), free(truth), free(k.data), free(frame.data);
    sc_image_free(&psf);
    sc_psfdict_free(&k0);
    sc_psfdict_free(&dict);
    return rc;
}
