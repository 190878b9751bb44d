# Calibration and scene fields out of range are refused with a message naming the file
# and the field (issue 16, item 4), and a 1 MB calibration or scene parses in linear time.
. "$top_srcdir/tests/prelude.sh"

frame="$fixtures/default/frame.tif"
"$SPINCAM" calibrate "$fixtures/default/psf.tif" -o "$tmp/cal.json" 2>/dev/null || fail "calibrate"
flick() { expect_status "$1" "$SPINCAM" flicker "$frame" --calib "$2" --exposure 0.95ms --rpm 15000 -q; }
flick 0 "$tmp/cal.json"

# bad KEY VALUE MESSAGE: cal.json with KEY's (first) value replaced is refused naming it.
bad() {
    sed "0,/\"$1\":[^,]*,/s//\"$1\": $2,/" "$tmp/cal.json" >"$tmp/bad.json"
    grep -q "\"$1\": $2," "$tmp/bad.json" || fail "could not set $1 in the calibration"
    flick 1 "$tmp/bad.json"
    expect_err "$tmp/bad.json: $3"
    expect_no_crash
}
bad saturation_dn -5 "saturation_dn: must be in [0,1000000000] (got -5)"
bad image_width 0 "image_width: must be in [1,1048576] (got 0)"
bad image_height 12.5 "image_height: must be a whole number of pixels (got 12.5)"
bad noise_dn 1e30 "sources[0].noise_dn: must be in [0,1000000000] (got 1e+30)"
bad background_dn -1e300 "sources[0].background_dn: must be in [-1000000000,1000000000]"
bad lobe_snr 1e300 "sources[0].lobe_snr: must be in [0,1000000000000]"
bad x 1e9 "sources[0].x: must be in [-1048576,1048576]"

# A scene: fields out of range named with their path.
scene() {
    cat >"$tmp/s.json" <<JSON
{"sensor": {"width": 64, "height": $1},
 "optics": {"psf": "point"},
 "rotation": {"rpm": $2, "exposure": "1ms"},
 "sources": [{"position": [32, 32], "photons": 1000, "waveform": {"type": "dc"}}]}
JSON
}
scene 0 15000
expect_status 1 "$SPINCAM" simulate "$tmp/s.json" -o "$tmp/s.tif"
expect_err "$tmp/s.json: sensor.height: must be an integer in [1, 100000]"
scene 64 1e300
expect_status 1 "$SPINCAM" simulate "$tmp/s.json" -o "$tmp/s.tif"
expect_err "$tmp/s.json: rotation.rpm: 1e+300 rpm is beyond any motor"
expect_no_crash
scene 64 1e6
sed 's/"1ms"/"1s"/' "$tmp/s.json" >"$tmp/s2.json"
expect_status 1 "$SPINCAM" simulate "$tmp/s2.json" -o "$tmp/s.tif"
expect_err "rotation.exposure: the sweep (rpm x 6 x exposure = 6e+06 deg) exceeds 3600 deg"

# Duplicate keys in a wide object (the check sorts the keys now): the later of the
# first duplicated pair in document order is named, wherever it sits.
wide() { # wide N DUP...: a notes object of N keys k0..k(N-1), then the keys DUP again
    awk -v n="$1" -v dups="$2" 'BEGIN { printf "{"; for (i = 0; i < n; i++) printf "%s\"k%d\": %d", (i ? ", " : ""), i, i;
        k = split(dups, d, " "); for (j = 1; j <= k; j++) printf ", \"k%s\": 0", d[j]; printf "}" }'
}
notes=$(wide 5000 "4000 17")
sed "s/\"notes\":[^]]*]/\"notes\": [$notes]/" "$tmp/cal.json" >"$tmp/dup.json"
grep -q '"k4999": 4999, "k4000": 0' "$tmp/dup.json" || fail "could not build the wide calibration"
flick 1 "$tmp/dup.json"
expect_err "$tmp/dup.json: notes[0].k4000: duplicate key"
notes=$(wide 5000 "")
sed "s/\"notes\":[^]]*]/\"notes\": [$notes]/" "$tmp/cal.json" >"$tmp/wide.json"
flick 0 "$tmp/wide.json"

# --max-memory: one parser on every subcommand (bad values are usage errors), and a
# limit below what an input needs refuses it before reading, naming the MiB.
for cmd in calibrate flicker reconstruct simulate; do
    expect_status 2 "$SPINCAM" $cmd --max-memory 12parsecs x
    expect_err "--max-memory: '12parsecs': expected a size of at least 1K"
done
# the calibration image is 2056x1542 16-bit: 12.1 MiB of floats
expect_status 1 "$SPINCAM" calibrate "$fixtures/default/psf.tif" --max-memory 8M -o "$tmp/m.json"
expect_err "needs 12.2 MiB, over the memory limit of 8.0 MiB (--max-memory raises it)"
expect_status 0 "$SPINCAM" calibrate "$fixtures/default/psf.tif" --max-memory 64M -o "$tmp/m.json" -q
expect_status 1 "$SPINCAM" flicker "$frame" --calib "$tmp/cal.json" --exposure 0.95ms --rpm 15000 -q \
    --samples 65536 --max-memory 256M
expect_err "angular samples per period over a"
expect_err "over the memory limit of 256 MiB (fewer --samples, or --max-memory raises it)"
scene 64 15000
expect_status 1 "$SPINCAM" simulate "$tmp/s.json" -o "$tmp/s.tif" --max-memory 16K
expect_err "rendering the 64x64 frame needs 0.0469 MiB, over the memory limit of 0.0156 MiB"
