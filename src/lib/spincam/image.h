/* Images: TIFF in and out, and the in-memory image type.
 *
 * Pixel (x, y) = (column, row), 0-based, stored row-major at data[y * width + x].
 * Values are the file's own numbers (DN for integer TIFFs, unscaled), held as float:
 * exact for 8- and 16-bit integers and for float32.
 *
 * Reading accepts 8/16/32-bit unsigned or signed integer and 32/64-bit IEEE float
 * samples (held as float: integers beyond 2^24 lose their low bits), one sample per pixel
 * or RGB/RGBA (reduced to luminance 0.2126 R + 0.7152 G + 0.0722 B unless a channel is
 * chosen), strips or tiles, any page of a multi-page file and any compression libtiff
 * decodes. A 2x2 Bayer colour filter array (a DNG's raw SubIFD, or CFA tags in the main
 * directory) becomes one colour plane at half resolution: the channel's sample of each
 * cell (green: the mean of two; luminance: the mean of all four). JPEG and PNG files are
 * refused by their signatures with the reason and the conversion to make. Palette,
 * bilevel, min-is-white, complex and other layouts are refused with a message, as are files libtiff would only read by guessing lost strip byte counts.
 * Before anything is allocated, the header is checked against max_pixels (counting
 * every sample) and max_bytes (counting the bit depth), and every strip or tile against
 * the file: present, inside it, and not claiming to decode to more than its codec can
 * expand its stored bytes (none 1:1, deflate ~1000:1, LZW, PackBits).
 * Float images holding NaN or Inf are rejected, naming the first such pixel: a
 * non-finite value in a camera frame means a broken pipeline upstream, and masking it
 * would hide that.
 *
 * Writing makes 16-bit unsigned (values rounded and clamped to 0..65535) or float32
 * TIFFs, one or several pages, deflate-compressed with a predictor, atomically
 * (temporary + rename); non-finite values are refused. Multi-page files carry the
 * page tags (SubfileType page, PageNumber).
 *
 * libtiff's error and warning handlers are replaced process-wide on first use: its
 * messages never reach stderr; the first error of a call ends our message as
 * "(libtiff: ...)". */
#ifndef SPINCAM_IMAGE_H
#define SPINCAM_IMAGE_H
#include <spincam/export.h>

#include <stddef.h>
#include <stdint.h>
#include <spincam/error.h>

#ifdef __cplusplus
extern "C" {
#endif

/* Default pixel limit per page: 2^28 (about 16384 x 16384). */
#define SC_IMAGE_DEFAULT_MAX_PIXELS ((size_t)1 << 28)

typedef struct sc_image {
    size_t width, height;
    float *data;        /* width * height values, malloc'd, owned by the image */
    int bits_per_sample; /* of the source file: 8, 16 or 32 (0 for images made in memory) */
    int is_float;        /* 1 when the source file held float samples */
} sc_image;

typedef enum sc_channel {
    SC_CHANNEL_LUMINANCE = -1, /* RGB -> luminance; mono images unaffected */
    SC_CHANNEL_RED = 0,
    SC_CHANNEL_GREEN = 1,
    SC_CHANNEL_BLUE = 2
} sc_channel;

typedef struct sc_image_read_options {
    sc_channel channel;  /* which channel of an RGB image; ignored for mono */
    size_t max_pixels;   /* samples per page (a pixel counts its samples per pixel);
                            0 = SC_IMAGE_DEFAULT_MAX_PIXELS */
    size_t max_bytes;    /* memory a page's decoding may hold (the float image plus one
                            strip or tile of raw samples); 0 = no limit beyond max_pixels */
} sc_image_read_options;

typedef enum sc_sample_format { SC_SAMPLE_UINT16, SC_SAMPLE_FLOAT32 } sc_sample_format;

/* Default options: luminance, default pixel limit. */
SC_API void sc_image_read_options_init(sc_image_read_options *opts);

/* Allocates a zeroed width x height image. */
SC_API sc_status sc_image_alloc(sc_image *img, size_t width, size_t height, sc_error *err);
SC_API void sc_image_free(sc_image *img);

/* The exposure time the camera wrote into the TIFF's EXIF directory (ExposureTime, s),
 * or *seconds = 0 when the file has none. Errors only for a file that is not a TIFF. */
SC_API sc_status sc_image_exposure_time(const char *path, double *seconds, sc_error *err);
/* Number of pages (directories) in a TIFF file. */
SC_API sc_status sc_image_count_pages(const char *path, size_t *pages, sc_error *err);
/* Reads page `page` (0-based) into *out (caller frees with sc_image_free). opts may be NULL. */
SC_API sc_status sc_image_read(const char *path, const sc_image_read_options *opts, size_t page,
                        sc_image *out, sc_error *err);
/* Reads every page; *pages is a malloc'd array of *count images (free each, then the array). */
SC_API sc_status sc_image_read_all(const char *path, const sc_image_read_options *opts,
                            sc_image **pages, size_t *count, sc_error *err);
/* Writes count pages (all the same size not required) as one output (spincam/fileio.h:
 * "-" is standard output, a device is written in place, a file is replaced atomically). */
SC_API sc_status sc_image_write(const char *path, const sc_image *pages, size_t count,
                         sc_sample_format format, sc_error *err);

/* How sc_image_write_opts encodes the pages. */
typedef enum sc_tiff_compression { SC_TIFF_DEFLATE = 0, SC_TIFF_LZW, SC_TIFF_NONE } sc_tiff_compression;
/* Predictors: horizontal for 16-bit, floating-point for float32. The floating-point one
 * needs a codec that some readers lack (Debian's python3-tifffile without imagecodecs). */
enum {
    SC_TIFF_PREDICTOR_NONE = 0,
    SC_TIFF_PREDICTOR_ALL = 1,     /* both */
    SC_TIFF_PREDICTOR_INTEGER = 2  /* horizontal for 16-bit, none for float32 */
};
typedef struct sc_image_write_options {
    sc_tiff_compression compression;
    int predictor;   /* SC_TIFF_PREDICTOR_*: difference neighbours before compressing */
    const char *const *descriptions; /* per page ImageDescription (count strings, entries
                                        may be NULL), or NULL for none */
} sc_image_write_options;
/* What sc_image_write uses: deflate with the predictor, no descriptions. */
SC_API void sc_image_write_options_init(sc_image_write_options *wo);
/* "none", "deflate" or "lzw". */
SC_API sc_status sc_tiff_compression_parse(const char *text, sc_tiff_compression *out, sc_error *err);
SC_API sc_status sc_image_write_opts(const char *path, const sc_image *pages, size_t count,
                              sc_sample_format format, const sc_image_write_options *wo,
                              sc_error *err);
struct sc_atomic_file;
/* Writes the TIFF into an output opened by sc_atomic_begin, without committing it (for
 * several outputs committed together); wo NULL: the defaults. On failure the caller
 * aborts the output. */
SC_API sc_status sc_image_write_to(struct sc_atomic_file *out, const sc_image *pages, size_t count,
                            sc_sample_format format, const sc_image_write_options *wo, sc_error *err);

/* The same, one page at a time, so that a video larger than memory never needs all its
 * pages at once: begin with the number of pages and their raw size in bytes (over 3 GiB:
 * BigTIFF), add each page in order, end (always frees the writer; an error if fewer pages
 * came than announced). wo, and the descriptions it points to, must stay valid until the
 * end. An output that cannot seek (standard output, a FIFO, a device) still holds the
 * compressed file in memory until the end. On any failure the caller aborts the output. */
typedef struct sc_image_pages sc_image_pages;
SC_API sc_status sc_image_pages_begin(struct sc_atomic_file *out, size_t count, uint64_t raw_bytes,
                               sc_sample_format format, const sc_image_write_options *wo,
                               sc_image_pages **writer, sc_error *err);
SC_API sc_status sc_image_pages_add(sc_image_pages *writer, const sc_image *page, sc_error *err);
SC_API sc_status sc_image_pages_end(sc_image_pages *writer, sc_error *err);

#ifdef __cplusplus
}
#endif
#endif
