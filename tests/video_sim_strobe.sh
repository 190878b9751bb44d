#!/bin/sh
# spincam simulate -> spincam reconstruct on the simulator's strobe-dense scene (nine disks
# lit by two 50-us flashes, each over two of the 16 frames), calibrated with video-psf.json,
# default weights: the light must come back in the flash frames, each flash with about its
# own share. Measured values are recorded in analysis/video.md ("Simulator fixtures").
. "$top_srcdir/tests/prelude.sh"
bin="$top_builddir/tests"
expect_status 0 "$SPINCAM" simulate "$fixtures/scenes/strobe-dense.json" -o "$tmp/frame.tif" \
    --truth "$tmp/truth.json"
expect_status 0 "$SPINCAM" simulate "$fixtures/scenes/video-psf.json" -o "$tmp/calframe.tif" \
    --psf-out "$tmp/psf.tif"
truth="$tmp/truth.video.tif" # written beside the truth JSON
[ -s "$truth" ] || fail "simulate wrote no truth video"
expect_status 0 "$SPINCAM" reconstruct "$tmp/frame.tif" --psf "$tmp/psf.tif" --exposure 0.95ms \
    --rpm 15000 --frames 16 --start-angle 0 --iterations 100 -o "$tmp/video.tif" --quiet
expect_no_crash
set -- $("$bin/video_psnr" --strobe "$tmp/video.tif" "$truth")
# share of the light in the truth's lit frames (a static video: 5/16 = 0.31) and each
# flash's recovered / true light: measured 0.82, 0.79 and 0.89 (100 iterations)
awk -v s="$1" -v lo="$2" -v hi="$3" 'BEGIN { exit !(s >= 0.7 && lo >= 0.6 && hi <= 1.5) }' ||
    fail "light in the flash frames $1 (want >= 0.7), flash ratios $2..$3 (want 0.6..1.5)"
