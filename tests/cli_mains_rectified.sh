# Issue 12, "also found": a full-wave rectified 50 Hz mains lamp with no floor (flicker at
# 100 Hz, cusps to zero). The white LED's broadband lobes once biased its waveform to
# ~1.05 x truth - 0.04 x peak: the mean ~5 % low, every relative harmonic and the SVM
# (+8.4 %) inflated, while the same scene with a red LED was right. Both must now agree
# with the closed form of |sin|: the m-th harmonic over the mean is 2 / (4 m^2 - 1), the
# SVM follows from those by IEC TR 61547-1 (written out below, not taken from spincam),
# percent flicker is 100 and the flicker index is the area above the mean over the whole
# (0.2105, integrated below).
# Tolerances: SVM within 2 % (the bias was 8.4 %), harmonics 1-4 within 3 % of their closed
# form, percent flicker within 5 points (the issue's bound for full-depth waveforms),
# flicker index within 0.01, fundamental within 0.05 %.
. "$top_srcdir/tests/prelude.sh"
command -v python3 >/dev/null || { echo "python3 missing"; exit 77; }

for spectrum in white red; do
    sed -e 's/"60Hz", "amplitude": 0.7, "floor": 0.3/"50Hz", "amplitude": 1.0, "floor": 0.0/' \
        -e "s/\"spectrum\": \"white\"/\"spectrum\": \"$spectrum\"/" \
        "$fixtures/scenes/mains-120hz.json" >"$tmp/s.json"
    grep -q '"floor": 0.0' "$tmp/s.json" && grep -q "\"$spectrum\"" "$tmp/s.json" ||
        fail "the scene edit did not take (fixtures/scenes/mains-120hz.json changed?)"
    "$SPINCAM" simulate "$tmp/s.json" -o "$tmp/f.tif" --psf-out "$tmp/p.tif" --seed 3 2>"$tmp/sim.err" ||
        { cat "$tmp/sim.err" >&2; fail "simulate ($spectrum)"; }
    expect_status 0 "$SPINCAM" flicker "$tmp/f.tif" --psf "$tmp/p.tif" --rpm 150 --exposure 95ms \
        --direction cw --json "$tmp/r.json"
    expect_no_crash
    python3 - "$tmp/r.json" "$spectrum" <<'PY' || { cat "$tmp/out" >&2; fail "rectified mains, $spectrum LED"; }
import json, math, sys
r = json.load(open(sys.argv[1]))["sources"][0]
which = sys.argv[2]
# |sin(w t)|: mean 2/pi; m-th harmonic (at 2 m x 50 Hz) 4 / (pi (4 m^2 - 1)).
rel = lambda m: 2.0 / (4 * m * m - 1)
T = lambda f: 1 / (1 + math.exp(-0.00518 * (f - 306.6))) + 20 * math.exp(-f / 10)
svm = sum((rel(m) / T(100.0 * m)) ** 3.7 for m in range(1, 21)) ** (1 / 3.7)
# Flicker index: area above the mean over the total area, for |sin| over half a period
# (t in [0, pi]): the mean level is 2/pi, crossed at t1 = asin(2/pi).
t1 = math.asin(2 / math.pi)
above = 2 * math.cos(t1) - (math.pi - 2 * t1) * 2 / math.pi
fi = above / 2.0
bad = []
def near(name, got, want, tol):
    if got is None or not abs(got - want) <= tol:
        bad.append(f"{name} {got} (closed form {want:.6g}, tolerance {tol:g})")
near("fundamental", r["fundamental_hz"], 100.0, 0.05)
near("SVM", r["svm"], svm, 0.02 * svm)
near("percent flicker", r["percent_flicker"], 100.0, 5.0)
near("flicker index", r["flicker_index"], fi, 0.01)
h = {x["order"]: x["relative_amplitude"] for x in r["harmonics"]}
for m in range(1, 5):
    near(f"harmonic {m}", h.get(m), rel(m), 0.03 * rel(m))
print(f"{which}: f0 {r['fundamental_hz']:.4f} Hz, SVM {r['svm']:.4f} (closed form {svm:.4f}), "
      f"PF {r['percent_flicker']:.2f}, FI {r['flicker_index']:.4f} ({fi:.4f}), "
      f"harmonics {[round(h.get(m, float('nan')), 4) for m in range(1, 5)]}")
if bad:
    print("; ".join(bad), file=sys.stderr)
    sys.exit(1)
PY
done
echo "cli_mains_rectified: ok"
