#!/bin/sh
# Runs the abuse cases of analysis/robustness.md with two spincam binaries (BEFORE,
# AFTER), alternating, and prints the median wall time and peak RSS of each.
# usage: sh analysis/robustness_measure.sh BEFORE AFTER [RUNS]   (from the source tree)
# BEFORE/AFTER: spincam binaries (for a libtool build: _build/src/.libs/spincam with
# LD_LIBRARY_PATH=_build/src/lib/.libs); RUNS defaults to 3 (the median is printed; a run
# over 20 s is not repeated; each run is cut at 120 s). Needs python3, /usr/bin/time.
set -eu
before=$1 after=$2 runs=${3:-3}
src=$(cd "$(dirname "$0")/.." && pwd)
work=$(mktemp -d "${TMPDIR:-/tmp}/spincam-robust.XXXXXX")
trap 'rm -rf "$work"' EXIT INT TERM
cd "$work"
F="$src/fixtures/default"
"$after" calibrate "$F/psf.tif" -o cal.json >/dev/null 2>&1
python3 "$src/analysis/robustness_inputs.py" cal.json
flick="$F/frame.tif --exposure 0.95ms --rpm 15000 --direction ccw -q"
cases="calibrate samples12000.tif --max-pixels 8100 -o x.json
calibrate samples12000_2mb.tif -o x.json
calibrate tiny_rgba.tif -o x.json
calibrate tiny_mono.tif -o x.json
calibrate deflate16k.tif -o x.json
calibrate deflate16k.tif --max-memory 1G -o x.json
flicker $flick --calib cal.json
flicker $flick --calib cal_1mb.json
simulate scene_1mb.json -o f.tif
flicker $flick --psf $F/psf.tif --samples 1048576"
echo "$cases" | while IFS= read -r c; do
    for which in before after; do
        eval bin=\$$which
        : >times
        i=0
        while [ $i -lt "$runs" ]; do
            # shellcheck disable=SC2086
            /usr/bin/time -f '%e %M' -o t1 timeout 120 $bin $c >/dev/null 2>err || true
            tail -1 t1 >>times
            i=$((i + 1))
            # a run over 20 s is measured once (timeout: 120 s)
            awk '{ exit !($1 > 20) }' t1 && break
        done
        n=$(wc -l <times)
        med=$(sort -n times | sed -n "$(( (n + 1) / 2 ))p")
        printf '%-6s %8s s %9s KB  %s  [%s]\n' "$which" ${med} "$c" "$(tail -1 err | cut -c1-150)"
    done
done
