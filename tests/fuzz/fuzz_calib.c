/* calib.json on arbitrary bytes. The kernel a calibration names is looked up next to
 * it: a valid 15x15 kernel "k.tif" waits there, so inputs that name it get past the
 * JSON into the kernel checks. */
#include <spincam/psf.h>

#include "fuzz.h"

static void make_kernel(void)
{
    static int done;
    if (done)
        return;
    done = 1;
    sc_image k;
    sc_error err;
    if (sc_image_alloc(&k, 15, 15, &err) != SC_OK)
        abort();
    k.data[7 * 15 + 7] = 0.5f;
    k.data[7 * 15 + 13] = 0.25f;
    k.data[1 * 15 + 7] = 0.25f;
    char path[128];
    snprintf(path, sizeof path, "%s/k.tif", fuzz_dir());
    if (sc_image_write(path, &k, 1, SC_SAMPLE_FLOAT32, &err) != SC_OK) {
        fprintf(stderr, "fuzz_calib: %s\n", err.message);
        abort();
    }
    sc_image_free(&k);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    make_kernel();
    const char *path = fuzz_file("c.json", data, size);
    sc_calibration cal;
    sc_error err;
    if (sc_calibration_load(path, &cal, &err) == SC_OK) {
        /* What a caller does next: pick the source nearest a point. */
        const sc_psf *p = sc_calibration_for(&cal, 10, 10);
        if (!p || p->kernel.width == 0)
            abort();
        sc_calibration_free(&cal);
    }
    return 0;
}
