# spincam rig sweep against the simulated board, with stand-ins for the capture and the
# flicker analysis (tests/rig_simboard.sh): the stand-in reports the achieved frequency
# back, 2 % off above 5 kHz (so the tolerance test has something to reject).
# The board resets during the capture of step 1: the sweep must notice, set the rig
# again and capture again. Then the board vanishes mid-sweep: the rows measured so far
# must be on disk.
. "$top_srcdir/tests/prelude.sh"
. "$top_srcdir/tests/rig_simboard.sh"
start_board
make_standins
cat > "$tmp/capture-reset" <<EOS
#!/bin/sh
if [ "\$1" = 1 ] && [ ! -e "$tmp/reset-done" ]; then
    touch "$tmp/reset-done"; kill -USR1 $sim; sleep 0.3
fi
exec "$tmp/capture" "\$@"
EOS
chmod +x "$tmp/capture-reset"

expect_status 0 timeout 60 "$tmp/sweep" --timeout 500ms --freqs 100,1kHz,2kHz,96kHz \
    --capture "$tmp/capture-reset {step} {achieved} {out}" --csv "$tmp/sweep.csv" --json "$tmp/sweep.json" --tolerance 0.5%
expect_no_crash
expect_err "step 1 (1000.000000 Hz): the rig reset during the capture"
# one progress line per step, "(k/N) step i: ..."
expect_err "(1/4) step 0: 100.000000 Hz achieved, 100.000000 Hz measured, within tolerance"
expect_err "(4/4) step 3: 95808.383234 Hz achieved, 97724.550899 Hz measured, outside tolerance"
[ "$(grep -c '^spincam rig sweep: ([1-4]/4) step ' "$tmp/err")" = 4 ] || { cat "$tmp/err"; fail "not one progress line per step"; }
[ "$(wc -l < "$tmp/sweep.csv")" = 5 ] || { cat "$tmp/sweep.csv"; fail "CSV should hold a header and 4 rows"; }
head -1 "$tmp/sweep.csv" | grep -q '^step,status,commanded_hz,commanded_duty,clock_hz,tolerance_percent,achieved_hz,period_cycles,duty,measured_hz,relative_error,percent_flicker,amplitude_response,within_tolerance,source_x,source_y,frame,reason$' \
    || fail "CSV header"
# step 3: 96 kHz makes 16 MHz / 167 and is measured 2 % off: outside 0.5 %
grep -q '^3,ok,96000.000000,0.500000,16000000.000,0.5,95808.38323353[0-9]*,167,0.502994,' "$tmp/sweep.csv" || { cat "$tmp/sweep.csv"; fail "96 kHz row"; }
grep -q '^3,.*,0,10,10,"[^"]*step-003.tif",""$' "$tmp/sweep.csv" || { cat "$tmp/sweep.csv"; fail "96 kHz should be outside tolerance"; }
grep -q '^1,ok,1000.000000,0.500000,16000000.000,0.5,1000.000000000,16000,0.500000,1000.000000000,0,' "$tmp/sweep.csv" || { cat "$tmp/sweep.csv"; fail "1 kHz row"; }
expect_out "highest frequency measured within 0.5 %: 2000.000000 Hz (every step up to 2000.000000 Hz)"
grep -q '"highest_within_tolerance_hz":[[:space:]]*2000' "$tmp/sweep.json" || { cat "$tmp/sweep.json"; fail "JSON report"; }
grep -q '"tolerance_percent":[[:space:]]*0.5,' "$tmp/sweep.json" || { cat "$tmp/sweep.json"; fail "tolerance in percent"; }
# amplitude response relative to the lowest step: (1 + 100/2000) / (1 + 2000/2000) = 0.525
grep -q '^2,ok,2000.000000,.*,0.525,1,' "$tmp/sweep.csv" || { cat "$tmp/sweep.csv"; fail "amplitude response"; }
# step 1 was captured twice (the reset), every other step once
[ "$(sort "$tmp/captures.log" | uniq -c | awk '{printf "%s:%s ", $2, $1}')" = "0:1 1:2 2:1 3:1 " ] || { cat "$tmp/captures.log"; fail "captures"; }

# the same CSV again without --resume or --force: refused, nothing truncated
cp "$tmp/sweep.csv" "$tmp/sweep.before"
expect_status 1 timeout 60 "$tmp/sweep" --freqs 100,1kHz,2kHz,96kHz --capture "$tmp/capture {step} {achieved} {out}" --csv "$tmp/sweep.csv"
expect_err "$tmp/sweep.csv already exists: give --resume to continue that sweep, or --force to start over"
cmp -s "$tmp/sweep.csv" "$tmp/sweep.before" || fail "the refused sweep changed the CSV"
# --resume of a finished sweep measures nothing and reports
: > "$tmp/captures.log"
expect_status 0 timeout 60 "$tmp/sweep" --freqs 100,1kHz,2kHz,96kHz --capture "$tmp/capture {step} {achieved} {out}" --csv "$tmp/sweep.csv" --resume
expect_err "resuming $tmp/sweep.csv: 4 of 4 steps measured, 0 to go"
expect_out "every step up to 2000.000000 Hz"
[ ! -s "$tmp/captures.log" ] || fail "a finished step was captured again"
cmp -s "$tmp/sweep.csv" "$tmp/sweep.before" || fail "resuming a finished sweep changed the CSV"
# --force starts over
expect_status 0 timeout 60 "$tmp/sweep" --freqs 100,1kHz --capture "$tmp/capture {step} {achieved} {out}" --csv "$tmp/sweep.csv" --force
[ "$(wc -l < "$tmp/sweep.csv")" = 3 ] || fail "--force: a header and 2 rows"

# a flicker report without sources: the step is recorded as failed with the frame
# named, the sweep goes on, exit 1
cat > "$tmp/flicker0" <<'EOS'
#!/bin/sh
while [ $# -gt 1 ]; do [ "$1" = --json ] && json=$2; shift; done
echo '{"schema": "spincam-flicker/1", "sources": []}' > "$json"
EOS
chmod +x "$tmp/flicker0"
expect_status 1 timeout 60 "$SPINCAM" rig sweep --port "$tmp/tty" --timeout 500ms --freqs 100,200 \
    --capture "$tmp/capture {step} {achieved} {out}" --flicker "$tmp/flicker0" \
    --psf psf.tif --exposure 1ms --rpm 15000 --csv "$tmp/none.csv"
expect_err "step 0 (100.000000 Hz): failed: $tmp/step-000.tif: the flicker analysis found no source in the frame"
expect_err "2 of 2 steps failed (reasons in $tmp/none.csv); run again with --resume to measure them"
grep -q '^1,failed,200.000000,.*,"[^"]*step-001.tif","[^"]*step-001.tif: the flicker analysis found no source in the frame"$' "$tmp/none.csv" \
    || { cat "$tmp/none.csv"; fail "failed row"; }
expect_out "failed: $tmp/step-001.tif: the flicker analysis found no source"
expect_out "no frequency was measured within 0.5 %"
# --source must be X,Y
expect_status 2 "$SPINCAM" rig sweep --port "$tmp/tty" --freqs 100 --capture true --psf psf.tif \
    --exposure 1ms --rpm 15000 --csv "$tmp/x.csv" --source 12
expect_err "--source: '12': expected X,Y in pixels"
expect_status 2 "$SPINCAM" rig sweep --port "$tmp/tty" --freqs 100 --capture true --psf psf.tif \
    --exposure 1ms --rpm 15000 --csv "$tmp/x.csv" --resume --force
expect_err "give one"

# the board disappears during step 2: exit 1, rows 0 and 1 kept
cat > "$tmp/capture2" <<EOS
#!/bin/sh
[ "\$1" = 2 ] && kill $sim
exec "$tmp/capture" "\$@"
EOS
chmod +x "$tmp/capture2"
expect_status 1 timeout 60 "$tmp/sweep" --timeout 300ms --freqs 100,1kHz,2kHz,96kHz \
    --capture "$tmp/capture2 {step} {achieved} {out}" --csv "$tmp/cut.csv"
expect_no_crash
expect_err "step 2 (2000.000000 Hz): the rig stopped answering"
expect_err "2 of 4 steps measured and kept in $tmp/cut.csv"
grep -c '^[01],ok,' "$tmp/cut.csv" | grep -qx 2 || { cat "$tmp/cut.csv"; fail "the CSV should keep rows 0 and 1"; }
