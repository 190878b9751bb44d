/* Integer Timer1 planning shared by the firmware and the host tests (see rig_plan.h). */
#include "rig_plan.h"

static const uint16_t prescalers[5] = {1, 8, 64, 256, 1024};

/* With F/(n k2) <= f <= F/(n k1), k2 = k1 + 1: the period k1 is nearer in frequency
 * when F/(n k1) - f <= f - F/(n k2), that is (times n k1 k2, in uHz) when
 * F*1e6 (k1 + k2) <= 2 f n k1 k2. Both products stay
 * below 2^64 for n*k2 <= 1024 * 65537 and f <= 8 MHz. */
static int lower_is_nearer(uint64_t f_uhz, uint32_t n, uint32_t k1)
{
    uint64_t k2 = (uint64_t)k1 + 1;
    uint64_t lhs = 2 * f_uhz * n * k1 * k2;
    uint64_t rhs = (uint64_t)RIG_PLAN_F_CPU * 1000000ULL * (k1 + k2);
    return rhs <= lhs;
}

int rig_plan_make(uint64_t f_uhz, uint32_t duty_ppm, rig_plan *out)
{
    if (f_uhz < RIG_PLAN_MIN_UHZ || f_uhz > RIG_PLAN_MAX_UHZ || duty_ppm == 0 || duty_ppm >= 1000000UL)
        return -1;
    const uint64_t f_cpu_uhz = (uint64_t)RIG_PLAN_F_CPU * 1000000ULL;
    for (uint8_t i = 0; i < 5; i++) {
        uint32_t n = prescalers[i];
        /* the ideal period F / (n f) lies in [k1, k1 + 1) ticks */
        uint64_t k1 = f_cpu_uhz / (f_uhz * n);
        if (k1 > RIG_PLAN_MAX_TICKS)
            continue; /* too slow for this prescaler */
        uint32_t k;
        if (k1 == RIG_PLAN_MAX_TICKS)
            k = RIG_PLAN_MAX_TICKS;
        else
            k = lower_is_nearer(f_uhz, n, (uint32_t)k1) ? (uint32_t)k1 : (uint32_t)k1 + 1;
        uint64_t h = ((uint64_t)duty_ppm * k + 500000ULL) / 1000000ULL;
        if (h < 1)
            h = 1;
        if (h > k - 1)
            h = k - 1;
        out->prescaler = (uint16_t)n;
        out->cs_bits = (uint8_t)(i + 1);
        out->period_ticks = k;
        out->high_ticks = (uint32_t)h;
        return 0;
    }
    return -1;
}

uint32_t rig_plan_period_cycles(const rig_plan *p)
{
    return (uint32_t)p->prescaler * p->period_ticks;
}

uint32_t rig_plan_high_cycles(const rig_plan *p)
{
    return (uint32_t)p->prescaler * p->high_ticks;
}

uint64_t rig_plan_achieved_uhz(const rig_plan *p)
{
    uint64_t c = rig_plan_period_cycles(p);
    return ((uint64_t)RIG_PLAN_F_CPU * 1000000ULL + c / 2) / c;
}

uint32_t rig_plan_achieved_ppm(const rig_plan *p)
{
    return (uint32_t)(((uint64_t)p->high_ticks * 1000000ULL + p->period_ticks / 2) / p->period_ticks);
}
