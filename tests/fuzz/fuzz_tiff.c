/* The TIFF reader on arbitrary bytes: every page, each channel choice, with limits low
 * enough that a header may not make it allocate more than 64 MiB. */
#include <spincam/image.h>

#include "fuzz.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    const char *path = fuzz_file("in.tif", data, size);
    sc_image_read_options o;
    sc_image_read_options_init(&o);
    o.max_pixels = (size_t)1 << 22;
    o.max_bytes = (size_t)64 << 20;
    o.channel = size ? (sc_channel)((int)(data[size - 1] % 4) - 1) : SC_CHANNEL_LUMINANCE;
    sc_error err;
    size_t pages = 0;
    if (sc_image_count_pages(path, &pages, &err) != SC_OK)
        return 0;
    for (size_t p = 0; p < pages && p < 4; p++) {
        sc_image img;
        if (sc_image_read(path, &o, p, &img, &err) == SC_OK)
            sc_image_free(&img);
    }
    sc_image *all = NULL;
    size_t count = 0;
    if (sc_image_read_all(path, &o, &all, &count, &err) == SC_OK) {
        for (size_t i = 0; i < count; i++)
            sc_image_free(&all[i]);
        free(all);
    }
    return 0;
}
