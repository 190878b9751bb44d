/* Units: every suffix the CLI documents, plain SI numbers, and refusals. */
#include <spincam/units.h>

#include "testutil.h"

static void ok(const char *text, sc_unit_kind kind, double want)
{
    double v = -1;
    sc_error err;
    sc_status st = sc_units_parse(text, kind, SC_POSITIVE, "--x", &v, &err);
    CHECK(st == SC_OK, "'%s' refused: %s", text, err.message);
    CHECK_NEAR(v, want, 1e-12 * fabs(want), text);
}

static void bad(const char *text, sc_unit_kind kind, sc_sign_rule sign, const char *msg)
{
    double v = 12345;
    sc_error err;
    sc_status st = sc_units_parse(text, kind, sign, "--x", &v, &err);
    CHECK(st == SC_ERR_INVALID, "'%s' accepted", text);
    CHECK(v == 12345, "'%s' changed the output on error", text);
    if (st != SC_OK) {
        CHECK_CONTAINS(err.message, "--x");
        CHECK_CONTAINS(err.message, msg);
    }
}

int main(void)
{
    ok("0.95ms", SC_UNIT_TIME, 0.95e-3);
    ok("950us", SC_UNIT_TIME, 950e-6);
    ok("950 us", SC_UNIT_TIME, 950e-6);
    ok("950\xc2\xb5s", SC_UNIT_TIME, 950e-6);
    ok("0.00095", SC_UNIT_TIME, 0.00095);
    ok("20ns", SC_UNIT_TIME, 20e-9);
    ok("1min", SC_UNIT_TIME, 60);
    ok("96kHz", SC_UNIT_FREQUENCY, 96000);
    ok("96000", SC_UNIT_FREQUENCY, 96000);
    ok("1.5MHz", SC_UNIT_FREQUENCY, 1.5e6);
    ok("120Hz", SC_UNIT_FREQUENCY, 120);
    ok("15000rpm", SC_UNIT_SPEED, 15000);
    ok("15000", SC_UNIT_SPEED, 15000);
    ok("250rps", SC_UNIT_SPEED, 15000);
    ok("250Hz", SC_UNIT_SPEED, 15000);
    ok("90000deg/s", SC_UNIT_SPEED, 15000);
    ok("90deg", SC_UNIT_ANGLE, 90);
    ok("90", SC_UNIT_ANGLE, 90);
    ok("0.25turn", SC_UNIT_ANGLE, 90);
    ok("3.141592653589793rad", SC_UNIT_ANGLE, 180);
    ok("3.45um", SC_UNIT_LENGTH, 3.45e-6);
    ok("16mm", SC_UNIT_LENGTH, 0.016);
    ok("1e3Hz", SC_UNIT_FREQUENCY, 1000);
    ok(".5s", SC_UNIT_TIME, 0.5);

    bad("", SC_UNIT_TIME, SC_POSITIVE, "empty");
    bad("fast", SC_UNIT_TIME, SC_POSITIVE, "not a number");
    bad("nan", SC_UNIT_TIME, SC_ANY_SIGN, "not a number");
    bad("inf", SC_UNIT_TIME, SC_ANY_SIGN, "not a number");
    bad("-inf", SC_UNIT_TIME, SC_ANY_SIGN, "not a number");
    bad("0x10", SC_UNIT_TIME, SC_ANY_SIGN, "not a number");
    bad("1e999", SC_UNIT_TIME, SC_ANY_SIGN, "out of range");
    bad("12parsecs", SC_UNIT_TIME, SC_POSITIVE, "unknown unit 'parsecs'");
    bad("96kHz", SC_UNIT_TIME, SC_POSITIVE, "expected s, ms");
    bad("0.95ms", SC_UNIT_FREQUENCY, SC_POSITIVE, "unknown unit");
    bad("-1ms", SC_UNIT_TIME, SC_POSITIVE, "greater than zero");
    bad("0", SC_UNIT_SPEED, SC_POSITIVE, "greater than zero");
    bad("0rpm", SC_UNIT_SPEED, SC_POSITIVE, "greater than zero");
    bad("-5deg", SC_UNIT_ANGLE, SC_NONNEGATIVE, "must not be negative");
    bad("5 deg", SC_UNIT_NONE, SC_ANY_SIGN, "not a plain number");
    bad("1.2.3", SC_UNIT_TIME, SC_POSITIVE, "unknown unit");

    double v = 0;
    CHECK(sc_units_parse("-90deg", SC_UNIT_ANGLE, SC_ANY_SIGN, "a", &v, NULL) == SC_OK && v == -90,
          "signed angle");
    CHECK(sc_units_parse("0", SC_UNIT_ANGLE, SC_NONNEGATIVE, "a", &v, NULL) == SC_OK && v == 0,
          "zero allowed when non-negative");
    return test_report("test_units");
}
