#!/bin/sh
# spincam simulate -> spincam reconstruct on the simulator's bouncing-ball scene (256x192,
# 16 truth frames), calibrated with the point source of video-psf.json (the scene's own
# --psf-out is the ball held steady, not a PSF), default weights: the motion (video minus
# its temporal mean) must correlate with the truth's, and the PSNR must beat the best
# static video (the truth's temporal mean, computed here) by 2 dB. Measured values are
# recorded in analysis/video.md ("Simulator fixtures").
. "$top_srcdir/tests/prelude.sh"
bin="$top_builddir/tests"
expect_status 0 "$SPINCAM" simulate "$fixtures/scenes/bouncing-ball.json" -o "$tmp/frame.tif" \
    --truth "$tmp/truth.json"
expect_status 0 "$SPINCAM" simulate "$fixtures/scenes/video-psf.json" -o "$tmp/calframe.tif" \
    --psf-out "$tmp/psf.tif"
truth="$tmp/truth.video.tif" # written beside the truth JSON
[ -s "$truth" ] || fail "simulate wrote no truth video"
# the scene's rotation: 15000 rpm, 0.95 ms, ccw from 0 deg
expect_status 0 "$SPINCAM" reconstruct "$tmp/frame.tif" --psf "$tmp/psf.tif" --exposure 0.95ms \
    --rpm 15000 --frames 16 --start-angle 0 --iterations 60 -o "$tmp/video.tif" --quiet
expect_no_crash
psnr=$("$bin/video_psnr" "$tmp/video.tif" "$truth")
static=$("$bin/video_psnr" --static "$truth")
motion=$("$bin/video_psnr" --motion "$tmp/video.tif" "$truth")
# measured PSNR 36.1 dB against the static video's 27.2, motion correlation 0.94
awk -v p="$psnr" -v s="$static" 'BEGIN { exit !(p >= s + 2) }' ||
    fail "PSNR $psnr dB not 2 dB over the static video's $static dB"
awk -v m="$motion" 'BEGIN { exit !(m >= 0.7) }' || fail "motion correlation $motion below 0.7"
# the start angle: found on this scene (85.5-degree sweep, truth 0 mod 90; measured 89.8
# deg, confidence 0.19), found on the same ball over 88 deg from 20 deg (the jump alone:
# measured 19.8 +- 7.5 deg, confidence 0.29; main's search refused it at 0.05) and refused
# on the ball held still over 88 deg (measured 0.11)
expect_status 0 "$SPINCAM" reconstruct "$tmp/frame.tif" --psf "$tmp/psf.tif" --exposure 0.95ms \
    --rpm 15000 --frames 16 --iterations 1 -o "$tmp/v2.tif"
start=$(sed -n 's/.*"start_angle_deg":[[:space:]]*\([-0-9.e]*\).*/\1/p' "$tmp/v2.json")
awk -v s="$start" 'BEGIN { d = s - 90 * int(s / 90); if (d > 45) d -= 90; exit !(d < 3 && d > -3) }' ||
    fail "start angle $start deg, want 0 mod 90 (+-3)"
expect_status 0 "$SPINCAM" simulate "$fixtures/scenes/video-ball88.json" -o "$tmp/b88.tif"
expect_status 0 "$SPINCAM" reconstruct "$tmp/b88.tif" --psf "$tmp/psf.tif" --exposure 0.9778ms \
    --rpm 15000 --frames 16 --iterations 1 -o "$tmp/v88.tif"
start=$(sed -n 's/.*"start_angle_deg":[[:space:]]*\([-0-9.e]*\).*/\1/p' "$tmp/v88.json")
unc=$(sed -n 's/.*"start_angle_uncertainty_deg":[[:space:]]*\([-0-9.e]*\).*/\1/p' "$tmp/v88.json")
conf=$(sed -n 's/.*"start_angle_confidence":[[:space:]]*\([-0-9.e]*\).*/\1/p' "$tmp/v88.json")
awk -v s="$start" -v u="$unc" 'BEGIN { d = s - 20 - 90 * int((s - 20) / 90); if (d < 0) d += 90; if (d > 45) d = 90 - d;
    exit !(u > 0 && u <= 8 && d <= u) }' || fail "88 deg: start angle $start +- $unc deg, want 20 mod 90 within it"
awk -v c="$conf" 'BEGIN { exit !(c >= 0.15) }' || fail "88 deg: confidence $conf below 0.15"
expect_status 0 "$SPINCAM" simulate "$fixtures/scenes/video-still.json" -o "$tmp/still.tif"
expect_status 1 "$SPINCAM" reconstruct "$tmp/still.tif" --psf "$tmp/psf.tif" --exposure 0.9778ms \
    --rpm 15000 --frames 16 -o "$tmp/v3.tif"
expect_err "give --start-angle"
[ ! -e "$tmp/v3.tif" ] || fail "video written despite the refusal"
