#include "cli.h"
#include "config.h"


#include <errno.h>
#include <getopt.h>
#include <limits.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

int cli_usage_error(const char *cmd, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    fprintf(stderr, "spincam %s: ", cmd);
    vfprintf(stderr, fmt, ap);
    fprintf(stderr, "\nTry 'spincam %s --help'.\n", cmd);
    va_end(ap);
    return EXIT_USAGE;
}

/* Levenshtein distance of a[0..na) and b[0..nb) (option names are short). */
static size_t edit_distance(const char *a, size_t na, const char *b, size_t nb)
{
    size_t row[64];
    if (na >= 63 || nb >= 63)
        return 99;
    for (size_t j = 0; j <= nb; j++)
        row[j] = j;
    for (size_t i = 1; i <= na; i++) {
        size_t diag = row[0];
        row[0] = i;
        for (size_t j = 1; j <= nb; j++) {
            size_t up = row[j];
            size_t best = diag + (a[i - 1] != b[j - 1]);
            if (up + 1 < best)
                best = up + 1;
            if (row[j - 1] + 1 < best)
                best = row[j - 1] + 1;
            row[j] = best;
            diag = up;
        }
    }
    return row[nb];
}

const char *cli_closest_option(const char *typed, const struct option *longopts)
{
    while (*typed == '-')
        typed++;
    size_t n = strcspn(typed, "=");
    if (n == 0)
        return NULL;
    const char *best = NULL;
    size_t best_d = 3;
    for (const struct option *o = longopts; o && o->name; o++) {
        size_t len = strlen(o->name);
        size_t d = edit_distance(typed, n, o->name, len);
        /* "--expo" for "--exposure": a prefix is as good as one typo */
        if (n >= 3 && n < len && strncmp(typed, o->name, n) == 0)
            d = d < 1 ? d : 1;
        if (d < best_d) {
            best_d = d;
            best = o->name;
        }
    }
    return best;
}

int cli_unknown_option(const char *cmd, const char *arg, const struct option *longopts)
{
    const char *near = arg && arg[0] == '-' ? cli_closest_option(arg, longopts) : NULL;
    if (near)
        return cli_usage_error(cmd, "unknown option '%s' (did you mean '--%s'?)", arg, near);
    return cli_usage_error(cmd, "unknown option '%s'", arg);
}

int cli_data_error(const char *cmd, const sc_error *err)
{
    fprintf(stderr, "spincam %s: %s\n", cmd, err && err->message[0] ? err->message : "failed");
    return EXIT_DATA;
}

void cli_warn(const char *cmd, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    fprintf(stderr, "spincam %s: warning: ", cmd);
    vfprintf(stderr, fmt, ap);
    fputc('\n', stderr);
    va_end(ap);
}

int cli_version(const char *cmd)
{
    if (cmd)
        printf("spincam %s %s\n", cmd, PACKAGE_VERSION);
    else
        printf("spincam %s\n", PACKAGE_VERSION);
    printf("Copyright (C) 2026 the spincam authors.\n"
           "License MIT: see the LICENSE file.\n"
           "This is free software: you are free to change and redistribute it.\n"
           "There is NO WARRANTY, to the extent permitted by law.\n\n");
    cli_bug_report_lines();
    return EXIT_OK;
}

/* Where to report bugs and the home page, the GNU way, from AC_INIT in configure.ac
 * (PACKAGE_BUGREPORT, PACKAGE_URL), which a distributor may change. */
void cli_bug_report_lines(void)
{
    printf("Report bugs to: %s\n", PACKAGE_BUGREPORT);
    if (PACKAGE_URL[0])
        printf("%s home page: <%s>\n", PACKAGE_NAME, PACKAGE_URL);
}

void cli_help_footer(void)
{
    putchar('\n');
    cli_bug_report_lines();
}

int cli_quantity(const char *cmd, const char *option, const char *text, sc_unit_kind kind,
                 sc_sign_rule sign, double *value)
{
    sc_error err;
    if (sc_units_parse(text, kind, sign, option, value, &err) != SC_OK) {
        cli_usage_error(cmd, "%s", err.message);
        return 1;
    }
    return 0;
}

int cli_integer(const char *cmd, const char *option, const char *text, long min, long max, long *value)
{
    char *end = NULL;
    errno = 0;
    long v = strtol(text, &end, 10);
    if (!text[0] || *end || errno == ERANGE || v < min || v > max) {
        cli_usage_error(cmd, "%s: '%s': expected an integer from %ld to %ld", option, text, min, max);
        return 1;
    }
    *value = v;
    return 0;
}

int cli_stderr_is_tty(void)
{
    return isatty(STDERR_FILENO);
}

int cli_channel(const char *cmd, const char *text, sc_image_read_options *opts)
{
    static const char *const names[] = {"luminance", "red", "green", "blue"};
    for (int i = 0; i < 4; i++)
        if (strcmp(text, names[i]) == 0) {
            opts->channel = (sc_channel)(i - 1);
            return 0;
        }
    cli_usage_error(cmd, "--channel: '%s': expected luminance, red, green or blue", text);
    return 1;
}

int cli_max_pixels(const char *cmd, const char *text, sc_image_read_options *opts)
{
    long v;
    if (cli_integer(cmd, "--max-pixels", text, 1, LONG_MAX, &v))
        return 1;
    opts->max_pixels = (size_t)v;
    return 0;
}

size_t cli_default_max_memory(void)
{
    /* The smaller of 4 GiB and half the physical memory: a run that would need more is
     * refused with a message instead of driving the machine into swap. */
    size_t limit = (size_t)4 << 30;
    long pages = sysconf(_SC_PHYS_PAGES), page = sysconf(_SC_PAGESIZE);
    if (pages > 0 && page > 0) {
        double half = 0.5 * (double)pages * (double)page;
        if (half < (double)limit)
            limit = (size_t)half;
    }
    return limit;
}

int cli_max_memory(const char *cmd, const char *text, size_t *bytes)
{
    char *end = NULL;
    errno = 0;
    double v = strtod(text, &end);
    double mul = 1;
    if (end != text) {
        switch (*end) {
        case 'K': case 'k': mul = 1024.0, end++; break;
        case 'M': case 'm': mul = 1048576.0, end++; break;
        case 'G': case 'g': mul = 1073741824.0, end++; break;
        case 'T': case 't': mul = 1099511627776.0, end++; break;
        default: break;
        }
        if (mul > 1 && end[0] == 'i' && end[1] == 'B')
            end += 2;
        else if (*end == 'B')
            end++;
    }
    double b = v * mul;
    if (end == text || *end || errno == ERANGE || !isfinite(b) || b < 1024.0 || b > 9.0e18) {
        cli_usage_error(cmd, "--max-memory: '%s': expected a size of at least 1K, e.g. 512M or 4G", text);
        return 1;
    }
    *bytes = (size_t)b;
    return 0;
}

int cli_check_outputs(const char *cmd, const cli_output *outs, size_t n, int *to_stdout)
{
    *to_stdout = 0;
    for (size_t i = 0; i < n; i++) {
        if (!outs[i].path)
            continue;
        /* Two outputs on one file would leave only the last; a device may take both. */
        struct stat st;
        int shareable = !sc_output_is_stdout(outs[i].path) && stat(outs[i].path, &st) == 0 &&
                        !S_ISREG(st.st_mode) && !S_ISDIR(st.st_mode);
        for (size_t j = 0; j < i && !shareable; j++)
            if (outs[j].path && strcmp(outs[i].path, outs[j].path) == 0)
                return cli_usage_error(cmd, "%s and %s both name '%s'", outs[j].option, outs[i].option,
                                       outs[i].path);
        *to_stdout |= sc_output_is_stdout(outs[i].path);
        sc_error err;
        if (sc_atomic_check(outs[i].path, outs[i].flags, &err) != SC_OK) {
            sc_error_prefix(&err, "%s", outs[i].option);
            return cli_data_error(cmd, &err);
        }
    }
    return EXIT_OK;
}
