/* spincam rig: drive the Arduino LED rig (spincam-rig firmware) over a serial port. */
#include "cli.h"
#include "cmd_rig_sweep.h"
#include "rig_connection.h"

#include <getopt.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

static void print_help(void)
{
    printf("Usage: spincam rig list\n"
           "       spincam rig id     --port PORT [--baud B] [--timeout T]\n"
           "       spincam rig status --port PORT [--baud B] [--timeout T]\n"
           "       spincam rig set    --port PORT [--freq F] [--duty D]\n"
           "                          [--mode square|on|off|burst] [--count N] [--every M]\n"
           "       spincam rig trigger --port PORT [--periods N]\n"
           "       spincam rig sweep  --port PORT --freqs LIST (--capture CMD | --watch DIR) ...\n"
           "                          (see 'spincam rig sweep --help')\n"
           "       spincam rig report SWEEP.csv [--json FILE] [--plot FILE.png]\n\n"
           "Drive the Arduino LED rig: an Arduino Uno running the spincam-rig firmware\n"
           "(LED on pin 9, camera trigger on pin 10), protocol in spincam-rig(1).\n\n"
           "  --port PORT      serial device of the Arduino (e.g. /dev/ttyACM0)\n"
           "  --baud B         baud rate (default 115200, the firmware's)\n"
           "  --timeout T      patience per reply (default 1s; units s, ms); a reply that\n"
           "                   does not come, comes garbled or was not readable is asked\n"
           "                   again (3 tries)\n"
           "  --boot-wait T    how long the board may take to boot after the port opens\n"
           "                   (default 2.5s, whatever --timeout is)\n"
           "  --freq F         LED frequency (Hz, kHz, MHz); the timer makes the nearest it can\n"
           "  --duty D         fraction of the period the LED is on, 0 < D < 1\n"
           "  --mode M         square (default after --freq), on, off, burst\n"
           "  --count N        burst: pulses per burst\n"
           "  --every M        burst: periods per burst cycle (repeat); 0 = one burst\n"
           "  --periods N      trigger: the pulse on pin 10 lasts until the LED's high time\n"
           "                   ends in the N-th period (default 1: the LED's high time)\n"
           "  -h, --help       this help;  -V, --version  the version\n\n"
           "set and status print the waveform the timer really makes: its frequency is\n"
           "16 MHz / (prescaler x period ticks), e.g. 95808.383234 Hz for 96 kHz.\n"
           "Exit status: 0 ok, 1 the rig could not be reached or refused, 2 bad usage.\n");
    cli_help_footer();
}

static int cmd_list(int argc, char **argv)
{
    if (argc == 2 && (strcmp(argv[1], "--help") == 0 || strcmp(argv[1], "-h") == 0)) {
        printf("Usage: spincam rig list\n\nLists the serial ports (name and description), one a line.\n");
        cli_help_footer();
        return EXIT_OK;
    }
    if (argc == 2 && (strcmp(argv[1], "--version") == 0 || strcmp(argv[1], "-V") == 0))
        return cli_version("rig list");
    if (argc > 1)
        return cli_usage_error("rig list", "unexpected argument '%s'", argv[1]);
    sc_serial_port_info *ports;
    size_t n;
    sc_error err;
    if (sc_serial_port_list(&ports, &n, &err) != SC_OK)
        return cli_data_error("rig list", &err);
    for (size_t i = 0; i < n; i++)
        printf("%s%s%s\n", ports[i].name, ports[i].description[0] ? "\t" : "", ports[i].description);
    if (n == 0)
        fprintf(stderr, "spincam rig list: no serial ports found (is the Arduino plugged in?)\n");
    sc_serial_port_list_free(ports, n);
    return EXIT_OK;
}

static int parse_mode(const char *text, sc_serial_rig_mode *mode)
{
    static const char *const names[] = {"off", "on", "square", "burst"};
    for (int i = 0; i < 4; i++)
        if (strcmp(text, names[i]) == 0) {
            *mode = (sc_serial_rig_mode)i;
            return 0;
        }
    return -1;
}

/* id, status, set, trigger: one connection, one or two commands. */
/* What 'rig id|status|set|trigger' is asked to do. */
typedef struct device_args {
    rig_connection conn;
    double freq, duty;
    sc_serial_rig_mode mode;
    int have_mode;
    long count, every, periods;
} device_args;

/* Parses the command line into *d; returns EXIT_OK to go on, else the exit status (*done
 * set for --help and --version). */
static int device_parse(const char *cmd, const char *sub, int argc, char **argv, device_args *d, int *done)
{
    int is_set = strcmp(sub, "set") == 0;
    static const struct option longopts[] = {
        {"port", required_argument, NULL, 'p'}, {"baud", required_argument, NULL, 'b'},
        {"timeout", required_argument, NULL, 't'}, {"freq", required_argument, NULL, 'f'},
        {"duty", required_argument, NULL, 'd'}, {"mode", required_argument, NULL, 'm'},
        {"count", required_argument, NULL, 'n'}, {"every", required_argument, NULL, 'e'},
        {"boot-wait", required_argument, NULL, 'W'}, {"periods", required_argument, NULL, 'N'},
        {"help", no_argument, NULL, 'h'}, {"version", no_argument, NULL, 'V'}, {NULL, 0, NULL, 0}};
    memset(d, 0, sizeof *d);
    d->freq = d->duty = NAN;
    d->mode = SC_SERIAL_RIG_SQUARE;
    d->periods = 1;
    *done = 0;
    int c;
    opterr = 0;
    optind = 1;
    while ((c = getopt_long(argc, argv, ":hV", longopts, NULL)) != -1) {
        int r = rig_connection_option(&d->conn, cmd, c, optarg);
        if (r < 0)
            return EXIT_USAGE;
        if (r > 0)
            continue;
        if (!is_set && strchr("fdmne", c))
            return cli_usage_error(cmd, "option '%s' is for 'spincam rig set'", argv[optind - 1]);
        if (c == 'N' && strcmp(sub, "trigger") != 0)
            return cli_usage_error(cmd, "option '%s' is for 'spincam rig trigger'", argv[optind - 1]);
        switch (c) {
        case 'f':
            if (cli_quantity(cmd, "--freq", optarg, SC_UNIT_FREQUENCY, SC_POSITIVE, &d->freq))
                return EXIT_USAGE;
            break;
        case 'd':
            if (cli_quantity(cmd, "--duty", optarg, SC_UNIT_NONE, SC_POSITIVE, &d->duty))
                return EXIT_USAGE;
            if (d->duty >= 1)
                return cli_usage_error(cmd, "--duty: '%s': must be in (0,1) (use --mode on for steady light)",
                                       optarg);
            break;
        case 'm':
            if (parse_mode(optarg, &d->mode))
                return cli_usage_error(cmd, "--mode: '%s': expected square, on, off or burst", optarg);
            d->have_mode = 1;
            break;
        case 'n':
            if (cli_integer(cmd, "--count", optarg, 1, 60000, &d->count))
                return EXIT_USAGE;
            break;
        case 'e':
            if (cli_integer(cmd, "--every", optarg, 0, 60000, &d->every))
                return EXIT_USAGE;
            break;
        case 'N':
            if (cli_integer(cmd, "--periods", optarg, 1, 255, &d->periods))
                return EXIT_USAGE;
            break;
        case 'h':
            print_help();
            *done = 1;
            return EXIT_OK;
        case 'V':
            *done = 1;
            return cli_version(cmd);
        case ':':
            return cli_usage_error(cmd, "option '%s' needs a value", argv[optind - 1]);
        default:
            return cli_unknown_option(cmd, argv[optind - 1], longopts);
        }
    }
    if (optind < argc)
        return cli_usage_error(cmd, "unexpected argument '%s'", argv[optind]);
    if (!d->conn.port)
        return cli_usage_error(cmd, "--port is required (see 'spincam rig list')");
    if (is_set && isnan(d->freq) && isnan(d->duty) && !d->have_mode)
        return cli_usage_error(cmd, "nothing to set: give --freq, --duty or --mode");
    if (d->mode == SC_SERIAL_RIG_BURST && d->count == 0)
        return cli_usage_error(cmd, "--mode burst needs --count N");
    if (d->mode == SC_SERIAL_RIG_BURST && d->every && d->every <= d->count)
        return cli_usage_error(cmd, "--every must exceed --count (periods per burst cycle)");
    return EXIT_OK;
}

/* Connects and runs the subcommand. */
static int device_run(const char *cmd, const char *sub, const device_args *d)
{
    sc_serial_rig *rig;
    sc_serial_rig_info info;
    if (rig_connect(&d->conn, cmd, &rig, &info) != SC_OK)
        return EXIT_DATA;
    sc_error err;
    sc_serial_rig_state state;
    sc_status st = SC_OK;
    if (strcmp(sub, "id") == 0) {
        printf("%s\n", info.banner);
        printf("port: %s (%s)\n", d->conn.port, sc_serial_rig_driver(rig));
    } else if (strcmp(sub, "status") == 0) {
        if ((st = sc_serial_rig_status(rig, &state, &err)) == SC_OK)
            rig_print_state(&state);
    } else if (strcmp(sub, "trigger") == 0) {
        st = sc_serial_rig_trigger(rig, (unsigned)d->periods, &err);
    } else {
        if (!isnan(d->freq) || !isnan(d->duty))
            st = sc_serial_rig_set(rig, d->freq, d->duty, &state, &err);
        if (st == SC_OK && (d->have_mode || !isnan(d->freq)))
            st = sc_serial_rig_set_mode(rig, d->mode, (unsigned)d->count, (unsigned)d->every, &state, &err);
        if (st == SC_OK)
            rig_print_state(&state);
    }
    sc_serial_rig_close(rig);
    return st == SC_OK ? EXIT_OK : cli_data_error(cmd, &err);
}

static int cmd_device(const char *sub, int argc, char **argv)
{
    char cmd[32];
    snprintf(cmd, sizeof cmd, "rig %s", sub);
    device_args d;
    int done, rc = device_parse(cmd, sub, argc, argv, &d, &done);
    if (rc != EXIT_OK || done)
        return rc;
    return device_run(cmd, sub, &d);
}

int sc_cli_rig(int argc, char **argv)
{
    if (argc < 2) {
        return cli_usage_error("rig", "no action given (list, id, status, set, trigger, sweep, report)");
    }
    const char *sub = argv[1];
    if (strcmp(sub, "--help") == 0 || strcmp(sub, "-h") == 0) {
        print_help();
        return EXIT_OK;
    }
    if (strcmp(sub, "--version") == 0 || strcmp(sub, "-V") == 0)
        return cli_version("rig");
    if (strcmp(sub, "list") == 0)
        return cmd_list(argc - 1, argv + 1);
    if (strcmp(sub, "sweep") == 0)
        return rig_sweep_main(argc - 1, argv + 1);
    if (strcmp(sub, "report") == 0)
        return rig_report_main(argc - 1, argv + 1);
    if (strcmp(sub, "id") == 0 || strcmp(sub, "status") == 0 || strcmp(sub, "set") == 0 ||
        strcmp(sub, "trigger") == 0)
        return cmd_device(sub, argc - 1, argv + 1);
    return cli_usage_error("rig", "unknown action '%s' (list, id, status, set, trigger, sweep, report)", sub);
}
