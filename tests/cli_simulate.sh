# spincam simulate from the command line: outputs, truth fields, determinism, bad scenes.
. "$top_srcdir/tests/prelude.sh"

scenes="$fixtures/scenes"

# A small scene: star PSF, 20 kHz square wave of 30 % duty.
cat >"$tmp/square.json" <<'JSON'
{"sensor": {"width": 160, "height": 120},
 "optics": {"psf": "star", "lobes": 4, "radius_px": 30, "width_px": 1},
 "rotation": {"rpm": 15000, "exposure": "0.95ms", "direction": "cw", "start_angle": "-4deg"},
 "sources": [{"position": [80, 60], "photons": 1e6,
              "waveform": {"type": "square", "frequency": "20kHz", "duty": 0.3}}]}
JSON
expect_status 0 "$SPINCAM" simulate "$tmp/square.json" -o "$tmp/f.tif" --psf-out "$tmp/p.tif" --truth "$tmp/t.json"
[ -s "$tmp/f.tif" ] && [ -s "$tmp/p.tif" ] && [ -s "$tmp/t.json" ] || fail "missing outputs"
# Truth metrics of a 0/1 square wave: percent flicker 100, flicker index 1 - duty = 0.7.
grep -q '"schema":[[:space:]]*"spincam-simulate-truth/1"' "$tmp/t.json" || fail "truth lacks its schema"
grep -q '"percent_flicker":[[:space:]]*100,' "$tmp/t.json" || fail "percent flicker is not 100"
grep -q '"flicker_index":[[:space:]]*0.7[0-9]*,' "$tmp/t.json" || fail "flicker index is not 0.7"
grep -q '"fundamental_hz":[[:space:]]*20000,' "$tmp/t.json" || fail "fundamental is not 20000 Hz"
grep -q '"sweep_deg":[[:space:]]*85.5' "$tmp/t.json" || fail "sweep is not 85.5 deg"
grep -q '"direction":[[:space:]]*"cw"' "$tmp/t.json" || fail "direction is not cw"
grep -q '"end_angle_deg":[[:space:]]*-89.5' "$tmp/t.json" || fail "end angle is not -4 - 85.5"

# No noise: the seed changes nothing. With noise: same seed, same bytes; other seed, other bytes.
expect_status 0 "$SPINCAM" simulate "$tmp/square.json" -o "$tmp/s1.tif" --seed 1
expect_status 0 "$SPINCAM" simulate "$tmp/square.json" -o "$tmp/s2.tif" --seed 2
cmp -s "$tmp/s1.tif" "$tmp/s2.tif" || fail "noise-free frame depends on the seed"
sed 's/"height": 120}/"height": 120, "preset": "mv-2056x1542", "effects": ["all"]}/' "$tmp/square.json" >"$tmp/noisy.json"
grep -q '"effects"' "$tmp/noisy.json" || fail "test setup: noisy scene not made"
expect_status 0 "$SPINCAM" simulate "$tmp/noisy.json" -o "$tmp/n1.tif" --seed 5
expect_status 0 "$SPINCAM" simulate "$tmp/noisy.json" -o "$tmp/n2.tif" --seed 5
expect_status 0 "$SPINCAM" simulate "$tmp/noisy.json" -o "$tmp/n3.tif" --seed 6
cmp -s "$tmp/n1.tif" "$tmp/n2.tif" || fail "same seed, different noisy frames"
! cmp -s "$tmp/n1.tif" "$tmp/n3.tif" || fail "different seeds, same noisy frame"

# Video scenes write a truth video beside the truth JSON.
expect_status 0 "$SPINCAM" simulate "$scenes/bouncing-ball.json" -o "$tmp/b.tif" --truth "$tmp/b.json"
[ -s "$tmp/b.video.tif" ] || fail "no truth video for a video scene"
grep -q '"frames":[[:space:]]*16' "$tmp/b.json" || fail "truth video frame count missing"

# A source off the sensor whose lobes land on it: allowed, with a warning.
sed 's/"position": \[80, 60\]/"position": [-20, 60]/' "$tmp/square.json" >"$tmp/off.json"
expect_status 0 "$SPINCAM" simulate "$tmp/off.json" -o "$tmp/off.tif"
expect_err "warning: sources[0] at (-20, 60) is off the sensor"
# ... but one whose light cannot reach it is refused.
sed 's/"position": \[80, 60\]/"position": [-500, 60]/' "$tmp/square.json" >"$tmp/far.json"
expect_status 1 "$SPINCAM" simulate "$tmp/far.json" -o "$tmp/far.tif"
expect_err "sources[0]: at (-500, 60)"
[ ! -e "$tmp/far.tif" ] || fail "a refused scene left an output"

# Bad scenes: exit 1, the file and the field path named.
bad() { # bad NAME SED-EXPRESSION EXPECTED-MESSAGE
    sed "$2" "$tmp/square.json" >"$tmp/$1.json"
    expect_status 1 "$SPINCAM" simulate "$tmp/$1.json" -o "$tmp/$1.tif"
    expect_err "spincam simulate: $tmp/$1.json: $3"
    expect_no_crash
    [ ! -e "$tmp/$1.tif" ] || fail "$1: a refused scene left an output"
}
bad negrpm 's/"rpm": 15000/"rpm": -15000/' "rotation.rpm"
bad zeroexp 's/"exposure": "0.95ms"/"exposure": 0/' "rotation.exposure"
bad duty 's/"duty": 0.3/"duty": 1.5/' "sources[0].waveform.duty"
bad unknown 's/"lobes": 4/"lobez": 4/' "optics"
expect_err "lobez"
bad missing 's/"rpm": 15000, //' "rotation.rpm"
expect_err "missing"
bad nobright 's/"photons": 1e6,//' "sources[0]: give either photons or peak_lobe_electrons"
bad wavetype 's/"square"/"triangle"/' "sources[0].waveform.type"
bad dir 's/"cw"/"sideways"/' "rotation.direction"
sed 's/"position": \[80, 60\], "photons": 1e6,/"type": "text", "text": "a@b", "position": [80, 60], "photons": 1e6,/' "$tmp/square.json" >"$tmp/glyph.json"
expect_status 1 "$SPINCAM" simulate "$tmp/glyph.json" -o "$tmp/glyph.tif"
expect_err "sources[0].text: the built-in font has no '@'"
printf '{"sensor": ' >"$tmp/trunc.json"
expect_status 1 "$SPINCAM" simulate "$tmp/trunc.json" -o "$tmp/trunc.tif"
expect_err "trunc.json"
expect_status 1 "$SPINCAM" simulate "$tmp/nonexistent.json" -o "$tmp/x.tif"
expect_err "nonexistent.json"

# Usage errors: exit 2.
expect_status 2 "$SPINCAM" simulate "$tmp/square.json"
expect_err "-o FRAME.tif"
expect_status 2 "$SPINCAM" simulate -o "$tmp/x.tif"
expect_status 2 "$SPINCAM" simulate "$tmp/square.json" -o "$tmp/x.tif" --seed banana
expect_status 2 "$SPINCAM" simulate "$tmp/square.json" -o "$tmp/x.tif" --time-model sometimes
# Every fixture scene loads (first source's truth only, no rendering needed for that).
for s in "$scenes"/*.json; do
    expect_status 0 "$SPINCAM" simulate "$s" -o "$tmp/fx.tif" --time-model discrete --time-steps 2
    expect_no_crash
done
