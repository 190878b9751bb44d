/* The serial connection options every `spincam rig` subcommand takes, opening the rig,
 * and printing its state. */
#include "cli.h"
#include "rig_connection.h"

#include <stdio.h>

int rig_connection_option(rig_connection *conn, const char *cmd, int c, const char *arg)
{
    long v;
    double t;
    switch (c) {
    case 'p':
        conn->port = arg;
        return 1;
    case 'b':
        if (cli_integer(cmd, "--baud", arg, 50, 4000000, &v))
            return -1;
        conn->opt.baud = (int)v;
        return 1;
    case 't':
        if (cli_quantity(cmd, "--timeout", arg, SC_UNIT_TIME, SC_POSITIVE, &t))
            return -1;
        if (t < 0.01 || t > 600) {
            cli_usage_error(cmd, "--timeout: '%s': expected 10ms to 600s", arg);
            return -1;
        }
        conn->opt.timeout_ms = (unsigned)(t * 1000 + 0.5);
        return 1;
    case 'W':
        /* the boot wait is the board's, not the line's: independent of --timeout */
        if (cli_quantity(cmd, "--boot-wait", arg, SC_UNIT_TIME, SC_POSITIVE, &t))
            return -1;
        if (t < 0.01 || t > 600) {
            cli_usage_error(cmd, "--boot-wait: '%s': expected 10ms to 600s", arg);
            return -1;
        }
        conn->opt.boot_ms = (unsigned)(t * 1000 + 0.5);
        return 1;
    default:
        return 0;
    }
}

sc_status rig_connect(const rig_connection *conn, const char *cmd, sc_serial_rig **rig, sc_serial_rig_info *info)
{
    sc_error err;
    sc_status st = sc_serial_rig_open(conn->port, &conn->opt, rig, info, &err);
    if (st != SC_OK)
        cli_data_error(cmd, &err);
    return st;
}

void rig_print_state(const sc_serial_rig_state *s)
{
    printf("mode: %s\n", sc_serial_rig_mode_name(s->mode));
    printf("frequency: %.6f Hz (period %lu cycles = prescaler %u x %u ticks)\n", s->freq_hz, s->period_cycles,
           s->prescaler, s->top + 1);
    printf("duty: %.6f (high %lu of %lu cycles)\n", s->duty, s->high_cycles, s->period_cycles);
    if (s->mode == SC_SERIAL_RIG_BURST) {
        if (s->burst_every)
            printf("burst: %u pulses every %u periods (%.6f Hz)%s\n", s->burst_count, s->burst_every,
                   s->freq_hz / s->burst_every, "");
        else
            printf("burst: %u pulses, once%s\n", s->burst_count, s->burst_done ? " (done)" : "");
    }
}
