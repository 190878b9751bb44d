# The bench's faults, through the fault-injecting proxy (tests/rig_proxy.c) between the
# host and the simulated board. Each sweep has 6 steps; each must end with 6 measured
# rows, every step captured once, and the achieved frequency the timer plan of the
# commanded one.
. "$top_srcdir/tests/prelude.sh"
. "$top_srcdir/tests/rig_simboard.sh"
make_standins
freqs=100,200,500,2kHz,3kHz,4kHz
# plan of each step: 16 MHz / (prescaler x ticks) nearest the commanded frequency
plan="0:160000 1:80000 2:32000 3:8000 4:5333 5:4000"
check_rows() {  # CSV: 6 ok rows, the planned periods, each step captured once
    [ "$(grep -c ',ok,' "$1")" = 6 ] || { cat "$1"; fail "$1: 6 measured rows expected"; }
    got=$(awk -F, 'NR > 1 { printf "%s:%s ", $1, $8 }' "$1")
    [ "$got" = "$plan " ] || { cat "$1"; fail "$1: periods '$got', planned '$plan '"; }
    [ "$(sort -n "$tmp/captures.log" | tr '\n' ' ')" = "0 1 2 3 4 5 " ] || { cat "$tmp/captures.log"; fail "each step captured once"; }
    : > "$tmp/captures.log"
}

# 5 junk bytes before a reply, junk inside a command, a noise line: resynchronised
# and asked again (or the noise dropped); no step lost, no step blamed on --baud
start_proxied --fault SET@3:junk --fault STATUS@2:junk-in --fault MODE@5:noise
expect_status 0 timeout 60 "$tmp/sweep" --timeout 500ms --freqs $freqs --capture "$tmp/capture {step} {achieved} {out}" \
    --csv "$tmp/junk.csv"
expect_no_crash
check_rows "$tmp/junk.csv"
grep -q '^F SET@3' "$tmp/proxy.log" && grep -q '^F STATUS@2' "$tmp/proxy.log" && grep -q '^F MODE@5' "$tmp/proxy.log" \
    || { cat "$tmp/proxy.log"; fail "the faults were not injected"; }
# (the exact counts on an idle machine: 2 retries, 0 timeouts, 1 garbled reply, 1 noise
# line; a loaded one may add timeouts)
grep -E -q "the serial line needed [0-9]+ retries \([0-9]+ timeouts, [1-9][0-9]* garbled replies\); [0-9]+ late replies and 1 noise lines were dropped" "$tmp/err" \
    || { cat "$tmp/err"; fail "line statistics"; }
if grep -q -- "--baud" "$tmp/err"; then cat "$tmp/err"; fail "a passing fault was blamed on --baud"; fi
stop_board

# one reply 0.7 s late with --timeout 500ms: asked again, the late reply dropped by its
# tag; no later reply shifted (no false reset, no step captured twice)
start_proxied --fault STATUS@2:delay=700
expect_status 0 timeout 60 "$tmp/sweep" --timeout 500ms --freqs $freqs --capture "$tmp/capture {step} {achieved} {out}" \
    --csv "$tmp/late.csv"
check_rows "$tmp/late.csv"
if grep -q "reset" "$tmp/err"; then cat "$tmp/err"; fail "a late reply passed for a reset"; fi
# (idle machine: 1 retry, 1 timeout, 1 late reply dropped)
grep -E -q "the serial line needed [0-9]+ retries \([1-9][0-9]* timeouts, 0 garbled replies\); [1-9][0-9]* late replies and 0 noise lines were dropped" "$tmp/err" \
    || { cat "$tmp/err"; fail "line statistics"; }
stop_board

# the board resets between SET and MODE, once with its banner, once with the banner
# lost (seen only in its state): set again, verified, the achieved frequency the plan's
start_proxied --fault SET@3:reset --fault SET@6:reset-quiet
expect_status 0 timeout 60 "$tmp/sweep" --timeout 500ms --freqs $freqs --capture "$tmp/capture {step} {achieved} {out}" \
    --csv "$tmp/reset.csv"
check_rows "$tmp/reset.csv"
grep -q 'the board resets (banner swallowed)' "$tmp/proxy.log" || { cat "$tmp/proxy.log"; fail "no quiet reset"; }
expect_err "step 2 (500.000000 Hz): the rig reset while being set (after SET: 32000 cycles; after MODE: SQUARE, 16000 cycles); trying again"
expect_err "step 4 (3000.000000 Hz): the rig reset while being set (after SET: 5333 cycles; after MODE: SQUARE, 16000 cycles); trying again"
stop_board

# a board that resets after every SET of a step: the step fails with the reason after
# 3 tries, the sweep goes on to the next, the failed row is never within tolerance
start_proxied --fault SET@2:reset-quiet --fault SET@3:reset-quiet --fault SET@4:reset-quiet
expect_status 1 timeout 60 "$tmp/sweep" --timeout 500ms --freqs 100,200,500 --capture "$tmp/capture {step} {achieved} {out}" \
    --csv "$tmp/fail.csv"
grep -q '^1,failed,200.000000,.*,0,,,"","the rig reset while being set' "$tmp/fail.csv" || { cat "$tmp/fail.csv"; fail "failed row"; }
grep -q '^2,ok,500.000000,' "$tmp/fail.csv" || { cat "$tmp/fail.csv"; fail "the sweep did not go on"; }
expect_err "1 of 3 steps failed"
stop_board

# still booting when the port opens (1.6 s, an Uno's bootloader) with --timeout 500ms:
# the boot wait (2.5 s) does not depend on --timeout
start_proxied --boot 1.6
expect_status 0 timeout 20 "$SPINCAM" rig id --port "$tmp/tty" --timeout 500ms
expect_out "SPINCAM-RIG 2 atmega328p 16000000"
stop_board
start_proxied --boot 1.6
# a boot wait shorter than the boot: 3 tries of 300 ms (about 1 s) end before 1.6 s
expect_status 1 timeout 20 "$SPINCAM" rig id --port "$tmp/tty" --timeout 300ms --boot-wait 300ms
expect_err "no reply within 300 ms"
stop_board

# the reply to the first ID cut (its first byte lost, as an input flush at open can do
# to a banner): asked once more, identified
start_proxied --fault ID@1:cut
expect_status 0 timeout 20 "$SPINCAM" rig id --port "$tmp/tty" --timeout 500ms
expect_out "SPINCAM-RIG 2 atmega328p 16000000"
grep -q '^B SPINCAM-RIG 2' "$tmp/proxy.log" || fail "no banner passed"
stop_board
