# The calibration checks of issue 13 beyond spincam calibrate's own image: a spinning
# frame with faint lobes given as the calibration image, a saved calibration (--calib)
# that is not stationary, and the same checks silent on a faint but stationary one.
. "$top_srcdir/tests/prelude.sh"

D="$fixtures/default"
DEF="--exposure 0.95ms --rpm 15000 --direction ccw"
# star NAME PHOTONS LOBE_FRACTION: a 700x700 steady lamp, lobes at 300 px; the frame's
# lobes swept over 85.5 deg, the calibration image's lobes at LOBE_FRACTION of full scale.
star() {
    cat >"$tmp/$1.json" <<JSON
{"sensor": {"width": 700, "height": 700, "preset": "mv-2056x1542", "effects": ["all"]},
 "optics": {"psf": "star", "lobes": 4, "radius_px": 300, "width_px": 1.5},
 "rotation": {"rpm": 15000, "exposure": "0.95ms", "direction": "ccw", "start_angle": "-4deg"},
 "sources": [{"position": [350, 350], "photons": $2, "waveform": {"type": "dc"}}],
 "calibration": {"frames_averaged": 1, "lobe_peak_fraction": $3}}
JSON
    "$SPINCAM" simulate "$tmp/$1.json" -o "$tmp/$1.tif" --psf-out "$tmp/$1.psf.tif" --seed 3 2>"$tmp/sim.err" ||
        { cat "$tmp/sim.err" >&2; fail "simulate $1"; }
}

# A spinning frame whose swept lobes are faint (17 x the noise, under the 20 x the arc
# tests need): their 6 deg width along the arc (31 px at radius 300) names it.
star faint 1e6 0.003
expect_status 1 "$SPINCAM" calibrate "$tmp/faint.tif" -o "$tmp/c.json"
expect_no_crash
expect_err "$tmp/faint.tif looks like a frame taken while the grating spun"
expect_err "wide along their arc at radius 300 px, but a stationary calibration's lobes are spots (at most 24 px)"
[ ! -e "$tmp/c.json" ] || fail "a refused calibration was written"
# ... and its stationary calibration image, as faint (10 x the noise), is accepted.
expect_status 0 "$SPINCAM" calibrate "$tmp/faint.psf.tif" -o "$tmp/c.json"
expect_out "lobe SNR 1"
! grep -q "looks like" "$tmp/err" || fail "a faint stationary calibration named a spinning frame"

# A saved calibration is checked again when read back (--calib): as written, accepted ...
expect_status 0 "$SPINCAM" calibrate "$D/psf.tif" -o "$tmp/cal.json"
expect_status 0 "$SPINCAM" flicker "$D/frame.tif" --calib "$tmp/cal.json" $DEF -q
# ... with lobes 2 deg wide (41 px at 1182 px): refused, naming the JSON;
sed -e 's/"angular_fwhm_deg":[[:space:]]*0.11/"angular_fwhm_deg": 2.0/' -e 's/cal.kernel0/wide.kernel0/' \
    "$tmp/cal.json" >"$tmp/wide.json"
cp "$tmp/cal.kernel0.tif" "$tmp/wide.kernel0.tif"
grep -q '"angular_fwhm_deg": 2.0' "$tmp/wide.json" || fail "test set-up: angular_fwhm_deg not replaced"
expect_status 1 "$SPINCAM" flicker "$D/frame.tif" --calib "$tmp/wide.json" $DEF --json "$tmp/r.json"
expect_err "$tmp/wide.json looks like a frame taken while the grating spun"
expect_err "2.00 deg (41 px) wide along their arc"
[ ! -e "$tmp/r.json" ] || fail "a refused calibration left a report"
# ... with the frame itself as its kernel: its dashed arcs name it.
# (without the kernel's checksum, which would refuse the swapped kernel before the check)
sed -e 's/cal.kernel0/spin.kernel0/' -e '/kernel_checksum/d' "$tmp/cal.json" >"$tmp/spin.json"
cp "$D/frame.tif" "$tmp/spin.kernel0.tif"
expect_status 1 "$SPINCAM" flicker "$D/frame.tif" --calib "$tmp/spin.json" $DEF -q
expect_err "$tmp/spin.json looks like a frame taken while the grating spun"
expect_err "separate stretches"

# The sample from another simulator: three lamps swept, lobes 18 x the noise.
samples=${SPINCAM_SAMPLES:-$top_srcdir/../shared/samples}
[ -d "$samples" ] || samples=/work/shared/samples
if [ -d "$samples/three_colours_cw" ]; then
    expect_status 1 "$SPINCAM" calibrate "$samples/three_colours_cw/frame.tif" -o "$tmp/c3.json"
    expect_err "frame.tif looks like a frame taken while the grating spun"
    expect_err "(55 px) wide along their arc"
    expect_status 0 "$SPINCAM" calibrate "$samples/three_colours_cw/psf.tif" -o "$tmp/c3.json"
else
    echo "cli_consistency_calib: samples not found ($samples): the sample case is skipped" >&2
fi
