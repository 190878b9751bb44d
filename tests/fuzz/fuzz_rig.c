/* The rig's reply parsers on arbitrary lines (what a wrong device, a wrong baud rate
 * or a hostile firmware could send): a consistent state or an error. */
#include <spincam/serial.h>

#include <math.h>

#include "fuzz.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    char *line = fuzz_string(data, size, SC_SERIAL_RIG_LINE_MAX - 1);
    sc_error err;
    sc_serial_rig_info info;
    sc_serial_rig_parse_banner(line, &info, &err);
    sc_serial_rig_state s;
    if (sc_serial_rig_parse_state(line, 16000000UL, &s, &err) == SC_OK) {
        if (!(s.freq_hz > 0) || !isfinite(s.freq_hz) || !(s.duty >= 0 && s.duty < 1) || s.prescaler == 0)
            abort();
    }
    free(line);
    return 0;
}
