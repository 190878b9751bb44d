# spincam flicker / calibrate refuse inputs that do not add up (issue 13), each mistake
# of the issue on the default fixture or a small simulated scene: exit 1, a message that
# names both facts, no report written. And the same checks stay silent on consistent
# input: the default fixture, the shared samples (when present) and simulated scenes.
. "$top_srcdir/tests/prelude.sh"

D="$fixtures/default"
flick() { # flick STATUS FRAME PSF [OPTIONS]: the default fixture's rotation unless given
    want=$1 frame=$2 psf=$3
    shift 3
    expect_status "$want" "$SPINCAM" flicker "$frame" --psf "$psf" --json "$tmp/r.json" "$@"
    expect_no_crash
    if [ "$want" = 1 ]; then
        [ ! -e "$tmp/r.json" ] || fail "a refused input left a JSON report"
    fi
    rm -f "$tmp/r.json"
}
json_num() { sed -n "s/.*\"$1\":[[:space:]]*\([0-9.e+-]*\),*\$/\1/p" "$2" | head -1; }
DEF="--exposure 0.95ms --rpm 15000 --direction ccw"

# The default fixture as it should be: no check fires, the report is the usual one.
expect_status 0 "$SPINCAM" flicker "$D/frame.tif" --psf "$D/psf.tif" $DEF --json "$tmp/auto.json"
f=$(json_num fundamental_hz "$tmp/auto.json")
awk -v f="$f" 'BEGIN { exit !(f > 95999 && f < 96001) }' || fail "default fixture: fundamental $f Hz"
! grep -q "moved\|stationary\|does not match" "$tmp/out" || fail "default fixture: a consistency note"

# 1. Frame and calibration image swapped.
flick 1 "$D/psf.tif" "$D/frame.tif" $DEF
expect_err "$D/frame.tif looks like a frame taken while the grating spun"
expect_err "separate stretches"
expect_status 1 "$SPINCAM" calibrate "$D/frame.tif" -o "$tmp/c.json"
expect_err "$D/frame.tif looks like a frame taken while the grating spun"
[ ! -e "$tmp/c.json" ] || fail "a refused calibration was written"
expect_status 0 "$SPINCAM" calibrate "$D/psf.tif" -o "$tmp/c.json"
flick 1 "$D/psf.tif" "$D/psf.tif" $DEF
expect_err "the lobes in the frame are stationary"
expect_err "looks like a calibration image"

# 2. rpm or exposure wrong: the sweep they give against the arcs the frame shows.
flick 1 "$D/frame.tif" "$D/psf.tif" --exposure 0.95ms --rpm 150000
expect_err "--rpm 150000 and --exposure 0.95 ms sweep 855 deg, past the PSF's 90 deg period"
expect_err "largest exposure that fits is 0.1 ms"
flick 1 "$D/frame.tif" "$D/psf.tif" --exposure 0.95ms --rpm 1500
expect_err "--rpm 1500 and --exposure 0.95 ms sweep 8.55 deg, but the arcs in the frame span 85."
flick 1 "$D/frame.tif" "$D/psf.tif" --exposure 2.4 --rpm 15000
expect_err "--exposure 2400 ms sweep 2.16e+05 deg, past the PSF's 90 deg period"
expect_err "a number without a unit is seconds"
expect_err "largest exposure that fits is 1 ms"

# 3. --source on empty sky: refused, the real source named; 5 px off: snapped, and the
# report is the automatic one (the issue: flicker index 0.69 -> 0.51 before).
flick 1 "$D/frame.tif" "$D/psf.tif" $DEF --source 5,5
expect_err "no source at (5.0, 5.0)"
expect_err "the nearest source in the frame is at (180.0, 160.0)"
expect_status 0 "$SPINCAM" flicker "$D/frame.tif" --psf "$D/psf.tif" $DEF --source 185,160 --json "$tmp/off.json"
expect_out "note: the source position (185.0, 160.0) was moved 5.0 px to the DC spot at (180.0, 160.0)"
! grep -q "crossing arcs" "$tmp/out" || fail "snapped source: crossing note with itself"
for k in fundamental_hz flicker_index percent_flicker; do
    [ "$(json_num $k "$tmp/off.json")" = "$(json_num $k "$tmp/auto.json")" ] ||
        fail "--source 5 px off: $k $(json_num $k "$tmp/off.json"), automatic $(json_num $k "$tmp/auto.json")"
done
expect_status 0 "$SPINCAM" flicker "$D/frame.tif" --psf "$D/psf.tif" $DEF --source 180,160 -q
! grep -q "moved" "$tmp/err" || fail "--source on the spot: moved"

# 4. Frame size and lobe radius, on small star scenes (width 200 or 180, radius 40 or 46).
star() { # star NAME WIDTH RADIUS
    cat >"$tmp/$1.json" <<JSON
{"sensor": {"width": $2, "height": 160, "preset": "mv-2056x1542", "effects": ["all"]},
 "optics": {"psf": "star", "lobes": 4, "radius_px": $3, "width_px": 1.5},
 "rotation": {"rpm": 15000, "exposure": "0.95ms", "direction": "ccw", "start_angle": "-4deg"},
 "sources": [{"position": [90, 80], "photons": 3e6, "waveform": {"type": "square", "frequency": "5kHz", "duty": 0.5}}]}
JSON
    "$SPINCAM" simulate "$tmp/$1.json" -o "$tmp/$1.tif" --psf-out "$tmp/$1.psf.tif" --seed 3 2>"$tmp/sim.err" ||
        { cat "$tmp/sim.err" >&2; fail "simulate $1"; }
}
star good 200 40
star narrow 180 40
star lens 200 46
flick 0 "$tmp/good.tif" "$tmp/good.psf.tif" $DEF
flick 1 "$tmp/narrow.tif" "$tmp/good.psf.tif" $DEF
expect_err "the frame is 180x160 but the calibration image is 200x160"
# the one-source calibration image may be a crop (DESIGN.md): a smaller one serves
flick 0 "$tmp/good.tif" "$tmp/narrow.psf.tif" $DEF
flick 1 "$tmp/lens.tif" "$tmp/good.psf.tif" $DEF
expect_err "the lobe radius does not match: other lens or other colour"
expect_err "the calibration's at 40."

# 5. A steady lamp: no flicker, and nothing that says otherwise.
"$SPINCAM" simulate "$fixtures/scenes/dc-lamp.json" -o "$tmp/dc.tif" --psf-out "$tmp/dc.psf.tif" --seed 4 \
    2>"$tmp/sim.err" || { cat "$tmp/sim.err" >&2; fail "simulate dc-lamp"; }
flick 0 "$tmp/dc.tif" "$tmp/dc.psf.tif" --exposure 10ms --rpm 1425
expect_out "no flicker: nothing rises above the noise"
expect_out "percent flicker                n/a: no flicker"
! grep -q "unresolved" "$tmp/out" || fail "steady lamp: unresolved alarm"

# Silence on consistent input: the project's simulated flicker scenes ...
for scene in pwm-dimming mains-120hz two-leds; do
    s="$fixtures/scenes/$scene.json"
    "$SPINCAM" simulate "$s" -o "$tmp/s.tif" --psf-out "$tmp/s.psf.tif" --seed 5 2>"$tmp/sim.err" ||
        { cat "$tmp/sim.err" >&2; fail "simulate $scene"; }
    exp=$(sed -n 's/.*"exposure":[[:space:]]*"\([^"]*\)".*/\1/p' "$s")
    rpm=$(sed -n 's/.*"rpm":[[:space:]]*"*\([0-9.]*\).*/\1/p' "$s")
    dir=$(sed -n 's/.*"direction":[[:space:]]*"\([a-z]*\)".*/\1/p' "$s")
    expect_status 0 "$SPINCAM" flicker "$tmp/s.tif" --psf "$tmp/s.psf.tif" --exposure "$exp" --rpm "$rpm" \
        --direction "${dir:-ccw}" -q || fail "$scene refused"
done
# ... and the independent samples, when shared/ lies beside the source tree.
samples=${SPINCAM_SAMPLES:-$top_srcdir/../shared/samples}
[ -d "$samples" ] || samples=/work/shared/samples
if [ -d "$samples/red10k_ccw" ] && [ -d "$samples/white40k_cw" ]; then
    flick 0 "$samples/red10k_ccw/frame.tif" "$samples/red10k_ccw/psf.tif" --exposure 2.4ms --rpm 6000 --direction ccw
    flick 0 "$samples/white40k_cw/frame.tif" "$samples/white40k_cw/psf.tif" --exposure 1.15ms --rpm 12000 \
        --direction cw --source 150.5,120.2
    # and the swap, on a sample from another simulator
    flick 1 "$samples/red10k_ccw/psf.tif" "$samples/red10k_ccw/frame.tif" --exposure 2.4ms --rpm 6000
    expect_err "looks like a frame taken while the grating spun"
else
    echo "cli_consistency: samples not found ($samples): the sample cases are skipped" >&2
fi
