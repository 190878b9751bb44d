/* Issue 4 item 6: LEDs of different colours in one frame of the paper's sensor (12-bit,
 * shot and read noise, continuous time), the calibration image holding them all, each
 * source using the calibration at its position: a white LED (lobes spread into rainbow
 * streaks) next to a narrowband green LED (compact lobes), tests/scenes/acc-white-narrow.json;
 * and the red and green LEDs of fixtures/scenes/two-leds.json (with issue 5 item 4's
 * flicker index within 0.02). Fundamentals within 0.1 %, a square's duty within 3 points,
 * percent flicker (a sine's depth) within 2 points. */
#include "testutil.h"
#include "acc1d.h"

static void colours(const char *path, unsigned long seed, const char *const labels[], int with_index)
{
    acc_run *run = acc_prepare(path, seed);
    if (!run)
        return;
    const sc_calibration *cal = acc_sim_calibration(run);
    /* every LED calibrated, each at its own position (spurious extra calibrations are
     * reported by the diagnosis, not judged here) */
    CHECK(cal->count >= acc_sim_facts(run)->source_count, "%s: the calibration image holds every LED: %zu calibrated",
          acc_sim_facts(run)->name, cal->count);
    for (size_t i = 0; i < acc_sim_facts(run)->source_count; i++) {
        acc_result res;
        acc_recover(run, i, NULL, &res);
        const sc_psf *p = sc_calibration_for(cal, res.x, res.y);
        int pass = p && hypot(p->x - res.truth.x, p->y - res.truth.y) < 2.0;
        CHECK(pass, "%s source %zu: the calibration used is not the one at its position", acc_sim_facts(run)->name, i);
        pass &= acc_check_case(run, &res, with_index);
        acc_table_line(run, &res, labels[i], NULL);
        if (!pass || acc_verbose())
            acc_diagnose(run, &res, pass ? NULL : "a check failed");
        acc_result_free(&res);
    }
    acc_sim_free(run);
}

int main(void)
{
    static const char *const white_narrow[] = {"white LED (rainbow lobes), 3 kHz square 75 %",
                                               "green LED (narrowband) beside it, 4 kHz sine 50 %"};
    static const char *const two_leds[] = {"two LEDs: red, 10 kHz square 30 %", "two LEDs: green, 4 kHz sine 60 %"};
    colours("tests/scenes/acc-white-narrow.json", 21, white_narrow, 0);
    colours("fixtures/scenes/two-leds.json", 1, two_leds, 1);
    return test_report("test_acc_colours");
}
