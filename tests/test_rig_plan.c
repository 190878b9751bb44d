/* The firmware's Timer1 plan against an exhaustive search over every prescaler and
 * period: the chosen period must be nearest in frequency, the high time nearest in duty. */
#include "rig_plan.h"
#include "testutil.h"

#include <gsl/gsl_rng.h>
#include <stdint.h>

static const unsigned prescalers[5] = {1, 8, 64, 256, 1024};

/* Smallest |F/(n k) - f| over all n and 2 <= k <= 65536. */
static double best_error(double f)
{
    double best = INFINITY;
    for (int i = 0; i < 5; i++) {
        double ideal = RIG_PLAN_F_CPU / (prescalers[i] * f);
        for (double k = floor(ideal) - 1; k <= ceil(ideal) + 1; k++) {
            if (k < 2 || k > 65536)
                continue;
            double e = fabs(RIG_PLAN_F_CPU / (prescalers[i] * k) - f);
            if (e < best)
                best = e;
        }
    }
    return best;
}

static void check_frequency(double f_hz, uint32_t duty_ppm)
{
    uint64_t f_uhz = (uint64_t)llround(f_hz * 1e6);
    rig_plan p;
    CHECK(rig_plan_make(f_uhz, duty_ppm, &p) == 0, "%.6f Hz refused", f_hz);
    double f = f_uhz * 1e-6;
    double made = RIG_PLAN_F_CPU / (double)rig_plan_period_cycles(&p);
    double best = best_error(f);
    /* nearest: no prescaler/period pair comes closer (1e-9 relative slack for rounding) */
    CHECK(fabs(made - f) <= best * (1 + 1e-9) + f * 1e-12, "%.6f Hz: made %.9f (n=%u k=%u), best error %.9g",
          f, made, p.prescaler, (unsigned)p.period_ticks, best);
    double want_high = duty_ppm * 1e-6 * p.period_ticks;
    CHECK(p.high_ticks >= 1 && p.high_ticks < p.period_ticks, "high ticks %u of %u", (unsigned)p.high_ticks,
          (unsigned)p.period_ticks);
    if (want_high >= 1 && want_high <= p.period_ticks - 1)
        CHECK(fabs(p.high_ticks - want_high) <= 0.5 + 1e-9, "%.6f Hz duty %u ppm: high %u of %u ticks", f,
              (unsigned)duty_ppm, (unsigned)p.high_ticks, (unsigned)p.period_ticks);
    CHECK(p.cs_bits >= 1 && p.cs_bits <= 5 && prescalers[p.cs_bits - 1] == p.prescaler, "cs bits %u for /%u",
          p.cs_bits, p.prescaler);
}

int main(void)
{
    rig_plan p;
    /* 96 kHz is not reachable: 16 MHz / 167 = 95808.383 Hz is nearest (166 gives 96385.5) */
    CHECK(rig_plan_make(96000000000ULL, 500000, &p) == 0, "96 kHz refused");
    CHECK(p.prescaler == 1 && p.period_ticks == 167 && p.high_ticks == 84, "96 kHz: /%u k=%u h=%u", p.prescaler,
          (unsigned)p.period_ticks, (unsigned)p.high_ticks);
    CHECK(rig_plan_achieved_uhz(&p) == 95808383234ULL, "96 kHz achieved %llu uHz",
          (unsigned long long)rig_plan_achieved_uhz(&p));
    CHECK(rig_plan_achieved_ppm(&p) == 502994, "96 kHz duty %u ppm", (unsigned)rig_plan_achieved_ppm(&p));
    /* 100 Hz needs the /8 prescaler: 8 * 20000 cycles exactly */
    CHECK(rig_plan_make(100000000ULL, 250000, &p) == 0, "100 Hz refused");
    CHECK(p.prescaler == 8 && p.period_ticks == 20000 && p.high_ticks == 5000, "100 Hz: /%u k=%u h=%u",
          p.prescaler, (unsigned)p.period_ticks, (unsigned)p.high_ticks);
    /* the ends of the range, and just outside */
    CHECK(rig_plan_make(RIG_PLAN_MAX_UHZ, 500000, &p) == 0 && p.period_ticks == 2 && p.high_ticks == 1,
          "8 MHz: k=%u", (unsigned)p.period_ticks);
    CHECK(rig_plan_make(RIG_PLAN_MIN_UHZ, 500000, &p) == 0 && p.prescaler == 1024 && p.period_ticks == 65536,
          "lowest: /%u k=%u", p.prescaler, (unsigned)p.period_ticks);
    CHECK(rig_plan_make(RIG_PLAN_MIN_UHZ - 1, 500000, &p) != 0, "below the range accepted");
    CHECK(rig_plan_make(RIG_PLAN_MAX_UHZ + 1, 500000, &p) != 0, "above the range accepted");
    CHECK(rig_plan_make(1000000000ULL, 0, &p) != 0, "duty 0 accepted");
    CHECK(rig_plan_make(1000000000ULL, 1000000, &p) != 0, "duty 1 accepted");
    /* the advertised lowest frequency is F / (1024 * 65536) rounded up to a uHz */
    CHECK_NEAR(RIG_PLAN_MIN_UHZ * 1e-6, RIG_PLAN_F_CPU / (1024.0 * 65536.0), 1e-6, "lowest frequency");

    const double fixed[] = {96000, 100, 1000, 0.238419, 0.3, 1.5, 31250.5, 244.140625, 61.03515625,
                            1234567.8, 8e6, 5.333333e6, 250000.000001};
    for (size_t i = 0; i < sizeof fixed / sizeof fixed[0]; i++)
        check_frequency(fixed[i], 500000);
    gsl_rng *rng = gsl_rng_alloc(gsl_rng_mt19937);
    gsl_rng_set(rng, 7);
    for (int i = 0; i < 2000; i++) {
        double f = 0.238419 * pow(8e6 / 0.238419, gsl_rng_uniform(rng));
        uint32_t duty = 1 + (uint32_t)gsl_rng_uniform_int(rng, 999998);
        check_frequency(f, duty);
    }
    gsl_rng_free(rng);
    return test_report("test_rig_plan");
}
