# spincam flicker on bad input (issue 5, item 7): frames from spincam simulate that are cut
# off, empty, saturated, lobeless or too fast, and absurd options. Each gives a clear
# message or a report that says what it could not determine, the exit status of
# DESIGN.md (1 data, 2 usage), and never a NaN in --json.
. "$top_srcdir/tests/prelude.sh"

# scene NAME POSITION PHOTONS WAVEFORM [PSF]: a small star-PSF scene with all sensor effects
# (12-bit, saturation at full scale), rendered to NAME.tif and its calibration NAME.psf.tif.
scene() {
    psf=${5:-'"psf": "star", "lobes": 4, "radius_px": 40, "width_px": 1.5'}
    cat >"$tmp/$1.json" <<JSON
{"sensor": {"width": 200, "height": 160, "preset": "mv-2056x1542", "effects": ["all"]},
 "optics": {$psf},
 "rotation": {"rpm": 15000, "exposure": "0.95ms", "direction": "ccw", "start_angle": "-4deg"},
 "sources": [{"position": $2, "photons": $3, "waveform": $4}]}
JSON
    "$SPINCAM" simulate "$tmp/$1.json" -o "$tmp/$1.tif" --psf-out "$tmp/$1.psf.tif" --seed 3 \
        2>"$tmp/sim.err" || { cat "$tmp/sim.err" >&2; fail "simulate $1"; }
}
# no_nan FILE: the JSON report holds no NaN or infinity (n/a values are null + a reason).
no_nan() {
    [ -s "$1" ] || fail "$1: no JSON report written"
    ! grep -E -i -q ':[[:space:]]*-?(nan|inf)' "$1" || fail "$1: NaN or infinity in the JSON"
    grep -q '"schema":[[:space:]]*"spincam-flicker/2"' "$1" || fail "$1: no schema"
}
run() { expect_status "$1" "$SPINCAM" flicker "$2" --psf "$3" --exposure 0.95ms --rpm 15000 ${4:-}; }

SQ='{"type": "square", "frequency": "5kHz", "duty": 0.5}'
scene good '[100, 80]' 3e6 "$SQ"

# The good scene itself: 5 kHz within 0.2 % (a 0.95 ms record holds ~4.75 periods, the
# CRB is a few Hz), no saturation, nothing unresolved.
run 0 "$tmp/good.tif" "$tmp/good.psf.tif" "--json $tmp/good.j -q"
no_nan "$tmp/good.j"
f=$(sed -n 's/.*"fundamental_hz":[[:space:]]*\([0-9.e+-]*\),*$/\1/p' "$tmp/good.j")
awk -v f="$f" 'BEGIN { exit !(f > 4990 && f < 5010) }' || fail "good scene: fundamental $f Hz, want 5000 +- 10"
grep -q '"saturated_pixels":[[:space:]]*0' "$tmp/good.j" || fail "good scene: saturation reported"
grep -q '"unresolved_flicker":[[:space:]]*false' "$tmp/good.j" || fail "good scene: unresolved flicker reported"
grep -q '"usable_fraction":[[:space:]]*1,' "$tmp/good.j" || fail "good scene: usable fraction not 1"
grep -q '"start_angle_estimated":[[:space:]]*true' "$tmp/good.j" || fail "good scene: start angle not flagged as estimated"
# The series CSV carries the signal, the recovery's impulse response (unit sum) and the spectrum.
run 0 "$tmp/good.tif" "$tmp/good.psf.tif" "--series $tmp/good.csv -q"
awk -F, '$3 == "impulse" { s += $6; n++ } END { exit !(n > 2 && s > 0.999 && s < 1.001) }' "$tmp/good.csv" ||
    fail "good scene: impulse rows missing or not of unit sum"
grep -q ',signal,' "$tmp/good.csv" && grep -q ',spectrum,' "$tmp/good.csv" || fail "good scene: CSV series missing"

# 1. Calibration images cut off by the border.
# Lobes cut: one lobe off the image; it is inferred from the PSF's period and the frame
# still gives the right frequency.
scene lobecut '[100, 12]' 3e6 "$SQ"
run 0 "$tmp/good.tif" "$tmp/lobecut.psf.tif" "--json $tmp/lobecut.j -q"
no_nan "$tmp/lobecut.j"
f=$(sed -n 's/.*"fundamental_hz":[[:space:]]*\([0-9.e+-]*\),*$/\1/p' "$tmp/lobecut.j")
awk -v f="$f" 'BEGIN { exit !(f > 4990 && f < 5010) }' || fail "cut lobes: fundamental $f Hz, want 5000 +- 10"
# The source itself off the image (only its lobes land on it): refused, file named.
scene srcoff '[-3, 80]' 3e6 "$SQ"
run 1 "$tmp/good.tif" "$tmp/srcoff.psf.tif" "--json $tmp/srcoff.j"
expect_err "spincam flicker: $tmp/srcoff.psf.tif: no spot with diffraction lobes"
expect_err "a source off the image"
expect_no_crash
[ ! -e "$tmp/srcoff.j" ] || fail "a refused calibration left a JSON report"

# 2. A frame with no point source (too dim to rise above the noise).
scene dark '[100, 80]' 30 "$SQ"
run 1 "$tmp/dark.tif" "$tmp/good.psf.tif" "--json $tmp/dark.j"
expect_err "spincam flicker: $tmp/dark.tif: no point source found"
[ ! -e "$tmp/dark.j" ] || fail "an empty frame left a JSON report"

# 3. A saturated frame: the report says the levels are clipped, level metrics are n/a.
# (The source finder takes a clipped arc plateau of this frame for a DC spot, and that point
# is refused for having no lobe ring about it: the source is given.)
scene sat '[100, 80]' 3e9 "$SQ"
run 0 "$tmp/sat.tif" "$tmp/good.psf.tif" "--json $tmp/sat.j --source 100,80"
expect_out "saturated frame:"
expect_out "percent flicker                n/a:"
no_nan "$tmp/sat.j"
grep -q '"saturated_pixels":[[:space:]]*[1-9]' "$tmp/sat.j" || fail "saturated frame: no saturated_pixels"
grep -q '"percent_flicker":[[:space:]]*null' "$tmp/sat.j" || fail "saturated frame: percent flicker given"
grep -q '"percent_flicker_na":[[:space:]]*".*saturated' "$tmp/sat.j" || fail "saturated frame: no reason"

# 4. A PSF with no lobes (a plain point image): refused with the reason.
scene point '[100, 80]' 3e6 "$SQ" '"psf": "point"'
run 1 "$tmp/good.tif" "$tmp/point.psf.tif"
expect_err "spincam flicker: $tmp/point.psf.tif:"
expect_err "no spot with diffraction lobes"
expect_no_crash

# 5. Exposure or rpm missing or absurd: usage errors (2) naming the option.
expect_status 2 "$SPINCAM" flicker "$tmp/good.tif" --psf "$tmp/good.psf.tif" --rpm 15000
expect_err "--exposure is required"
expect_status 2 "$SPINCAM" flicker "$tmp/good.tif" --psf "$tmp/good.psf.tif" --exposure 0.95ms
expect_err "--rpm is required"
expect_status 2 "$SPINCAM" flicker "$tmp/good.tif" --psf "$tmp/good.psf.tif" --exposure 0.95ms --rpm 0
expect_err "--rpm"
expect_status 2 "$SPINCAM" flicker "$tmp/good.tif" --psf "$tmp/good.psf.tif" --exposure 1min --rpm 15000
expect_err "absurd"
# Too slow to sweep the lobes over any pixels: the options are named with the sweep.
expect_status 2 "$SPINCAM" flicker "$tmp/good.tif" --psf "$tmp/good.psf.tif" --exposure 0.95ms --rpm 1
expect_err "--rpm 1 with --exposure 0.00095 s sweeps 0.0057 deg"
expect_status 2 "$SPINCAM" flicker "$tmp/good.tif" --psf "$tmp/good.psf.tif" --exposure 1ns --rpm 15000
expect_err "too little to recover a signal"
# A wrong (10x) exposure sweeps past the PSF's period while the frame's arcs span 85.5 deg:
# refused, both named, no report written (tests/cli_consistency.sh has the other cases).
expect_status 1 "$SPINCAM" flicker "$tmp/good.tif" --psf "$tmp/good.psf.tif" --exposure 9.5ms \
    --rpm 15000 --json "$tmp/long.j" -q
expect_err "--rpm 15000 and --exposure 9.5 ms sweep 855 deg, past the PSF's 90 deg period"
expect_err "largest exposure that fits"
[ ! -e "$tmp/long.j" ] || fail "a refused sweep left a JSON report"

# 6. Flicker beyond the resolvable limit (300 kHz, fs ~64 kS/s here; one period is 0.2 px
# of arc, so the frame shows a steady-looking source): the report says it found no
# flicker or flicker above the resolvable limit, states a resolvable limit below 300 kHz,
# and invents no fundamental.
scene fast '[100, 80]' 3e6 '{"type": "square", "frequency": "300kHz", "duty": 0.5}'
run 0 "$tmp/fast.tif" "$tmp/good.psf.tif" "--json $tmp/fast.j"
grep -q "no flicker\|flicker above the resolvable limit" "$tmp/out" || fail "fast flicker: neither no flicker nor above the limit"
expect_out "resolvable limit"
no_nan "$tmp/fast.j"
r=$(sed -n 's/.*"resolvable_hz":[[:space:]]*\([0-9.e+-]*\),*$/\1/p' "$tmp/fast.j" | head -1)
awk -v r="$r" 'BEGIN { exit !(r > 0 && r < 300000) }' || fail "fast flicker: resolvable limit $r Hz, want below 300 kHz"
grep -q '"flicker_detected":[[:space:]]*false' "$tmp/fast.j" || fail "fast flicker: an aliased fundamental reported"
# The steady lamp of the fixture scenes: no flicker detected, no NaN. (Its recovered
# Mod% is not yet below 1: see analysis/flicker-e2e.md.)
"$SPINCAM" simulate "$fixtures/scenes/dc-lamp.json" -o "$tmp/dc.tif" --psf-out "$tmp/dc.psf.tif" \
    --seed 4 2>"$tmp/sim.err" || { cat "$tmp/sim.err" >&2; fail "simulate dc-lamp"; }
exp=$(sed -n 's/.*"exposure":[[:space:]]*"\([^"]*\)".*/\1/p' "$fixtures/scenes/dc-lamp.json")
rpm=$(sed -n 's/.*"rpm":[[:space:]]*"*\([0-9.]*\).*/\1/p' "$fixtures/scenes/dc-lamp.json")
expect_status 0 "$SPINCAM" flicker "$tmp/dc.tif" --psf "$tmp/dc.psf.tif" --exposure "$exp" --rpm "$rpm" \
    --json "$tmp/dc.j" -q
no_nan "$tmp/dc.j"
grep -q '"flicker_detected":[[:space:]]*false' "$tmp/dc.j" || fail "steady lamp: flicker detected"
expect_no_crash
