/* The rig's reply parser: every number range-checked as text before it is converted,
 * fractions refused where the firmware prints a counter. Expected values come from the
 * timer arithmetic (f = F_CPU / (PRESCALER (TOP + 1))), not from the parser. */
#include <spincam/serial.h>

#include "testutil.h"

static const unsigned long F_CPU = 16000000UL;

static sc_status parse(const char *line, sc_serial_rig_state *s, sc_error *err)
{
    memset(s, 0, sizeof *s);
    return sc_serial_rig_parse_state(line, F_CPU, s, err);
}

int main(void)
{
    sc_serial_rig_state s;
    sc_error err;
    /* 1 kHz at 50 %: 16 MHz / (1 * 16000) cycles, high for 8000. */
    const char *good = "OK MODE SQUARE FREQ 1000.000000 DUTY 0.500000 PRESCALER 1 TOP 15999 OCR 7999 "
                       "PERIOD 16000 HIGH 8000 BURST 0 EVERY 0 DONE 0";
    CHECK(parse(good, &s, &err) == SC_OK, "%s", err.message);
    CHECK_NEAR(s.freq_hz, 1000.0, 1e-9, "freq");
    CHECK_NEAR(s.duty, 0.5, 1e-12, "duty");
    CHECK(s.prescaler == 1 && s.top == 15999 && s.ocr == 7999, "counters %u %u %u", s.prescaler, s.top, s.ocr);

    static const struct { const char *line, *says; } bad[] = {
        /* (unsigned)1e300 was undefined behaviour */
        {"OK MODE SQUARE FREQ 1000 DUTY 0.5 PRESCALER 1e300 TOP 15999 OCR 7999 PERIOD 16000 HIGH 8000",
         "PRESCALER '1e300' is not a whole number in [0, 1024]"},
        /* a fraction used to be truncated to 15999 and pass */
        {"OK MODE SQUARE FREQ 1000 DUTY 0.5 PRESCALER 1 TOP 15999.5 OCR 7999 PERIOD 16000 HIGH 8000",
         "TOP '15999.5'"},
        {"OK MODE SQUARE FREQ 1000 DUTY 0.5 PRESCALER 1 TOP 15999 OCR 7999 PERIOD 16000 HIGH 8000.9",
         "HIGH '8000.9'"},
        {"OK MODE SQUARE FREQ 1000 DUTY 0.5 PRESCALER 1 TOP 65536 OCR 7999 PERIOD 16000 HIGH 8000",
         "TOP '65536' is not a whole number in [0, 65535]"},
        {"OK MODE SQUARE FREQ 1000 DUTY 0.5 PRESCALER -1 TOP 15999 OCR 7999 PERIOD 16000 HIGH 8000",
         "PRESCALER '-1'"},
        {"OK MODE SQUARE FREQ 1000 DUTY 0.5 PRESCALER 1 TOP 15999 OCR 7999 PERIOD 99999999999999999999999 HIGH 8000",
         "PERIOD '99999999999999999999999'"},
        {"OK MODE SQUARE FREQ 1e300 DUTY 0.5 PRESCALER 1 TOP 15999 OCR 7999 PERIOD 16000 HIGH 8000",
         "FREQ '1e300' is not a number in [0, 1e9]"},
        {"OK MODE SQUARE FREQ 1000 DUTY 2 PRESCALER 1 TOP 15999 OCR 7999 PERIOD 16000 HIGH 8000",
         "DUTY '2'"},
        {"OK MODE SQUARE FREQ nan DUTY 0.5 PRESCALER 1 TOP 15999 OCR 7999 PERIOD 16000 HIGH 8000",
         "FREQ 'nan'"},
        {"OK MODE SQUARE FREQ 1000 DUTY 0.5 PRESCALER 1 TOP 15999 OCR 7999 PERIOD 16000 HIGH 8000 BURST 1.5",
         "BURST '1.5'"},
    };
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        err.message[0] = '\0';
        CHECK(parse(bad[i].line, &s, &err) == SC_ERR_FORMAT, "accepted '%s'", bad[i].line);
        CHECK_CONTAINS(err.message, bad[i].says);
    }

    sc_serial_rig_info info;
    CHECK(sc_serial_rig_parse_banner("SPINCAM-RIG 2 atmega328p 16000000", &info, &err) == SC_OK, "%s", err.message);
    CHECK(info.f_cpu_hz == 16000000UL && info.protocol == 2 && strcmp(info.mcu, "atmega328p") == 0, "banner fields");
    static const char *const bad_banners[] = {
        "SPINCAM-RIG 1 atmega328p 1.6e7", "SPINCAM-RIG 1 atmega328p 16000000.5",
        "SPINCAM-RIG 99999999999999999999 atmega328p 16000000", "SPINCAM-RIG 1 atmega328p -16000000",
        "SPINCAM-RIG 1 atmega328p 16000000 extra", "SPINCAM-RIG 1"};
    for (size_t i = 0; i < sizeof bad_banners / sizeof bad_banners[0]; i++)
        CHECK(sc_serial_rig_parse_banner(bad_banners[i], &info, &err) != SC_OK, "accepted '%s'", bad_banners[i]);
    return test_report("test_rig_reply");
}
