/* One step of `spincam rig sweep` (cmd_rig_sweep.c): set the LED and check the rig's
 * answers, get the frame (capture command, watched directory, trigger), check the LED
 * is still set, analyse the frame; retried, or recorded as failed with the reason. */
#ifndef SPINCAM_CMD_RIG_SWEEP_STEP_H
#define SPINCAM_CMD_RIG_SWEEP_STEP_H

#include "rig_connection.h"

#include <signal.h>
#include <spincam/rigsweep.h>

#define MAX_STEPS 1000

typedef struct sweep_opts {
    rig_connection conn;
    double freqs[MAX_STEPS];
    size_t nfreqs;
    double duty;
    const char *capture, *watch, *csv, *json, *plot, *frames, *flicker;
    const char *psf, *calib, *exposure, *rpm, *direction;
    const char *start_angle; /* NULL: flicker finds it from the lit arc */
    double tolerance, settle_s, step_timeout_s;
    double source_x, source_y; /* --source: the LED's position in the frame (NaN: unknown) */
    double clock_hz;           /* --clock-hz: the board's measured clock (NaN: its banner's) */
    int resume, force, trigger, release_port, trigger_delay_given;
    double trigger_delay_s, trigger_width_s; /* width NaN: the LED's high time */
    long retries;                            /* extra tries of a step */
    const char *max_memory;                  /* --max-memory as given: passed to flicker */
    size_t max_memory_bytes;                 /* and the bound of the CSV read for --resume */
} sweep_opts;

/* The first of SIGINT, SIGTERM, SIGHUP the sweep received (0: none); every wait of a
 * step ends soon after it is set. */
extern volatile sig_atomic_t rig_sweep_signal;

typedef struct sweep_rig {
    sc_serial_rig *rig; /* NULL while released (--release-port) */
    double f_cpu;       /* the clock the firmware plans with (its banner) */
    double clock_hz;    /* the board's real clock */
    int released;       /* the port was closed and opened again during this step */
} sweep_rig;

/* How a step's rig exchange ended. */
enum { RIG_OK = 0, RIG_RESET = 1, RIG_FAILED = -1, RIG_LOST = -2 };

typedef struct sweep_ctx {
    const sweep_opts *o;
    sweep_rig *r;
    sc_rigsweep *sweep;
    const char *self, *frames, *json_tmp;
} sweep_ctx;

/* Opens the rig and takes its clock (the banner's, or --clock-hz). 0 or -1 (err). */
int rig_open(const sweep_opts *o, sweep_rig *r, sc_error *err);
/* One step, tried up to 1 + --retries times: RIG_OK (rec measured, or failed with a
 * reason), RIG_LOST (the port is gone: rec failed), or -3 (interrupted: rec unusable). */
int run_step(sweep_ctx *c, sc_rigsweep_record *rec);

#endif
