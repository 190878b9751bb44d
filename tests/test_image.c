/* TIFF round trips: every supported type and layout, written by libtiff directly and
 * read back bit-exactly; luminance and channel selection; sc_image_write of uint16 and
 * float32, single and multi-page, with its rounding and clamping rule and its tags. */
#include <spincam/image.h>

#include <dirent.h>
#include <stdint.h>
#include <unistd.h>
#include "testutil.h"
#include "tiffgen.h"

static char dir[64];

static const char *tmp_path(const char *name)
{
    static char buf[256];
    snprintf(buf, sizeof buf, "%s/%s", dir, name);
    return buf;
}

/* The value the reader must return for pixel (x, y): the sample itself for mono or a
 * chosen channel, the Rec. 709 luminance for RGB. */
static double want_value(const gen_spec *g, uint32_t x, uint32_t y, int page, sc_channel ch)
{
    if (g->samples == 1)
        return gen_value(g, x, y, 0, page);
    if (ch != SC_CHANNEL_LUMINANCE)
        return gen_value(g, x, y, (int)ch, page);
    return 0.2126 * gen_value(g, x, y, 0, page) + 0.7152 * gen_value(g, x, y, 1, page) +
           0.0722 * gen_value(g, x, y, 2, page);
}

/* Compares a read image with the pattern; exact unless luminance (float arithmetic). */
static void compare(const char *label, const gen_spec *g, const sc_image *img, int page, sc_channel ch)
{
    CHECK(img->width == g->width && img->height == g->height, "%s: size %zux%zu", label, img->width, img->height);
    CHECK(img->bits_per_sample == g->bits, "%s: bits %d", label, img->bits_per_sample);
    CHECK(img->is_float == (g->format == SAMPLEFORMAT_IEEEFP), "%s: is_float %d", label, img->is_float);
    if (img->width != g->width || img->height != g->height)
        return;
    int exact = g->samples == 1 || ch != SC_CHANNEL_LUMINANCE;
    size_t bad = 0;
    for (uint32_t y = 0; y < g->height; y++)
        for (uint32_t x = 0; x < g->width; x++) {
            double want = want_value(g, x, y, page, ch);
            const float *pix = &img->data[(size_t)y * g->width + x];
            double got = *pix;
            float want_f = (float)want;
            /* Bit-exact comparison: subnormals and signs must survive too. */
            int ok = exact ? memcmp(&want_f, pix, sizeof want_f) == 0
                           : fabs(got - want) <= 1e-6 * fmax(1.0, fabs(want));
            if (!ok && bad++ == 0)
                CHECK(ok, "%s: pixel (%u,%u) = %.9g, want %.9g", label, x, y, got, want);
        }
    CHECK(bad == 0, "%s: %zu pixels differ", label, bad);
}

static void round_trip(const gen_spec *g, const char *label)
{
    const char *path = tmp_path("variant.tif");
    CHECK(gen_write(path, g, 1) == 0, "%s: libtiff could not write the test file", label);
    sc_image img;
    sc_error err;
    sc_status st = sc_image_read(path, NULL, 0, &img, &err);
    CHECK(st == SC_OK, "%s: %s", label, err.message);
    if (st == SC_OK) {
        compare(label, g, &img, 0, SC_CHANNEL_LUMINANCE);
        sc_image_free(&img);
    }
    if (g->samples >= 3) {
        for (int c = 0; c < 3; c++) {
            sc_image_read_options o;
            sc_image_read_options_init(&o);
            o.channel = (sc_channel)c;
            st = sc_image_read(path, &o, 0, &img, &err);
            CHECK(st == SC_OK, "%s channel %d: %s", label, c, err.message);
            if (st == SC_OK) {
                compare(label, g, &img, 0, (sc_channel)c);
                sc_image_free(&img);
            }
        }
    }
}

static void all_variants(void)
{
    const uint16_t bits[] = { 8, 16, 32 };
    const uint16_t samples[] = { 1, 3, 4 };
    const uint16_t compressions[] = { COMPRESSION_NONE, COMPRESSION_LZW, COMPRESSION_ADOBE_DEFLATE,
                                      COMPRESSION_PACKBITS };
    const uint32_t sizes[][2] = { { 1, 1 }, { 37, 19 } };
    /* storage: rows per strip 1, 3, whole image; or 16x16 tiles */
    const uint32_t rps[] = { 1, 3, 0, 0 };
    const uint32_t tiles[] = { 0, 0, 0, 16 };
    int files = 0;
    for (size_t b = 0; b < 3; b++)
        for (size_t s = 0; s < 3; s++)
            for (int planar = PLANARCONFIG_CONTIG; planar <= PLANARCONFIG_SEPARATE; planar++)
                for (size_t k = 0; k < 4; k++)
                    for (size_t c = 0; c < 4; c++)
                        for (size_t z = 0; z < 2; z++) {
                            if (samples[s] == 1 && planar == PLANARCONFIG_SEPARATE)
                                continue; /* same file as contig */
                            gen_spec g;
                            gen_spec_init(&g, sizes[z][0], sizes[z][1], bits[b]);
                            g.samples = samples[s];
                            g.photometric = samples[s] == 1 ? PHOTOMETRIC_MINISBLACK : PHOTOMETRIC_RGB;
                            g.planar = (uint16_t)planar;
                            g.compression = compressions[c];
                            g.rows_per_strip = rps[k];
                            g.tile = tiles[k];
                            /* Predictors on the deflate variants: horizontal for integers,
                             * floating-point for floats. */
                            if (g.compression == COMPRESSION_ADOBE_DEFLATE)
                                g.predictor = bits[b] == 32 ? PREDICTOR_FLOATINGPOINT : PREDICTOR_HORIZONTAL;
                            char label[160];
                            snprintf(label, sizeof label, "%ux%u %u-bit spp=%u %s %s compression=%u", g.width,
                                     g.height, g.bits, g.samples, planar == 1 ? "contig" : "separate",
                                     g.tile ? "tiles16" : rps[k] ? (rps[k] == 1 ? "rps1" : "rps3") : "onestrip",
                                     g.compression);
                            round_trip(&g, label);
                            files++;
                        }
    CHECK(files == 3 * (1 * 4 * 4 * 2 + 2 * 2 * 4 * 4 * 2), "variant count %d", files);
    fprintf(stderr, "round-tripped %d variants\n", files);
}

/* A DNG as raw converters write it: a reduced RGB preview in the main directory, the
 * 16-bit Bayer mosaic (pattern given) in a SubIFD; or the mosaic in the main directory. */
static int write_dng(const char *path, uint32_t w, uint32_t h, const uint8_t pattern[4], int in_subifd)
{
    TIFF *tif = TIFFOpen(path, "w");
    if (!tif)
        return -1;
    if (in_subifd) {
        uint64_t sub[1] = {0};
        TIFFSetField(tif, TIFFTAG_SUBFILETYPE, FILETYPE_REDUCEDIMAGE);
        TIFFSetField(tif, TIFFTAG_IMAGEWIDTH, 4);
        TIFFSetField(tif, TIFFTAG_IMAGELENGTH, 2);
        TIFFSetField(tif, TIFFTAG_BITSPERSAMPLE, 8);
        TIFFSetField(tif, TIFFTAG_SAMPLESPERPIXEL, 3);
        TIFFSetField(tif, TIFFTAG_PHOTOMETRIC, PHOTOMETRIC_RGB);
        TIFFSetField(tif, TIFFTAG_PLANARCONFIG, PLANARCONFIG_CONTIG);
        TIFFSetField(tif, TIFFTAG_SUBIFD, 1, sub);
        unsigned char prev[12] = {200, 200, 200, 200, 200, 200, 200, 200, 200, 200, 200, 200};
        for (uint32_t y = 0; y < 2; y++)
            TIFFWriteScanline(tif, prev, y, 0);
        if (!TIFFWriteDirectory(tif))
            return TIFFClose(tif), -1;
    }
    uint16_t dim[2] = {2, 2};
    TIFFSetField(tif, TIFFTAG_SUBFILETYPE, 0);
    TIFFSetField(tif, TIFFTAG_IMAGEWIDTH, w);
    TIFFSetField(tif, TIFFTAG_IMAGELENGTH, h);
    TIFFSetField(tif, TIFFTAG_BITSPERSAMPLE, 16);
    TIFFSetField(tif, TIFFTAG_SAMPLESPERPIXEL, 1);
    TIFFSetField(tif, TIFFTAG_PHOTOMETRIC, PHOTOMETRIC_CFA);
    TIFFSetField(tif, TIFFTAG_PLANARCONFIG, PLANARCONFIG_CONTIG);
    TIFFSetField(tif, TIFFTAG_CFAREPEATPATTERNDIM, dim);
    TIFFSetField(tif, TIFFTAG_CFAPATTERN, 4, pattern);
    uint16_t *row = malloc(w * sizeof *row);
    for (uint32_t y = 0; y < h; y++) {
        /* colour c of cell (X, Y) holds 1000 c + 10 X + Y + 1, the green of the cell's
         * bottom row 2 more */
        for (uint32_t x = 0; x < w; x++) {
            int c = pattern[(y % 2) * 2 + x % 2];
            row[x] = (uint16_t)(1000 * c + 10 * (x / 2) + y / 2 + 1 + (c == 1 && y % 2 ? 2 : 0));
        }
        TIFFWriteScanline(tif, row, y, 0);
    }
    free(row);
    int ok = TIFFWriteDirectory(tif);
    TIFFClose(tif);
    return ok ? 0 : -1;
}

static void dng_cfa(void)
{
    static const uint8_t rggb[4] = {0, 1, 1, 2}, gbrg[4] = {1, 2, 0, 1};
    for (int sub = 0; sub < 2; sub++)
        for (int pat = 0; pat < 2; pat++) {
            const uint8_t *p = pat ? gbrg : rggb;
            char name[32];
            snprintf(name, sizeof name, "raw%d%d.dng", sub, pat);
            const char *path = tmp_path(name);
            CHECK(write_dng(path, 10, 6, p, sub) == 0, "libtiff wrote no DNG");
            const sc_channel chans[] = {SC_CHANNEL_RED, SC_CHANNEL_GREEN, SC_CHANNEL_BLUE, SC_CHANNEL_LUMINANCE};
            for (int c = 0; c < 4; c++) {
                sc_image_read_options o;
                sc_image_read_options_init(&o);
                o.channel = chans[c];
                sc_image img = {0};
                sc_error err;
                CHECK(sc_image_read(path, &o, 0, &img, &err) == SC_OK, "%s: %s", path, err.message);
                CHECK(img.width == 5 && img.height == 3, "plane %zux%zu, want 5x3", img.width, img.height);
                for (size_t y = 0; y < img.height && img.data; y++)
                    for (size_t x = 0; x < img.width; x++) {
                        double base = 10.0 * (double)x + (double)y + 1;
                        /* the greens of a cell: one in the top row, one in the bottom (+2) */
                        double want = c == 0 ? base : c == 1 ? 1000 + base + 1 : c == 2 ? 2000 + base
                                      : (base + (1000 + base + 1) * 2 + 2000 + base) / 4;
                        CHECK(fabs(img.data[y * img.width + x] - want) < 1e-3, "%s channel %d (%zu,%zu): %g want %g",
                              path, c, x, y, img.data[y * img.width + x], want);
                    }
                sc_image_free(&img);
            }
            unlink(path);
        }
}

/* int16 (negatives), uint32 and float64 (numpy's default) mono frames, strips and tiles,
 * with and without compression. */
static void wider_types(void)
{
    const struct { uint16_t bits, format; const char *name; } types[] = {
        {16, SAMPLEFORMAT_INT, "int16"}, {32, SAMPLEFORMAT_UINT, "uint32"}, {32, SAMPLEFORMAT_INT, "int32"},
        {64, SAMPLEFORMAT_IEEEFP, "float64"}};
    for (size_t t = 0; t < 4; t++)
        for (int tiled = 0; tiled < 2; tiled++)
            for (int deflate = 0; deflate < 2; deflate++) {
                gen_spec g;
                gen_spec_init(&g, 37, 19, types[t].bits);
                g.format = types[t].format;
                g.tile = tiled ? 16 : 0;
                g.rows_per_strip = tiled ? 0 : 3;
                g.compression = deflate ? COMPRESSION_ADOBE_DEFLATE : COMPRESSION_NONE;
                g.samples = t == 3 && deflate ? 3 : 1; /* and an RGB float64 */
                g.photometric = g.samples == 3 ? PHOTOMETRIC_RGB : PHOTOMETRIC_MINISBLACK;
                char label[96];
                snprintf(label, sizeof label, "%s %s %s spp=%u", types[t].name, tiled ? "tiles16" : "rps3",
                         deflate ? "deflate" : "none", g.samples);
                round_trip(&g, label);
            }
}

static void multi_page_read(void)
{
    const char *path = tmp_path("pages.tif");
    gen_spec g;
    gen_spec_init(&g, 23, 17, 16);
    g.compression = COMPRESSION_LZW;
    g.rows_per_strip = 5;
    CHECK(gen_write(path, &g, 3) == 0, "libtiff could not write");
    sc_error err;
    size_t n = 0;
    CHECK(sc_image_count_pages(path, &n, &err) == SC_OK && n == 3, "page count %zu: %s", n, err.message);
    for (int p = 2; p >= 0; p--) {
        sc_image img;
        sc_status st = sc_image_read(path, NULL, (size_t)p, &img, &err);
        CHECK(st == SC_OK, "page %d: %s", p, err.message);
        if (st == SC_OK) {
            compare("multi-page read", &g, &img, p, SC_CHANNEL_LUMINANCE);
            sc_image_free(&img);
        }
    }
    sc_image *all = NULL;
    CHECK(sc_image_read_all(path, NULL, &all, &n, &err) == SC_OK && n == 3, "read_all: %s", err.message);
    for (size_t p = 0; p < n; p++) {
        compare("read_all", &g, &all[p], (int)p, SC_CHANNEL_LUMINANCE);
        sc_image_free(&all[p]);
    }
    free(all);
}

static void write_uint16_rounding(void)
{
    const float in[] = { -5.0f, 0.0f, 0.49f, 0.5f, 1.5f, 2.5f, 1234.4999f, 65534.4f, 65534.5f, 65535.0f,
                         70000.0f, 1e30f };
    const uint16_t want[] = { 0, 0, 0, 1, 2, 3, 1234, 65534, 65535, 65535, 65535, 65535 };
    size_t n = sizeof in / sizeof in[0];
    sc_image img;
    sc_error err;
    CHECK(sc_image_alloc(&img, n, 1, &err) == SC_OK, "%s", err.message);
    memcpy(img.data, in, sizeof in);
    const char *path = tmp_path("round.tif");
    CHECK(sc_image_write(path, &img, 1, SC_SAMPLE_UINT16, &err) == SC_OK, "%s", err.message);
    sc_image back;
    sc_status st = sc_image_read(path, NULL, 0, &back, &err);
    CHECK(st == SC_OK, "%s", err.message);
    if (st == SC_OK) {
        CHECK(back.bits_per_sample == 16 && !back.is_float, "read back as %d-bit", back.bits_per_sample);
        for (size_t i = 0; i < n; i++)
            CHECK(back.data[i] == want[i], "%.4f written as %.0f, want %u", in[i], back.data[i], want[i]);
        sc_image_free(&back);
    }
    sc_image_free(&img);
}

/* Pattern exactly representable in both output types. */
static void fill(sc_image *img, int page, int is_float)
{
    for (size_t y = 0; y < img->height; y++)
        for (size_t x = 0; x < img->width; x++) {
            size_t i = y * img->width + x;
            img->data[i] = is_float ? (i == 7 ? 1e-40f : (float)(sin(0.1 * (double)i + page) * 1e3))
                                    : (float)((i * 2654435761u + (size_t)page * 40503u) % 65536u);
        }
}

static void write_round_trip(sc_sample_format fmt)
{
    int is_float = fmt == SC_SAMPLE_FLOAT32;
    const size_t sizes[][2] = { { 1, 1 }, { 37, 19 }, { 300, 250 } };
    sc_image pages[3];
    sc_error err;
    for (int p = 0; p < 3; p++) {
        CHECK(sc_image_alloc(&pages[p], sizes[p][0], sizes[p][1], &err) == SC_OK, "%s", err.message);
        fill(&pages[p], p, is_float);
    }
    for (size_t count = 1; count <= 3; count += 2) {
        const char *path = tmp_path("written.tif");
        CHECK(sc_image_write(path, pages + (count == 1 ? 1 : 0), count, fmt, &err) == SC_OK, "%s", err.message);
        size_t n = 0;
        CHECK(sc_image_count_pages(path, &n, &err) == SC_OK && n == count, "pages %zu, want %zu", n, count);
        for (size_t p = 0; p < count; p++) {
            const sc_image *src = &pages[p + (count == 1 ? 1 : 0)];
            sc_image back;
            sc_status st = sc_image_read(path, NULL, p, &back, &err);
            CHECK(st == SC_OK, "%s", err.message);
            if (st != SC_OK)
                continue;
            CHECK(back.width == src->width && back.height == src->height, "size");
            CHECK(back.is_float == is_float && back.bits_per_sample == (is_float ? 32 : 16), "type");
            if (back.width == src->width && back.height == src->height)
                CHECK(memcmp(back.data, src->data, src->width * src->height * sizeof(float)) == 0,
                      "page %zu of %zu (%s) not bit-exact", p, count, is_float ? "float32" : "uint16");
            sc_image_free(&back);
        }
        /* The tags a viewer relies on. */
        TIFF *tif = TIFFOpen(path, "r");
        CHECK(tif != NULL, "libtiff cannot open our output");
        if (tif) {
            for (size_t p = 0; p < count; p++) {
                TIFFSetDirectory(tif, (tdir_t)p);
                uint16_t comp = 0, pred = 0, pg = 0, total = 0;
                uint32_t subfile = 99;
                const char *software = NULL;
                TIFFGetField(tif, TIFFTAG_COMPRESSION, &comp);
                TIFFGetField(tif, TIFFTAG_PREDICTOR, &pred);
                TIFFGetField(tif, TIFFTAG_SOFTWARE, &software);
                TIFFGetFieldDefaulted(tif, TIFFTAG_SUBFILETYPE, &subfile);
                CHECK(comp == COMPRESSION_ADOBE_DEFLATE, "compression %u", comp);
                CHECK(pred == (is_float ? PREDICTOR_FLOATINGPOINT : PREDICTOR_HORIZONTAL), "predictor %u", pred);
                CHECK(software && strncmp(software, "spincam", 7) == 0, "software tag '%s'", software ? software : "");
                if (count > 1) {
                    CHECK(subfile == FILETYPE_PAGE, "subfile type %u", subfile);
                    CHECK(TIFFGetField(tif, TIFFTAG_PAGENUMBER, &pg, &total) && pg == p && total == count,
                          "page number %u/%u", pg, total);
                } else {
                    CHECK(subfile == 0, "single page subfile type %u", subfile);
                }
            }
            TIFFClose(tif);
        }
    }
    for (int p = 0; p < 3; p++)
        sc_image_free(&pages[p]);
}

static int dir_entries(const char *d)
{
    DIR *dp = opendir(d);
    int n = 0;
    for (struct dirent *e; dp && (e = readdir(dp));)
        n += e->d_name[0] != '.';
    if (dp)
        closedir(dp);
    return n;
}

static void write_refusals(void)
{
    sc_image img;
    sc_error err;
    CHECK(sc_image_alloc(&img, 4, 3, &err) == SC_OK, "%s", err.message);
    int before = dir_entries(dir);
    char path[256];
    snprintf(path, sizeof path, "%s/no/such/dir/out.tif", dir);
    CHECK(sc_image_write(path, &img, 1, SC_SAMPLE_UINT16, &err) == SC_ERR_IO, "write into a missing directory");
    CHECK_CONTAINS(err.message, path);
    img.data[2 * 4 + 3] = NAN;
    snprintf(path, sizeof path, "%s/nan.tif", dir);
    CHECK(sc_image_write(path, &img, 1, SC_SAMPLE_FLOAT32, &err) == SC_ERR_INVALID, "NaN written");
    CHECK_CONTAINS(err.message, "pixel (x=3, y=2) is not finite");
    CHECK(access(path, F_OK) != 0, "a refused write left %s", path);
    CHECK(dir_entries(dir) == before, "refused writes left files behind");
    sc_image_free(&img);
}

int main(void)
{
    snprintf(dir, sizeof dir, "%s", "test_image.XXXXXX");
    if (!mkdtemp(dir)) {
        perror("mkdtemp");
        return 1;
    }
    wider_types();
    dng_cfa();
    all_variants();
    multi_page_read();
    write_uint16_rounding();
    write_round_trip(SC_SAMPLE_UINT16);
    write_round_trip(SC_SAMPLE_FLOAT32);
    write_refusals();
    unlink(tmp_path("variant.tif"));
    unlink(tmp_path("pages.tif"));
    unlink(tmp_path("round.tif"));
    unlink(tmp_path("written.tif"));
    CHECK(rmdir(dir) == 0, "temporary directory %s not empty", dir);
    return test_report("test_image");
}
