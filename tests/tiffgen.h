/* Test TIFFs written directly with libtiff (not through libspincam), so the reader is
 * checked against files it did not produce. Sample values follow a fixed pattern that
 * spans each type's range, so a round trip can be compared value by value. */
#ifndef SPINCAM_TIFFGEN_H
#define SPINCAM_TIFFGEN_H

#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <tiffio.h>

typedef struct gen_spec {
    uint32_t width, height;
    uint16_t bits;        /* 8, 16, 32 (float, or an integer with format set), 64 (float) */
    uint16_t format;      /* SAMPLEFORMAT_UINT, _INT, _IEEEFP */
    uint16_t samples;     /* 1, 3 (RGB), 4 (RGBA) */
    uint16_t photometric; /* PHOTOMETRIC_MINISBLACK, _RGB, ... */
    uint16_t planar;      /* PLANARCONFIG_CONTIG or _SEPARATE */
    uint16_t compression; /* COMPRESSION_NONE, _LZW, _ADOBE_DEFLATE, _PACKBITS */
    uint16_t predictor;   /* 1 = none */
    uint32_t rows_per_strip; /* 0 = whole image in one strip */
    uint32_t tile;        /* 0 = strips, else square tiles of this size */
} gen_spec;

static void gen_spec_init(gen_spec *s, uint32_t w, uint32_t h, uint16_t bits)
{
    memset(s, 0, sizeof *s);
    s->width = w;
    s->height = h;
    s->bits = bits;
    s->format = bits == 32 || bits == 64 ? SAMPLEFORMAT_IEEEFP : SAMPLEFORMAT_UINT;
    s->samples = 1;
    s->photometric = PHOTOMETRIC_MINISBLACK;
    s->planar = PLANARCONFIG_CONTIG;
    s->compression = COMPRESSION_NONE;
    s->predictor = 1;
}

/* Sample s of pixel (x, y) on page p, exactly representable in the file's type. Float
 * patterns include negatives, a subnormal and a value near FLT_MAX. */
static double gen_value(const gen_spec *g, uint32_t x, uint32_t y, int s, int p)
{
    unsigned u16 = (x * 2579u + y * 7919u + (unsigned)s * 12345u + (unsigned)p * 999u) % 65536u;
    /* Signed 16-bit: the whole range, negatives included. */
    if (g->format == SAMPLEFORMAT_INT && g->bits == 16)
        return (double)u16 - 32768.0;
    /* 32-bit integers: up to 2^24 (what a float holds exactly), the high bytes used. */
    if (g->format != SAMPLEFORMAT_IEEEFP && g->bits == 32)
        return (double)u16 * 256.0;
    if (g->bits == 8)
        return (double)((x * 7u + y * 13u + (unsigned)s * 50u + (unsigned)p * 31u) % 256u);
    if (g->bits == 16)
        return (double)((x * 2579u + y * 7919u + (unsigned)s * 12345u + (unsigned)p * 999u) % 65536u);
    if (x == 1 && y == 0)
        return (double)1e-40f;
    if (x == 2 && y == 0)
        return (double)3.0e38f;
    return (double)(float)(((double)x - 3.25) * 1e-3 * (y + 1) + s * 1e5 + p * 0.5);
}

static void gen_store(const gen_spec *g, unsigned char *dst, double v)
{
    if (g->format == SAMPLEFORMAT_INT && g->bits == 16) {
        int16_t i = (int16_t)v;
        memcpy(dst, &i, 2);
    } else if (g->format != SAMPLEFORMAT_IEEEFP && g->bits == 32) {
        uint32_t u = (uint32_t)v;
        memcpy(dst, &u, 4);
    } else if (g->bits == 64) {
        memcpy(dst, &v, 8);
    } else if (g->bits == 8) {
        dst[0] = (unsigned char)v;
    } else if (g->bits == 16) {
        uint16_t u = (uint16_t)v;
        memcpy(dst, &u, 2);
    } else {
        float f = (float)v;
        memcpy(dst, &f, 4);
    }
}

/* Writes `pages` pages. Returns 0 on success. value(x, y, s, p) overrides gen_value
 * when not NULL (used to plant NaN/Inf). */
typedef double (*gen_value_fn)(const gen_spec *g, uint32_t x, uint32_t y, int s, int p);

static int gen_write_with(const char *path, const gen_spec *g, int pages, gen_value_fn value)
{
    if (!value)
        value = gen_value;
    TIFF *tif = TIFFOpen(path, "w");
    if (!tif)
        return -1;
    size_t bytes = g->bits / 8;
    int separate = g->planar == PLANARCONFIG_SEPARATE && g->samples > 1;
    size_t per_pixel = separate ? 1 : g->samples;
    for (int p = 0; p < pages; p++) {
        TIFFSetField(tif, TIFFTAG_IMAGEWIDTH, g->width);
        TIFFSetField(tif, TIFFTAG_IMAGELENGTH, g->height);
        TIFFSetField(tif, TIFFTAG_BITSPERSAMPLE, g->bits);
        TIFFSetField(tif, TIFFTAG_SAMPLEFORMAT, g->format);
        TIFFSetField(tif, TIFFTAG_SAMPLESPERPIXEL, g->samples);
        TIFFSetField(tif, TIFFTAG_PHOTOMETRIC, g->photometric);
        TIFFSetField(tif, TIFFTAG_PLANARCONFIG, g->planar);
        TIFFSetField(tif, TIFFTAG_COMPRESSION, g->compression);
        if (g->predictor > 1)
            TIFFSetField(tif, TIFFTAG_PREDICTOR, g->predictor);
        if (g->samples == 4) {
            uint16_t extra = EXTRASAMPLE_UNASSALPHA;
            TIFFSetField(tif, TIFFTAG_EXTRASAMPLES, 1, &extra);
        }
        if (g->photometric == PHOTOMETRIC_PALETTE) {
            static uint16_t r[256], gr[256], b[256];
            for (int i = 0; i < 256; i++)
                r[i] = gr[i] = b[i] = (uint16_t)(i * 257);
            TIFFSetField(tif, TIFFTAG_COLORMAP, r, gr, b);
        }
        if (pages > 1) {
            TIFFSetField(tif, TIFFTAG_SUBFILETYPE, FILETYPE_PAGE);
            TIFFSetField(tif, TIFFTAG_PAGENUMBER, (uint16_t)p, (uint16_t)pages);
        }
        int planes = separate ? g->samples : 1;
        if (g->tile) {
            TIFFSetField(tif, TIFFTAG_TILEWIDTH, g->tile);
            TIFFSetField(tif, TIFFTAG_TILELENGTH, g->tile);
            size_t tsize = (size_t)TIFFTileSize(tif);
            unsigned char *buf = malloc(tsize);
            for (int pl = 0; pl < planes; pl++)
                for (uint32_t y0 = 0; y0 < g->height; y0 += g->tile)
                    for (uint32_t x0 = 0; x0 < g->width; x0 += g->tile) {
                        memset(buf, 0, tsize);
                        for (uint32_t j = 0; j < g->tile && y0 + j < g->height; j++)
                            for (uint32_t i = 0; i < g->tile && x0 + i < g->width; i++)
                                for (size_t k = 0; k < per_pixel; k++) {
                                    int s = separate ? pl : (int)k;
                                    unsigned char *d = buf + ((j * g->tile + i) * per_pixel + k) * bytes;
                                    gen_store(g, d, value(g, x0 + i, y0 + j, s, p));
                                }
                        if (TIFFWriteTile(tif, buf, x0, y0, 0, (uint16_t)pl) < 0) {
                            free(buf);
                            TIFFClose(tif);
                            return -1;
                        }
                    }
            free(buf);
        } else {
            uint32_t rps = g->rows_per_strip ? g->rows_per_strip : g->height;
            TIFFSetField(tif, TIFFTAG_ROWSPERSTRIP, rps);
            if (g->bits < 8) {
                /* Bilevel: rows of packed bits, alternating pixels. */
                size_t line = (g->width * g->bits + 7) / 8;
                unsigned char *row = calloc(line, 1);
                memset(row, 0x55, line);
                for (uint32_t y = 0; y < g->height; y++)
                    TIFFWriteScanline(tif, row, y, 0);
                free(row);
            } else {
                unsigned char *row = malloc(g->width * per_pixel * bytes);
                for (int pl = 0; pl < planes; pl++)
                    for (uint32_t y = 0; y < g->height; y++) {
                        for (uint32_t x = 0; x < g->width; x++)
                            for (size_t k = 0; k < per_pixel; k++) {
                                int s = separate ? pl : (int)k;
                                gen_store(g, row + (x * per_pixel + k) * bytes, value(g, x, y, s, p));
                            }
                        if (TIFFWriteScanline(tif, row, y, (uint16_t)pl) < 0) {
                            free(row);
                            TIFFClose(tif);
                            return -1;
                        }
                    }
                free(row);
            }
        }
        if (!TIFFWriteDirectory(tif)) {
            TIFFClose(tif);
            return -1;
        }
    }
    TIFFClose(tif);
    return 0;
}

static int gen_write(const char *path, const gen_spec *g, int pages)
{
    return gen_write_with(path, g, pages, NULL);
}

#endif
