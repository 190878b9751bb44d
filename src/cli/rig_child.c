/* Child processes of the rig sweep, supervised (see rig_child.h).
 *
 * The sweep forks a supervisor that leads a new process group and forks the command
 * into it. The supervisor asks the kernel for SIGTERM when the sweep dies
 * (PR_SET_PDEATHSIG, Linux), so even a kill -9 of the sweep ends the command: on
 * SIGTERM the supervisor sends SIGTERM to the whole group, waits up to 2 s for the
 * command, then SIGKILLs the group (itself included). When the command ends by
 * itself, anything it left running in the group is sent SIGTERM, so no capture
 * helper outlives its step. */
#define _DEFAULT_SOURCE
#include "rig_child.h"

#include <errno.h>
#include <stdio.h>
#include <string.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>
#ifdef __linux__
#include <sys/prctl.h>
#endif

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + ts.tv_nsec * 1e-9;
}

static void nap_ms(long ms)
{
    struct timespec ts = {ms / 1000, (ms % 1000) * 1000000L};
    nanosleep(&ts, NULL);
}

static volatile sig_atomic_t supervisor_term;

static void supervisor_on_term(int sig)
{
    (void)sig;
    supervisor_term = 1;
}

/* The supervisor: never returns. */
static void supervise(char *const argv[], pid_t sweep)
{
    setpgid(0, 0);
    struct sigaction sa;
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = supervisor_on_term;
    sigaction(SIGTERM, &sa, NULL);
    sigaction(SIGHUP, &sa, NULL);
#ifdef __linux__
    prctl(PR_SET_PDEATHSIG, SIGTERM);
#endif
    if (getppid() != sweep)
        _exit(126); /* the sweep died before the request took effect */
    pid_t cmd = fork();
    if (cmd < 0)
        _exit(126);
    if (cmd == 0) {
        sa.sa_handler = SIG_DFL;
        sigaction(SIGTERM, &sa, NULL);
        sigaction(SIGHUP, &sa, NULL);
        /* The sweep's standard output holds its report, or its CSV rows (--csv -): what a
         * capture command or the analysis prints goes to standard error. */
        dup2(STDERR_FILENO, STDOUT_FILENO);
        execv(argv[0], argv);
        fprintf(stderr, "spincam rig sweep: cannot run '%s': %s\n", argv[0], strerror(errno));
        _exit(127);
    }
    int status = 0;
    for (;;) {
        pid_t r = waitpid(cmd, &status, 0);
        if (r == cmd)
            break;
        if (r < 0 && errno != EINTR)
            _exit(126);
        if (supervisor_term) {
            signal(SIGTERM, SIG_IGN);
            kill(-getpgrp(), SIGTERM);
            for (int i = 0; i < 200 && waitpid(cmd, &status, WNOHANG) == 0; i++)
                nap_ms(10);
            kill(-getpgrp(), SIGKILL);
            _exit(126);
        }
    }
    /* leftovers of the command in its group */
    signal(SIGTERM, SIG_IGN);
    kill(-getpgrp(), SIGTERM);
    if (WIFEXITED(status))
        _exit(WEXITSTATUS(status));
    signal(WTERMSIG(status), SIG_DFL);
    raise(WTERMSIG(status));
    _exit(126);
}

int rig_child_run(char *const argv[], double timeout_s, const volatile sig_atomic_t *stop, rig_child_tick tick,
                  void *arg, char *why, size_t why_size)
{
    pid_t sweep = getpid();
    fflush(NULL);
    pid_t pid = fork();
    if (pid < 0) {
        snprintf(why, why_size, "cannot start '%s': %s", argv[0], strerror(errno));
        return -1;
    }
    if (pid == 0)
        supervise(argv, sweep);
    setpgid(pid, pid); /* also here: no window in which the group does not exist */
    double start = now_s(), term_at = 0;
    for (;;) {
        int status;
        pid_t r = waitpid(pid, &status, WNOHANG);
        if (r == pid) {
            if (term_at > 0) {
                kill(-pid, SIGKILL); /* whatever ignored SIGTERM */
                return -2;
            }
            if (WIFEXITED(status))
                return WEXITSTATUS(status);
            snprintf(why, why_size, "'%s' was killed by signal %d", argv[0], WTERMSIG(status));
            return -1;
        }
        if (r < 0 && errno != EINTR) {
            snprintf(why, why_size, "waiting for '%s': %s", argv[0], strerror(errno));
            return -1;
        }
        double t = now_s();
        if (stop && *stop && term_at == 0) {
            kill(-pid, SIGTERM);
            term_at = t;
        }
        if (term_at > 0 && t - term_at > 3)
            kill(-pid, SIGKILL);
        if (term_at == 0 && t - start > timeout_s) {
            kill(-pid, SIGKILL);
            waitpid(pid, &status, 0);
            snprintf(why, why_size, "'%s' did not finish within %g s (killed)", argv[0], timeout_s);
            return -1;
        }
        if (tick && term_at == 0)
            tick(arg, t - start);
        nap_ms(10);
    }
}
