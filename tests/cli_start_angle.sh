# Issue 12: the start angle of a low-duty PWM. Its dark runs (80 % of a period at 20 %
# duty) are longer than the gap between the sweep's ends, so darkness does not say where
# the record's time wraps; the record's periodicity does. The rig of
# fixtures/scenes/pwm-dimming.json (red LED, 9 mm lens, 1425 rpm, 10 ms: an 85.5 deg sweep
# of the 90 deg period, 4.5 deg gap) at 1 kHz, six start angles across the period and
# duties 0.1, 0.2, 0.5 and 0.8: the frequency within 0.5 %, the flicker index within 0.03
# of 1 - D, harmonics 1 to 3 within 10 % of the closed form 2 |sin(pi n D)| / (pi n D), the
# start angle within the room the gap has in its dark run (+1 deg). A wrong cut splices the record with a jump
# of the gap's duration (0.526 ms: half a period at 1 kHz), which every case here shows,
# so each must be found. At 950 Hz the PSF period's time (10.526 ms) holds exactly ten
# periods: every cut leaves the same record, the start cannot be found, and the report
# must say so (note and JSON) with the spread across the cuts (small there: the metrics
# agree).
. "$top_srcdir/tests/prelude.sh"
command -v python3 >/dev/null || { echo "python3 missing"; exit 77; }

scene() { # scene FREQ START DUTY > json
    sed -e "s/\"2kHz\"/\"$1\"/; s/\"-87deg\"/\"${2}deg\"/; s/\"duty\": 0.2/\"duty\": $3/" \
        "$fixtures/scenes/pwm-dimming.json"
}
run() { # run FREQ START DUTY: simulate and analyse; the report in $tmp/r.json, $tmp/r.txt
    scene "$1" "$2" "$3" >"$tmp/s.json"
    if [ ! -f "$tmp/p.tif" ]; then
        "$SPINCAM" simulate "$tmp/s.json" -o "$tmp/f.tif" --psf-out "$tmp/p.tif" --seed 5 2>"$tmp/sim.err" ||
            { cat "$tmp/sim.err" >&2; fail "simulate $*"; }
    else
        "$SPINCAM" simulate "$tmp/s.json" -o "$tmp/f.tif" --seed 5 2>"$tmp/sim.err" ||
            { cat "$tmp/sim.err" >&2; fail "simulate $*"; }
    fi
    expect_status 0 "$SPINCAM" flicker "$tmp/f.tif" --psf "$tmp/p.tif" --exposure 10ms --rpm 1425 \
        --direction ccw --json "$tmp/r.json"
    expect_no_crash
    cp "$tmp/out" "$tmp/r.txt"
}
check() { # check START DUTY: the 1 kHz report against the closed form
    python3 - "$tmp/r.json" "$1" "$2" <<'PY' || { cat "$tmp/r.txt" >&2; fail "1 kHz start $1 duty $2"; }
import json, math, sys
r = json.load(open(sys.argv[1]))["sources"][0]
start, D = float(sys.argv[2]), float(sys.argv[3])
bad = []
f0 = r["fundamental_hz"]
if f0 is None or abs(f0 - 1000.0) > 5.0:
    bad.append("fundamental %s Hz, want 1000 +- 5" % f0)
fi = r["flicker_index"]
if fi is None or abs(fi - (1.0 - D)) > 0.03:
    bad.append("flicker index %s, want %.3f +- 0.03" % (fi, 1.0 - D))
amp = {h["order"]: h["relative_amplitude"] for h in r["harmonics"]}
c1 = 2 * math.sin(math.pi * D) / (math.pi * D)
for n in (1, 2, 3):
    c = abs(2 * math.sin(math.pi * n * D) / (math.pi * n * D))
    tol = 0.1 * max(c, 0.1 * c1)  # a vanishing harmonic (n D whole) within a tenth of 10 % of c1
    a = amp.get(n, 0.0)
    if abs(a - c) > tol:
        bad.append("harmonic %d %.4f, want %.4f +- %.4f" % (n, a, c, tol))
s = r["start_angle_search"]
if s is not None and not s["found"]:
    bad.append("start angle not found (margin %s)" % s["margin"])
# the gap may sit anywhere in its dark run: the room the search states, else (not
# ambiguous: the dark run is the gap and less than 0.8 of it more) the off phase
# ((1 - D) of the 8.55 deg period); 1 deg for the blur and the noise on top (0.5 without a search)
room = s["halfwidth_deg"] + 1.0 if s else (1.0 - D) * 8.55 + 0.5
d = (r["start_angle_deg"] - start + 45.0) % 90.0 - 45.0
if abs(d) > room:
    bad.append("start angle %.2f deg, %.2f from the true %.1f (room %.2f)" % (r["start_angle_deg"], d, start, room))
if bad:
    print("start %g duty %g: %s" % (start, D, "; ".join(bad)), file=sys.stderr)
    sys.exit(1)
PY
    ! grep -F -q "could not be found" "$tmp/r.txt" || fail "start $1 duty $2: found, yet a note says not"
}

for d in 0.1 0.2 0.5 0.8; do
    for s in -42 -27 -12 3 18 33; do
        run 1kHz "$s" "$d"
        check "$s" "$d"
    done
done
# the low duties are the ambiguous ones: the report says how the start was found
run 1kHz 3 0.2
grep -F -q "the start angle was found by the record's continuity" "$tmp/r.txt" ||
    { cat "$tmp/r.txt" >&2; fail "20 % duty: no note on how the start was found"; }

# 950 Hz: ten periods per PSF period's time, every cut as good: flagged, with the spread.
run 950Hz 3 0.2
grep -F -q "note: the start angle is ambiguous" "$tmp/r.txt" && grep -F -q "the start angle could not be found" "$tmp/r.txt" ||
    { cat "$tmp/r.txt" >&2; fail "950 Hz: no note that the start angle could not be found"; }
python3 - "$tmp/r.json" <<'PY' || fail "950 Hz: start_angle_search"
import json, sys
s = json.load(open(sys.argv[1]))["sources"][0]["start_angle_search"]
assert s is not None and not s["found"], s
assert len(s["alternatives_deg"]) >= 1, s
for k in ("fundamental_hz", "percent_flicker", "flicker_index", "svm"):
    assert s["spread_" + k] is not None and s["spread_" + k] >= 0, (k, s)
# the cuts leave the same periodic record: the metrics agree across them
assert s["spread_fundamental_hz"] < 0.5 and s["spread_flicker_index"] < 0.03, s
PY
