/* Fixed texts of the LED rig line protocol, shared by the firmware and the host
 * (spincam-rig(1) documents the protocol). */
#ifndef SPINCAM_RIG_PROTOCOL_H
#define SPINCAM_RIG_PROTOCOL_H

/* Identification line, also sent once at every reset: name, protocol version, MCU,
 * CPU clock in Hz. Protocol 2 added reply tags ("#n"), CR / CRLF line ends, the
 * receive-overflow error and TRIGGER <periods>. */
#define RIG_BANNER_PREFIX "SPINCAM-RIG"
#define RIG_PROTOCOL_VERSION 2
#define RIG_BANNER "SPINCAM-RIG 2 atmega328p 16000000"

/* A command may end in a tag word "#n" (n: 1 to 5 digits); its reply line then ends
 * in the same " #n", so a host can tell the reply to this command from a late reply
 * to an earlier one. Lines the firmware cannot read (unreadable bytes, too long,
 * bytes lost to a receive overflow) are answered untagged. */
#define RIG_TAG_DIGITS_MAX 5

#define RIG_ERR_OVERFLOW "receive overflow: bytes were lost (send one command, then wait for its reply)"
#define RIG_ERR_TRIGGER_PERIODS "TRIGGER [periods 1..255]"
/* A trigger pulse longer than one period is held by the overflow interrupt, which must
 * run before the LED's high time ends. */
#define RIG_TRIGGER_MIN_HIGH_CYCLES 100UL
#define RIG_ERR_TRIGGER_LONG "TRIGGER <periods> needs an LED high time of at least 100 CPU cycles"

#define RIG_ERR_FREQ_RANGE "frequency out of range: 0.238419..8000000 Hz"
#define RIG_ERR_DUTY_RANGE "duty out of range: 0 < duty < 1 (MODE ON / MODE OFF for steady light)"
#define RIG_ERR_BURST_OFF "burst needs an off time of at least 200 CPU cycles per period"

/* The compare-match interrupt that gates bursts must finish within the off time. */
#define RIG_BURST_MIN_OFF_CYCLES 200UL

/* State after reset: LED off, 1 kHz at 50 % prepared. */
#define RIG_DEFAULT_UHZ 1000000000ULL
#define RIG_DEFAULT_PPM 500000UL

#endif
