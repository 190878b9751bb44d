#!/bin/sh
# The README's table of spincam's results on the independent samples, made from the
# --csv metrics table: analysis/readme_samples.sh SPINCAM SAMPLES_DIR prints it;
# with a third argument README.md, replaces the table between its markers in place.
set -eu
spincam=$1 samples=$2 readme=${3:-}
[ -d "$samples" ] || { echo "readme_samples: $samples: no such directory" >&2; exit 77; }
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
run() { # NAME EXPOSURE RPM DIRECTION
    "$spincam" flicker "$samples/$1/frame.tif" --psf "$samples/$1/psf.tif" --exposure "$2" --rpm "$3" \
        --direction "$4" --csv "$tmp/$1.csv" -q 2>/dev/null
    awk -F, -v name="$1" '
        NR == 1 { for (i = 1; i <= NF; i++) col[$i] = i; next }
        function v(k, fmt) { x = $col[k]; return x == "" ? "n/a" : sprintf(fmt, x) }
        { printf "| %s | %s | (%s, %s) | %s | %s | %s | %s | %s |\n", name, $col["source"],
              v("x", "%.2f"), v("y", "%.2f"), v("fundamental_hz", "%.1f"), v("percent_flicker", "%.1f"),
              v("flicker_index", "%.3f"), v("duty_cycle_percent", "%.1f"), $col["ieee1789"] }' "$tmp/$1.csv"
}
{
    echo "| sample | source | x, y (px) | fundamental_hz | percent_flicker | flicker_index | duty_cycle_percent | ieee1789 |"
    echo "|---|---|---|---|---|---|---|---|"
    run red10k_ccw 2.4ms 6000 ccw
    run white40k_cw 1.15ms 12000 cw
    run three_colours_cw 3ms 4000 cw
} >"$tmp/table"
if [ -z "$readme" ]; then
    cat "$tmp/table"
    exit 0
fi
grep -q '^<!-- samples table: begin' "$readme" || { echo "readme_samples: $readme has no table markers" >&2; exit 1; }
awk -v table="$tmp/table" '
    /^<!-- samples table: begin/ { print; while ((getline l < table) > 0) print l; skip = 1; next }
    /^<!-- samples table: end/ { skip = 0 }
    !skip { print }' "$readme" >"$tmp/readme"
cat "$tmp/readme" >"$readme"
