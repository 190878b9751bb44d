/* Timer1 plan of the LED rig firmware: which prescaler and TOP make a requested
 * frequency and duty on an ATmega328P, in integer arithmetic only (the AVR has no
 * double, and the host tests must reproduce the firmware's choice exactly).
 *
 * Timer1 runs in fast-PWM mode 14 (TOP = ICR1, output OC1A set at BOTTOM, cleared on
 * compare match): one LED period lasts prescaler * period_ticks CPU cycles, of which
 * prescaler * high_ticks are high, with ICR1 = period_ticks - 1, OCR1A = high_ticks - 1.
 * Frequencies travel as unsigned micro-hertz (uHz), duties as parts per million (ppm). */
#ifndef SPINCAM_RIG_PLAN_H
#define SPINCAM_RIG_PLAN_H

#include <stdint.h>

#define RIG_PLAN_F_CPU 16000000UL   /* Arduino Uno crystal, Hz */
#define RIG_PLAN_MAX_TICKS 65536UL  /* 16-bit TOP + 1 */
#define RIG_PLAN_MIN_TICKS 2UL      /* one high tick and one low tick */
/* Range of frequencies the timer can make, uHz: F_CPU / (1024 * 65536) rounded up, F_CPU / 2. */
#define RIG_PLAN_MIN_UHZ 238419ULL
#define RIG_PLAN_MAX_UHZ 8000000000000ULL

typedef struct rig_plan {
    uint16_t prescaler;    /* CPU cycles per timer tick: 1, 8, 64, 256 or 1024 */
    uint8_t cs_bits;       /* TCCR1B clock-select value of that prescaler (1..5) */
    uint32_t period_ticks; /* timer ticks per LED period, 2..65536 (TOP + 1) */
    uint32_t high_ticks;   /* ticks the LED is on per period, 1..period_ticks-1 */
} rig_plan;

/* Chooses the prescaler and period nearest in frequency to f_uhz (the smallest
 * prescaler that reaches it, which also gives the finest duty steps), then the high
 * time nearest to duty_ppm of the period. Returns 0, or -1 when f_uhz is outside
 * [RIG_PLAN_MIN_UHZ, RIG_PLAN_MAX_UHZ] or duty_ppm is not in (0, 1000000). */
int rig_plan_make(uint64_t f_uhz, uint32_t duty_ppm, rig_plan *out);
/* CPU cycles per LED period and high cycles per period. */
uint32_t rig_plan_period_cycles(const rig_plan *p);
uint32_t rig_plan_high_cycles(const rig_plan *p);
/* The frequency the plan makes, F_CPU / period_cycles in uHz, rounded to nearest. */
uint64_t rig_plan_achieved_uhz(const rig_plan *p);
/* The duty the plan makes, high_ticks / period_ticks in ppm, rounded to nearest. */
uint32_t rig_plan_achieved_ppm(const rig_plan *p);

#endif
