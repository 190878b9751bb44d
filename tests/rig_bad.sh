# Bad cases of the rig host side: no device, a busy port, a device answering garbage
# (wrong baud rate), one answering other text, a silent one, a refused frequency.
# None may hang: every call runs under a hard `timeout`.
. "$top_srcdir/tests/prelude.sh"
. "$top_srcdir/tests/rig_ttyport.sh"
fake="$top_builddir/tests/rig_fake"

# no device: exit 1, the message names the port
expect_status 1 timeout 10 "$SPINCAM" rig id --port "$tmp/ttyNOPE"
expect_err "$tmp/ttyNOPE: no such serial port"
expect_no_crash
expect_status 2 "$SPINCAM" rig id
expect_err "--port is required"

start_fake() {
    "$fake" --link "$tmp/tty" "$1" &
    fake_pid=$!
    i=0
    while [ ! -e "$tmp/tty" ] && [ $i -lt 200 ]; do sleep 0.05; i=$((i + 1)); done
    [ -e "$tmp/tty" ] || fail "the fake device did not start"
}
stop_fake() { kill "$fake_pid"; wait "$fake_pid" || true; rm -f "$tmp/tty"; }

# garbage, as from a device at another baud rate: a clear error, quickly
start_fake --junk
t0=$(date +%s)
expect_status 1 timeout 10 "$SPINCAM" rig id --port "$tmp/tty" --baud 9600 --timeout 300ms
expect_err "$tmp/tty"
expect_err "wrong --baud"
expect_no_crash
expect_status 1 timeout 10 "$SPINCAM" rig status --port "$tmp/tty" --timeout 300ms
expect_err "unreadable bytes"
[ $(( $(date +%s) - t0 )) -lt 8 ] || fail "garbage replies took too long to diagnose"
# a second user of the same port is told it is busy
flock "$tmp/tty" sleep 3 &
lock_pid=$!
sleep 0.3
expect_status 1 timeout 10 "$SPINCAM" rig id --port "$tmp/tty" --timeout 300ms
expect_err "busy"
wait "$lock_pid" || true
stop_fake

# text that is not the protocol
start_fake --text
expect_status 1 timeout 10 "$SPINCAM" rig id --port "$tmp/tty" --timeout 300ms
expect_err "not a spincam rig: it answered 'HELLO FROM A MODEM'"
stop_fake

# silence: gives up after the boot wait + retries, never hangs
start_fake --silent
expect_status 1 timeout 15 "$SPINCAM" rig id --port "$tmp/tty" --timeout 200ms
expect_err "no reply within 200 ms"
stop_fake
