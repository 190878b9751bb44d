# spincam rig sweep against the simulated board, with a stand-in for the flicker
# analysis (its contract: `PROGRAM flicker FRAME ... --json FILE`): the "frame" holds
# the achieved frequency the capture command was given; the stand-in reports it back,
# 2 % off above 5 kHz (so the tolerance test has something to reject).
# The board resets during the capture of step 1: the sweep must notice, set the rig
# again and capture again. Then the board vanishes mid-sweep: the rows measured so far
# must be on disk.
. "$top_srcdir/tests/prelude.sh"
. "$top_srcdir/tests/rig_ttyport.sh"
elf="$top_builddir/src/firmware/spincam-rig.elf"
start_board() {
    rm -f "$tmp/tty"
    "$top_builddir/tests/rig_sim" "$elf" --link "$tmp/tty" >/dev/null 2>&1 &
    sim=$!
    i=0
    while [ ! -e "$tmp/tty" ] && [ $i -lt 200 ]; do sleep 0.05; i=$((i + 1)); done
}
start_board
trap 'kill $sim 2>/dev/null || true; rm -rf "$tmp"' EXIT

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
if [ "\$1" = 1 ] && [ ! -e "$tmp/reset-done" ]; then
    touch "$tmp/reset-done"; kill -USR1 $sim; sleep 0.3
fi
printf '%s' "\$2" > "\$3"
EOS
chmod +x "$tmp/capture"

expect_status 0 timeout 60 "$SPINCAM" rig sweep --port "$tmp/tty" --timeout 500ms --freqs 100,1kHz,2kHz,96kHz \
    --capture "$tmp/capture {step} {achieved} {out}" --flicker "$tmp/flicker" \
    --psf psf.tif --exposure 1ms --rpm 15000 --csv "$tmp/sweep.csv" --json "$tmp/sweep.json" --tolerance 0.5%
expect_no_crash
expect_err "step 1 (1000.000000 Hz): the rig reset during the capture"
[ "$(wc -l < "$tmp/sweep.csv")" = 5 ] || { cat "$tmp/sweep.csv"; fail "CSV should hold a header and 4 rows"; }
# step 3: 96 kHz makes 16 MHz / 167 and is measured 2 % off: outside 0.5 %
grep -q '^3,96000.000000,95808.38323353[0-9]*,167,0.502994,' "$tmp/sweep.csv" || { cat "$tmp/sweep.csv"; fail "96 kHz row"; }
grep -q '^3,.*,0,' "$tmp/sweep.csv" || fail "96 kHz should be outside tolerance"
grep -q '^1,1000.000000,1000.000000000,16000,0.500000,1000.000000000,0,' "$tmp/sweep.csv" || { cat "$tmp/sweep.csv"; fail "1 kHz row"; }
expect_out "highest frequency measured within 0.5 %: 2000.000000 Hz (every step up to 2000.000000 Hz)"
grep -q '"highest_within_tolerance_hz":[[:space:]]*2000' "$tmp/sweep.json" || { cat "$tmp/sweep.json"; fail "JSON report"; }
# amplitude response relative to the lowest step: (1 + 100/2000) / (1 + 2000/2000) = 0.525
grep -q '^2,2000.000000,.*,0.525,1,' "$tmp/sweep.csv" || { cat "$tmp/sweep.csv"; fail "amplitude response"; }

# --csv -: the journal on standard output, in place of the text table (frames in --frames).
expect_status 0 timeout 60 "$SPINCAM" rig sweep --port "$tmp/tty" --timeout 500ms --freqs 100,1kHz,2kHz,96kHz \
    --capture "$tmp/capture {step} {achieved} {out}" --flicker "$tmp/flicker" --frames "$tmp" \
    --psf psf.tif --exposure 1ms --rpm 15000 --csv - --tolerance 0.5%
[ "$(wc -l < "$tmp/out")" = 5 ] || { cat "$tmp/out"; fail "--csv - should print a header and 4 rows"; }
head -n 1 "$tmp/out" | grep -q '^step,commanded_hz,' || fail "--csv - lacks the CSV header"
! grep -q 'temporal-resolution sweep' "$tmp/out" || fail "--csv - mixed the text table into the CSV"
[ ! -e ./- ] || fail "--csv - created a file named '-'"

# a flicker report without sources: the step fails with the frame named, exit 1
cat > "$tmp/flicker0" <<'EOS'
#!/bin/sh
while [ $# -gt 1 ]; do [ "$1" = --json ] && json=$2; shift; done
echo '{"schema": "spincam-flicker/1", "sources": []}' > "$json"
EOS
chmod +x "$tmp/flicker0"
expect_status 1 timeout 60 "$SPINCAM" rig sweep --port "$tmp/tty" --timeout 500ms --freqs 100 \
    --capture "$tmp/capture {step} {achieved} {out}" --flicker "$tmp/flicker0" \
    --psf psf.tif --exposure 1ms --rpm 15000 --csv "$tmp/none.csv"
expect_err "step 0 (100.000000 Hz): $tmp/step-000.tif: the flicker analysis found no source in the frame"
expect_err "0 of 1 steps measured and kept in $tmp/none.csv"
# --source must be X,Y
expect_status 2 "$SPINCAM" rig sweep --port "$tmp/tty" --freqs 100 --capture true --psf psf.tif \
    --exposure 1ms --rpm 15000 --csv "$tmp/x.csv" --source 12
expect_err "--source: '12': expected X,Y in pixels"

# the board disappears during step 2: exit 1, rows 0 and 1 kept
cat > "$tmp/capture2" <<EOS
#!/bin/sh
[ "\$1" = 2 ] && kill $sim
printf '%s' "\$2" > "\$3"
EOS
chmod +x "$tmp/capture2"
expect_status 1 timeout 60 "$SPINCAM" rig sweep --port "$tmp/tty" --timeout 300ms --freqs 100,1kHz,2kHz,96kHz \
    --capture "$tmp/capture2 {step} {achieved} {out}" --flicker "$tmp/flicker" \
    --psf psf.tif --exposure 1ms --rpm 15000 --csv "$tmp/cut.csv"
expect_no_crash
expect_err "step 2 (2000.000000 Hz): the rig stopped answering"
expect_err "2 of 4 steps measured and kept in $tmp/cut.csv"
[ "$(wc -l < "$tmp/cut.csv")" = 3 ] || { cat "$tmp/cut.csv"; fail "the CSV should keep 2 rows"; }
