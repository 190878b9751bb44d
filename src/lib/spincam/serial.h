/* The Arduino LED rig over a serial port (libserialport), and the port itself.
 *
 * Two layers:
 *  - sc_serial_port: a serial port opened 8N1 without flow control, read and written
 *    in lines, every call with a deadline (nothing here ever blocks without one).
 *  - sc_serial_rig: the spincam-rig firmware on that port (protocol in spincam-rig(1)):
 *    identify, set frequency/duty, choose the mode, read the status back.
 *
 * Errors: SC_ERR_IO for a port that is missing, busy or silent (no reply before the
 * deadline); SC_ERR_FORMAT when the device answers something that is not the protocol
 * (garbage, typically a wrong baud rate); SC_ERR_INVALID when the device refuses a
 * command ("ERR ..."), with its reason in the message. Messages name the port.
 * Ownership: *_open allocates, *_close frees (NULL is fine); list results are freed
 * with sc_serial_port_list_free. */
#ifndef SPINCAM_SERIAL_H
#define SPINCAM_SERIAL_H
#include <spincam/export.h>

#include <stddef.h>
#include <spincam/error.h>

#ifdef __cplusplus
extern "C" {
#endif

/* ---- ports ---- */

typedef struct sc_serial_port sc_serial_port;

/* One port the system knows: its device path and a human description. */
typedef struct sc_serial_port_info {
    char *name;        /* "/dev/ttyACM0" */
    char *description; /* "Arduino Uno" or "" */
} sc_serial_port_info;

SC_API sc_status sc_serial_port_list(sc_serial_port_info **ports, size_t *count, sc_error *err);
SC_API void sc_serial_port_list_free(sc_serial_port_info *ports, size_t count);

/* Opens path at baud, 8N1, no flow control, and takes an exclusive advisory lock
 * (a second spincam on the same port gets "busy"). Pending input is discarded. */
SC_API sc_status sc_serial_port_open(const char *path, int baud, sc_serial_port **out, sc_error *err);
SC_API void sc_serial_port_close(sc_serial_port *port);
/* The path the port was opened with. */
SC_API const char *sc_serial_port_name(const sc_serial_port *port);
/* What carries the bytes: "libserialport", or "termios" for a pseudo-terminal that
 * libserialport 0.1.1 refuses (see spincam-rig(1), PSEUDO-TERMINALS). */
SC_API const char *sc_serial_port_driver(const sc_serial_port *port);
/* Writes line followed by "\n" within timeout_ms. */
SC_API sc_status sc_serial_port_write_line(sc_serial_port *port, const char *line, unsigned timeout_ms, sc_error *err);
/* Reads one line (without its "\r\n") into buf within timeout_ms. A line longer than
 * size - 1, or holding bytes that are not printable ASCII, is SC_ERR_FORMAT (the
 * rest of it is consumed). Silence until the deadline is SC_ERR_IO "no reply". */
SC_API sc_status sc_serial_port_read_line(sc_serial_port *port, char *buf, size_t size, unsigned timeout_ms,
                                   sc_error *err);
/* Drops input until the line has been quiet for quiet_ms (at most max_ms in all). */
SC_API void sc_serial_port_discard(sc_serial_port *port, unsigned quiet_ms, unsigned max_ms);
/* Non-zero once a read or write failed on the port itself (unplugged, hung up), as
 * opposed to a deadline passing in silence. */
SC_API int sc_serial_port_lost(const sc_serial_port *port);

/* ---- the LED rig ---- */

#define SC_SERIAL_RIG_BAUD 115200
#define SC_SERIAL_RIG_LINE_MAX 256
#define SC_SERIAL_RIG_BOOT_MS 2500

typedef struct sc_serial_rig sc_serial_rig;

/* How patient the host is. Zeros take the defaults. */
typedef struct sc_serial_rig_options {
    int baud;              /* default SC_SERIAL_RIG_BAUD */
    unsigned timeout_ms;   /* per reply, default 1000 */
    unsigned boot_ms;      /* wait for the board after opening, default SC_SERIAL_RIG_BOOT_MS
                              (an Uno resets when the port opens; its bootloader takes
                              ~1.6 s); independent of timeout_ms */
    unsigned attempts;     /* tries of a command whose reply timed out, came garbled or
                              was not readable by the board, default 3 */
} sc_serial_rig_options;

/* What the line did since the rig was opened (every command is tagged, so a late
 * reply is recognised and dropped, never taken for the answer to a later command). */
typedef struct sc_serial_rig_stats {
    unsigned long retries;  /* commands sent again after a resynchronisation */
    unsigned long timeouts; /* tries that got no reply in time */
    unsigned long garbled;  /* tries whose reply held unreadable bytes */
    unsigned long stale;    /* late replies to earlier commands, dropped */
    unsigned long noise;    /* other lines that answered nothing, dropped */
} sc_serial_rig_stats;

/* What the device said it is (its ID line). */
typedef struct sc_serial_rig_info {
    int protocol;             /* protocol version, 1 */
    char mcu[32];             /* "atmega328p" */
    unsigned long f_cpu_hz;   /* CPU clock the timer counts, 16000000 */
    char banner[SC_SERIAL_RIG_LINE_MAX];
} sc_serial_rig_info;

typedef enum sc_serial_rig_mode {
    SC_SERIAL_RIG_OFF = 0,
    SC_SERIAL_RIG_ON,
    SC_SERIAL_RIG_SQUARE,
    SC_SERIAL_RIG_BURST
} sc_serial_rig_mode;

/* The device's state as it reports it. The achieved waveform is exact integers of CPU
 * cycles: freq_hz = f_cpu / period_cycles, duty = high_cycles / period_cycles. */
typedef struct sc_serial_rig_state {
    sc_serial_rig_mode mode;
    double freq_hz;              /* achieved frequency, Hz (from period_cycles) */
    double duty;                 /* achieved duty, 0..1 (from high_cycles) */
    double reported_freq_hz;     /* the decimal the firmware printed (uHz resolution) */
    double reported_duty;        /* idem, ppm resolution */
    unsigned prescaler;          /* CPU cycles per timer tick */
    unsigned top;                /* ICR1: period_ticks - 1 */
    unsigned ocr;                /* OCR1A: high_ticks - 1 */
    unsigned long period_cycles; /* CPU cycles per LED period */
    unsigned long high_cycles;   /* CPU cycles the LED is on per period */
    unsigned burst_count;        /* pulses per burst (BURST mode) */
    unsigned burst_every;        /* periods per burst cycle, 0 = a single burst */
    int burst_done;              /* the single burst has been emitted */
} sc_serial_rig_state;

/* Opens the port, waits for the reset banner (or asks ID), and checks it is a
 * spincam rig of a protocol this build speaks. info may be NULL. */
SC_API sc_status sc_serial_rig_open(const char *path, const sc_serial_rig_options *opt, sc_serial_rig **out,
                             sc_serial_rig_info *info, sc_error *err);
SC_API void sc_serial_rig_close(sc_serial_rig *rig);
SC_API sc_status sc_serial_rig_identify(sc_serial_rig *rig, sc_serial_rig_info *info, sc_error *err);
/* SET FREQ/DUTY; pass a NaN to leave that one unchanged. */
SC_API sc_status sc_serial_rig_set(sc_serial_rig *rig, double freq_hz, double duty, sc_serial_rig_state *state,
                            sc_error *err);
/* MODE; count/every are used for SC_SERIAL_RIG_BURST only. */
SC_API sc_status sc_serial_rig_set_mode(sc_serial_rig *rig, sc_serial_rig_mode mode, unsigned count, unsigned every,
                             sc_serial_rig_state *state, sc_error *err);
SC_API sc_status sc_serial_rig_status(sc_serial_rig *rig, sc_serial_rig_state *state, sc_error *err);
/* One camera trigger pulse on pin 10 rising with the next LED period (SQUARE mode),
 * lasting the LED's high time (periods 0 or 1) or until the LED's high time ends in
 * the last of `periods` periods (at most 255). */
SC_API sc_status sc_serial_rig_trigger(sc_serial_rig *rig, unsigned periods, sc_error *err);
/* Sends one raw command line and returns its reply line (an "ERR" reply is SC_OK here). */
SC_API sc_status sc_serial_rig_command(sc_serial_rig *rig, const char *line, char *reply, size_t size, sc_error *err);
/* Non-zero once the device has reset since the rig was opened or since the last call
 * (its banner arrived unasked); the call clears the flag. */
SC_API int sc_serial_rig_reset_seen(sc_serial_rig *rig);
SC_API void sc_serial_rig_get_stats(const sc_serial_rig *rig, sc_serial_rig_stats *stats);
/* The CPU clock the rig's banner states (Hz). */
SC_API unsigned long sc_serial_rig_f_cpu(const sc_serial_rig *rig);
/* sc_serial_port_lost of the rig's port. */
SC_API int sc_serial_rig_lost(const sc_serial_rig *rig);
SC_API const char *sc_serial_rig_mode_name(sc_serial_rig_mode mode);
/* sc_serial_port_driver of the rig's port. */
SC_API const char *sc_serial_rig_driver(const sc_serial_rig *rig);

/* Parsers of the device's lines, for tests and fake devices. */
SC_API sc_status sc_serial_rig_parse_banner(const char *line, sc_serial_rig_info *info, sc_error *err);
SC_API sc_status sc_serial_rig_parse_state(const char *line, unsigned long f_cpu_hz, sc_serial_rig_state *state,
                                    sc_error *err);

#ifdef __cplusplus
}
#endif
#endif
