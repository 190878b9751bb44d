/* spincam: git-style dispatch to one subcommand per file. */
#include "cli.h"
#include "config.h"

#include <errno.h>
#include <signal.h>
#include <stdio.h>
#include <string.h>

#include <spincam/fileio.h>
#ifdef __GLIBC__
#include <malloc.h>
#endif

typedef struct command {
    const char *name;
    sc_cli_command_fn run;
    const char *summary;
} command;

static const command commands[] = {
    {"calibrate", sc_cli_calibrate, "calibrate the PSF from a stationary point-source image"},
    {"flicker", sc_cli_flicker, "flicker report of each point source in a frame (the main job)"},
    {"reconstruct", sc_cli_reconstruct, "high-speed video from one frame (full 2D solver)"},
    {"simulate", sc_cli_simulate, "render a frame, calibration image and truth from a scene file"},
    {"rig", sc_cli_rig, "drive the Arduino LED rig over a serial port; temporal-resolution sweep"},
};

static void print_help(void)
{
    printf("Usage: spincam COMMAND [OPTIONS] [ARGS]\n"
           "       spincam help COMMAND | --help | --version\n\n"
           "A flicker meter and compressive high-speed camera from one frame of a camera\n"
           "with a spinning diffraction grating in front of its lens.\n\n"
           "Commands:\n");
    for (size_t i = 0; i < sizeof commands / sizeof commands[0]; i++)
        printf("  %-12s %s\n", commands[i].name, commands[i].summary);
    printf("\nEach command takes --help and --version. Exit status: 0 ok, 1 the data could\n"
           "not be analysed, 2 bad usage. See spincam(1) and spincam-COMMAND(1).\n");
    cli_help_footer();
}

/* A signal that ends the process first removes the temporaries of unfinished outputs,
 * then ends it as the signal would have (SA_RESETHAND restored the default action; the
 * signal, blocked while its handler runs, is delivered again on return). */
static void on_fatal_signal(int sig)
{
    sc_output_remove_pending();
    raise(sig);
}

static void install_signal_cleanup(void)
{
    static const int sigs[] = {SIGINT, SIGTERM, SIGHUP, SIGPIPE, SIGQUIT};
    for (size_t i = 0; i < sizeof sigs / sizeof sigs[0]; i++) {
        struct sigaction old, sa;
        /* A signal the caller ignores (nohup, a shell's background job) stays ignored. */
        if (sigaction(sigs[i], NULL, &old) == 0 && old.sa_handler == SIG_IGN)
            continue;
        memset(&sa, 0, sizeof sa);
        sa.sa_handler = on_fatal_signal;
        sa.sa_flags = SA_RESETHAND;
        sigemptyset(&sa.sa_mask);
        sigaction(sigs[i], &sa, NULL);
    }
}

/* The text report and "-" outputs go through stdout's buffer: a full disk or a closed
 * pipe shows only when it is flushed, and must not end in exit status 0. */
static int close_stdout(int status)
{
    errno = 0;
    if (fflush(stdout) != 0 || ferror(stdout)) {
        if (status != EXIT_OK)
            return status; /* the command has reported its failure, this is likely it */
        fprintf(stderr, "spincam: standard output: write error: %s\n", strerror(errno ? errno : EIO));
        return status == EXIT_OK ? EXIT_DATA : status;
    }
    return status;
}

int main(int argc, char **argv)
{
#ifdef __GLIBC__
    /* Frames are tens of MB and a run allocates and frees several of them: keep freed
     * memory in the heap instead of returning it to the kernel and faulting it in again
     * (page faults were a third of a flicker run's time). */
    mallopt(M_MMAP_THRESHOLD, 512 << 20);
    mallopt(M_TRIM_THRESHOLD, 1 << 30);
#endif
    if (argc < 2) {
        fprintf(stderr, "spincam: no command given\nTry 'spincam --help'.\n");
        return EXIT_USAGE;
    }
    const char *name = argv[1];
    /* "spincam help CMD" is "spincam CMD --help". */
    if (strcmp(name, "help") == 0 && argc >= 3) {
        for (size_t i = 0; i < sizeof commands / sizeof commands[0]; i++)
            if (strcmp(argv[2], commands[i].name) == 0) {
                char *help_argv[] = {argv[2], (char *)"--help", NULL};
                return close_stdout(commands[i].run(2, help_argv));
            }
        fprintf(stderr, "spincam: '%s' is not a spincam command\nTry 'spincam --help'.\n", argv[2]);
        return EXIT_USAGE;
    }
    if (strcmp(name, "--help") == 0 || strcmp(name, "-h") == 0 || strcmp(name, "help") == 0) {
        print_help();
        return close_stdout(EXIT_OK);
    }
    if (strcmp(name, "--version") == 0 || strcmp(name, "-V") == 0)
        return close_stdout(cli_version(NULL));
    install_signal_cleanup();
    for (size_t i = 0; i < sizeof commands / sizeof commands[0]; i++)
        if (strcmp(name, commands[i].name) == 0)
            return close_stdout(commands[i].run(argc - 1, argv + 1));
    fprintf(stderr, "spincam: '%s' is not a spincam command\nTry 'spincam --help'.\n", name);
    return EXIT_USAGE;
}
