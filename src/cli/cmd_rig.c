/* spincam rig: placeholder until its issue lands; answers --help and --version. */
#include "cli.h"

#include <getopt.h>
#include <stdio.h>

int sc_cli_rig(int argc, char **argv)
{
    static const struct option longopts[] = {
        {"help", no_argument, NULL, 'h'}, {"version", no_argument, NULL, 'V'}, {NULL, 0, NULL, 0}};
    int c;
    opterr = 0;
    while ((c = getopt_long(argc, argv, "hV", longopts, NULL)) != -1) {
        switch (c) {
        case 'h':
            printf("Usage: spincam rig [OPTIONS]\n\nThis build does not include 'rig' yet.\n");
            return EXIT_OK;
        case 'V':
            return cli_version("rig");
        default:
            return cli_usage_error("rig", "unknown option '%s'", argv[optind - 1]);
        }
    }
    fprintf(stderr, "spincam rig: this build does not include 'rig' yet\n");
    return EXIT_DATA;
}
