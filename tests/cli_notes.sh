# Every note and warning spincam flicker can print beside its report (issue 13, item 5),
# each produced by a case made for it and absent from one that must not give it. The
# report's own notes (flicker_report.c) have their pairs in test_report_consistency.c; the
# recovery's and the source choice's, which need a frame, are here.
. "$top_srcdir/tests/prelude.sh"

D="$fixtures/default"
run() { # run FRAME PSF RPM [OPTIONS]: spincam flicker, stdout and stderr kept in $tmp/all
    run_status 0 "$@"
}
run_status() { # run_status STATUS FRAME PSF RPM [OPTIONS]
    want=$1 frame=$2 psf=$3 rpm=$4
    shift 4
    expect_status "$want" "$SPINCAM" flicker "$frame" --psf "$psf" --exposure 0.95ms --rpm "$rpm" --direction ccw "$@"
    expect_no_crash
    cat "$tmp/out" "$tmp/err" >"$tmp/all"
}
has() { grep -F -q -- "$1" "$tmp/all"; }
pair() { # pair TEXT WHAT: the last run gives TEXT; then the default fixture's must not
    has "$1" || { cat "$tmp/all" >&2; fail "$2: no '$1'"; }
    ! grep -F -q -- "$1" "$tmp/default" || fail "default fixture: '$1' ($2 only)"
}
run "$D/frame.tif" "$D/psf.tif" 15000
cp "$tmp/all" "$tmp/default"

# The recovery's notes. The fixture's lit arc is 85.5 deg (15000 rpm, 0.95 ms): at 14800
# rpm the options sweep 84.36 deg, within the 3 % a motor may run fast: the measured arc
# sets the time axis (and the fundamental stays 96 kHz). At 14555 rpm (82.96 deg, 3.06 %
# short, inside the consistency check's tolerance of 3 % + the lobe width + 2 steps) the
# arc is longer than any drift explains: checked options.
run "$D/frame.tif" "$D/psf.tif" 14800 --json "$tmp/r.json"
pair "note: the lit arc (85.50 deg) is longer than the nominal sweep (84.36 deg): the motor ran 1.35 % faster" \
    "--rpm 14800"
f=$(sed -n 's/.*"fundamental_hz":[[:space:]]*\([0-9.e+-]*\),*$/\1/p' "$tmp/r.json" | head -1)
awk -v f="$f" 'BEGIN { exit !(f > 95950 && f < 96050) }' || fail "--rpm 14800: fundamental $f Hz, want 96 kHz +- 50"
! has "more than the sweep" || fail "--rpm 14800: the drift was also called a wrong option"
run "$D/frame.tif" "$D/psf.tif" 14555
pair "note: the lit arc spans 85.50 deg, more than the sweep 82.96 deg that --rpm and --exposure give" "--rpm 14555"
! has "is longer than the nominal sweep" || fail "--rpm 14555: taken as motor drift"

# Small star scenes (240x160, one lamp, radius R px at (X, 80)); the edge scene adds a
# second lamp with its DC spot on the border.
star() { # star NAME X RADIUS [EXTRA SOURCE JSON]
    cat >"$tmp/$1.json" <<JSON
{"sensor": {"width": 240, "height": 160, "preset": "mv-2056x1542", "effects": ["all"]},
 "optics": {"psf": "star", "lobes": 4, "radius_px": $3, "width_px": 1.5},
 "rotation": {"rpm": 15000, "exposure": "0.95ms", "direction": "ccw", "start_angle": "-4deg"},
 "sources": [{"position": [$2, 80], "photons": 3e6, "waveform": {"type": "square", "frequency": "5kHz", "duty": 0.5}}${4:-}]}
JSON
    "$SPINCAM" simulate "$tmp/$1.json" -o "$tmp/$1.tif" --psf-out "$tmp/$1.psf.tif" --seed 3 2>"$tmp/sim.err" ||
        { cat "$tmp/sim.err" >&2; fail "simulate $1"; }
}
star cal 90 40
star other 140 46
star edge 150 40 ', {"position": [1, 60], "photons": 3e6, "waveform": {"type": "square", "frequency": "3kHz", "duty": 0.5}}'
# A lamp where the calibration has none, of another colour: the calibration's kernel is
# scaled to the frame's lobe radius (46 / 40 = 1.15), and the sources come from the frame.
run "$tmp/other.tif" "$tmp/cal.psf.tif" 15000
pair "has another colour: its kernel was scaled radially by 1.1500 to the lobe radius the frame shows (46.0 px)" \
    "a lamp of another colour"
pair "the calibrated source at (90.0, 80.0) is not in the frame" "a lamp elsewhere"
pair "none of the 1 calibrated source is in the frame: sources found in the frame alone" "a lamp elsewhere"
run "$tmp/cal.tif" "$tmp/cal.psf.tif" 15000
! has "another colour" && ! has "not in the frame" || fail "the calibrated lamp itself: colour or missing note"
# --find-sources says what the frame-only search found and rejected.
run "$D/frame.tif" "$D/psf.tif" 15000 --find-sources
pair "frame-only source search: 1 found" "--find-sources"
# A calibration with two lamps, one on the image border. This star PSF has no (1, 1) or
# (2, 0) orders, and the calibration looked for them where they land on the image (their
# levels stay under 3 sigma): the crossing masks leave them out, nothing crosses the border
# lamp's one wholly clear lobe arc, and both lamps are measured (3 kHz and 5 kHz squares).
run "$tmp/edge.tif" "$tmp/edge.psf.tif" 15000 --start-angle -4deg --json "$tmp/edge.json"
pair "source at (1.0, 60.0): its DC spot touches the image border; its centre may be biased" "a DC spot on the border"
pair "the source at (1.0, 60.0) is cut off by the image border" "a DC spot on the border"
pair "2 sources calibrated;" "two lamps"
! has "crossing arcs" && ! has "refused" || fail "edge scene: a star PSF without higher orders was masked as crossed"
awk '/"fundamental_hz"/ { gsub(/[^0-9.e+-]/, "", $2); f = $2 + 0;
        if (f > 2985 && f < 3015) a = 1; if (f > 4975 && f < 5025) b = 1 }
     END { exit !(a && b) }' "$tmp/edge.json" || fail "edge scene: fundamentals not 3 kHz and 5 kHz within 0.5 %"
# A refused source is in the report (text, JSON, CSV: where and why) beside the measured
# ones; named with --source, it fails the run (exit 1) once the reports are written.
run_status 1 "$tmp/edge.tif" "$tmp/edge.psf.tif" 15000 --start-angle -4deg --source 150,80 --source 60,130 \
    --json "$tmp/ref.json" --csv "$tmp/ref.csv"
grep -q '"refused":[[:space:]]*"source at (60.0, 130.0): no source at (60.0, 130.0)' "$tmp/ref.json" ||
    fail "--source on nothing: no refusal in the JSON report"
grep -q '"refused":[[:space:]]*null' "$tmp/ref.json" && grep -q '"fundamental_hz"' "$tmp/ref.json" ||
    fail "--source on nothing: the other source is not reported"
grep -q '^[^,]*,1,60,130,.*,"source at (60.0, 130.0): no source' "$tmp/ref.csv" || fail "--source on nothing: no CSV row"
has "refused                        source at (60.0, 130.0)" || fail "--source on nothing: not in the text report"
# --source off its DC spot: moved (the pair's other half: the default run above).
run "$D/frame.tif" "$D/psf.tif" 15000 --source 185,160
pair "was moved 5.0 px to the DC spot at (180.0, 160.0)" "--source 5 px off"
# A dim lamp (5e4 photons): the noise is too high for any level to come back within 10 %.
# Its 5 kHz square has exactly 5 periods in the PSF period's time (1 ms): every cut of
# the record is as good, so the start cannot be found (issue 12); given, as here, the
# note is the noise's alone.
sed 's/"photons": 3e6/"photons": 5e4/' "$tmp/cal.json" >"$tmp/dim.json"
"$SPINCAM" simulate "$tmp/dim.json" -o "$tmp/dim.tif" --seed 3 2>"$tmp/sim.err" || { cat "$tmp/sim.err" >&2; fail "simulate dim"; }
run "$tmp/dim.tif" "$tmp/cal.psf.tif" 15000 --start-angle -4deg
pair "is too high for any full-depth amplitude to come back within 10 %: the resolvable limit is 0" "a dim lamp"
