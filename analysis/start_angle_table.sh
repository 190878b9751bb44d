#!/bin/sh
# The start angle of a 1 kHz PWM on the rig of fixtures/scenes/pwm-dimming.json (issue 12):
# a markdown table row per start angle and duty, for one spincam binary.
# usage: analysis/start_angle_table.sh SPINCAM [FREQ] ["STARTS"] ["DUTIES"]
set -eu
S=$1
FREQ=${2:-1kHz}
STARTS=${3:-"-42 -27 -12 3 18 33"}
DUTIES=${4:-"0.1 0.2 0.5 0.8"}
top=$(cd "$(dirname "$0")/.." && pwd)
W=$(mktemp -d)
trap 'rm -rf "$W"' EXIT
echo "| duty | start | found start | f0 Hz | FI (1 - D) | h1 | h2 | h3 (closed form) | search | start-angle notes |"
echo "|---|---|---|---|---|---|---|---|---|---|"
for d in $DUTIES; do for s in $STARTS; do
    sed -e "s/\"2kHz\"/\"$FREQ\"/; s/\"-87deg\"/\"${s}deg\"/; s/\"duty\": 0.2/\"duty\": $d/" \
        "$top/fixtures/scenes/pwm-dimming.json" >"$W/s.json"
    "$S" simulate "$W/s.json" -o "$W/f.tif" --psf-out "$W/p.tif" --seed 5 2>/dev/null
    rc=0
    "$S" flicker "$W/f.tif" --psf "$W/p.tif" --exposure 10ms --rpm 1425 --direction ccw \
        --json "$W/r.json" >"$W/r.txt" 2>&1 || rc=$?
    python3 - "$W/r.json" "$W/r.txt" "$s" "$d" "$rc" <<'PY'
import json, math, sys
r = json.load(open(sys.argv[1]))["sources"][0]
txt = open(sys.argv[2]).read()
s, D, rc = float(sys.argv[3]), float(sys.argv[4]), sys.argv[5]
amp = {h["order"]: h["relative_amplitude"] for h in r.get("harmonics") or []}
cf = [abs(2 * math.sin(math.pi * n * D) / (math.pi * n * D)) for n in (1, 2, 3)]
ss = r.get("start_angle_search", "absent")
if ss == "absent":
    search = "-"
elif ss is None:
    search = "not ambiguous"
elif ss["found"]:
    m = "only one" if ss["margin"] is None else "margin %.0f" % ss["margin"]
    search = "found of %d, %s, +-%.2f deg" % (ss["cuts"], m, ss["halfwidth_deg"])
else:
    search = "NOT found (margin %.2f; spread f0 %.3g Hz, FI %.3g, SVM %.3g)" % (
        ss["margin"], ss["spread_fundamental_hz"], ss["spread_flicker_index"], ss["spread_svm"])
notes = [n for n in r.get("notes", []) if "start angle" in n]
kinds = []
for n in notes:
    if "was found" in n: kinds.append("found")
    elif "could not be found" in n: kinds.append("could not be found")
    elif "ambiguous" in n: kinds.append("ambiguous")
    else: kinds.append("other")
f0 = r["fundamental_hz"]
h = " | ".join("%.3f (%.3f)" % (amp.get(n + 1, 0.0), cf[n]) for n in range(3))
print("| %.1f | %g | %.1f | %s | %.3f (%.2f) | %s | %s | %s |" % (
    D, s, r["start_angle_deg"], "%.1f" % f0 if f0 else "none", r["flicker_index"] or float("nan"), 1 - D, h,
    search, ", ".join(kinds) or "none"))
PY
done; done
