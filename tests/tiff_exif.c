/* tiff_exif IN.tif OUT.tif SECONDS: copies a mono frame to a 16-bit TIFF whose EXIF
 * directory holds ExposureTime = SECONDS, as a camera writes it (the tests' stand-in for
 * a camera's file; libtiff writes the EXIF IFD, spincam only reads it). */
#include <spincam/image.h>

#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <tiffio.h>

int main(int argc, char **argv)
{
    if (argc != 4) {
        fprintf(stderr, "usage: tiff_exif IN.tif OUT.tif SECONDS\n");
        return 2;
    }
    sc_image img = {0};
    sc_error err;
    if (sc_image_read(argv[1], NULL, 0, &img, &err)) {
        fprintf(stderr, "tiff_exif: %s\n", err.message);
        return 1;
    }
    TIFF *tif = TIFFOpen(argv[2], "w");
    if (!tif)
        return 1;
    uint16_t *row = malloc(img.width * sizeof *row);
    TIFFSetField(tif, TIFFTAG_IMAGEWIDTH, (uint32_t)img.width);
    TIFFSetField(tif, TIFFTAG_IMAGELENGTH, (uint32_t)img.height);
    TIFFSetField(tif, TIFFTAG_BITSPERSAMPLE, 16);
    TIFFSetField(tif, TIFFTAG_SAMPLESPERPIXEL, 1);
    TIFFSetField(tif, TIFFTAG_PHOTOMETRIC, PHOTOMETRIC_MINISBLACK);
    TIFFSetField(tif, TIFFTAG_PLANARCONFIG, PLANARCONFIG_CONTIG);
    TIFFSetField(tif, TIFFTAG_ROWSPERSTRIP, 64);
    TIFFSetField(tif, TIFFTAG_EXIFIFD, (uint64_t)0); /* rewritten below */
    int ok = row != NULL;
    for (size_t y = 0; ok && y < img.height; y++) {
        for (size_t x = 0; x < img.width; x++) {
            double v = round(img.data[y * img.width + x]);
            row[x] = (uint16_t)(v < 0 ? 0 : v > 65535 ? 65535 : v);
        }
        ok = TIFFWriteScanline(tif, row, (uint32_t)y, 0) == 1;
    }
    ok = ok && TIFFWriteDirectory(tif);
    uint64_t exif_off = 0;
    ok = ok && TIFFCreateEXIFDirectory(tif) == 0 && TIFFSetField(tif, EXIFTAG_EXPOSURETIME, atof(argv[3])) &&
         TIFFWriteCustomDirectory(tif, &exif_off);
    ok = ok && TIFFSetDirectory(tif, 0) && TIFFSetField(tif, TIFFTAG_EXIFIFD, exif_off) && TIFFRewriteDirectory(tif);
    TIFFClose(tif);
    free(row);
    sc_image_free(&img);
    if (!ok)
        fprintf(stderr, "tiff_exif: cannot write %s\n", argv[2]);
    return ok ? 0 : 1;
}
