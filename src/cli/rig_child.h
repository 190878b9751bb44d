/* The processes `spincam rig sweep` starts (the capture command, the flicker analysis):
 * each in its own process group under a small supervisor, so that a deadline, a
 * Ctrl-C or the sweep's own death (kill -9) ends everything the command started. */
#ifndef SPINCAM_RIG_CHILD_H
#define SPINCAM_RIG_CHILD_H

#include <signal.h>
#include <stddef.h>
#include <sys/types.h>

typedef struct rig_child {
    pid_t pid; /* the supervisor, leader of the command's process group */
} rig_child;

/* Called about every 10 ms while waiting, with the seconds since the start. */
typedef void (*rig_child_tick)(void *arg, double elapsed_s);

/* Runs argv (execv, no PATH search; its standard output goes to standard error) and
 * waits: its exit status (>= 0); -1 with why when
 * it could not run, was killed by a signal, or outlived timeout_s (its group is
 * killed); -2 when *stop became non-zero (its group got SIGTERM, then SIGKILL after
 * 2 s). tick may be NULL. */
int rig_child_run(char *const argv[], double timeout_s, const volatile sig_atomic_t *stop, rig_child_tick tick,
                  void *arg, char *why, size_t why_size);

#endif
