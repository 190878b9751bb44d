# Issue 11: a source the analysis refuses by itself (here a red LED 40 px from a white
# phosphor one: the red lobe band lies inside the white's over the whole sweep, so none of
# its sweep is seen clear of the white's arcs) does not fail the run while another source
# is measured and no --source names it: exit 0, the refusal in the text, JSON and CSV
# reports (with its position and reason), the white LED's figures within the issue's
# tolerances. Named with --source, the refused source fails the run (exit 1).
. "$top_srcdir/tests/prelude.sh"

expect_status 0 "$SPINCAM" simulate "$top_srcdir/tests/scenes/multi-refused.json" --seed 5 -o "$tmp/f.tif" \
    --psf-out "$tmp/p.tif"
expect_status 0 "$SPINCAM" calibrate "$tmp/p.tif" -o "$tmp/cal.json"
expect_out "2 sources"
rig="--calib $tmp/cal.json --rpm 4000 --exposure 3ms --direction ccw"
# shellcheck disable=SC2086
expect_status 0 "$SPINCAM" flicker "$tmp/f.tif" $rig --json "$tmp/r.json" --csv "$tmp/r.csv"
expect_err "refused: "
expect_err "source at (1040.0, 760.0)"
expect_err "under the 25 % needed to analyse it"
expect_no_crash
grep -q "^  refused  *source at (1040.0, 760.0)" "$tmp/out" || { cat "$tmp/out" >&2; fail "text report lacks the refused source"; }
# the measured one: a 2 kHz sine of 30 % depth (flicker index 0.3 / pi)
line=$(awk '$1 ~ /f\.tif$/ && $2 == 0 { print }' "$tmp/out")
set -- $line
echo "white: f0 $5 Hz, PF $6 %, FI $7"
awk -v f="$5" -v p="$6" -v i="$7" 'BEGIN { exit !(f > 1990 && f < 2010 && p > 27 && p < 33 && i > 0.0655 && i < 0.1255) }' ||
    fail "white LED: f0 $5 Hz, PF $6 %, FI $7 (truth 2000 Hz, 30 %, 0.0955)"
awk '$1 ~ /f\.tif$/ && $2 == 1 { found = ($5 == "refused") } END { exit !found }' "$tmp/out" ||
    fail "the table does not show source 1 refused"
# JSON: source 1 refused with its reason and position, source 0 with no refusal
grep -q '"refused":[[:space:]]*"source at (1040.0, 760.0)[^"]*under the 25 % needed' "$tmp/r.json" ||
    { cat "$tmp/r.json" >&2; fail "JSON lacks the refused source"; }
grep -q '"refused":[[:space:]]*null' "$tmp/r.json" || fail "JSON: the measured source is not marked as not refused"
# CSV: the header's last column is the refusal; source 1's row carries it, source 0's is empty
head -1 "$tmp/r.csv" | grep -q ',refused$' || fail "CSV header lacks the refused column"
grep -q '^[^,]*f\.tif,1,1040,760,.*under the 25 % needed' "$tmp/r.csv" || { cat "$tmp/r.csv" >&2; fail "CSV lacks the refused row"; }
grep -q '^[^,]*f\.tif,0,1000,760,.*,$' "$tmp/r.csv" || fail "CSV: source 0's row is not an analysed one"

# named: the refusal is an error
# shellcheck disable=SC2086
expect_status 1 "$SPINCAM" flicker "$tmp/f.tif" $rig --source 1000,760 --source 1040,760
expect_err "source at (1040.0, 760.0)"
expect_err "under the 25 % needed to analyse it"
expect_no_crash
# naming only the measured one is not
# shellcheck disable=SC2086
expect_status 0 "$SPINCAM" flicker "$tmp/f.tif" $rig --source 1000,760
