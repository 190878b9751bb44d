/* spincam_analyse: the smallest program around libspincam's analyser. It calibrates from a
 * stationary point-source image, makes one analyser for the rig's settings and prints the
 * fundamental and percent flicker of every source of one frame.
 *
 *   cc spincam_analyse.c $(pkg-config --cflags --libs spincam) -o spincam_analyse
 *   ./spincam_analyse psf.tif frame.tif 0.00095 15000 ccw
 *
 * Installed with libspincam (share/spincam/examples); `make installcheck` builds and runs
 * it against the installed library. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <spincam/analyser.h>
#include <spincam/image.h>
#include <spincam/psf.h>
#include <spincam/version.h>

int main(int argc, char **argv)
{
    if (argc != 6) {
        fprintf(stderr, "usage: %s PSF.tif FRAME.tif EXPOSURE_S RPM ccw|cw\n", argv[0]);
        return 2;
    }
    sc_error err;
    sc_image psf = {0}, frame = {0};
    sc_calibration cal;
    if (sc_image_read(argv[1], NULL, 0, &psf, &err) || sc_calibrate(&psf, NULL, argv[1], NULL, &cal, &err)) {
        fprintf(stderr, "%s\n", err.message);
        sc_image_free(&psf);
        return 1;
    }
    sc_image_free(&psf);

    sc_analyser_options o;
    sc_analyser_options_init(&o);
    o.rotation.exposure_s = atof(argv[3]);
    o.rotation.rpm = atof(argv[4]);
    o.rotation.direction = strcmp(argv[5], "cw") == 0 ? SC_CW : SC_CCW;
    o.calibration_name = argv[1];
    sc_analyser *an;
    if (sc_analyser_new(&cal, &o, &an, &err)) {
        fprintf(stderr, "%s\n", err.message);
        sc_calibration_free(&cal);
        return 1;
    }
    int rc = 1;
    sc_frame_reports fr;
    if (sc_image_read(argv[2], NULL, 0, &frame, &err) == SC_OK &&
        sc_analyser_run(an, &frame, argv[2], &fr, &err) == SC_OK) {
        printf("libspincam %s\n", sc_version());
        for (size_t i = 0; i < fr.count; i++) {
            const sc_flicker_report *r = &fr.reports[i];
            printf("source %zu at (%.1f, %.1f): fundamental %.1f Hz, percent flicker %.1f %%\n", fr.source[i], r->x,
                   r->y, r->fundamental.frequency_hz, r->percent_flicker.value);
        }
        for (size_t i = 0; i < fr.failure_count; i++)
            fprintf(stderr, "%s\n", fr.failures[i].error.message);
        rc = fr.count ? 0 : 1;
    } else {
        fprintf(stderr, "%s\n", err.message);
    }
    sc_frame_reports_free(&fr);
    sc_image_free(&frame);
    sc_analyser_free(an);
    sc_calibration_free(&cal);
    return rc;
}
