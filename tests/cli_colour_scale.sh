# Issue 11 item 4: a calibration of one colour serving a lamp of another. A white
# phosphor LED calibrated, a red LED (5 kHz square, 30 % duty) in the frame 100 px away:
# its kernel is the white one stretched radially to the lobe radius the frame shows, and
# the waveform's shape holds (square: flicker index 1 - duty = 0.70, duty 30 %). A lamp
# whose frame shows no lobe ring cannot be scaled: refused, naming it.
. "$top_srcdir/tests/prelude.sh"

scenes="$top_srcdir/tests/scenes"
expect_status 0 "$SPINCAM" simulate "$scenes/colour-scale-white-cal.json" --seed 1005 -o "$tmp/white.tif" \
    --psf-out "$tmp/white_psf.tif"
expect_status 0 "$SPINCAM" simulate "$scenes/colour-scale-red-frame.json" --seed 5 -o "$tmp/red.tif"
expect_status 0 "$SPINCAM" flicker "$tmp/red.tif" --psf "$tmp/white_psf.tif" --exposure 3ms --rpm 4000 \
    --direction ccw
expect_out "has another colour: its kernel was scaled radially"
f0=$(awk 'index($0, "  fundamental") == 1 { print $2 }' "$tmp/out")
fi=$(awk 'index($0, "  flicker index") == 1 { print $3 }' "$tmp/out")
duty=$(awk 'index($0, "  duty cycle") == 1 { print $3 }' "$tmp/out")
echo "f0 $f0 Hz, flicker index $fi, duty $duty %"
awk -v f="$f0" 'BEGIN { exit !(f > 4975 && f < 5025) }' || fail "fundamental $f0 Hz, truth 5000 Hz (0.5 %)"
awk -v v="$fi" 'BEGIN { exit !(v > 0.67 && v < 0.73) }' || fail "flicker index $fi, truth 0.70 (tolerance 0.03)"
awk -v v="$duty" 'BEGIN { exit !(v > 27 && v < 33) }' || fail "duty $duty %, truth 30 % (tolerance 3 points)"

expect_status 0 "$SPINCAM" simulate "$scenes/colour-scale-red-noring.json" --seed 5 -o "$tmp/noring.tif"
expect_status 1 "$SPINCAM" flicker "$tmp/noring.tif" --psf "$tmp/white_psf.tif" --exposure 3ms --rpm 4000 \
    --direction ccw --source 1100,700
expect_err "source at (1100.0, 700.0): the calibration holds no lamp there"
expect_err "no lobe ring to scale its kernel to"
expect_no_crash
