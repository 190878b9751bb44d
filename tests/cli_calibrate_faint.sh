# Issue 12 point 6 through the CLI: a calibration image whose brightest lobe pixel is ~5x its
# own noise (tests/scenes/acc-faintcal5x.json, see test_acc_faintcal5x.c) calibrates, with
# its two on-sensor lobes found and its kernel modelled, and flicker reads its frame; the
# same sensor with no light (photons 0: the black level and the 16-exposure average's noise
# only) and with a lobe-less DC spot of the faint image's brightness are refused (exit 1,
# the file named), and the faint calibration finds no source in the noise-only frame.
. "$top_srcdir/tests/prelude.sh"

cd "$tmp"
faint="$top_srcdir/tests/scenes/acc-faintcal5x.json"
variant() { # variant FILE OPTICS SOURCE-BRIGHTNESS CALIBRATION
    sed -e "s|\"optics\": {[^}]*}|\"optics\": $2|" -e "s|\"peak_lobe_electrons\": 3000|$3|" \
        -e "s|\"calibration\": {[^}]*}|\"calibration\": $4|" "$faint" >"$1"
}
variant noise.json '{"psf": "grating", "lines_per_mm": 531, "focal_length": "16mm", "blur_sigma_px": 1.0}' \
    '"photons": 0' '{"frames_averaged": 16, "scale": 1}'
variant point.json '{"psf": "point", "blur_sigma_px": 1.0}' '"photons": 1e6' \
    '{"frames_averaged": 16, "peak_fraction": 0.07}'
grep -q '"photons": 0' noise.json && grep -q '"point"' point.json || fail "scene variants not written"

expect_status 0 "$SPINCAM" simulate "$faint" -o frame.tif --psf-out psf.tif --seed 7
expect_status 0 "$SPINCAM" calibrate psf.tif -o calib.json
expect_out "lobes at"
grep -q '"kernel_model_noise"' calib.json || fail "the faint kernel is not modelled"
expect_status 0 "$SPINCAM" flicker frame.tif --calib calib.json --exposure 1.15ms --rpm 12000 --direction cw \
    --json report.json
f0=$(sed -n 's/.*"fundamental_hz":[[:space:]]*\([0-9.eE+-]*\).*/\1/p' report.json | head -n 1)
awk -v f="$f0" 'BEGIN { exit !(f > 39960 && f < 40040) }' || { cat report.json >&2; fail "fundamental $f0 Hz, not within 0.1 % of 40 kHz"; }
expect_status 0 "$SPINCAM" simulate noise.json -o noise-frame.tif --psf-out noise-psf.tif
expect_status 1 "$SPINCAM" calibrate noise-psf.tif -o noise-calib.json
expect_err "noise-psf.tif"
expect_err "no point source found"
expect_no_crash
[ ! -e noise-calib.json ] || fail "a calibration written for a noise-only image"
expect_status 1 "$SPINCAM" flicker noise-frame.tif --calib calib.json --exposure 1.15ms --rpm 12000 --direction cw
expect_err "noise-frame.tif"
expect_no_crash

expect_status 0 "$SPINCAM" simulate point.json -o point-frame.tif --psf-out point-psf.tif
expect_status 1 "$SPINCAM" calibrate point-psf.tif -o point-calib.json
expect_err "point-psf.tif"
expect_err "no spot with diffraction lobes"
expect_no_crash
exit 0
