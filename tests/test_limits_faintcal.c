/* Issue 12 point 6 with point 1: the stated limit must still hold when the kernel is the
 * lobes' model (psf_smooth.c). test_limits_sim's checks (a full-depth sine at 0.9 x the
 * stated limit within 10 % of its depth and 5 points of percent flicker, one at 1.2 x
 * flagged; tv and wiener) on the white40k_cw rig with a calibration whose lobes stand ~10
 * sigma (tests/scenes/acc-faintcal5.json). With the raw crop as kernel this scene failed 6
 * of them (depth 0.62 for tv, 0.46 for wiener at 0.9 x their limits). */
#define LIMITS_SCENE "tests/scenes/acc-faintcal5.json"
#define LIMITS_READ_HZ 20e3
#define LIMITS_TEST "test_limits_faintcal"
#include "test_limits_sim.c"
