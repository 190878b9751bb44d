/* Quantities with unit suffixes, as the CLI and scene files accept them.
 *
 * Values come back in the units spincam computes in: seconds, hertz, degrees,
 * revolutions per minute, metres. A plain number is taken in those units (so
 * "--rpm 15000" is 15000 rpm and "--exposure 0.00095" is 0.95 ms).
 *   time:   s, ms, us (also µs), ns, min          "0.95ms", "950us"
 *   freq:   Hz, kHz, MHz                           "96kHz"
 *   angle:  deg, rad, turn                          "90deg", "1.5708rad"
 *   speed:  rpm, rps, Hz (revolutions/s), deg/s     "15000rpm", "90000deg/s"
 *   length: m, mm, um, nm                           "3.45um", "16mm"
 * Suffixes are case-sensitive except that "hz"/"HZ" and "RPM" are accepted;
 * whitespace between number and unit is allowed. */
#ifndef SPINCAM_UNITS_H
#define SPINCAM_UNITS_H
#include <spincam/export.h>

#include <spincam/error.h>

#ifdef __cplusplus
extern "C" {
#endif

typedef enum sc_unit_kind {
    SC_UNIT_TIME,
    SC_UNIT_FREQUENCY,
    SC_UNIT_ANGLE,
    SC_UNIT_SPEED,
    SC_UNIT_LENGTH,
    SC_UNIT_NONE /* a plain number, no suffix allowed */
} sc_unit_kind;

typedef enum sc_sign_rule {
    SC_ANY_SIGN = 0,
    SC_POSITIVE,    /* > 0 */
    SC_NONNEGATIVE  /* >= 0 */
} sc_sign_rule;

/* Parses text as a finite quantity of the given kind. `what` names it in messages
 * ("--exposure"); the message reads e.g. "--exposure: '12parsecs': unknown unit 'parsecs'
 * (expected s, ms, us, ns)". */
SC_API sc_status sc_units_parse(const char *text, sc_unit_kind kind, sc_sign_rule sign,
                         const char *what, double *value, sc_error *err);
/* The unit names accepted for a kind, for help texts ("s, ms, us, ns, min"). */
SC_API const char *sc_units_names(sc_unit_kind kind);

#ifdef __cplusplus
}
#endif
#endif
