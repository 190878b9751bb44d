/* video_psnr GOT.tif TRUTH.tif: prints the PSNR (dB, peak = truth maximum) over all pages. */
#include "video_testlib.h"

#include <stdio.h>

int main(int argc, char **argv)
{
    if (argc != 3) return 2;
    sc_image *a, *b;
    size_t na, nb;
    sc_error err;
    if (sc_image_read_all(argv[1], NULL, &a, &na, &err) || sc_image_read_all(argv[2], NULL, &b, &nb, &err)) {
        fprintf(stderr, "video_psnr: %s\n", err.message);
        return 1;
    }
    if (na != nb || a[0].width != b[0].width || a[0].height != b[0].height) {
        fprintf(stderr, "video_psnr: %zu vs %zu pages or sizes differ\n", na, nb);
        return 1;
    }
    size_t s = a[0].width * a[0].height;
    float *va = malloc(na * s * sizeof(float)), *vb = malloc(na * s * sizeof(float));
    for (size_t k = 0; k < na; k++) {
        memcpy(va + k * s, a[k].data, s * sizeof(float));
        memcpy(vb + k * s, b[k].data, s * sizeof(float));
        sc_image_free(&a[k]);
        sc_image_free(&b[k]);
    }
    printf("%.3f\n", vt_psnr(va, vb, na * s));
    free(a), free(b), free(va), free(vb);
    return 0;
}
