# A calibration on disk: calibrate -> calib.json -> flicker --calib gives the report that
# calibrating from the PSF image in the same run gives, and the truth's flicker; a JSON
# moved without its kernels, beside another calibration's kernels, naming a kernel in
# another directory, or describing a grating the solver does not model (period_deg 180,
# lobes off the period) is refused with the file and what is wrong.
. "$top_srcdir/tests/prelude.sh"

cd "$tmp"
scene() { # scene FILE X Y FREQ
    cat >"$1" <<JSON
{"sensor": {"width": 400, "height": 320},
 "optics": {"psf": "star", "lobes": 4, "radius_px": 140, "width_px": 1.5},
 "rotation": {"rpm": 15000, "exposure": "0.95ms", "direction": "cw", "start_angle": "-4deg"},
 "sources": [{"position": [$2, $3], "photons": 1e7,
              "waveform": {"type": "square", "frequency": "$4", "duty": 0.3}}]}
JSON
}
scene a.json 200 160 8kHz
scene b.json 190 150 5kHz
expect_status 0 "$SPINCAM" simulate a.json -o frame.tif --psf-out psf.tif --truth truth.json
expect_status 0 "$SPINCAM" simulate b.json -o frame-b.tif --psf-out psf-b.tif --truth truth-b.json
mkdir cal other
expect_status 0 "$SPINCAM" calibrate psf.tif -o cal/calib.json
expect_status 0 "$SPINCAM" calibrate psf-b.tif -o other/calib.json
rig="--exposure 0.95ms --rpm 15000 --direction cw"
# The reports without the run's header (its time stamp and calibration file), and JSON
# without the time stamp.
reports() { sed -n '/^frame/,$p' "$1"; }
untimed() { grep -v '"timestamp_utc"' "$1"; }

# The round trip: the same report as --psf, and the simulated 8 kHz, 30 % duty square
# (frequency within 0.5 %: 7.6 periods in the record; duty within 2 points).
expect_status 0 "$SPINCAM" flicker frame.tif --psf psf.tif $rig
reports "$tmp/out" >from-psf.txt
grep -q "duty cycle" from-psf.txt || fail "test set-up: no report in the output"
expect_status 0 "$SPINCAM" flicker frame.tif --calib cal/calib.json $rig --json report.json
reports "$tmp/out" >from-calib.txt
cmp -s from-calib.txt from-psf.txt || { diff from-psf.txt from-calib.txt >&2; fail "--calib and --psf reports differ"; }
f=$(sed -n 's/.*"frequency_hz":[[:space:]]*\([0-9.e+-]*\).*/\1/p' report.json | head -1)
awk -v f="$f" 'BEGIN { exit !(f > 7960 && f < 8040) }' || fail "round trip: fundamental $f Hz, truth 8000"
expect_out "duty cycle"
d=$(sed -n 's/^  duty cycle *\([0-9.]*\) %.*/\1/p' "$tmp/out")
awk -v d="$d" 'BEGIN { exit !(d > 28 && d < 32) }' || fail "round trip: duty $d %, truth 30"

# --threads: frames analysed at once report exactly what one thread reports, messages in
# frame order (a missing frame among them).
expect_status 1 "$SPINCAM" flicker frame.tif frame-b.tif missing.tif frame.tif --calib cal/calib.json $rig \
    --json one.json
reports "$tmp/out" >one.out
cp "$tmp/err" one.err
expect_status 1 "$SPINCAM" flicker frame.tif frame-b.tif missing.tif frame.tif --calib cal/calib.json $rig \
    --json three.json --threads 3
reports "$tmp/out" >three.out
cmp -s three.out one.out || fail "--threads 3 changed the text report"
cmp -s "$tmp/err" one.err || { diff one.err "$tmp/err" >&2; fail "--threads 3 changed the messages"; }
untimed three.json >three.untimed
untimed one.json >one.untimed
cmp -s three.untimed one.untimed || fail "--threads 3 changed the JSON report"
grep -q "missing.tif" one.err || fail "the missing frame was not reported"
expect_status 2 "$SPINCAM" flicker frame.tif --calib cal/calib.json $rig --threads 0
expect_err "--threads"

# Moved alone: refused, saying that the kernels must come along.
mkdir moved
cp cal/calib.json moved/
expect_status 1 "$SPINCAM" flicker frame.tif --calib moved/calib.json $rig
expect_err "moved/calib.json: sources[0]: its kernel must lie beside it"
expect_no_crash
# Beside another calibration's kernel of the same name: refused by its checksum.
cp cal/calib.json other/calib.json
expect_status 1 "$SPINCAM" flicker frame.tif --calib other/calib.json $rig
expect_err "other/calib.json: sources[0]: other/calib.kernel0.tif is not the kernel this calibration was written with"
# Moved with its kernel: works.
cp cal/calib.kernel0.tif moved/
expect_status 0 "$SPINCAM" flicker frame.tif --calib moved/calib.json $rig
# A kernel named with a directory (here an absolute path) is not beside the JSON.
sed "s|\"calib.kernel0.tif\"|\"$tmp/cal/calib.kernel0.tif\"|" cal/calib.json >cal/abs.json
expect_status 1 "$SPINCAM" flicker frame.tif --calib cal/abs.json $rig
expect_err "is not a file name: a calibration's kernels lie beside its JSON"
# A file of before the checksum still loads.
grep -v kernel_checksum cal/calib.json >cal/old.json
expect_status 0 "$SPINCAM" flicker frame.tif --calib cal/old.json $rig
reports "$tmp/out" >old.txt
cmp -s old.txt from-psf.txt || fail "a calibration without a checksum gives another report"

# The grating's geometry: period_deg 180 (a single-axis grating's) is refused, not
# analysed as if the lobes lay 90 deg apart.
sed 's/"period_deg":[[:space:]]*90/"period_deg": 180/' cal/calib.json >cal/p180.json
grep -q '"period_deg": 180' cal/p180.json || fail "test set-up: no period_deg to change"
expect_status 1 "$SPINCAM" flicker frame.tif --calib cal/p180.json $rig
expect_err "cal/p180.json: sources[0]: period_deg is 180: spincam models a double-axis grating"
# A fifth lobe: a double-axis grating has four.
sed 's/"lobes":[[:space:]]*\[{/"lobes": [{"angle_deg": 0, "radius_px": 1000, "measured": false}, {/' cal/calib.json >cal/l5.json
cmp -s cal/l5.json cal/calib.json && fail "test set-up: no lobe added"
expect_status 1 "$SPINCAM" flicker frame.tif --calib cal/l5.json $rig
expect_err "cal/l5.json: sources[0]: 5 lobes: a double-axis grating has 1 to 4"
# Nine lobes, more than the array holds, get the same reason (not "1 to 8").
extra='{"angle_deg": 0, "radius_px": 1000, "measured": false}, '
sed "s/\"lobes\":[[:space:]]*\[{/\"lobes\": [$extra$extra$extra$extra$extra{/" cal/calib.json >cal/l9.json
expect_status 1 "$SPINCAM" flicker frame.tif --calib cal/l9.json $rig
expect_err "cal/l9.json: sources[0]: 9 lobes: a double-axis grating has 1 to 4"
# Lobe 1 moved 15 deg off lobe 0 + 90 deg.
awk 'BEGIN { n = 0 } /"angle_deg"/ { n++; if (n == 2) { sub(/"angle_deg":[[:space:]]*[-0-9.e+]*/, "\"angle_deg\": 75") } } { print }' \
    cal/calib.json >cal/lobe.json
cmp -s cal/lobe.json cal/calib.json && fail "test set-up: no lobe angle changed"
expect_status 1 "$SPINCAM" flicker frame.tif --calib cal/lobe.json $rig
expect_err "lobe k must lie k periods from lobe 0"
echo "calibration files: ok"
