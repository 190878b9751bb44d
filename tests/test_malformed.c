/* Broken and unsupported TIFFs, made by the test: each must give an error status and a
 * message that names the file and says what is wrong, never a crash (the suite also
 * runs under ASan + UBSan). Headers are hand-assembled where libtiff would refuse to
 * write such a file. */
#include <spincam/image.h>

#include <stdint.h>
#include <sys/stat.h>
#include <unistd.h>
#include "testutil.h"
#include "tiffgen.h"

static char dir[64];

static const char *tmp_path(const char *name)
{
    static char buf[4][256];
    static int k;
    k = (k + 1) % 4;
    snprintf(buf[k], sizeof buf[k], "%s/%s", dir, name);
    return buf[k];
}

static void write_bytes(const char *path, const void *data, size_t n)
{
    FILE *fp = fopen(path, "wb");
    CHECK(fp && fwrite(data, 1, n, fp) == n && fclose(fp) == 0, "cannot write %s", path);
}

/* A little-endian classic TIFF: header, one IFD at offset 8, then the block offset and
 * byte-count arrays, then the pixel data (pattern bytes, only when small). */
typedef struct craft {
    uint32_t width, height;
    uint16_t bits, samples, photometric, format;
    uint32_t rows_per_strip; /* 0 = whole image */
    uint32_t tile;           /* 0 = strips */
    int zero_counts;         /* every byte count 0 */
    int cut_data;            /* drop the second half of the pixel data */
    uint16_t compression;    /* 0 = none */
    uint32_t stored;         /* > 0: every block stores this many bytes, whatever it decodes to */
} craft;

typedef struct bytes {
    unsigned char *p;
    size_t len;
} bytes;

static void put(bytes *b, size_t at, uint64_t v, int n)
{
    for (int i = 0; i < n; i++)
        b->p[at + (size_t)i] = (unsigned char)(v >> (8 * i));
}

typedef struct ifd_entry {
    uint16_t tag, type;
    uint32_t count, value;
} ifd_entry;

static void craft_write(const char *path, const craft *c)
{
    uint64_t block_w = c->tile ? c->tile : c->width;
    uint64_t block_h = c->tile ? c->tile : (c->rows_per_strip ? c->rows_per_strip : c->height);
    uint64_t across = c->tile ? (c->width + c->tile - 1) / c->tile : 1;
    uint64_t down = block_h ? (c->height + block_h - 1) / block_h : 1;
    uint32_t nblocks = across * down > 0 ? (uint32_t)(across * down) : 1;
    uint64_t block_bytes = block_w * block_h * c->samples * (c->bits ? c->bits : 8) / 8;
    if (block_bytes > UINT32_MAX)
        block_bytes = UINT32_MAX;
    /* Huge headers point at data that is not there: never write more than 1 MiB. */
    if (c->stored)
        block_bytes = c->stored;
    uint64_t data_bytes = block_bytes * nblocks;
    if (data_bytes > ((uint64_t)1 << 20))
        data_bytes = 16;
    ifd_entry e[16];
    int n = 0;
    size_t ifd_bytes = 2 + 16 * 12 + 4;
    size_t arrays = 8 + ifd_bytes;
    size_t data_at = arrays + (nblocks > 1 ? 8u * nblocks : 0);
    uint32_t off_value = nblocks > 1 ? (uint32_t)arrays : (uint32_t)data_at;
    uint32_t cnt_value = nblocks > 1 ? (uint32_t)(arrays + 4u * nblocks) : (c->zero_counts ? 0 : (uint32_t)block_bytes);
#define ENTRY(t, ty, cn, v) e[n++] = (ifd_entry){ (t), (ty), (cn), (v) }
    ENTRY(256, 4, 1, c->width);
    ENTRY(257, 4, 1, c->height);
    ENTRY(258, 3, 1, c->bits);
    ENTRY(259, 3, 1, c->compression ? c->compression : 1);
    ENTRY(262, 3, 1, c->photometric);
    if (!c->tile)
        ENTRY(273, 4, nblocks, off_value);
    ENTRY(277, 3, 1, c->samples);
    if (!c->tile) {
        ENTRY(278, 4, 1, (uint32_t)block_h);
        ENTRY(279, 4, nblocks, cnt_value);
    }
    ENTRY(284, 3, 1, 1);
    if (c->tile) {
        ENTRY(322, 4, 1, c->tile);
        ENTRY(323, 4, 1, c->tile);
        ENTRY(324, 4, nblocks, off_value);
        ENTRY(325, 4, nblocks, cnt_value);
    }
    ENTRY(339, 3, 1, c->format);
#undef ENTRY
    bytes b;
    b.len = data_at + (size_t)data_bytes;
    b.p = calloc(b.len, 1);
    memcpy(b.p, "II", 2);
    put(&b, 2, 42, 2);
    put(&b, 4, 8, 4);
    put(&b, 8, (uint64_t)n, 2);
    for (int i = 0; i < n; i++) {
        size_t at = 10 + 12 * (size_t)i;
        put(&b, at, e[i].tag, 2);
        put(&b, at + 2, e[i].type, 2);
        put(&b, at + 4, e[i].count, 4);
        put(&b, at + 8, e[i].value, e[i].type == 3 && e[i].count == 1 ? 2 : 4);
    }
    put(&b, 10 + 12 * (size_t)n, 0, 4); /* no next IFD */
    if (nblocks > 1)
        for (uint32_t i = 0; i < nblocks; i++) {
            put(&b, arrays + 4 * i, data_at + (data_bytes == 16 ? 0 : i * block_bytes), 4);
            put(&b, arrays + 4 * (nblocks + i), c->zero_counts ? 0 : block_bytes, 4);
        }
    for (size_t i = data_at; i < b.len; i++)
        b.p[i] = (unsigned char)(i * 37);
    size_t len = c->cut_data ? data_at + (size_t)data_bytes / 2 : b.len;
    write_bytes(path, b.p, len);
    free(b.p);
}

static void craft_init(craft *c, uint32_t w, uint32_t h)
{
    memset(c, 0, sizeof *c);
    c->width = w;
    c->height = h;
    c->bits = 16;
    c->samples = 1;
    c->photometric = PHOTOMETRIC_MINISBLACK;
    c->format = SAMPLEFORMAT_UINT;
}

/* Reading page `page` of path must fail with status `want` (SC_OK = any error) and a
 * message holding the path and `text`. */
static void refused_page(const char *path, size_t page, sc_status want, const char *text)
{
    sc_image img = { 0 };
    sc_error err;
    sc_status st = sc_image_read(path, NULL, page, &img, &err);
    CHECK(st != SC_OK, "%s accepted (expected: %s)", path, text);
    if (st == SC_OK) {
        sc_image_free(&img);
        return;
    }
    CHECK(want == SC_OK || st == want, "%s: status %s, want %s (%s)", path, sc_status_string(st),
          sc_status_string(want), err.message);
    CHECK(img.data == NULL, "%s: image not left empty on error", path);
    CHECK(strncmp(err.message, path, strlen(path)) == 0, "message does not start with the file: '%s'", err.message);
    CHECK_CONTAINS(err.message, text);
    if (getenv("SHOW_MESSAGES"))
        fprintf(stderr, "  %s\n", err.message);
}

static void refused(const char *path, sc_status want, const char *text)
{
    refused_page(path, 0, want, text);
}

static double with_nan(const gen_spec *g, uint32_t x, uint32_t y, int s, int p)
{
    return x == 5 && y == 3 && p == 0 ? NAN : gen_value(g, x, y, s, p);
}

static double with_inf(const gen_spec *g, uint32_t x, uint32_t y, int s, int p)
{
    if (p == 1 && ((x == 6 && y == 2) || (x == 1 && y == 4)))
        return -INFINITY;
    return gen_value(g, x, y, s, p);
}

int main(void)
{
    snprintf(dir, sizeof dir, "%s", "test_malformed.XXXXXX");
    if (!mkdtemp(dir)) {
        perror("mkdtemp");
        return 1;
    }
    sc_error err;

    /* Not TIFFs at all. */
    const char *p = tmp_path("text.tif");
    write_bytes(p, "hello, this is not an image\n", 28);
    refused(p, SC_ERR_FORMAT, "not a TIFF file");
    p = tmp_path("magic.tif");
    write_bytes(p, "IX*\0\10\0\0\0\0\0\0\0", 12);
    refused(p, SC_ERR_FORMAT, "TIFF signature");
    p = tmp_path("tiny.tif");
    write_bytes(p, "II", 2);
    refused(p, SC_ERR_FORMAT, "only 2 bytes");
    p = tmp_path("empty.tif");
    write_bytes(p, "", 0);
    refused(p, SC_ERR_FORMAT, "not a TIFF file");
    p = tmp_path("header-only.tif");
    write_bytes(p, "II*\0\xff\xff\0\0", 8);
    refused(p, SC_ERR_FORMAT, "file is truncated (the image directory should start at byte 65535, the file has 8 bytes)");
    refused(tmp_path("missing.tif"), SC_ERR_IO, "No such file");
    refused(dir, SC_ERR_IO, "is a directory");
    size_t pages = 9;
    CHECK(sc_image_count_pages(tmp_path("missing.tif"), &pages, &err) == SC_ERR_IO, "count of a missing file");

    /* Truncated: a valid compressed file cut in half (its directory is at the end), and
     * an uncompressed file whose strip runs past the end. */
    sc_image img;
    CHECK(sc_image_alloc(&img, 64, 64, &err) == SC_OK, "%s", err.message);
    for (size_t i = 0; i < 64 * 64; i++)
        img.data[i] = (float)((i * 2654435761u) % 65536u);
    p = tmp_path("whole.tif");
    CHECK(sc_image_write(p, &img, 1, SC_SAMPLE_FLOAT32, &err) == SC_OK, "%s", err.message);
    sc_image_free(&img);
    char *all = NULL;
    size_t len = 0;
    FILE *fp = fopen(p, "rb");
    struct stat sb;
    if (fp && stat(p, &sb) == 0 && (all = malloc((size_t)sb.st_size)))
        len = fread(all, 1, (size_t)sb.st_size, fp);
    if (fp)
        fclose(fp);
    CHECK(len > 1000, "whole.tif is %zu bytes", len);
    p = tmp_path("half.tif");
    write_bytes(p, all, len / 2);
    refused(p, SC_ERR_FORMAT, "file is truncated (the image directory should start at byte");
    free(all);
    craft c;
    craft_init(&c, 40, 30);
    c.rows_per_strip = 8;
    c.cut_data = 1;
    p = tmp_path("cut-strips.tif");
    craft_write(p, &c);
    refused(p, SC_ERR_FORMAT, "file is truncated (strip 2 needs bytes up to");
    /* The crafter itself makes readable files: the same without the cut reads. */
    c.cut_data = 0;
    p = tmp_path("crafted-ok.tif");
    craft_write(p, &c);
    CHECK(sc_image_read(p, NULL, 0, &img, &err) == SC_OK, "crafted control file refused: %s", err.message);
    sc_image_free(&img);

    /* Absurd and zero dimensions: refused before allocation (ASan would catch a huge
     * allocation attempt as an error, and the data are not there anyway). */
    craft_init(&c, 100000, 100000);
    p = tmp_path("huge.tif");
    craft_write(p, &c);
    refused(p, SC_ERR_LIMIT, "100000x100000 = 10000000000 pixels, over the limit of 268435456 pixels");
    craft_init(&c, 2147483648u, 1);
    p = tmp_path("wide.tif");
    craft_write(p, &c);
    refused(p, SC_ERR_LIMIT, "over the limit");
    craft_init(&c, 4294967295u, 4294967295u);
    c.bits = 8;
    p = tmp_path("max.tif");
    craft_write(p, &c);
    refused(p, SC_OK, p); /* libtiff may refuse this header itself; any error will do */
    craft_init(&c, 0, 10);
    p = tmp_path("zero-width.tif");
    craft_write(p, &c);
    refused(p, SC_ERR_FORMAT, "zero");
    craft_init(&c, 500, 400);
    p = tmp_path("limit.tif");
    craft_write(p, &c);
    sc_image_read_options o;
    sc_image_read_options_init(&o);
    o.max_pixels = 199999;
    CHECK(sc_image_read(p, &o, 0, &img, &err) == SC_ERR_LIMIT, "a lowered limit was ignored");
    CHECK_CONTAINS(err.message, "over the limit of 199999 pixels");
    o.max_pixels = 200000;
    CHECK(sc_image_read(p, &o, 0, &img, &err) == SC_OK, "a file at the limit refused: %s", err.message);
    sc_image_free(&img);
    craft_init(&c, 32, 32);
    c.tile = 1u << 20;
    p = tmp_path("huge-tile.tif");
    craft_write(p, &c);
    refused(p, SC_OK, p);

    /* Samples per pixel count against the pixel limit (issue 16: 12000 samples per pixel
     * took 198 MB under a limit of 8100 pixels), bit depth against the memory limit. */
    craft_init(&c, 90, 90);
    c.samples = 12000;
    p = tmp_path("samples.tif");
    craft_write(p, &c);
    o.max_pixels = 8100;
    CHECK(sc_image_read(p, &o, 0, &img, &err) == SC_ERR_LIMIT, "12000 samples per pixel passed 8100 pixels");
    CHECK_CONTAINS(err.message, "90x90 pixels of 12000 samples = 97200000 samples, over the limit of 8100");
    craft_init(&c, 300, 200);
    c.samples = 3;
    c.photometric = PHOTOMETRIC_RGB;
    p = tmp_path("rgb.tif");
    craft_write(p, &c);
    o.max_pixels = 180000;
    CHECK(sc_image_read(p, &o, 0, &img, &err) == SC_OK, "an RGB file of 180000 samples refused: %s", err.message);
    sc_image_free(&img);
    o.max_pixels = 179999;
    CHECK(sc_image_read(p, &o, 0, &img, &err) == SC_ERR_LIMIT, "an RGB file of 180000 samples passed 179999");
    /* 300x200: 240000 bytes of float image plus one strip of raw samples (libtiff chops
     * an uncompressed single strip into ~8 KiB pieces, so the strip is small here). */
    o.max_pixels = 0;
    o.max_bytes = 240000;
    sc_status mst = sc_image_read(p, &o, 0, &img, &err);
    CHECK(mst == SC_ERR_LIMIT, "the memory limit was ignored (status %d)", (int)mst);
    if (mst == SC_OK)
        sc_image_free(&img);
    CHECK_CONTAINS(err.message, "reading this 300x200 image (16-bit, 3 samples per pixel) needs 0.2 MiB, over the memory limit of 0.2 MiB");
    o.max_bytes = 480000;
    CHECK(sc_image_read(p, &o, 0, &img, &err) == SC_OK, "a file within the memory limit refused: %s", err.message);
    sc_image_free(&img);
    o.max_bytes = 0;

    /* Strip byte counts checked before allocation: a few stored bytes cannot fill a
     * 16384x16384 strip (issue 16: a 363-byte file asked malloc for 3.46 GB). The data
     * are not there, so any read would fail; the point is the message and that ASan sees
     * no gigabyte allocation. */
    craft_init(&c, 16384, 16384);
    c.compression = COMPRESSION_ADOBE_DEFLATE;
    c.stored = 12;
    p = tmp_path("deflate-bomb.tif");
    craft_write(p, &c);
    refused(p, SC_ERR_FORMAT, "strip 0 stores 12 bytes but must decode to 536870912 (more than its compression can expand)");
    craft_init(&c, 64, 64);
    c.rows_per_strip = 16;
    c.stored = 1000; /* a 16-row strip of 16-bit samples holds 2048 bytes */
    p = tmp_path("short-raw.tif");
    craft_write(p, &c);
    refused(p, SC_ERR_FORMAT, "strip 0 stores 1000 bytes but must decode to 2048 (uncompressed)");
    craft_init(&c, 64, 64);
    c.rows_per_strip = 16;
    c.compression = COMPRESSION_LZW;
    c.stored = 1;
    p = tmp_path("lzw-bomb.tif");
    craft_write(p, &c);
    refused(p, SC_OK, p); /* 2048 bytes from 1 is within the slack: libtiff's decoder refuses it */

    /* Zero-size strips and tiles. */
    craft_init(&c, 40, 30);
    c.rows_per_strip = 8;
    c.zero_counts = 1;
    p = tmp_path("zero-strips.tif");
    craft_write(p, &c);
    refused(p, SC_ERR_FORMAT, "strip 0 is empty (byte count 0)");
    craft_init(&c, 40, 30);
    c.zero_counts = 1;
    p = tmp_path("zero-strip.tif");
    craft_write(p, &c);
    refused(p, SC_ERR_FORMAT, "strip or tile byte counts are missing or wrong");
    craft_init(&c, 40, 30);
    c.tile = 16;
    c.zero_counts = 1;
    p = tmp_path("zero-tiles.tif");
    craft_write(p, &c);
    refused(p, SC_ERR_FORMAT, "tile 0 is empty (byte count 0)");

    /* Valid TIFFs spincam does not take. */
    gen_spec g;
    gen_spec_init(&g, 16, 8, 8);
    g.photometric = PHOTOMETRIC_PALETTE;
    p = tmp_path("palette.tif");
    CHECK(gen_write(p, &g, 1) == 0, "libtiff wrote no palette file");
    refused(p, SC_ERR_UNSUPPORTED, "palette (indexed colour) images are not supported");
    gen_spec_init(&g, 16, 8, 1);
    p = tmp_path("bilevel.tif");
    CHECK(gen_write(p, &g, 1) == 0, "libtiff wrote no bilevel file");
    refused(p, SC_ERR_UNSUPPORTED, "bilevel (1-bit) images are not supported");
    gen_spec_init(&g, 16, 8, 16);
    g.format = SAMPLEFORMAT_COMPLEXINT;
    p = tmp_path("signed.tif");
    CHECK(gen_write(p, &g, 1) == 0, "libtiff wrote no complex file");
    refused(p, SC_ERR_UNSUPPORTED, "16-bit untyped or complex samples are not supported");
    gen_spec_init(&g, 16, 8, 16);
    g.photometric = PHOTOMETRIC_MINISWHITE;
    p = tmp_path("white.tif");
    CHECK(gen_write(p, &g, 1) == 0, "libtiff wrote no min-is-white file");
    refused(p, SC_ERR_UNSUPPORTED, "min-is-white grayscale images are not supported");
    craft_init(&c, 8, 8);
    c.bits = 12;
    p = tmp_path("12bit.tif");
    craft_write(p, &c);
    refused(p, SC_ERR_UNSUPPORTED, "12-bit unsigned samples are not supported");
    craft_init(&c, 8, 8);
    c.bits = 64;
    c.format = SAMPLEFORMAT_UINT;
    p = tmp_path("double.tif");
    craft_write(p, &c);
    refused(p, SC_ERR_UNSUPPORTED, "64-bit unsigned samples are not supported");
    /* JPEG and PNG: named, with the reason and the conversion to make. */
    p = tmp_path("photo.tif");
    write_bytes(p, "\xff\xd8\xff\xe0\0\x10JFIF\0\1\1\0", 14);
    refused(p, SC_ERR_UNSUPPORTED, "a JPEG file, not a TIFF: JPEG's gamma curve and lossy compression");
    refused(p, SC_ERR_UNSUPPORTED, "16-bit TIFF");
    p = tmp_path("shot.png");
    write_bytes(p, "\x89PNG\r\n\x1a\n\0\0\0\rIHDR", 16);
    refused(p, SC_ERR_UNSUPPORTED, "a PNG file, not a TIFF");
    refused(p, SC_ERR_UNSUPPORTED, "convert in.png -depth 16");

    /* Non-finite floats: named by pixel and page. */
    gen_spec_init(&g, 12, 6, 32);
    p = tmp_path("nan.tif");
    CHECK(gen_write_with(p, &g, 1, with_nan) == 0, "libtiff wrote no NaN file");
    refused(p, SC_ERR_INVALID, "page 0, pixel (x=5, y=3) is NaN");
    p = tmp_path("inf.tif");
    g.rows_per_strip = 2;
    CHECK(gen_write_with(p, &g, 2, with_inf) == 0, "libtiff wrote no Inf file");
    CHECK(sc_image_read(p, NULL, 0, &img, &err) == SC_OK, "page 0 of inf.tif is finite: %s", err.message);
    sc_image_free(&img);
    refused_page(p, 1, SC_ERR_INVALID, "page 1, pixel (x=6, y=2) is -Inf");
    sc_image *every = NULL;
    size_t count = 7;
    CHECK(sc_image_read_all(p, NULL, &every, &count, &err) == SC_ERR_INVALID && every == NULL && count == 0,
          "read_all accepted an Inf page");
    CHECK_CONTAINS(err.message, "page 1, pixel (x=6, y=2)");

    /* A page past the end. */
    refused_page(p, 2, SC_ERR_INVALID, "page 2 does not exist (the file has 2 pages");
    refused_page(tmp_path("crafted-ok.tif"), 1, SC_ERR_INVALID, "page 1 does not exist (the file has 1 page,");

    /* A bad channel choice is a usage error, not a crash. */
    sc_image_read_options_init(&o);
    o.channel = (sc_channel)7;
    CHECK(sc_image_read(tmp_path("crafted-ok.tif"), &o, 0, &img, &err) == SC_ERR_INVALID, "channel 7 accepted");

    const char *made[] = { "text.tif", "magic.tif", "tiny.tif", "empty.tif", "header-only.tif", "whole.tif",
                           "half.tif", "cut-strips.tif", "crafted-ok.tif", "huge.tif", "wide.tif", "max.tif",
                           "zero-width.tif", "limit.tif", "huge-tile.tif", "zero-strips.tif", "zero-strip.tif",
                           "zero-tiles.tif", "palette.tif", "bilevel.tif", "signed.tif", "white.tif",
                           "12bit.tif", "double.tif", "nan.tif", "inf.tif", "samples.tif", "rgb.tif",
                           "deflate-bomb.tif", "short-raw.tif", "lzw-bomb.tif", "photo.tif", "shot.png" };
    for (size_t i = 0; i < sizeof made / sizeof made[0]; i++)
        unlink(tmp_path(made[i]));
    CHECK(rmdir(dir) == 0, "temporary directory %s not empty", dir);
    return test_report("test_malformed");
}
