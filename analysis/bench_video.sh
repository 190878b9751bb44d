#!/bin/sh
# Regenerates analysis/video.md, analysis/video-psnr-time.png and video-motion-time.png:
#   sh analysis/bench_video.sh [BUILD_DIR]   (default _build; builds analysis/bench_video)
set -eu
here=$(cd "$(dirname "$0")" && pwd)
build=${1:-$here/../_build}
make -C "$build" analysis/bench_video >/dev/null
bench="$build/analysis/bench_video"
out="$here/video.md"
tmp="$out.tmp"
{
    sed -n '1,/^<!-- results -->$/p' "$here/video.md.in"
    echo
    echo "Machine: $(nproc) cores ($(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //')), $(date -u +%Y-%m-%d)."
    echo
    "$bench" scene "$here/video-psnr-time.png" "$here/video-motion-time.png"
    echo
    "$bench" threads
    echo
    "$bench" paper 150
    echo
    sed -n '/^<!-- end -->$/,$p' "$here/video.md.in"
} >"$tmp"
mv "$tmp" "$out"
echo "wrote $out and $here/video-psnr-time.png"
