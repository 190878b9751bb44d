/* spincam LED rig firmware for an Arduino Uno (ATmega328P, 16 MHz).
 *
 * The LED on pin 9 (PB1/OC1A) is driven by Timer1 in fast-PWM mode 14, so its
 * frequency and duty come from the hardware, never from software timing. Pin 10
 * (PB2/OC1B) gives a camera trigger pulse that coincides with the first LED pulse of a
 * burst (or of the next period, on TRIGGER). A line protocol at 115200 baud, 8N1,
 * documented in spincam-rig(1): every command gets exactly one reply line, tagged
 * like the command (rig_protocol.h). */
#include <avr/interrupt.h>
#include <avr/io.h>
#include <avr/sleep.h>
#include <stdint.h>
#include <string.h>

#include "rig_plan.h"
#include "rig_protocol.h"

#define LINE_MAX 64
#define RX_RING 128 /* power of two */

/* Bytes from the UART receive interrupt to the main loop. */
static volatile uint8_t rx_ring[RX_RING];
static volatile uint8_t rx_head, rx_tail;
static volatile uint8_t rx_lost; /* a byte came while the ring was full */

/* The tag of the command being answered ("#12"), "" for an untagged one. */
static char reply_tag[RIG_TAG_DIGITS_MAX + 2];

enum mode { MODE_OFF, MODE_ON, MODE_SQUARE, MODE_BURST };

/* What the LED does now. Burst fields are shared with the compare-match interrupt. */
static uint8_t mode = MODE_OFF;
static rig_plan plan;
static uint32_t plan_duty_ppm;
static volatile uint16_t burst_count;    /* pulses per burst */
static volatile uint16_t burst_every;    /* periods per burst cycle, 0 = one burst only */
static volatile uint16_t burst_next;     /* index of the next period in its burst cycle */
static volatile uint8_t burst_done;      /* the single burst has been emitted */
static volatile uint8_t trigger_pending; /* TRIGGER: fire OC1B on the next period */
static volatile uint8_t trigger_left;    /* periods a long trigger pulse still lasts */

ISR(USART_RX_vect)
{
    uint8_t c = UDR0;
    uint8_t next = (uint8_t)((rx_head + 1) & (RX_RING - 1));
    if (next != rx_tail) {
        rx_ring[rx_head] = c;
        rx_head = next;
    } else {
        rx_lost = 1; /* answered with an error at the end of the line */
    }
}

/* End of the high phase of a period (OC1A has just been cleared): connect or
 * disconnect the outputs for the next period. A disconnected OC1A leaves the pin to
 * PORTB1 = 0, so no glitch; the next period starts at least RIG_BURST_MIN_OFF_CYCLES
 * later, which leaves this interrupt time to finish. */
ISR(TIMER1_COMPA_vect)
{
    uint8_t a = 0, b = 0;
    if (mode == MODE_BURST) {
        uint16_t n = burst_next;
        if (burst_every) {
            n = (uint16_t)(n + 1 == burst_every ? 0 : n + 1);
        } else if (n < burst_count) {
            n++;
        }
        burst_next = n;
        a = n < burst_count;
        b = n == 0;
        if (!burst_every && n >= burst_count) {
            burst_done = 1;
            TIMSK1 = 0;
        }
    } else {
        /* TRIGGER: OC1B is connected for the next period, so it rises at its BOTTOM
         * with the LED, exactly. A pulse of one period falls with the LED in hardware
         * (OCR1B = OCR1A) and is disconnected at the next compare match. A longer one
         * is taken over by the port at that BOTTOM (TIMER1_OVF_vect) and released here,
         * at the end of the LED's high time in its last period (late by this
         * interrupt's entry, some 30 cycles). */
        uint8_t keep = 0;
        a = 1;
        if (trigger_pending) {
            b = keep = 1;
            trigger_left = trigger_pending > 1 ? trigger_pending : 0;
            trigger_pending = 0;
            if (trigger_left) {
                TIFR1 = _BV(TOV1);
                TIMSK1 |= _BV(TOIE1);
            }
        } else if (trigger_left) {
            keep = 1;
            if (--trigger_left == 0) {
                PORTB &= (uint8_t)~_BV(PB2);
                keep = 0;
            }
        }
        if (!keep)
            TIMSK1 = 0;
    }
    TCCR1A = (uint8_t)((a ? _BV(COM1A1) : 0) | (b ? _BV(COM1B1) : 0) | _BV(WGM11));
    if (b)
        TIMSK1 |= _BV(OCIE1A); /* come back to disconnect OC1B after its pulse */
}

/* A long trigger pulse has just risen (BOTTOM of its first period): the port holds the
 * pin high, OC1B is disconnected so its compare match does not end the pulse. */
ISR(TIMER1_OVF_vect)
{
    PORTB |= _BV(PB2);
    TCCR1A = (uint8_t)(TCCR1A & ~(_BV(COM1B1) | _BV(COM1B0)));
    TIMSK1 &= (uint8_t)~_BV(TOIE1);
}

static void uart_init(void)
{
    /* 115200 baud: U2X, UBRR = 16 gives 117647 baud (+2.1 %), as the Arduino core does */
    UCSR0A = _BV(U2X0);
    UBRR0H = 0;
    UBRR0L = 16;
    UCSR0B = _BV(RXEN0) | _BV(TXEN0) | _BV(RXCIE0);
    UCSR0C = _BV(UCSZ01) | _BV(UCSZ00);
}

static void put_char(char c)
{
    while (!(UCSR0A & _BV(UDRE0)))
        ;
    UDR0 = (uint8_t)c;
}

static void put_str(const char *s)
{
    while (*s)
        put_char(*s++);
}

/* value / 10^decimals printed with exactly `decimals` digits after the point. */
static void put_fixed(uint64_t value, uint8_t decimals)
{
    char buf[24];
    uint8_t n = 0;
    do {
        buf[n++] = (char)('0' + value % 10);
        value /= 10;
        if (n == decimals)
            buf[n++] = '.';
    } while (value || n <= decimals + (decimals ? 1 : 0) - 1 || (decimals && n <= decimals + 1));
    while (n)
        put_char(buf[--n]);
}

static void put_uint(uint32_t v)
{
    put_fixed(v, 0);
}

/* Ends a reply line: the command's tag, if it had one, then CR LF. */
static void put_end(void)
{
    if (reply_tag[0]) {
        put_char(' ');
        put_str(reply_tag);
    }
    put_str("\r\n");
}

static void stop_timer(void)
{
    TCCR1B = 0;
    TIMSK1 = 0;
    TIFR1 = 0xff;
    TCCR1A = 0;
}

/* Starts Timer1 on the current plan; TCNT1 = TOP so the first tick is a BOTTOM that
 * sets OC1A: the first period starts one timer tick after this call. */
static void start_timer(uint8_t com)
{
    ICR1 = (uint16_t)(plan.period_ticks - 1);
    OCR1A = (uint16_t)(plan.high_ticks - 1);
    OCR1B = (uint16_t)(plan.high_ticks - 1);
    trigger_pending = trigger_left = 0;
    TCNT1 = (uint16_t)(plan.period_ticks - 1);
    TCCR1A = (uint8_t)(com | _BV(WGM11));
    TCCR1B = (uint8_t)(_BV(WGM13) | _BV(WGM12) | plan.cs_bits);
}

static void apply(void)
{
    uint8_t sreg = SREG;
    cli();
    stop_timer();
    PORTB &= (uint8_t)~(_BV(PB1) | _BV(PB2));
    switch (mode) {
    case MODE_OFF:
        break;
    case MODE_ON:
        PORTB |= _BV(PB1);
        break;
    case MODE_SQUARE:
        start_timer(_BV(COM1A1));
        break;
    case MODE_BURST:
        burst_next = 0;
        burst_done = 0;
        start_timer(_BV(COM1A1) | _BV(COM1B1));
        TIMSK1 = _BV(OCIE1A);
        break;
    }
    SREG = sreg;
}

static void put_state(void)
{
    static const char *const names[] = {"OFF", "ON", "SQUARE", "BURST"};
    put_str("OK MODE ");
    put_str(names[mode]);
    put_str(" FREQ ");
    put_fixed(rig_plan_achieved_uhz(&plan), 6);
    put_str(" DUTY ");
    put_fixed(rig_plan_achieved_ppm(&plan), 6);
    put_str(" PRESCALER ");
    put_uint(plan.prescaler);
    put_str(" TOP ");
    put_uint(plan.period_ticks - 1);
    put_str(" OCR ");
    put_uint(plan.high_ticks - 1);
    put_str(" PERIOD ");
    put_uint(rig_plan_period_cycles(&plan));
    put_str(" HIGH ");
    put_uint(rig_plan_high_cycles(&plan));
    put_str(" BURST ");
    put_uint(burst_count);
    put_str(" EVERY ");
    put_uint(burst_every);
    put_str(" DONE ");
    put_uint(burst_done);
    put_end();
}

static void put_err(const char *what)
{
    put_str("ERR ");
    put_str(what);
    put_end();
}

static void put_banner(void)
{
    put_str(RIG_BANNER);
    put_end();
}

static char upcase(char c)
{
    return (c >= 'a' && c <= 'z') ? (char)(c - 'a' + 'A') : c;
}

/* Next blank-separated word of *s, upper-cased in place; "" at the end. */
static char *next_word(char **s)
{
    char *p = *s;
    while (*p == ' ' || *p == '\t')
        p++;
    char *w = p;
    while (*p && *p != ' ' && *p != '\t') {
        *p = upcase(*p);
        p++;
    }
    if (*p)
        *p++ = 0;
    *s = p;
    return w;
}

/* A decimal number with up to `scale_digits` fraction digits (more are rounded off),
 * as an integer in units of 10^-scale_digits. Returns 0 or -1 (not a number, or more
 * than 8 integer digits). */
static int parse_fixed(const char *s, uint8_t scale_digits, uint64_t *out)
{
    uint64_t v = 0;
    uint8_t int_digits = 0, frac_digits = 0, any = 0, round_up = 0, seen_round = 0;
    while (*s >= '0' && *s <= '9') {
        if (++int_digits > 8)
            return -1;
        v = v * 10 + (uint8_t)(*s++ - '0');
        any = 1;
    }
    if (*s == '.') {
        s++;
        while (*s >= '0' && *s <= '9') {
            if (frac_digits < scale_digits) {
                v = v * 10 + (uint8_t)(*s - '0');
                frac_digits++;
            } else if (!seen_round) {
                round_up = *s >= '5';
                seen_round = 1;
            }
            s++;
            any = 1;
        }
    }
    if (!any || *s)
        return -1;
    while (frac_digits++ < scale_digits)
        v *= 10;
    *out = v + round_up;
    return 0;
}

static void cmd_set(char *args)
{
    uint64_t f_uhz = rig_plan_achieved_uhz(&plan);
    uint32_t duty = plan_duty_ppm;
    char *w;
    uint8_t any = 0;
    while (*(w = next_word(&args))) {
        char *v = next_word(&args);
        uint64_t x;
        if (strcmp(w, "FREQ") == 0) {
            if (parse_fixed(v, 6, &x) != 0) {
                put_err("FREQ needs a number of Hz");
                return;
            }
            if (x < RIG_PLAN_MIN_UHZ || x > RIG_PLAN_MAX_UHZ) {
                put_err(RIG_ERR_FREQ_RANGE);
                return;
            }
            f_uhz = x;
        } else if (strcmp(w, "DUTY") == 0) {
            if (parse_fixed(v, 6, &x) != 0 || x == 0 || x >= 1000000ULL) {
                put_err(RIG_ERR_DUTY_RANGE);
                return;
            }
            duty = (uint32_t)x;
        } else {
            put_err("SET takes FREQ <hz> and/or DUTY <fraction>");
            return;
        }
        any = 1;
    }
    if (!any) {
        put_err("SET takes FREQ <hz> and/or DUTY <fraction>");
        return;
    }
    rig_plan p;
    if (rig_plan_make(f_uhz, duty, &p) != 0) {
        put_err(RIG_ERR_FREQ_RANGE);
        return;
    }
    if (mode == MODE_BURST && rig_plan_period_cycles(&p) - rig_plan_high_cycles(&p) < RIG_BURST_MIN_OFF_CYCLES) {
        put_err(RIG_ERR_BURST_OFF);
        return;
    }
    plan = p;
    plan_duty_ppm = duty;
    apply();
    put_state();
}

static void cmd_mode(char *args)
{
    char *w = next_word(&args);
    uint8_t m;
    if (strcmp(w, "OFF") == 0) {
        m = MODE_OFF;
    } else if (strcmp(w, "ON") == 0) {
        m = MODE_ON;
    } else if (strcmp(w, "SQUARE") == 0) {
        m = MODE_SQUARE;
    } else if (strcmp(w, "BURST") == 0) {
        uint64_t count = 0, every = 0;
        char *c = next_word(&args);
        char *e = next_word(&args);
        if (parse_fixed(c, 0, &count) != 0 || count < 1 || count > 60000 ||
            (*e && (parse_fixed(e, 0, &every) != 0 || every > 60000 || (every && every <= count)))) {
            put_err("MODE BURST <count 1..60000> [<every: periods per burst, > count>]");
            return;
        }
        if (rig_plan_period_cycles(&plan) - rig_plan_high_cycles(&plan) < RIG_BURST_MIN_OFF_CYCLES) {
            put_err(RIG_ERR_BURST_OFF);
            return;
        }
        burst_count = (uint16_t)count;
        burst_every = (uint16_t)every;
        m = MODE_BURST;
    } else {
        put_err("MODE takes OFF, ON, SQUARE or BURST <count> [<every>]");
        return;
    }
    if (*next_word(&args)) {
        put_err("too many words after MODE");
        return;
    }
    mode = m;
    apply();
    put_state();
}

/* TRIGGER [periods]: one pulse on pin 10 rising with the next LED period, lasting
 * the LED's high time (1 period, the default) or until the LED's high time ends in
 * the last of `periods` periods. */
static void cmd_trigger(char *args)
{
    uint64_t periods = 1;
    char *w = next_word(&args);
    if ((*w && (parse_fixed(w, 0, &periods) != 0 || periods < 1 || periods > 255)) || *next_word(&args)) {
        put_err(RIG_ERR_TRIGGER_PERIODS);
        return;
    }
    if (mode != MODE_SQUARE) {
        put_err("TRIGGER needs MODE SQUARE (bursts trigger by themselves)");
        return;
    }
    if (periods > 1 && (rig_plan_high_cycles(&plan) < RIG_TRIGGER_MIN_HIGH_CYCLES ||
                        rig_plan_period_cycles(&plan) < 2 * RIG_TRIGGER_MIN_HIGH_CYCLES)) {
        put_err(RIG_ERR_TRIGGER_LONG);
        return;
    }
    if (trigger_pending || trigger_left) {
        put_err("TRIGGER: the previous pulse is not over");
        return;
    }
    uint8_t sreg = SREG;
    cli();
    trigger_pending = (uint8_t)periods;
    TIFR1 = _BV(OCF1A);
    TIMSK1 = _BV(OCIE1A);
    SREG = sreg;
    put_str("OK TRIGGER");
    put_end();
}

/* Takes a trailing tag word "#n" off line into reply_tag ("" when there is none). */
static void take_tag(char *line)
{
    reply_tag[0] = 0;
    char *end = line + strlen(line);
    while (end > line && (end[-1] == ' ' || end[-1] == '\t'))
        end--;
    char *w = end;
    while (w > line && w[-1] != ' ' && w[-1] != '\t')
        w--;
    uint8_t digits = (uint8_t)(end - w - 1);
    if (w[0] != '#' || digits < 1 || digits > RIG_TAG_DIGITS_MAX)
        return;
    for (char *p = w + 1; p < end; p++)
        if (*p < '0' || *p > '9')
            return;
    memcpy(reply_tag, w, (size_t)(end - w));
    reply_tag[end - w] = 0;
    *w = 0;
}

static void handle_line(char *line)
{
    take_tag(line);
    char *args = line;
    char *w = next_word(&args);
    if (!*w)
        return; /* blank lines are ignored, so a host may send "\n" to flush */
    if (strcmp(w, "ID") == 0 && !*next_word(&args))
        put_banner();
    else if (strcmp(w, "STATUS") == 0 && !*next_word(&args))
        put_state();
    else if (strcmp(w, "SET") == 0)
        cmd_set(args);
    else if (strcmp(w, "MODE") == 0)
        cmd_mode(args);
    else if (strcmp(w, "TRIGGER") == 0)
        cmd_trigger(args);
    else
        put_err("unknown command (ID, STATUS, SET, MODE, TRIGGER)");
}

static int rx_pop(uint8_t *c)
{
    uint8_t ok = 0;
    cli();
    if (rx_tail != rx_head) {
        *c = rx_ring[rx_tail];
        rx_tail = (uint8_t)((rx_tail + 1) & (RX_RING - 1));
        ok = 1;
    }
    sei();
    return ok;
}

int main(void)
{
    static char line[LINE_MAX + 1];
    uint8_t len = 0, overflow = 0, garbage = 0, after_cr = 0;
    DDRB |= _BV(DDB1) | _BV(DDB2);
    PORTB &= (uint8_t)~(_BV(PB1) | _BV(PB2));
    uart_init();
    rig_plan_make(RIG_DEFAULT_UHZ, RIG_DEFAULT_PPM, &plan);
    plan_duty_ppm = RIG_DEFAULT_PPM;
    set_sleep_mode(SLEEP_MODE_IDLE);
    sei();
    put_banner();
    for (;;) {
        uint8_t c;
        if (!rx_pop(&c)) {
            /* idle until the next interrupt; sleeping with interrupts enabled in the
             * same instruction pair leaves no window to miss a byte */
            cli();
            if (rx_tail == rx_head) {
                sleep_enable();
                sei();
                sleep_cpu();
                sleep_disable();
            }
            sei();
            continue;
        }
        /* a line ends at CR, LF or CR LF (the LF of a CR LF ends nothing) */
        uint8_t was_cr = after_cr;
        after_cr = c == '\r';
        if (c == '\r' || c == '\n') {
            if (c == '\n' && was_cr)
                continue;
            line[len] = 0;
            cli();
            uint8_t lost = rx_lost;
            rx_lost = 0;
            sei();
            reply_tag[0] = 0; /* a line that cannot be read is answered untagged */
            if (lost)
                put_err(RIG_ERR_OVERFLOW);
            else if (overflow)
                put_err("line too long");
            else if (garbage)
                put_err("unreadable bytes in command (wrong baud rate?)");
            else
                handle_line(line);
            len = overflow = garbage = 0;
        } else if (c < 0x20 || c > 0x7e) {
            garbage = 1;
        } else if (len < LINE_MAX) {
            line[len++] = (char)c;
        } else {
            overflow = 1;
        }
    }
}
