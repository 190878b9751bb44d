#!/bin/sh
# spincam reconstruct end to end: a synthetic bouncing-ball frame and its PSF image.
. "$top_srcdir/tests/prelude.sh"
bin="$top_builddir/tests"
"$bin/video_mkscene" "$tmp/frame.tif" "$tmp/psf.tif" "$tmp/truth.tif" 8 80 30

# known start angle: PSNR against the truth (threshold from tests/test_solve2d: 22.5 dB)
expect_status 0 "$SPINCAM" reconstruct "$tmp/frame.tif" --psf "$tmp/psf.tif" --exposure 10ms \
    --rpm 1333.333 --frames 8 --start-angle 30 -o "$tmp/video.tif" --log "$tmp/log.json" \
    --time-image "$tmp/time.png" --quiet
expect_no_crash
[ ! -s "$tmp/err" ] || fail "--quiet printed: $(cat "$tmp/err")"
psnr=$("$bin/video_psnr" "$tmp/video.tif" "$tmp/truth.tif")
awk -v p="$psnr" 'BEGIN { exit !(p >= 22.0) }' || fail "PSNR $psnr dB below 22 dB"
grep -q '"schema":[[:space:]]*"spincam-reconstruct-log/1"' "$tmp/log.json" || fail "log schema"
grep -q '"peak_rss_bytes"' "$tmp/log.json" || fail "log lacks peak RSS"
if grep -q '^#define HAVE_CAIRO 1' "$top_builddir/config.h"; then
    [ "$(head -c 8 "$tmp/time.png" | od -An -c | tr -d ' ')" = '211PNG\r\n032\n' ] || fail "time image is not a PNG"
fi

# FISTA as the paper gives the same kind of answer
expect_status 0 "$SPINCAM" reconstruct "$tmp/frame.tif" --psf "$tmp/psf.tif" --exposure 10ms \
    --rpm 1333.333 --frames 8 --start-angle 30 --solver fista --iterations 400 -o "$tmp/vf.tif" --quiet
psnr=$("$bin/video_psnr" "$tmp/vf.tif" "$tmp/truth.tif")
awk -v p="$psnr" 'BEGIN { exit !(p >= 21.0) }' || fail "FISTA PSNR $psnr dB below 21 dB"

# unknown start angle: the window search finds it modulo the PSF's 90-degree period
expect_status 0 "$SPINCAM" reconstruct "$tmp/frame.tif" --psf "$tmp/psf.tif" --exposure 10ms \
    --rpm 1333.333 --frames 8 -o "$tmp/video2.tif" --log "$tmp/log2.json"
expect_err "from the window search"
start=$(sed -n 's/.*"start_angle_deg":[[:space:]]*\([-0-9.e]*\).*/\1/p' "$tmp/log2.json")
awk -v s="$start" 'BEGIN { d = s - 30; d = d - 90 * int(d / 90); if (d > 45) d -= 90; if (d < -45) d += 90;
    exit !(d < 12 && d > -12) }' || fail "window search start $start deg, want 30 mod 90 (+-12)"

# refusals: memory, bad usage, bad file; nothing half-written
expect_status 1 "$SPINCAM" reconstruct "$tmp/frame.tif" --psf "$tmp/psf.tif" --exposure 10ms \
    --rpm 1333.333 --frames 8 --start-angle 30 --max-memory 100K -o "$tmp/no.tif"
expect_err "MiB"
[ ! -e "$tmp/no.tif" ] || fail "output written despite the refusal"
expect_status 2 "$SPINCAM" reconstruct "$tmp/frame.tif" --psf "$tmp/psf.tif" --rpm 1000 --frames 8 -o "$tmp/no.tif"
expect_err "--exposure is required"
expect_status 2 "$SPINCAM" reconstruct "$tmp/frame.tif" --psf "$tmp/psf.tif" --calib x.json --exposure 1ms --rpm 1000 --frames 8 -o "$tmp/no.tif"
expect_status 2 "$SPINCAM" reconstruct "$tmp/frame.tif" --psf "$tmp/psf.tif" --exposure 1ms --rpm 1000 --frames 8 --solver cg -o "$tmp/no.tif"
expect_status 1 "$SPINCAM" reconstruct "$tmp/missing.tif" --psf "$tmp/psf.tif" --exposure 1ms --rpm 1000 --frames 8 -o "$tmp/no.tif"
expect_err "missing.tif"
expect_no_crash
expect_status 0 "$SPINCAM" reconstruct --help
expect_out "--max-memory"
