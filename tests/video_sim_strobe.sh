#!/bin/sh
# spincam simulate -> spincam reconstruct on the simulator's strobe-dense scene (nine disks
# lit by two short flashes): the light must come back in the flash frames. Thresholds and
# the measured values are recorded in analysis/video.md ("Simulator fixtures").
. "$top_srcdir/tests/prelude.sh"
bin="$top_builddir/tests"
expect_status 0 "$SPINCAM" simulate "$fixtures/scenes/strobe-dense.json" -o "$tmp/frame.tif" \
    --psf-out "$tmp/psf.tif" --truth "$tmp/truth.json"
truth="$tmp/truth.video.tif" # written beside the truth JSON
[ -s "$truth" ] || fail "simulate wrote no truth video"
expect_status 0 "$SPINCAM" reconstruct "$tmp/frame.tif" --psf "$tmp/psf.tif" --exposure 0.95ms \
    --rpm 15000 --frames 16 --start-angle 0 --iterations 60 --lambda-tv 100 --lambda-t 1 \
    -o "$tmp/video.tif" --quiet
expect_no_crash
psnr=$("$bin/video_psnr" "$tmp/video.tif" "$truth")
# measured 27.9 dB (best static video 28.4: the dense disks overlap each other's lobes)
awk -v p="$psnr" 'BEGIN { exit !(p >= 26.5) }' || fail "PSNR $psnr dB below 26.5 dB"
r=$("$bin/video_psnr" --profile "$tmp/video.tif" "$truth")
# correlation of the light per frame with the truth's (two flashes): measured 0.66
awk -v r="$r" 'BEGIN { exit !(r >= 0.45) }' || fail "time profile correlation $r below 0.45"
