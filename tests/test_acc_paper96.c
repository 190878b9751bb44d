/* Issue 4 item 6 and issue 5 item 4 on the paper's rig: the 96 kHz 50 % square of
 * fixtures/scenes/paper-96khz.json (16 mm lens, 15000 rpm, 2056x1542 12-bit sensor with
 * shot and read noise, continuous time) through the whole library pipeline: fundamental
 * within 0.1 %, duty within 3 points, percent flicker within 2 points, flicker index
 * within 0.02 of the truth. */
#include "testutil.h"
#include "acc1d.h"

int main(void)
{
    acc_run *run = acc_prepare("fixtures/scenes/paper-96khz.json", 1);
    if (run) {
        const acc_facts *f = acc_sim_facts(run);
        CHECK(f->width == 2056 && f->height == 1542, "paper sensor 2056x1542, got %zux%zu", f->width, f->height);
        CHECK(f->continuous, "continuous time model");
        CHECK(f->bit_depth == 12 && f->shot_noise && f->read_noise, "12-bit sensor with shot and read noise");
        acc_result res;
        acc_recover(run, 0, NULL, &res);
        int pass = acc_check_case(run, &res, 1);
        acc_table_line(run, &res, "96 kHz 50 % square, paper rig", NULL);
        if (!pass || acc_verbose())
            acc_diagnose(run, &res, pass ? NULL : "a check failed");
        acc_result_free(&res);
    }
    acc_sim_free(run);
    return test_report("test_acc_paper96");
}
