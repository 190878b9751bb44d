/* Test helpers around tests/rig_sim (see rig_board.h). */
#include "rig_board.h"

#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

static void nap_ms(long ms)
{
    struct timespec ts = {ms / 1000, (ms % 1000) * 1000000L};
    nanosleep(&ts, NULL);
}

int rig_board_start(rig_board *b, const char *elf, long block)
{
    memset(b, 0, sizeof b[0]);
    snprintf(b->dir, sizeof b->dir, "%s/spincam-rig.XXXXXX", getenv("TMPDIR") ? getenv("TMPDIR") : "/tmp");
    if (!mkdtemp(b->dir))
        return -1;
    snprintf(b->link, sizeof b->link, "%s/tty", b->dir);
    snprintf(b->edges, sizeof b->edges, "%s/edges", b->dir);
    const char *builddir = getenv("top_builddir") ? getenv("top_builddir") : ".";
    char sim[512], blk[32];
    snprintf(sim, sizeof sim, "%s/tests/rig_sim", builddir);
    snprintf(blk, sizeof blk, "%ld", block);
    b->pid = fork();
    if (b->pid < 0)
        return -1;
    if (b->pid == 0) {
        execl(sim, sim, elf, "--link", b->link, "--edges", b->edges, "--block", blk, (char *)NULL);
        _exit(127);
    }
    for (int i = 0; i < 500; i++) {
        struct stat st;
        if (lstat(b->link, &st) == 0)
            return 0;
        nap_ms(10);
    }
    rig_board_stop(b);
    return -1;
}

void rig_board_stop(rig_board *b)
{
    if (b->pid > 0) {
        kill(b->pid, SIGTERM);
        waitpid(b->pid, NULL, 0);
        b->pid = 0;
    }
    unlink(b->edges);
    unlink(b->link);
    rmdir(b->dir);
}

void rig_board_reset(const rig_board *b)
{
    kill(b->pid, SIGUSR1);
}

int rig_board_edges(rig_board *b, rig_edge *out, int max, double timeout_s, int *complete)
{
    long k = ++b->blocks;
    kill(b->pid, SIGUSR2);
    char done[32];
    snprintf(done, sizeof done, "X %ld", k);
    for (long waited = 0; waited < (long)(timeout_s * 1000); waited += 20) {
        FILE *f = fopen(b->edges, "r");
        int n = 0, done_seen = 0;
        char line[128];
        while (f && fgets(line, sizeof line, f)) {
            long blk;
            rig_edge e;
            if (strncmp(line, done, strlen(done)) == 0 && (line[strlen(done)] == '\n')) {
                done_seen = 1;
                break;
            }
            if (sscanf(line, "E %ld %llu %d %d %d", &blk, &e.cycle, &e.pin, &e.level, &e.sleeping) == 5 && blk == k &&
                n < max)
                out[n++] = e;
        }
        if (f)
            fclose(f);
        *complete = done_seen;
        if (done_seen || waited + 20 >= (long)(timeout_s * 1000))
            return n;
        nap_ms(20);
    }
    *complete = 0;
    return 0;
}
