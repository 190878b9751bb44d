/* The unit parser on arbitrary text, every kind and sign rule: a finite value that
 * obeys the sign rule, or an error with a message. */
#include <spincam/units.h>

#include <math.h>

#include "fuzz.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    char *text = fuzz_string(data, size, 256);
    for (int kind = SC_UNIT_TIME; kind <= SC_UNIT_NONE; kind++)
        for (int sign = SC_ANY_SIGN; sign <= SC_NONNEGATIVE; sign++) {
            double v = NAN;
            sc_error err;
            err.message[0] = '\0';
            if (sc_units_parse(text, (sc_unit_kind)kind, (sc_sign_rule)sign, "--fuzz", &v, &err) == SC_OK) {
                if (!isfinite(v) || (sign == SC_POSITIVE && !(v > 0)) || (sign == SC_NONNEGATIVE && !(v >= 0)))
                    abort();
            } else if (!err.message[0]) {
                abort();
            }
        }
    free(text);
    return 0;
}
