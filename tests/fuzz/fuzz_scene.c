/* Scene files on arbitrary bytes: parsed, and rendered when the sensor is small (the
 * render is what a scene drives; large sensors are only parsed to keep runs fast). */
#include <spincam/scene.h>
#include <spincam/simulate.h>

#include "fuzz.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    const char *path = fuzz_file("s.json", data, size);
    sc_scene scene;
    sc_notes notes = {0};
    sc_error err;
    if (sc_scene_load(path, &scene, &notes, &err) == SC_OK) {
        if (scene.sensor.width * scene.sensor.height <= 64 * 64) {
            sc_simulate_options o;
            sc_simulate_options_init(&o);
            o.max_memory_bytes = (size_t)64 << 20;
            sc_image img;
            sc_render_info info;
            if (sc_simulate_frame(&scene, &o, &img, &info, NULL, &err) == SC_OK)
                sc_image_free(&img);
        }
        sc_scene_free(&scene);
    }
    sc_notes_free(&notes);
    return 0;
}
