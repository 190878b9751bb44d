/* TIFF reading and writing on libtiff, and the in-memory image.
 *
 * libtiff reports problems through process-wide handlers that print to stderr by
 * default. libspincam replaces them once (first TIFF call) with handlers that keep the
 * first error message of the current call in a thread-local buffer; it becomes the tail
 * of our own message. Warnings are dropped: everything we rely on is checked here. */
#include <config.h>
#include <spincam/image.h>

#include <errno.h>
#include <inttypes.h>
#include <math.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <tiffio.h>
#include <spincam/fileio.h>
#include "internal/alloc_large.h"
#include "internal/tiff_memory.h"

/* ---- libtiff message capture ---- */

typedef struct tiff_capture {
    char error[512]; /* first libtiff error of the current call, "" if none */
    /* libtiff "repairs" missing or zero strip byte counts by guessing them from the
     * image size and only warns; spincam refuses such files instead of trusting a guess. */
    char repaired[256];
} tiff_capture;

static _Thread_local tiff_capture *capture_now;
static pthread_once_t handlers_once = PTHREAD_ONCE_INIT;

/* SC_PRINTF(2, 0): fmt is a printf format whose arguments come as a va_list. */
static void on_tiff_error(const char *module, const char *fmt, va_list ap) SC_PRINTF(2, 0);
static void on_tiff_warning(const char *module, const char *fmt, va_list ap) SC_PRINTF(2, 0);

static void on_tiff_error(const char *module, const char *fmt, va_list ap)
{
    (void)module; /* libtiff's module is a function name or the file name: noise here */
    if (!capture_now || capture_now->error[0])
        return;
    vsnprintf(capture_now->error, sizeof capture_now->error, fmt, ap);
}

static void on_tiff_warning(const char *module, const char *fmt, va_list ap)
{
    (void)module;
    if (!capture_now || capture_now->repaired[0])
        return;
    char msg[sizeof capture_now->repaired];
    vsnprintf(msg, sizeof msg, fmt, ap);
    if (strstr(msg, "ByteCounts"))
        memcpy(capture_now->repaired, msg, sizeof msg);
}

static void install_handlers(void)
{
    TIFFSetErrorHandler(on_tiff_error);
    TIFFSetWarningHandler(on_tiff_warning);
}

static void capture_begin(tiff_capture *cap)
{
    pthread_once(&handlers_once, install_handlers);
    cap->error[0] = '\0';
    cap->repaired[0] = '\0';
    capture_now = cap;
}

static void capture_end(void)
{
    capture_now = NULL;
}

/* "CONTEXT: what (libtiff: detail)" */
static sc_status tiff_fail(sc_error *err, sc_status st, const tiff_capture *cap, const char *context,
                           const char *what)
{
    if (cap->error[0])
        return sc_error_set(err, st, "%s: %s (libtiff: %s)", context, what, cap->error);
    return sc_error_set(err, st, "%s: %s", context, what);
}

/* ---- in-memory images ---- */

void sc_image_read_options_init(sc_image_read_options *opts)
{
    opts->channel = SC_CHANNEL_LUMINANCE;
    opts->max_pixels = 0;
    opts->max_bytes = 0;
}

sc_status sc_image_alloc(sc_image *img, size_t width, size_t height, sc_error *err)
{
    memset(img, 0, sizeof *img);
    if (width == 0 || height == 0)
        return sc_error_set(err, SC_ERR_INVALID, "image size %zux%zu: width and height must be positive",
                            width, height);
    if (width > SIZE_MAX / sizeof(float) / height)
        return sc_error_set(err, SC_ERR_LIMIT, "image size %zux%zu is too large", width, height);
    img->data = sci_calloc_large(width * height, sizeof(float));
    if (!img->data)
        return sc_error_set(err, SC_ERR_NOMEM, "out of memory for a %zux%zu image", width, height);
    img->width = width;
    img->height = height;
    return SC_OK;
}

void sc_image_free(sc_image *img)
{
    if (!img)
        return;
    free(img->data);
    memset(img, 0, sizeof *img);
}

/* ---- reading ---- */

typedef struct tiff_reader {
    const char *path;
    TIFF *tif;
    uint64_t file_size;
    tdir_t pages;
    tiff_capture cap;
} tiff_reader;

static void reader_close(tiff_reader *r)
{
    if (r->tif)
        TIFFClose(r->tif);
    r->tif = NULL;
    capture_end();
}

/* Checks the file itself (exists, regular, TIFF signature) before libtiff sees it, so
 * the common mistakes get a plain message, then opens it. */
static sc_status reader_open(tiff_reader *r, const char *path, sc_error *err)
{
    memset(r, 0, sizeof *r);
    r->path = path;
    struct stat sb;
    if (stat(path, &sb) != 0)
        return sc_error_set(err, SC_ERR_IO, "%s: cannot open: %s", path, strerror(errno));
    if (S_ISDIR(sb.st_mode))
        return sc_error_set(err, SC_ERR_IO, "%s: is a directory, not a TIFF file", path);
    FILE *fp = fopen(path, "rb");
    if (!fp)
        return sc_error_set(err, SC_ERR_IO, "%s: cannot open: %s", path, strerror(errno));
    unsigned char magic[16] = { 0 };
    size_t got = fread(magic, 1, sizeof magic, fp);
    fclose(fp);
    if (got < 4)
        return sc_error_set(err, SC_ERR_FORMAT, "%s: not a TIFF file (only %zu bytes long)", path, got);
    /* Formats people reach for first, told apart by their signatures. */
    if (magic[0] == 0xFF && magic[1] == 0xD8 && magic[2] == 0xFF)
        return sc_error_set(err, SC_ERR_UNSUPPORTED,
                            "%s: a JPEG file, not a TIFF: JPEG's gamma curve and lossy compression destroy the "
                            "light levels the recovery reads. Save the camera's linear raw data as a 16-bit TIFF "
                            "instead (a raw file: dcraw -4 -T, or its DNG as it is)", path);
    if (got >= 8 && !memcmp(magic, "\x89PNG\r\n\x1a\n", 8))
        return sc_error_set(err, SC_ERR_UNSUPPORTED,
                            "%s: a PNG file, not a TIFF: PNGs are usually 8-bit and gamma-encoded, which bends "
                            "the light levels. Save the camera's linear data as a 16-bit TIFF; a PNG that is "
                            "linear 16-bit converts without loss (convert in.png -depth 16 -compress none "
                            "out.tif)", path);
    int le = magic[0] == 'I' && magic[1] == 'I' && (magic[2] == 42 || magic[2] == 43) && magic[3] == 0;
    int be = magic[0] == 'M' && magic[1] == 'M' && magic[2] == 0 && (magic[3] == 42 || magic[3] == 43);
    if (!le && !be)
        return sc_error_set(err, SC_ERR_FORMAT,
                            "%s: not a TIFF file (it does not start with the TIFF signature II*/MM*)", path);
    r->file_size = (uint64_t)sb.st_size;
    /* Where the first directory starts (classic: 4 bytes at 4; BigTIFF: 8 bytes at 8):
     * past the end means the file was cut, which deserves a plain word. */
    int big = magic[2] == 43 || magic[3] == 43;
    uint64_t ifd = 0;
    for (int i = 0; i < (big ? 8 : 4); i++) {
        int k = le ? (big ? 8 : 4) + i : (big ? 15 : 7) - i;
        ifd |= (uint64_t)magic[k] << (8 * i);
    }
    if (got < (big ? 16u : 8u) || ifd >= r->file_size)
        return sc_error_set(err, SC_ERR_FORMAT,
                            "%s: file is truncated (the image directory should start at byte %" PRIu64
                            ", the file has %" PRIu64 " bytes)",
                            path, ifd, r->file_size);
    capture_begin(&r->cap);
    r->tif = TIFFOpen(path, "r");
    if (!r->tif) {
        sc_status st = tiff_fail(err, SC_ERR_FORMAT, &r->cap, path, "truncated or damaged TIFF file");
        capture_end();
        return st;
    }
    r->pages = TIFFNumberOfDirectories(r->tif);
    return SC_OK;
}

/* The layout of the page being decoded. */
typedef struct page_layout {
    uint32_t width, height;
    uint16_t bits, samples, format, photometric, planar;
    int tiled;
    uint32_t block_w, block_h; /* tile size, or (width, rows per strip) */
    uint64_t block_bytes;      /* decoded size of one full strip or tile */
    double weight[4];          /* contribution of samples 0..3 to the output value */
    int cfa;                   /* 1: a colour filter array (raw mosaic), reduced after decoding */
    uint8_t cfa_pattern[4];    /* the 2x2 pattern's colours (0 red, 1 green, 2 blue), row-major */
} page_layout;

static const char *photometric_name(uint16_t p)
{
    switch (p) {
    case PHOTOMETRIC_MINISWHITE: return "min-is-white grayscale";
    case PHOTOMETRIC_PALETTE: return "palette";
    case PHOTOMETRIC_MASK: return "transparency mask";
    case 34892: return "DNG linear raw"; /* PhotometricInterpretation LinearRaw */
    case PHOTOMETRIC_SEPARATED: return "separated (CMYK)";
    case PHOTOMETRIC_YCBCR: return "YCbCr";
    case PHOTOMETRIC_CIELAB: return "CIE L*a*b*";
    case PHOTOMETRIC_LOGL: return "LogL";
    case PHOTOMETRIC_LOGLUV: return "LogLuv";
    default: return "unknown";
    }
}

/* A raw mosaic's 2x2 pattern (CFARepeatPatternDim 2x2, CFAPattern of red 0, green 1,
 * blue 2: the Bayer layouts every raw camera and DNG writer uses). */
static sc_status read_cfa_pattern(TIFF *tif, const char *ctx, page_layout *L, sc_error *err)
{
    uint16_t *dim = NULL;
    uint8_t *pat = NULL;
    uint16_t n = 0;
    /* libtiff 4.5 knows both tags as fixed-size arrays (the dimension's count is 2). */
    if (!TIFFGetField(tif, TIFFTAG_CFAREPEATPATTERNDIM, &dim) || !dim)
        return sc_error_set(err, SC_ERR_FORMAT, "%s: raw colour filter array without a CFARepeatPatternDim tag",
                            ctx);
    if (dim[0] != 2 || dim[1] != 2)
        return sc_error_set(err, SC_ERR_UNSUPPORTED, "%s: a %ux%u colour filter pattern is not supported (expected "
                            "a 2x2 Bayer pattern)", ctx, (unsigned)dim[0], (unsigned)dim[1]);
    if (!TIFFGetField(tif, TIFFTAG_CFAPATTERN, &n, &pat) || !pat || n != 4)
        return sc_error_set(err, SC_ERR_FORMAT, "%s: raw colour filter array without a 4-entry CFAPattern tag", ctx);
    int count[3] = {0, 0, 0};
    for (int i = 0; i < 4; i++) {
        if (pat[i] > 2)
            return sc_error_set(err, SC_ERR_UNSUPPORTED, "%s: CFAPattern colour %u is not red, green or blue", ctx,
                                (unsigned)pat[i]);
        L->cfa_pattern[i] = pat[i];
        count[pat[i]]++;
    }
    if (count[0] != 1 || count[1] != 2 || count[2] != 1)
        return sc_error_set(err, SC_ERR_UNSUPPORTED, "%s: the CFA pattern is not a Bayer pattern (one red, two "
                            "green, one blue)", ctx);
    L->cfa = 1;
    return SC_OK;
}

/* The colour plane of a Bayer mosaic at half resolution: each 2x2 cell gives one pixel
 * (red or blue: its sample; green: the mean of its two; luminance: the mean of all four),
 * so plane pixel (x, y) is the cell whose top-left mosaic pixel is (2x, 2y). */
static sc_status cfa_plane(sc_image *img, const page_layout *L, sc_channel channel, sc_error *err)
{
    size_t w = img->width / 2, h = img->height / 2;
    if (w == 0 || h == 0)
        return sc_error_set(err, SC_ERR_FORMAT, "colour filter array of %zux%zu pixels holds no 2x2 cell",
                            img->width, img->height);
    sc_image plane = {0};
    sc_status st = sc_image_alloc(&plane, w, h, err);
    if (st)
        return st;
    for (size_t y = 0; y < h; y++)
        for (size_t x = 0; x < w; x++) {
            double acc = 0;
            int used = 0;
            for (int k = 0; k < 4; k++) {
                if (channel != SC_CHANNEL_LUMINANCE && L->cfa_pattern[k] != (uint8_t)channel)
                    continue;
                acc += img->data[(2 * y + (size_t)(k / 2)) * img->width + 2 * x + (size_t)(k % 2)];
                used++;
            }
            plane.data[y * w + x] = (float)(acc / used);
        }
    sc_image_free(img);
    *img = plane;
    return SC_OK;
}

/* The size, sample and colour tags, and whether spincam can decode them. */
static sc_status read_sample_tags(TIFF *tif, const char *ctx, page_layout *L, sc_error *err)
{
    if (!TIFFGetField(tif, TIFFTAG_IMAGEWIDTH, &L->width) || !TIFFGetField(tif, TIFFTAG_IMAGELENGTH, &L->height))
        return sc_error_set(err, SC_ERR_FORMAT, "%s: the image size tags are missing", ctx);
    TIFFGetFieldDefaulted(tif, TIFFTAG_BITSPERSAMPLE, &L->bits);
    TIFFGetFieldDefaulted(tif, TIFFTAG_SAMPLESPERPIXEL, &L->samples);
    TIFFGetFieldDefaulted(tif, TIFFTAG_SAMPLEFORMAT, &L->format);
    TIFFGetFieldDefaulted(tif, TIFFTAG_PLANARCONFIG, &L->planar);
    if (!TIFFGetField(tif, TIFFTAG_PHOTOMETRIC, &L->photometric))
        L->photometric = L->samples >= 3 ? PHOTOMETRIC_RGB : PHOTOMETRIC_MINISBLACK;
    if (L->width == 0 || L->height == 0)
        return sc_error_set(err, SC_ERR_FORMAT, "%s: image has zero size (%" PRIu32 "x%" PRIu32 ")", ctx,
                            L->width, L->height);
    if (L->photometric == PHOTOMETRIC_PALETTE)
        return sc_error_set(err, SC_ERR_UNSUPPORTED,
                            "%s: palette (indexed colour) images are not supported; convert to grayscale", ctx);
    if (L->bits == 1)
        return sc_error_set(err, SC_ERR_UNSUPPORTED, "%s: bilevel (1-bit) images are not supported", ctx);
    if (L->photometric == PHOTOMETRIC_CFA) {
        sc_status st = read_cfa_pattern(tif, ctx, L, err);
        if (st)
            return st;
    } else if (L->photometric != PHOTOMETRIC_MINISBLACK && L->photometric != PHOTOMETRIC_RGB) {
        return sc_error_set(err, SC_ERR_UNSUPPORTED,
                            "%s: %s images are not supported (expected min-is-black grayscale, RGB or a raw "
                            "colour filter array)", ctx, photometric_name(L->photometric));
    }
    int ok_int = (L->format == SAMPLEFORMAT_UINT || L->format == SAMPLEFORMAT_INT) &&
                 (L->bits == 8 || L->bits == 16 || L->bits == 32);
    int ok_float = L->format == SAMPLEFORMAT_IEEEFP && (L->bits == 32 || L->bits == 64);
    if (!ok_int && !ok_float)
        return sc_error_set(err, SC_ERR_UNSUPPORTED,
                            "%s: %u-bit %s samples are not supported (expected 8/16/32-bit integers or 32/64-bit "
                            "float)", ctx, (unsigned)L->bits,
                            L->format == SAMPLEFORMAT_IEEEFP ? "float"
                            : L->format == SAMPLEFORMAT_UINT ? "unsigned"
                            : L->format == SAMPLEFORMAT_INT ? "signed" : "untyped or complex");
    if (L->cfa && L->samples != 1)
        return sc_error_set(err, SC_ERR_UNSUPPORTED, "%s: a colour filter array of %u samples per pixel is not "
                            "supported (expected 1)", ctx, (unsigned)L->samples);
    if (L->samples == 0 || (L->photometric == PHOTOMETRIC_RGB && L->samples < 3))
        return sc_error_set(err, SC_ERR_FORMAT, "%s: %u samples per pixel do not fit a %s image", ctx,
                            (unsigned)L->samples, L->photometric == PHOTOMETRIC_RGB ? "RGB" : "grayscale");
    if (L->planar != PLANARCONFIG_CONTIG && L->planar != PLANARCONFIG_SEPARATE)
        return sc_error_set(err, SC_ERR_FORMAT, "%s: unknown planar configuration %u", ctx, (unsigned)L->planar);
    return SC_OK;
}

/* The pixel limit, before any allocation; the product of two uint32 fits uint64.
 * Every sample counts: the decoder holds them all before reducing a pixel to one
 * value, so 12000 samples per pixel cost what 12000 pixels do. */
static sc_status check_pixel_limit(const char *ctx, const sc_image_read_options *opts, const page_layout *L,
                                   sc_error *err)
{
    size_t max = opts->max_pixels ? opts->max_pixels : SC_IMAGE_DEFAULT_MAX_PIXELS;
    uint64_t npix = (uint64_t)L->width * L->height;
    if (npix > (uint64_t)max)
        return sc_error_set(err, SC_ERR_LIMIT,
                            "%s: image is %" PRIu32 "x%" PRIu32 " = %" PRIu64
                            " pixels, over the limit of %zu pixels (--max-pixels raises it)",
                            ctx, L->width, L->height, npix, max);
    if (npix > (uint64_t)max / L->samples)
        return sc_error_set(err, SC_ERR_LIMIT,
                            "%s: image is %" PRIu32 "x%" PRIu32 " pixels of %u samples = %.0f samples, over the "
                            "limit of %zu (--max-pixels counts every sample of a pixel; it raises the limit)",
                            ctx, L->width, L->height, (unsigned)L->samples, (double)npix * L->samples, max);
    return SC_OK;
}

/* The strip or tile each decode step reads, and a tile size that fits the image. */
static sc_status read_block_layout(TIFF *tif, const char *ctx, size_t max, page_layout *L, sc_error *err)
{
    L->tiled = TIFFIsTiled(tif);
    if (L->tiled) {
        if (!TIFFGetField(tif, TIFFTAG_TILEWIDTH, &L->block_w) || !TIFFGetField(tif, TIFFTAG_TILELENGTH, &L->block_h)
            || L->block_w == 0 || L->block_h == 0)
            return sc_error_set(err, SC_ERR_FORMAT, "%s: tiled image without a valid tile size", ctx);
        /* A tile may exceed the image, but not absurdly: it is one buffer. */
        uint64_t tile_px = (uint64_t)L->block_w * L->block_h;
        uint64_t room = (((uint64_t)L->width + 15) / 16 * 16) * (((uint64_t)L->height + 15) / 16 * 16);
        if (tile_px > (uint64_t)max || (tile_px > room && tile_px > 65536))
            return sc_error_set(err, SC_ERR_FORMAT, "%s: tile size %" PRIu32 "x%" PRIu32
                                " is absurd for a %" PRIu32 "x%" PRIu32 " image", ctx, L->block_w,
                                L->block_h, L->width, L->height);
    } else {
        uint32_t rps = 0;
        TIFFGetFieldDefaulted(tif, TIFFTAG_ROWSPERSTRIP, &rps);
        if (rps == 0)
            return sc_error_set(err, SC_ERR_FORMAT, "%s: RowsPerStrip is 0", ctx);
        L->block_w = L->width;
        L->block_h = rps < L->height ? rps : L->height;
    }
    return SC_OK;
}

/* What decoding holds at once: the float image and one block of raw samples (the
 * bit depth and every sample counted), refused before anything is allocated. */
static sc_status check_decode_memory(const char *ctx, const sc_image_read_options *opts, page_layout *L,
                                     sc_error *err)
{
    uint64_t npix = (uint64_t)L->width * L->height;
    uint64_t per_pixel = L->planar == PLANARCONFIG_CONTIG ? L->samples : 1;
    L->block_bytes = (uint64_t)L->block_w * L->block_h * per_pixel * (L->bits / 8);
    uint64_t need = npix * sizeof(float) + L->block_bytes;
    if (opts->max_bytes && need > (uint64_t)opts->max_bytes)
        return sc_error_set(err, SC_ERR_LIMIT,
                            "%s: reading this %" PRIu32 "x%" PRIu32 " image (%u-bit, %u sample%s per pixel) needs "
                            "%.1f MiB, over the memory limit of %.1f MiB (--max-memory raises it)",
                            ctx, L->width, L->height, (unsigned)L->bits, (unsigned)L->samples,
                            L->samples == 1 ? "" : "s", (double)need / 1048576.0,
                            (double)opts->max_bytes / 1048576.0);
    return SC_OK;
}

/* The weights that reduce a pixel's samples to the channel asked for. */
static void set_channel_weights(const sc_image_read_options *opts, page_layout *L)
{
    if (L->photometric == PHOTOMETRIC_MINISBLACK || L->cfa) {
        L->weight[0] = 1;
    } else if (opts->channel == SC_CHANNEL_LUMINANCE) {
        L->weight[0] = 0.2126;
        L->weight[1] = 0.7152;
        L->weight[2] = 0.0722;
    } else {
        L->weight[opts->channel] = 1;
    }
}

/* Reads and checks the tags of the current directory; nothing is allocated. */
static sc_status read_layout(tiff_reader *r, const char *ctx, const sc_image_read_options *opts,
                             page_layout *L, sc_error *err)
{
    memset(L, 0, sizeof *L);
    size_t max = opts->max_pixels ? opts->max_pixels : SC_IMAGE_DEFAULT_MAX_PIXELS;
    sc_status st;
    if ((st = read_sample_tags(r->tif, ctx, L, err)) || (st = check_pixel_limit(ctx, opts, L, err)) ||
        (st = read_block_layout(r->tif, ctx, max, L, err)) || (st = check_decode_memory(ctx, opts, L, err)))
        return st;
    set_channel_weights(opts, L);
    return SC_OK;
}

/* One sample in the file's own type (libtiff has swapped it to the host's byte order). */
static double sample_value(const unsigned char *p, const page_layout *L)
{
    int is_signed = L->format == SAMPLEFORMAT_INT;
    if (L->format == SAMPLEFORMAT_IEEEFP) {
        if (L->bits == 64) {
            double d;
            memcpy(&d, p, sizeof d);
            return d;
        }
        float f;
        memcpy(&f, p, sizeof f);
        return f;
    }
    switch (L->bits) {
    case 8: return is_signed ? (double)(int8_t)p[0] : (double)p[0];
    case 16: {
        uint16_t v;
        memcpy(&v, p, sizeof v);
        return is_signed ? (double)(int16_t)v : (double)v;
    }
    default: {
        uint32_t v;
        memcpy(&v, p, sizeof v);
        return is_signed ? (double)(int32_t)v : (double)v;
    }
    }
}

/* Decodes one strip or tile (index `block`, top-left (x0, y0), of plane `plane` when
 * separate) into out. buf holds at least `expected` bytes. */
static sc_status decode_block(tiff_reader *r, const char *ctx, const page_layout *L, uint32_t block,
                              uint32_t x0, uint32_t y0, int plane, unsigned char *buf, tmsize_t expected,
                              float *out, sc_error *err)
{
    const char *kind = L->tiled ? "tile" : "strip";
    char what[160];
    tmsize_t got = L->tiled ? TIFFReadEncodedTile(r->tif, block, buf, expected)
                            : TIFFReadEncodedStrip(r->tif, block, buf, expected);
    if (got != expected) {
        if (got < 0)
            snprintf(what, sizeof what, "cannot decode %s %" PRIu32, kind, block);
        else
            snprintf(what, sizeof what, "%s %" PRIu32 " decodes to %lld bytes, expected %lld", kind, block,
                     (long long)got, (long long)expected);
        return tiff_fail(err, SC_ERR_FORMAT, &r->cap, ctx, what);
    }

    size_t bytes = L->bits / 8;
    size_t per_pixel = L->planar == PLANARCONFIG_CONTIG ? L->samples : 1;
    size_t row_bytes = (size_t)L->block_w * per_pixel * bytes;
    uint32_t rows = L->block_h, cols = L->block_w;
    if (rows > L->height - y0)
        rows = L->height - y0;
    if (cols > L->width - x0)
        cols = L->width - x0;
    size_t used = per_pixel < 4 ? per_pixel : 4; /* samples past RGBA never carry weight */
    if (per_pixel == 1 && L->weight[0] == 1 && L->planar == PLANARCONFIG_CONTIG && L->bits == 16 &&
        L->format == SAMPLEFORMAT_UINT) {
        /* The common case, a mono 16-bit camera frame: a plain conversion loop. */
        for (uint32_t j = 0; j < rows; j++) {
            const unsigned char *row = buf + (size_t)j * row_bytes;
            float *dst = out + (size_t)(y0 + j) * L->width + x0;
            for (uint32_t i = 0; i < cols; i++) {
                uint16_t v;
                memcpy(&v, row + 2 * (size_t)i, sizeof v);
                dst[i] = (float)v;
            }
        }
        return SC_OK;
    }
    for (uint32_t j = 0; j < rows; j++) {
        const unsigned char *row = buf + (size_t)j * row_bytes;
        float *dst = out + (size_t)(y0 + j) * L->width + x0;
        for (uint32_t i = 0; i < cols; i++) {
            const unsigned char *px = row + (size_t)i * per_pixel * bytes;
            if (L->planar == PLANARCONFIG_CONTIG) {
                double acc = 0;
                for (size_t k = 0; k < used; k++)
                    if (L->weight[k] != 0)
                        acc += L->weight[k] * sample_value(px + k * bytes, L);
                dst[i] = (float)acc;
            } else {
                dst[i] += (float)(L->weight[plane] * sample_value(px, L));
            }
        }
    }
    return SC_OK;
}

/* How far a codec can expand its input at most (decoded / stored bytes), or 0 when it
 * has no small bound (JPEG, LZMA, ZSTD...: those are held to the memory limit only).
 * Deflate tops out at 1032:1; LZW's strings grow by one byte per 12-bit code, so a
 * table of 4094 codes yields at most ~1300:1; PackBits repeats one byte 128 times. */
static uint64_t max_expansion(uint16_t compression)
{
    switch (compression) {
    case COMPRESSION_NONE: return 1;
    case COMPRESSION_ADOBE_DEFLATE:
    case COMPRESSION_DEFLATE: return 1100;
    case COMPRESSION_LZW: return 2048;
    case COMPRESSION_PACKBITS: return 128;
    default: return 0;
    }
}

/* Every strip or tile the page is made of, before anything is allocated: present, inside
 * the file, and able to decode to its size (a 166-byte file must not make us allocate
 * gigabytes for strips whose few stored bytes cannot possibly fill them). */
static sc_status check_blocks(tiff_reader *r, const char *ctx, const page_layout *L, sc_error *err)
{
    const char *kind = L->tiled ? "tile" : "strip";
    uint16_t compression = COMPRESSION_NONE;
    TIFFGetFieldDefaulted(r->tif, TIFFTAG_COMPRESSION, &compression);
    uint64_t ratio = max_expansion(compression);
    uint32_t blocks = L->tiled ? TIFFNumberOfTiles(r->tif) : TIFFNumberOfStrips(r->tif);
    uint32_t per_plane = L->planar == PLANARCONFIG_SEPARATE && L->samples ? blocks / L->samples : blocks;
    char what[160];
    for (uint32_t b = 0; b < blocks; b++) {
        uint64_t count = TIFFGetStrileByteCount(r->tif, b);
        uint64_t offset = TIFFGetStrileOffset(r->tif, b);
        if (count == 0) {
            snprintf(what, sizeof what, "%s %" PRIu32 " is empty (byte count 0)", kind, b);
            return tiff_fail(err, SC_ERR_FORMAT, &r->cap, ctx, what);
        }
        if (offset > r->file_size || count > r->file_size - offset)
            return sc_error_set(err, SC_ERR_FORMAT,
                                "%s: file is truncated (%s %" PRIu32 " needs bytes up to %" PRIu64
                                ", the file has %" PRIu64 ")",
                                ctx, kind, b, offset + count, r->file_size);
        if (!ratio)
            continue;
        uint64_t decoded = L->block_bytes;
        if (!L->tiled && per_plane) {
            uint64_t y0 = (uint64_t)(b % per_plane) * L->block_h;
            if (y0 < L->height && L->height - y0 < L->block_h)
                decoded = L->block_bytes / L->block_h * (L->height - y0);
        }
        /* The slack covers tiny blocks, whose codec headers dominate. */
        if (ratio == 1 ? count < decoded : decoded > count * ratio + 4096)
            return sc_error_set(err, SC_ERR_FORMAT,
                                "%s: %s %" PRIu32 " stores %" PRIu64 " bytes but must decode to %" PRIu64
                                " (%s); the file is damaged", ctx, kind, b, count, decoded,
                                ratio == 1 ? "uncompressed" : "more than its compression can expand");
    }
    return SC_OK;
}

static sc_status decode_page(tiff_reader *r, const char *ctx, const page_layout *L, float *out, sc_error *err)
{
    int separate = L->planar == PLANARCONFIG_SEPARATE;
    tmsize_t block_size = L->tiled ? TIFFTileSize(r->tif) : TIFFStripSize(r->tif);
    size_t per_pixel = separate ? 1 : L->samples;
    uint64_t want = (uint64_t)L->block_w * L->block_h * per_pixel * (L->bits / 8);
    if (block_size <= 0 || (uint64_t)block_size != want)
        return tiff_fail(err, SC_ERR_FORMAT, &r->cap, ctx, "inconsistent strip or tile size");
    unsigned char *buf = malloc((size_t)block_size);
    if (!buf)
        return sc_error_set(err, SC_ERR_NOMEM, "%s: out of memory", ctx);
    sc_status st = SC_OK;
    int planes = separate ? L->samples : 1;
    for (int plane = 0; plane < planes && !st; plane++) {
        if (separate && (plane >= 4 || L->weight[plane] == 0))
            continue;
        for (uint32_t y0 = 0; y0 < L->height && !st; y0 += L->block_h) {
            if (!L->tiled) {
                uint32_t strip = TIFFComputeStrip(r->tif, y0, (uint16_t)plane);
                uint32_t rows = L->height - y0 < L->block_h ? L->height - y0 : L->block_h;
                tmsize_t expected = TIFFVStripSize(r->tif, rows);
                st = decode_block(r, ctx, L, strip, 0, y0, plane, buf, expected, out, err);
                continue;
            }
            for (uint32_t x0 = 0; x0 < L->width && !st; x0 += L->block_w) {
                uint32_t tile = TIFFComputeTile(r->tif, x0, y0, 0, (uint16_t)plane);
                st = decode_block(r, ctx, L, tile, x0, y0, plane, buf, block_size, out, err);
            }
        }
    }
    free(buf);
    return st;
}

/* A DNG keeps a reduced preview in its main directory and the raw mosaic in a SubIFD:
 * when the page is a reduced image with SubIFDs, move to the first full-resolution one. */
static void enter_raw_subifd(TIFF *tif, tdir_t page)
{
    uint32_t subtype = 0;
    uint16_t nsub = 0;
    uint64_t *subs = NULL;
    if (!TIFFGetField(tif, TIFFTAG_SUBFILETYPE, &subtype) || !(subtype & FILETYPE_REDUCEDIMAGE) ||
        !TIFFGetField(tif, TIFFTAG_SUBIFD, &nsub, &subs) || nsub == 0 || !subs)
        return;
    uint64_t off[16];
    size_t n = nsub < 16 ? nsub : 16;
    memcpy(off, subs, n * sizeof off[0]); /* libtiff frees subs on the next directory change */
    for (size_t i = 0; i < n; i++) {
        uint32_t st = 0;
        if (TIFFSetSubDirectory(tif, off[i]) && (!TIFFGetField(tif, TIFFTAG_SUBFILETYPE, &st) || st == 0))
            return;
    }
    TIFFSetDirectory(tif, page);
}

static sc_status read_page(tiff_reader *r, const sc_image_read_options *opts, size_t page, sc_image *out,
                           sc_error *err)
{
    memset(out, 0, sizeof *out);
    if (page >= r->pages)
        return sc_error_set(err, SC_ERR_INVALID, "%s: page %zu does not exist (the file has %lu page%s, numbered from 0)",
                            r->path, page, (unsigned long)r->pages, r->pages == 1 ? "" : "s");
    char ctx[4200];
    if (r->pages > 1)
        snprintf(ctx, sizeof ctx, "%s: page %zu", r->path, page);
    else
        snprintf(ctx, sizeof ctx, "%s", r->path);
    r->cap.error[0] = '\0';
    r->cap.repaired[0] = '\0';
    if (!TIFFSetDirectory(r->tif, (tdir_t)page))
        return tiff_fail(err, SC_ERR_FORMAT, &r->cap, ctx, "cannot read the image directory");
    enter_raw_subifd(r->tif, (tdir_t)page);
    page_layout L;
    sc_status st = read_layout(r, ctx, opts, &L, err);
    if (st)
        return st;
    /* After the layout checks, which say more about a hopeless header. */
    if (r->cap.repaired[0])
        return sc_error_set(err, SC_ERR_FORMAT, "%s: strip or tile byte counts are missing or wrong (libtiff: %s)",
                            ctx, r->cap.repaired);
    st = check_blocks(r, ctx, &L, err);
    if (st)
        return st;
    st = sc_image_alloc(out, L.width, L.height, err);
    if (st) {
        sc_error_prefix(err, "%s", ctx);
        return st;
    }
    st = decode_page(r, ctx, &L, out->data, err);
    if (st) {
        sc_image_free(out);
        return st;
    }
    if (L.cfa && (st = cfa_plane(out, &L, opts->channel, err))) {
        sc_error_prefix(err, "%s", ctx);
        sc_image_free(out);
        return st;
    }
    out->bits_per_sample = L.bits;
    out->is_float = L.format == SAMPLEFORMAT_IEEEFP;
    if (out->is_float) {
        size_t n = out->width * out->height;
        for (size_t i = 0; i < n; i++)
            if (!isfinite(out->data[i])) {
                float v = out->data[i];
                sc_image_free(out);
                return sc_error_set(err, SC_ERR_INVALID,
                                    "%s: page %zu, pixel (x=%zu, y=%zu) is %s; float images must hold finite values",
                                    r->path, page, i % L.width, i / L.width,
                                    isnan(v) ? "NaN" : v > 0 ? "+Inf" : "-Inf");
            }
    }
    return SC_OK;
}

static sc_status check_options(const char *path, const sc_image_read_options *opts, sc_error *err)
{
    if (opts->channel < SC_CHANNEL_LUMINANCE || opts->channel > SC_CHANNEL_BLUE)
        return sc_error_set(err, SC_ERR_INVALID, "%s: invalid channel %d", path, (int)opts->channel);
    return SC_OK;
}

sc_status sc_image_exposure_time(const char *path, double *seconds, sc_error *err)
{
    *seconds = 0;
    tiff_reader r;
    sc_status st = reader_open(&r, path, err);
    if (st)
        return st;
    uint64_t exif = 0;
    /* A damaged EXIF directory is not worth refusing the frame for: the exposure is then
     * simply not known from the file. */
    if (TIFFGetField(r.tif, TIFFTAG_EXIFIFD, &exif) && exif > 0 && exif < r.file_size &&
        TIFFReadEXIFDirectory(r.tif, exif)) {
        /* Storage of the rational: float in libtiff 4.5's EXIF table, double in others. */
        union { float f; double d; } v = {0};
        int as_float = 0;
#ifdef HAVE_TIFFFIELDSETGETSIZE
        const TIFFField *fip = TIFFFindField(r.tif, EXIFTAG_EXPOSURETIME, TIFF_ANY);
        as_float = fip && TIFFFieldSetGetSize(fip) == 4;
#endif
        if (TIFFGetField(r.tif, EXIFTAG_EXPOSURETIME, &v)) {
            double t = v.d;
            if (as_float) {
                /* The rational (95/100000) came through a float: its 7 significant digits
                 * give back the camera's number without float noise (0.00095, not
                 * 0.0009500000160). */
                char buf[32];
                snprintf(buf, sizeof buf, "%.7g", (double)v.f);
                t = strtod(buf, NULL);
            }
            if (isfinite(t) && t > 0)
                *seconds = t;
        }
    }
    reader_close(&r);
    return SC_OK;
}

sc_status sc_image_count_pages(const char *path, size_t *pages, sc_error *err)
{
    tiff_reader r;
    sc_status st = reader_open(&r, path, err);
    if (st)
        return st;
    *pages = r.pages;
    reader_close(&r);
    return SC_OK;
}

sc_status sc_image_read(const char *path, const sc_image_read_options *opts, size_t page, sc_image *out,
                        sc_error *err)
{
    sc_image_read_options defaults;
    sc_image_read_options_init(&defaults);
    if (!opts)
        opts = &defaults;
    memset(out, 0, sizeof *out);
    sc_status st = check_options(path, opts, err);
    if (st)
        return st;
    tiff_reader r;
    st = reader_open(&r, path, err);
    if (st)
        return st;
    st = read_page(&r, opts, page, out, err);
    reader_close(&r);
    return st;
}

sc_status sc_image_read_all(const char *path, const sc_image_read_options *opts, sc_image **pages, size_t *count,
                            sc_error *err)
{
    sc_image_read_options defaults;
    sc_image_read_options_init(&defaults);
    if (!opts)
        opts = &defaults;
    *pages = NULL;
    *count = 0;
    sc_status st = check_options(path, opts, err);
    if (st)
        return st;
    tiff_reader r;
    st = reader_open(&r, path, err);
    if (st)
        return st;
    sc_image *all = calloc(r.pages ? r.pages : 1, sizeof *all);
    if (!all) {
        reader_close(&r);
        return sc_error_set(err, SC_ERR_NOMEM, "%s: out of memory", path);
    }
    /* The pages are held together: each is read within what the earlier ones left. */
    sc_image_read_options left = *opts;
    size_t n = 0;
    for (; n < r.pages && !st; n++) {
        st = read_page(&r, &left, n, &all[n], err);
        size_t held = all[n].width * all[n].height * sizeof(float);
        if (!st && left.max_bytes)
            left.max_bytes = held < left.max_bytes ? left.max_bytes - held : 1;
    }
    reader_close(&r);
    if (st) {
        for (size_t i = 0; i < n; i++)
            sc_image_free(&all[i]);
        free(all);
        return st;
    }
    *pages = all;
    *count = n;
    return SC_OK;
}

/* ---- writing ---- */

/* Rounds half up and clamps to the uint16 range. */
static uint16_t to_uint16(float v)
{
    if (!(v > 0))
        return 0;
    if (v >= 65535.0f)
        return 65535;
    return (uint16_t)floor((double)v + 0.5);
}

static sc_status check_pages(const char *path, const sc_image *pages, size_t count, sc_error *err)
{
    if (count == 0)
        return sc_error_set(err, SC_ERR_INVALID, "%s: no pages to write", path);
    for (size_t p = 0; p < count; p++) {
        const sc_image *img = &pages[p];
        if (!img->data || img->width == 0 || img->height == 0 || img->width > UINT32_MAX || img->height > UINT32_MAX)
            return sc_error_set(err, SC_ERR_INVALID, "%s: page %zu has an invalid size %zux%zu", path, p,
                                img->width, img->height);
        size_t n = img->width * img->height;
        for (size_t i = 0; i < n; i++)
            if (!isfinite(img->data[i]))
                return sc_error_set(err, SC_ERR_INVALID,
                                    "%s: page %zu, pixel (x=%zu, y=%zu) is not finite; refusing to write it",
                                    path, p, i % img->width, i / img->width);
    }
    return SC_OK;
}

static sc_status write_page(TIFF *tif, const tiff_capture *cap, const char *path, const sc_image *img, size_t page,
                            size_t count, sc_sample_format format, const sc_image_write_options *wo,
                            sc_error *err)
{
    int is_float = format == SC_SAMPLE_FLOAT32;
    size_t bytes = is_float ? 4 : 2;
    uint32_t w = (uint32_t)img->width, h = (uint32_t)img->height;
    /* Strips of about 64 KiB: large enough for deflate to work well, small enough to stream. */
    size_t row_bytes = (size_t)w * bytes;
    uint32_t rps = row_bytes >= 65536 ? 1 : (uint32_t)(65536 / row_bytes);
    if (rps > h)
        rps = h;
    TIFFSetField(tif, TIFFTAG_IMAGEWIDTH, w);
    TIFFSetField(tif, TIFFTAG_IMAGELENGTH, h);
    TIFFSetField(tif, TIFFTAG_BITSPERSAMPLE, (uint16_t)(bytes * 8));
    TIFFSetField(tif, TIFFTAG_SAMPLESPERPIXEL, (uint16_t)1);
    TIFFSetField(tif, TIFFTAG_SAMPLEFORMAT, (uint16_t)(is_float ? SAMPLEFORMAT_IEEEFP : SAMPLEFORMAT_UINT));
    TIFFSetField(tif, TIFFTAG_PHOTOMETRIC, (uint16_t)PHOTOMETRIC_MINISBLACK);
    TIFFSetField(tif, TIFFTAG_PLANARCONFIG, (uint16_t)PLANARCONFIG_CONTIG);
    uint16_t comp = wo->compression == SC_TIFF_NONE ? COMPRESSION_NONE
                    : wo->compression == SC_TIFF_LZW ? COMPRESSION_LZW : COMPRESSION_ADOBE_DEFLATE;
    TIFFSetField(tif, TIFFTAG_COMPRESSION, comp);
    /* Differencing neighbours makes smooth images compress far better. */
    if (comp != COMPRESSION_NONE &&
        (wo->predictor == SC_TIFF_PREDICTOR_ALL || (wo->predictor == SC_TIFF_PREDICTOR_INTEGER && !is_float)))
        TIFFSetField(tif, TIFFTAG_PREDICTOR, (uint16_t)(is_float ? PREDICTOR_FLOATINGPOINT : PREDICTOR_HORIZONTAL));
    if (wo->descriptions && wo->descriptions[page])
        TIFFSetField(tif, TIFFTAG_IMAGEDESCRIPTION, wo->descriptions[page]);
    TIFFSetField(tif, TIFFTAG_ROWSPERSTRIP, rps);
    TIFFSetField(tif, TIFFTAG_SOFTWARE, PACKAGE_STRING);
    if (count > 1) {
        TIFFSetField(tif, TIFFTAG_SUBFILETYPE, (uint32_t)FILETYPE_PAGE);
        if (count <= UINT16_MAX)
            TIFFSetField(tif, TIFFTAG_PAGENUMBER, (uint16_t)page, (uint16_t)count);
    }
    unsigned char *buf = malloc((size_t)rps * row_bytes);
    if (!buf)
        return sc_error_set(err, SC_ERR_NOMEM, "%s: out of memory", path);
    sc_status st = SC_OK;
    for (uint32_t y0 = 0, strip = 0; y0 < h && !st; y0 += rps, strip++) {
        uint32_t rows = h - y0 < rps ? h - y0 : rps;
        const float *src = img->data + (size_t)y0 * w;
        size_t n = (size_t)rows * w;
        if (is_float) {
            memcpy(buf, src, n * sizeof(float));
        } else {
            for (size_t i = 0; i < n; i++) {
                uint16_t v = to_uint16(src[i]);
                memcpy(buf + 2 * i, &v, 2);
            }
        }
        if (TIFFWriteEncodedStrip(tif, strip, buf, (tmsize_t)(n * bytes)) < 0)
            st = tiff_fail(err, SC_ERR_IO, cap, path, "cannot write image data");
    }
    free(buf);
    if (!st && !TIFFWriteDirectory(tif))
        st = tiff_fail(err, SC_ERR_IO, cap, path, "cannot write the TIFF directory");
    return st;
}

void sc_image_write_options_init(sc_image_write_options *wo)
{
    wo->compression = SC_TIFF_DEFLATE;
    wo->predictor = SC_TIFF_PREDICTOR_ALL;
    wo->descriptions = NULL;
}

sc_status sc_tiff_compression_parse(const char *text, sc_tiff_compression *out, sc_error *err)
{
    if (strcmp(text, "deflate") == 0) *out = SC_TIFF_DEFLATE;
    else if (strcmp(text, "lzw") == 0) *out = SC_TIFF_LZW;
    else if (strcmp(text, "none") == 0) *out = SC_TIFF_NONE;
    else return sc_error_set(err, SC_ERR_INVALID, "compression '%s': must be none, deflate or lzw", text);
    return SC_OK;
}

struct sc_image_pages {
    sc_atomic_file *out;
    const char *path;
    TIFF *tif;
    tiff_capture cap;    /* libtiff's first error over the whole file */
    sci_tiff_memory mem;  /* the file assembled in memory for an output that cannot seek */
    size_t count, next;  /* pages announced, pages written */
    sc_sample_format format;
    sc_image_write_options wo;
};

/* Each call captures libtiff's messages into the writer's buffer, keeping earlier ones. */
static void capture_resume(tiff_capture *cap)
{
    pthread_once(&handlers_once, install_handlers);
    capture_now = cap;
}

sc_status sc_image_pages_begin(sc_atomic_file *out, size_t count, uint64_t raw_bytes, sc_sample_format format,
                               const sc_image_write_options *wo, sc_image_pages **writer, sc_error *err)
{
    *writer = NULL;
    const char *path = sc_atomic_name(out);
    if (format != SC_SAMPLE_UINT16 && format != SC_SAMPLE_FLOAT32)
        return sc_error_set(err, SC_ERR_INVALID, "%s: unknown sample format %d", path, (int)format);
    if (count == 0)
        return sc_error_set(err, SC_ERR_INVALID, "%s: no pages to write", path);
    sc_image_pages *w = calloc(1, sizeof *w);
    if (!w)
        return sc_error_set(err, SC_ERR_NOMEM, "%s: out of memory", path);
    w->out = out;
    w->path = path;
    w->count = count;
    w->format = format;
    if (wo)
        w->wo = *wo;
    else
        sc_image_write_options_init(&w->wo);
    /* Classic TIFF offsets are 32-bit; BigTIFF when the raw data could approach 4 GiB. */
    const char *mode = raw_bytes > ((uint64_t)3 << 30) ? "w8" : "w";
    capture_begin(&w->cap);
    if (out->tmp_path) {
        /* libtiff writes through its own descriptor; the temporary only reserves the name. */
        fclose(out->fp);
        out->fp = NULL;
        w->tif = TIFFOpen(out->tmp_path, mode);
    } else {
        /* Standard output, a FIFO or a device cannot seek back: assemble, then write. */
        w->tif = sci_tiff_memory_open(&w->mem, path, mode);
    }
    sc_status st = w->tif ? SC_OK : tiff_fail(err, SC_ERR_IO, &w->cap, path, "cannot create the TIFF file");
    capture_end();
    if (st) {
        free(w->mem.data);
        free(w);
        return st;
    }
    *writer = w;
    return SC_OK;
}

sc_status sc_image_pages_add(sc_image_pages *w, const sc_image *page, sc_error *err)
{
    if (w->next == w->count)
        return sc_error_set(err, SC_ERR_INVALID, "%s: more pages than the %zu announced", w->path, w->count);
    sc_status st = check_pages(w->path, page, 1, err);
    if (st)
        return st;
    capture_resume(&w->cap);
    st = write_page(w->tif, &w->cap, w->path, page, w->next, w->count, w->format, &w->wo, err);
    capture_end();
    w->next += st == SC_OK;
    return st;
}

sc_status sc_image_pages_end(sc_image_pages *w, sc_error *err)
{
    if (!w)
        return SC_OK;
    sc_status st = SC_OK;
    if (w->next != w->count)
        st = sc_error_set(err, SC_ERR_INVALID, "%s: %zu of the %zu pages announced were written", w->path,
                          w->next, w->count);
    capture_resume(&w->cap);
    TIFFClose(w->tif);
    if (!st && w->cap.error[0])
        st = tiff_fail(err, SC_ERR_IO, &w->cap, w->path, "error while writing");
    capture_end();
    if (!st && !w->out->tmp_path && fwrite(w->mem.data, 1, w->mem.size, w->out->fp) != w->mem.size)
        st = sc_error_set(err, SC_ERR_IO, "%s: cannot write output file: %s", w->path, strerror(errno));
    free(w->mem.data);
    free(w);
    return st;
}

sc_status sc_image_write_to(sc_atomic_file *out, const sc_image *pages, size_t count, sc_sample_format format,
                            const sc_image_write_options *wo, sc_error *err)
{
    const char *path = sc_atomic_name(out);
    sc_status st = check_pages(path, pages, count, err);
    if (st)
        return st;
    uint64_t total = 0;
    for (size_t p = 0; p < count; p++)
        total += (uint64_t)pages[p].width * pages[p].height * (format == SC_SAMPLE_FLOAT32 ? 4 : 2);
    sc_image_pages *w;
    if ((st = sc_image_pages_begin(out, count, total, format, wo, &w, err)))
        return st;
    for (size_t p = 0; p < count && !st; p++)
        st = sc_image_pages_add(w, &pages[p], err);
    sc_error end_err;
    sc_status end = sc_image_pages_end(w, st ? &end_err : err);
    return st ? st : end;
}

sc_status sc_image_write(const char *path, const sc_image *pages, size_t count, sc_sample_format format,
                         sc_error *err)
{
    return sc_image_write_opts(path, pages, count, format, NULL, err);
}

sc_status sc_image_write_opts(const char *path, const sc_image *pages, size_t count, sc_sample_format format,
                              const sc_image_write_options *wo, sc_error *err)
{
    sc_atomic_file af;
    sc_status st = sc_atomic_begin(&af, path, SC_OUTPUT_BINARY, err);
    if (st)
        return st;
    if ((st = sc_image_write_to(&af, pages, count, format, wo, err))) {
        sc_atomic_abort(&af);
        return st;
    }
    return sc_atomic_commit(&af, err);
}
