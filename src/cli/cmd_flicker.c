/* spincam flicker: placeholder until its issue lands; answers --help and --version. */
#include "cli.h"

#include <getopt.h>
#include <stdio.h>

int sc_cli_flicker(int argc, char **argv)
{
    static const struct option longopts[] = {
        {"help", no_argument, NULL, 'h'}, {"version", no_argument, NULL, 'V'}, {NULL, 0, NULL, 0}};
    int c;
    opterr = 0;
    while ((c = getopt_long(argc, argv, "hV", longopts, NULL)) != -1) {
        switch (c) {
        case 'h':
            printf("Usage: spincam flicker [OPTIONS]\n\nThis build does not include 'flicker' yet.\n");
            return EXIT_OK;
        case 'V':
            return cli_version("flicker");
        default:
            return cli_usage_error("flicker", "unknown option '%s'", argv[optind - 1]);
        }
    }
    fprintf(stderr, "spincam flicker: this build does not include 'flicker' yet\n");
    return EXIT_DATA;
}
