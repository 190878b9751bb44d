# Resuming a sweep CSV, `spincam rig report` of an unfinished one, and --clock-hz.
. "$top_srcdir/tests/prelude.sh"
. "$top_srcdir/tests/rig_simboard.sh"
make_standins
start_proxied
run() { want=$1; shift; expect_status "$want" timeout 60 "$tmp/sweep" --timeout 500ms --capture "$tmp/capture {step} {achieved} {out}" "$@"; }
# a sweep whose capture fails at step 2 (a camera that is not ready): recorded failed
cat > "$tmp/capture-flaky" <<EOS
#!/bin/sh
[ "\$1" = 2 ] && [ ! -e "$tmp/camera-ready" ] && { echo "camera busy" >&2; exit 3; }
exec "$tmp/capture" "\$@"
EOS
chmod +x "$tmp/capture-flaky"
expect_status 1 timeout 60 "$tmp/sweep" --timeout 500ms --freqs 100,1kHz,2kHz,4kHz --retries 1 \
    --capture "$tmp/capture-flaky {step} {achieved} {out}" --csv "$tmp/s.csv"
expect_err "step 2 (2000.000000 Hz): failed: the capture command failed (exit status 3)"
grep -q '^2,failed,' "$tmp/s.csv" || { cat "$tmp/s.csv"; fail "failed row"; }

# the unfinished sweep has a report: text, JSON, never nan
expect_status 0 "$SPINCAM" rig report "$tmp/s.csv" --json "$tmp/s.json"
expect_out "temporal-resolution sweep: 4 steps (3 measured, 1 failed), tolerance 0.5 %"
expect_out "failed: the capture command failed (exit status 3)"
expect_out "highest frequency measured within 0.5 %: 4000.000000 Hz (every step up to 1000.000000 Hz)"
if grep -qi nan "$tmp/out" "$tmp/s.json"; then cat "$tmp/out"; fail "nan in the report"; fi
grep -q '"status":[[:space:]]*"failed"' "$tmp/s.json" || fail "JSON: failed step"
# fontconfig (under cairo's text) keeps its cache to the end: a sanitizer build's leak
# check would count it against us, so it is off for this one run
if ASAN_OPTIONS="${ASAN_OPTIONS:+$ASAN_OPTIONS:}detect_leaks=0" "$SPINCAM" rig report "$tmp/s.csv" \
    --plot "$tmp/s.png" >/dev/null 2>"$tmp/err"; then
    [ "$(head -c 8 "$tmp/s.png" | od -An -tx1 | tr -d ' \n')" = 89504e470d0a1a0a ] || fail "--plot: not a PNG"
else
    expect_err "built without cairo"
fi

# a crash in the middle of a write leaves an unfinished last line: reported without
# it, and dropped (never a finished row) when the sweep resumes
cp "$tmp/s.csv" "$tmp/s.full"
printf '3,ok,4000.000000,0.5000' >> "$tmp/s.csv"
expect_status 0 "$SPINCAM" rig report "$tmp/s.csv"
expect_err "its last line is unfinished"

# --resume with another plan: refused, both values named
run 1 --freqs 100,1kHz,2kHz,4kHz --duty 0.25 --csv "$tmp/s.csv" --resume
expect_err "step 0 was measured with duty 0.500000, this sweep asks for 0.250000: a different plan"
run 1 --freqs 100,1500,2kHz,4kHz --csv "$tmp/s.csv" --resume
expect_err "step 1 was measured with frequency 1000.000000 Hz, this sweep asks for 1500.000000 Hz"
run 1 --freqs 100,1kHz,2kHz,4kHz --clock-hz 16.032MHz --csv "$tmp/s.csv" --resume
expect_err "a board clock of 16000000.000 Hz, this sweep uses 16032000.000 Hz (--clock-hz)"
run 1 --freqs 100,1kHz --csv "$tmp/s.csv" --resume
expect_err "holds step 2, this sweep has 2 steps"

# resumed: the unfinished line dropped, only step 2 measured again, the kept rows
# byte for byte what they were
: > "$tmp/captures.log"
touch "$tmp/camera-ready"
run 0 --freqs 100,1kHz,2kHz,4kHz --csv "$tmp/s.csv" --resume
expect_err "resuming $tmp/s.csv: 3 of 4 steps measured, 1 to go"
expect_err "its last line is unfinished (23 bytes, cut by a crash?): dropped"
[ "$(cat "$tmp/captures.log")" = 2 ] || { cat "$tmp/captures.log"; fail "resume measured other steps"; }
head -c "$(wc -c < "$tmp/s.full")" "$tmp/s.csv" | cmp -s - "$tmp/s.full" || fail "the kept rows changed"
expect_out "highest frequency measured within 0.5 %: 4000.000000 Hz (every step up to 4000.000000 Hz)"
expect_status 0 "$SPINCAM" rig report "$tmp/s.csv"
expect_out "4 steps (4 measured, 0 failed)"

# a sweep CSV written before the tolerance column was in percent: "tolerance" holds
# the ratio (0.005 for 0.5 %). Made here from the interrupted sweep's rows.
old_csv() {
    awk -F, -v tol="$2" 'BEGIN { OFS = "," } NR == 1 { sub(/,tolerance_percent,/, ",tolerance,") }
        NR > 1 { $6 = tol } { print }' "$1"
}
old_csv "$tmp/s.full" 0.005 > "$tmp/old.csv"
head -1 "$tmp/old.csv" | grep -q ',clock_hz,tolerance,achieved_hz,' || fail "the older CSV was not made"
cp "$tmp/old.csv" "$tmp/old.before"
# reported as it is (0.5 %), and left as it is
expect_status 0 "$SPINCAM" rig report "$tmp/old.csv" --json "$tmp/old.json"
expect_out "temporal-resolution sweep: 4 steps (3 measured, 1 failed), tolerance 0.5 %"
grep -q '"tolerance_percent":[[:space:]]*0.5,' "$tmp/old.json" || { cat "$tmp/old.json"; fail "older CSV: tolerance in the JSON"; }
cmp -s "$tmp/old.csv" "$tmp/old.before" || fail "rig report changed the older CSV"
# its plan is 0.5 %: another tolerance is refused with both values, nothing changed
run 1 --freqs 100,1kHz,2kHz,4kHz --tolerance 2% --csv "$tmp/old.csv" --resume
expect_err "step 0 was measured with tolerance 0.5 %, this sweep asks for 2 %: a different plan"
cmp -s "$tmp/old.csv" "$tmp/old.before" || fail "a refused resume changed the older CSV"
# resumed: rewritten in the current layout (the same rows, tolerance 0.5), then the
# missing step appended; never a file of two layouts
: > "$tmp/captures.log"
run 0 --freqs 100,1kHz,2kHz,4kHz --csv "$tmp/old.csv" --resume
expect_err "$tmp/old.csv: an older sweep CSV (its tolerance column a ratio): rewritten with tolerance_percent"
expect_err "resuming $tmp/old.csv: 3 of 4 steps measured, 1 to go"
[ "$(cat "$tmp/captures.log")" = 2 ] || { cat "$tmp/captures.log"; fail "the older CSV's resume measured other steps"; }
head -c "$(wc -c < "$tmp/s.full")" "$tmp/old.csv" | cmp -s - "$tmp/s.full" || { cat "$tmp/old.csv"; fail "older CSV: rows not rewritten as the current layout writes them"; }
[ "$(awk -F, 'NR > 1 && $6 != "0.5"' "$tmp/old.csv" | wc -l)" = 0 ] || { cat "$tmp/old.csv"; fail "a row without tolerance_percent 0.5"; }
[ "$(wc -l < "$tmp/old.csv")" = 6 ] || { cat "$tmp/old.csv"; fail "older CSV resumed: a header and 5 rows"; }
expect_out "highest frequency measured within 0.5 %: 4000.000000 Hz (every step up to 4000.000000 Hz)"
# an older CSV of another tolerance (2 %): resumed with --tolerance 2 %
old_csv "$tmp/s.full" 0.02 > "$tmp/old2.csv"
run 0 --freqs 100,1kHz,2kHz,4kHz --tolerance 2% --csv "$tmp/old2.csv" --resume
[ "$(awk -F, 'NR > 1 && $6 != "2"' "$tmp/old2.csv" | wc -l)" = 0 ] || { cat "$tmp/old2.csv"; fail "2 % is not tolerance_percent 2"; }
expect_out "tolerance 2 %"

# the lowest step outside tolerance: the report says so, never "up to nan Hz"
awk -F, 'BEGIN { OFS = "," } NR == 2 { $14 = 0 } { print }' "$tmp/s.csv" > "$tmp/low.csv"
expect_status 0 "$SPINCAM" rig report "$tmp/low.csv"
expect_out "highest frequency measured within 0.5 %: 4000.000000 Hz (the lowest step, 100.000000 Hz, was not within it)"
# rows scored with two tolerances are not one sweep; both named in percent
awk -F, 'BEGIN { OFS = "," } NR == 3 { $6 = 1 } { print }' "$tmp/s.full" > "$tmp/mixed.csv"
expect_status 1 "$SPINCAM" rig report "$tmp/mixed.csv"
expect_err "step 0 was scored with tolerance 0.5 %, step 1 with 1 %: not one sweep"
# not a sweep CSV
printf 'a,b\n1,2\n' > "$tmp/other.csv"
expect_status 1 "$SPINCAM" rig report "$tmp/other.csv"
expect_err "$tmp/other.csv: not a spincam rig sweep CSV"
expect_status 2 "$SPINCAM" rig report

# --clock-hz: a board 0.2 % fast. The sweep asks the firmware for f x 16 MHz / clock so
# that the real frequency is f; achieved = clock / period, recorded with the clock.
: > "$tmp/proxy.log"
run 0 --freqs 100,1kHz --clock-hz 16.032MHz --csv "$tmp/clk.csv"
grep -q '^H SET FREQ 99.800399 DUTY 0.500000 #' "$tmp/proxy.log" || { grep '^H SET' "$tmp/proxy.log"; fail "SET with the clock"; }
# 16e6 / 99.800399 = 160320.6 cycles: the timer makes 160320 (/8 x 20040); 16032000 / 160320 = 100 Hz
grep -q '^0,ok,100.000000,0.500000,16032000.000,0.5,100.000000000,160320,' "$tmp/clk.csv" || { cat "$tmp/clk.csv"; fail "clock row"; }
