/* Test helpers: start the simulated board (tests/rig_sim) and read its edge log. */
#ifndef SPINCAM_TEST_RIG_BOARD_H
#define SPINCAM_TEST_RIG_BOARD_H

#include <sys/types.h>

typedef struct rig_board {
    pid_t pid;
    char dir[256];   /* private temporary directory */
    char link[300];  /* the pty the host opens */
    char edges[300]; /* the edge log */
    long blocks;     /* edge blocks requested so far */
} rig_board;

/* One logged pin edge: CPU cycle, pin (1 = LED, 2 = trigger), new level, whether the
 * CPU was asleep (then the cycle is exact). */
typedef struct rig_edge {
    unsigned long long cycle;
    int pin, level, sleeping;
} rig_edge;

/* Starts the board on the firmware ELF, logging `block` edges per block; 0 or -1. */
int rig_board_start(rig_board *b, const char *elf, long block);
void rig_board_stop(rig_board *b);
/* Resets the AVR (as a DTR pulse would). */
void rig_board_reset(const rig_board *b);
/* Starts a new edge block and waits (at most timeout_s) until it is complete; returns
 * the number of edges stored in out (at most max); *complete = 0 after a timeout. */
int rig_board_edges(rig_board *b, rig_edge *out, int max, double timeout_s, int *complete);

#endif
