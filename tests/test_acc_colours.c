/* Issue 4 item 6: a white LED (lobes spread into rainbow streaks) next to a narrowband
 * green LED (compact lobes) in one frame of the paper's sensor (12-bit, shot and read
 * noise, continuous time); the calibration image holds both and each source must use the
 * calibration at its position. Fundamentals within 0.1 %, the square's duty within 3
 * points, percent flicker (the sine's depth) within 2 points. */
#include "testutil.h"
#include "acc1d.h"

int main(void)
{
    acc_run *run = acc_prepare("tests/scenes/acc-white-narrow.json", 21);
    if (run) {
        const sc_calibration *cal = acc_sim_calibration(run);
        /* both LEDs calibrated, each at its own position (spurious extra calibrations are
         * reported by the diagnosis, not judged here) */
        CHECK(cal->count >= 2, "the calibration image holds both LEDs: %zu calibrated", cal->count);
        for (size_t i = 0; i < acc_sim_facts(run)->source_count; i++) {
            acc_result res;
            acc_recover(run, i, NULL, &res);
            const sc_psf *p = sc_calibration_for(cal, res.x, res.y);
            int pass = p && hypot(p->x - res.truth.x, p->y - res.truth.y) < 2.0;
            CHECK(pass, "source %zu: the calibration used is not the one at its position", i);
            pass &= acc_check_case(run, &res, 0);
            acc_table_line(run, &res, i == 0 ? "white LED (rainbow lobes), 3 kHz square 40 %"
                                             : "green LED (narrowband) beside it, 4 kHz sine 50 %", NULL);
            if (!pass || acc_verbose())
                acc_diagnose(run, &res, pass ? NULL : "a check failed");
            acc_result_free(&res);
        }
    }
    acc_sim_free(run);
    return test_report("test_acc_colours");
}
