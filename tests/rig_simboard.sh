# Sourced (after prelude.sh) by the tests that run the firmware on the simulated
# board: a visible SKIP (exit 77) when simavr or avr-gcc was missing at configure
# time, the pty preload (rig_ttyport.sh), and helpers: the board alone, or behind the
# fault-injecting proxy (tests/rig_proxy.c), and stand-ins for the capture command and
# the flicker analysis.
if [ "${SPINCAM_RIG_SIM:-no}" != yes ]; then
    echo "SKIP: the simulated board needs simavr (libsimavr-dev) and avr-gcc at configure time"
    exit 77
fi
. "$top_srcdir/tests/rig_ttyport.sh"
elf="$top_builddir/src/firmware/spincam-rig.elf"
sim=
proxy=
wait_link() {
    i=0
    while [ ! -e "$1" ] && [ $i -lt 200 ]; do sleep 0.05; i=$((i + 1)); done
    [ -e "$1" ] || fail "$1 did not appear"
}
# start_board: the board on $tmp/tty
start_board() {
    rm -f "$tmp/tty"
    "$top_builddir/tests/rig_sim" "$elf" --link "$tmp/tty" >/dev/null 2>&1 &
    sim=$!
    wait_link "$tmp/tty"
}
# start_proxied [PROXY OPTIONS]: the board on $tmp/board, the proxy on $tmp/tty,
# every line and fault logged in $tmp/proxy.log
start_proxied() {
    rm -f "$tmp/tty" "$tmp/board"
    "$top_builddir/tests/rig_sim" "$elf" --link "$tmp/board" >/dev/null 2>&1 &
    sim=$!
    wait_link "$tmp/board"
    : > "$tmp/proxy.log"
    "$top_builddir/tests/rig_proxy" --board "$tmp/board" --link "$tmp/tty" --sim-pid "$sim" --log "$tmp/proxy.log" "$@" &
    proxy=$!
    wait_link "$tmp/tty"
}
stop_board() {
    # their exit status does not matter (a sanitizer build's leak report makes it non-zero),
    # and under set -e a failing last command of an && list would end the test
    if [ -n "$proxy" ]; then kill "$proxy" 2>/dev/null || :; wait "$proxy" 2>/dev/null || :; fi
    if [ -n "$sim" ]; then kill "$sim" 2>/dev/null || :; wait "$sim" 2>/dev/null || :; fi
    proxy=
    sim=
    rm -f "$tmp/tty" "$tmp/board"
    return 0
}
trap 'stop_board; rm -rf "$tmp"' EXIT

# The flicker stand-in (contract: `PROGRAM flicker FRAME ... --json FILE`): the "frame"
# holds the achieved frequency the capture was given; the report gives it back, 2 %
# off above 5 kHz. The capture stand-in writes that frame and logs its step in
# $tmp/captures.log.
make_standins() {
    cat > "$tmp/flicker" <<'EOS'
#!/bin/sh
frame=$2
while [ $# -gt 1 ]; do [ "$1" = --json ] && json=$2; shift; done
awk -v f="$(cat "$frame")" 'BEGIN {
    m = f > 5000 ? f * 1.02 : f
    printf "{\"schema\": \"spincam-flicker/1\", \"sources\": [{\"x\": 10, \"y\": 10, \"fundamental_hz\": %.9f, \"percent_flicker\": %.6f}]}\n", m, 100 / (1 + f / 2000)
}' > "$json"
EOS
    chmod +x "$tmp/flicker"
    cat > "$tmp/capture" <<EOS
#!/bin/sh
# \$1 step, \$2 achieved Hz, \$3 output frame
echo "\$1" >> "$tmp/captures.log"
printf '%s' "\$2" > "\$3"
EOS
    chmod +x "$tmp/capture"
    # $tmp/sweep ARGS...: the sweep with the stand-ins and the usual flicker options
    cat > "$tmp/sweep" <<EOS
#!/bin/sh
exec "$SPINCAM" rig sweep --port "$tmp/tty" --flicker "$tmp/flicker" --psf psf.tif --exposure 1ms --rpm 15000 "\$@"
EOS
    chmod +x "$tmp/sweep"
}
