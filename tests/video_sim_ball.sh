#!/bin/sh
# spincam simulate -> spincam reconstruct on the simulator's bouncing-ball scene (256x192,
# 16 truth frames): the ball must be followed through the exposure. Thresholds and the
# measured values are recorded in analysis/video.md ("Simulator fixtures").
. "$top_srcdir/tests/prelude.sh"
bin="$top_builddir/tests"
expect_status 0 "$SPINCAM" simulate "$fixtures/scenes/bouncing-ball.json" -o "$tmp/frame.tif" \
    --psf-out "$tmp/psf.tif" --truth "$tmp/truth.json"
truth="$tmp/truth.video.tif" # written beside the truth JSON
[ -s "$truth" ] || fail "simulate wrote no truth video"
# the scene's rotation: 15000 rpm, 0.95 ms, ccw from 0 deg
expect_status 0 "$SPINCAM" reconstruct "$tmp/frame.tif" --psf "$tmp/psf.tif" --exposure 0.95ms \
    --rpm 15000 --frames 16 --start-angle 0 --iterations 60 --lambda-tv 10 --lambda-t 1 \
    -o "$tmp/video.tif" --quiet
expect_no_crash
psnr=$("$bin/video_psnr" "$tmp/video.tif" "$truth")
# measured 26.9 dB (the best static video scores 27.2: PSNR on a small object on black is
# dominated by its edges; the tracking check below is the one that needs the motion)
awk -v p="$psnr" 'BEGIN { exit !(p >= 25.5) }' || fail "PSNR $psnr dB below 25.5 dB"
set -- $("$bin/video_psnr" --track "$tmp/video.tif" "$truth")
# mean centroid error per frame: measured 10.4 px; a static video (no motion) 25.7 px
awk -v e="$1" -v s="$2" 'BEGIN { exit !(e <= 14 && e <= 0.6 * s) }' ||
    fail "ball tracked within $1 px per frame (static video $2 px), want <= 14 px"
