/* spincam simulate: placeholder until its issue lands; answers --help and --version. */
#include "cli.h"

#include <getopt.h>
#include <stdio.h>

int sc_cli_simulate(int argc, char **argv)
{
    static const struct option longopts[] = {
        {"help", no_argument, NULL, 'h'}, {"version", no_argument, NULL, 'V'}, {NULL, 0, NULL, 0}};
    int c;
    opterr = 0;
    while ((c = getopt_long(argc, argv, "hV", longopts, NULL)) != -1) {
        switch (c) {
        case 'h':
            printf("Usage: spincam simulate [OPTIONS]\n\nThis build does not include 'simulate' yet.\n");
            return EXIT_OK;
        case 'V':
            return cli_version("simulate");
        default:
            return cli_usage_error("simulate", "unknown option '%s'", argv[optind - 1]);
        }
    }
    fprintf(stderr, "spincam simulate: this build does not include 'simulate' yet\n");
    return EXIT_DATA;
}
