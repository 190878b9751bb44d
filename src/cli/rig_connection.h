/* Shared parts of `spincam rig`: the connection options every subcommand takes (used by
 * the dispatcher cmd_rig.c and by the sweep, which includes nothing of the dispatcher). */
#ifndef SPINCAM_RIG_CONNECTION_H
#define SPINCAM_RIG_CONNECTION_H

#include <spincam/serial.h>

/* --port, --baud, --timeout as given on the command line. */
typedef struct rig_connection {
    const char *port;
    sc_serial_rig_options opt;
} rig_connection;

/* Handles --port/--baud/--timeout (c = 'p', 'b', 't'); returns 1 when consumed,
 * 0 when c is not one of them, -1 after a usage error was printed. */
int rig_connection_option(rig_connection *conn, const char *cmd, int c, const char *arg);
/* Opens the rig; prints the error (exit status 1) or returns SC_OK. */
sc_status rig_connect(const rig_connection *conn, const char *cmd, sc_serial_rig **rig, sc_serial_rig_info *info);
/* "mode square, 95808.383234 Hz (period 167 cycles = prescaler 1 x 167), duty 0.502994 ..." */
void rig_print_state(const sc_serial_rig_state *s);


#endif
