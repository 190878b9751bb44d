#include <spincam/units.h>

#include <ctype.h>
#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

typedef struct unit_entry {
    const char *suffix;
    double factor;
} unit_entry;

static const unit_entry time_units[] = {
    {"s", 1.0}, {"ms", 1e-3}, {"us", 1e-6}, {"\xc2\xb5s", 1e-6}, {"ns", 1e-9}, {"min", 60.0}, {NULL, 0}};
static const unit_entry freq_units[] = {
    {"Hz", 1.0}, {"hz", 1.0}, {"HZ", 1.0}, {"kHz", 1e3}, {"khz", 1e3}, {"MHz", 1e6}, {NULL, 0}};
static const unit_entry angle_units[] = {
    {"deg", 1.0}, {"rad", 57.29577951308232}, {"turn", 360.0}, {NULL, 0}};
/* Speeds come back in rpm. */
static const unit_entry speed_units[] = {
    {"rpm", 1.0}, {"RPM", 1.0}, {"rps", 60.0}, {"Hz", 60.0}, {"hz", 60.0}, {"deg/s", 1.0 / 6.0}, {NULL, 0}};
static const unit_entry length_units[] = {
    {"m", 1.0}, {"mm", 1e-3}, {"um", 1e-6}, {"\xc2\xb5m", 1e-6}, {"nm", 1e-9}, {NULL, 0}};
static const unit_entry no_units[] = {{NULL, 0}};

static const unit_entry *table_for(sc_unit_kind kind)
{
    switch (kind) {
    case SC_UNIT_TIME: return time_units;
    case SC_UNIT_FREQUENCY: return freq_units;
    case SC_UNIT_ANGLE: return angle_units;
    case SC_UNIT_SPEED: return speed_units;
    case SC_UNIT_LENGTH: return length_units;
    case SC_UNIT_NONE: break;
    }
    return no_units;
}

const char *sc_units_names(sc_unit_kind kind)
{
    switch (kind) {
    case SC_UNIT_TIME: return "s, ms, us, ns, min";
    case SC_UNIT_FREQUENCY: return "Hz, kHz, MHz";
    case SC_UNIT_ANGLE: return "deg, rad, turn";
    case SC_UNIT_SPEED: return "rpm, rps, Hz, deg/s";
    case SC_UNIT_LENGTH: return "m, mm, um, nm";
    case SC_UNIT_NONE: break;
    }
    return "none";
}

sc_status sc_units_parse(const char *text, sc_unit_kind kind, sc_sign_rule sign,
                         const char *what, double *value, sc_error *err)
{
    if (!text || !*text)
        return sc_error_set(err, SC_ERR_INVALID, "%s: empty value", what);
    const char *p = text;
    while (isspace((unsigned char)*p))
        p++;
    /* strtod would also take "nan", "inf" and hex floats: allow only decimal numbers. */
    const char *q = (*p == '-' || *p == '+') ? p + 1 : p;
    if (!(isdigit((unsigned char)*q) || (*q == '.' && isdigit((unsigned char)q[1]))) ||
        (q[0] == '0' && (q[1] == 'x' || q[1] == 'X')))
        return sc_error_set(err, SC_ERR_INVALID, "%s: '%s' is not a number", what, text);
    char *end = NULL;
    errno = 0;
    double v = strtod(p, &end);
    if (end == p)
        return sc_error_set(err, SC_ERR_INVALID, "%s: '%s' is not a number", what, text);
    if (errno == ERANGE || !isfinite(v))
        return sc_error_set(err, SC_ERR_INVALID, "%s: '%s' is out of range", what, text);
    while (isspace((unsigned char)*end))
        end++;
    double factor = 1.0;
    if (*end) {
        const unit_entry *t = table_for(kind);
        size_t len = strlen(end);
        while (len > 0 && isspace((unsigned char)end[len - 1]))
            len--;
        int found = 0;
        for (; t->suffix; t++)
            if (strlen(t->suffix) == len && strncmp(t->suffix, end, len) == 0) {
                factor = t->factor;
                found = 1;
                break;
            }
        if (!found) {
            if (kind == SC_UNIT_NONE)
                return sc_error_set(err, SC_ERR_INVALID, "%s: '%s' is not a plain number", what, text);
            return sc_error_set(err, SC_ERR_INVALID, "%s: '%s': unknown unit '%.*s' (expected %s)",
                                what, text, (int)len, end, sc_units_names(kind));
        }
    }
    v *= factor;
    if (!isfinite(v))
        return sc_error_set(err, SC_ERR_INVALID, "%s: '%s' is out of range", what, text);
    if (sign == SC_POSITIVE && !(v > 0))
        return sc_error_set(err, SC_ERR_INVALID, "%s: '%s': must be greater than zero", what, text);
    if (sign == SC_NONNEGATIVE && v < 0)
        return sc_error_set(err, SC_ERR_INVALID, "%s: '%s': must not be negative", what, text);
    *value = v;
    return SC_OK;
}
