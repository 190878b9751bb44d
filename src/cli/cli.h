/* What every subcommand of the spincam program shares: exit codes, messages, and
 * parsing helpers for options with units. Only the CLI prints; the library returns. */
#ifndef SPINCAM_CLI_H
#define SPINCAM_CLI_H

#include <spincam/error.h>
#include <spincam/fileio.h>
#include <spincam/units.h>

enum { EXIT_OK = 0, EXIT_DATA = 1, EXIT_USAGE = 2 };

/* A subcommand: argv[0] is its name. Returns the process exit status. */
typedef int (*sc_cli_command_fn)(int argc, char **argv);

int sc_cli_calibrate(int argc, char **argv);
int sc_cli_flicker(int argc, char **argv);
int sc_cli_reconstruct(int argc, char **argv);
int sc_cli_simulate(int argc, char **argv);
int sc_cli_rig(int argc, char **argv);

/* "spincam CMD: message" on stderr, then "Try 'spincam CMD --help'."; returns EXIT_USAGE. */
int cli_usage_error(const char *cmd, const char *fmt, ...) SC_PRINTF(2, 3);
struct option;
/* The usage error for an unknown option `arg` (as typed), with "did you mean '--X'?" when
 * one of longopts is a close spelling (edit distance <= 2, or a prefix of it). */
int cli_unknown_option(const char *cmd, const char *arg, const struct option *longopts);
/* The longopts name closest to `typed` (without its dashes and any "=value"), or NULL. */
const char *cli_closest_option(const char *typed, const struct option *longopts);
/* "spincam CMD: <err->message>" on stderr; returns EXIT_DATA. */
int cli_data_error(const char *cmd, const sc_error *err);
/* "spincam CMD: warning: text" on stderr. */
void cli_warn(const char *cmd, const char *fmt, ...) SC_PRINTF(2, 3);
/* "Report bugs to: ..." and the home page (from configure.ac's AC_INIT). */
void cli_bug_report_lines(void);
/* The same after a blank line: the last lines of every --help. */
void cli_help_footer(void);
/* Prints "spincam CMD VERSION" on stdout; returns EXIT_OK. */
int cli_version(const char *cmd);
/* Parses an option value with units; on error prints a usage error and returns non-zero. */
int cli_quantity(const char *cmd, const char *option, const char *text, sc_unit_kind kind,
                 sc_sign_rule sign, double *value);
/* Parses a non-negative integer option within [min, max]. */
int cli_integer(const char *cmd, const char *option, const char *text, long min, long max, long *value);
/* True when stderr is a terminal (progress displays only then). */
int cli_stderr_is_tty(void);

/* One output file of a command: the option that names it, the path (NULL when not
 * asked for) and SC_OUTPUT_TEXT or SC_OUTPUT_BINARY. */
typedef struct cli_output {
    const char *option;
    const char *path;
    int flags;
} cli_output;
/* Checks a command's outputs before it computes anything: at most one is "-" (standard
 * output), no two are the same path, none is a directory or in a directory that cannot be
 * written, no binary output goes to a terminal. Prints the error and returns EXIT_USAGE or
 * EXIT_DATA, else EXIT_OK with *to_stdout telling whether one of them is "-". */
int cli_check_outputs(const char *cmd, const cli_output *outs, size_t n, int *to_stdout);

#include <spincam/image.h>
/* --channel luminance|red|green|blue and --max-pixels N, shared by every command that
 * reads images. Return non-zero after printing a usage error. */
int cli_channel(const char *cmd, const char *text, sc_image_read_options *opts);
int cli_max_pixels(const char *cmd, const char *text, sc_image_read_options *opts);
/* --max-memory B (bytes, or with a K/M/G/T suffix, binary): one parser and one default
 * for every subcommand. The default is the smaller of 4 GiB and half the physical memory. */
size_t cli_default_max_memory(void);
int cli_max_memory(const char *cmd, const char *text, size_t *bytes);
/* The shared option lines, their descriptions starting at column 20 + strlen(PAD) (PAD
 * a string of spaces), so that each command's --help stays aligned. */
#define CLI_MAX_MEMORY_HELP_AT(PAD)                                                          \
    "      --max-memory B" PAD "refuse inputs and problems needing more memory than B\n"      \
    "                    " PAD "(bytes, or K/M/G suffix; default the smaller of 4G and half\n" \
    "                    " PAD "of RAM)\n"
#define CLI_IMAGE_OPTIONS_HELP_AT(PAD)                                                       \
    "      --channel C   " PAD "RGB and raw (DNG/CFA) images: luminance (default), red,\n"    \
    "                    " PAD "green or blue\n"                                             \
    "      --max-pixels N" PAD "refuse image pages of more than N samples (a pixel counts\n"  \
    "                    " PAD "its samples; default 268435456)\n"                           \
    CLI_MAX_MEMORY_HELP_AT(PAD)
#define CLI_MAX_MEMORY_HELP CLI_MAX_MEMORY_HELP_AT("   ")
#define CLI_IMAGE_OPTIONS_HELP CLI_IMAGE_OPTIONS_HELP_AT("   ")

#endif
