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

# pages: the time bin in each ImageDescription, no floating-point predictor; the log
# beside the video by default
grep -a -q 'spincam frame=7 frames=8 t_start_s=0.00875 t_end_s=0.01' "$tmp/video.tif" ||
    fail "page 7's description lacks its time bin"
expect_status 0 "$SPINCAM" reconstruct "$tmp/frame.tif" --psf "$tmp/psf.tif" --exposure 10ms \
    --rpm 1333.333 --frames 8 --start-angle 30 --iterations 5 --compression none -o "$tmp/plain.tif" --quiet
[ -s "$tmp/plain.json" ] || fail "no log beside the video"
# uncompressed: 8 pages of 48x40 float32 = 61440 bytes of pixels at least
[ "$(wc -c < "$tmp/plain.tif")" -ge 61440 ] || fail "--compression none wrote a compressed file"
py=
for p in python3 /usr/bin/python3; do
    if "$p" -c 'import tifffile' 2>/dev/null; then py=$p; break; fi
done
if [ -n "$py" ]; then # Debian: apt install python3-tifffile (no imagecodecs needed)
    for f in video plain; do
        "$py" -c 'import sys, tifffile; t = tifffile.TiffFile(sys.argv[1]); a = t.asarray()
assert a.shape == (8, 40, 48) and str(a.dtype) == "float32", a.shape
assert t.pages[0].predictor == 1, t.pages[0].predictor
assert "t_centre_s=" in t.pages[3].description' "$tmp/$f.tif" || fail "python3-tifffile cannot read $f.tif"
    done
fi
expect_status 2 "$SPINCAM" reconstruct "$tmp/frame.tif" --psf "$tmp/psf.tif" --exposure 10ms \
    --rpm 1333.333 --frames 8 --compression zstd -o "$tmp/no.tif"
expect_err "must be none, deflate or lzw"

# unknown start angle: found modulo the PSF's 90-degree period
expect_status 0 "$SPINCAM" reconstruct "$tmp/frame.tif" --psf "$tmp/psf.tif" --exposure 10ms \
    --rpm 1333.333 --frames 8 -o "$tmp/video2.tif" --log "$tmp/log2.json"
expect_err "from the start angle search"
start=$(sed -n 's/.*"start_angle_deg":[[:space:]]*\([-0-9.e]*\).*/\1/p' "$tmp/log2.json")
awk -v s="$start" 'BEGIN { d = s - 30; d = d - 90 * int(d / 90); if (d > 45) d -= 90; if (d < -45) d += 90;
    exit !(d < 4 && d > -4) }' || fail "start angle search: $start deg, want 30 mod 90 (+-4)"
# a sweep of 88 deg over a scene held still: no cue, refused with the way out
"$bin/video_mkscene" "$tmp/f88.tif" "$tmp/p88.tif" "$tmp/t88.tif" 8 88 30 still
expect_status 1 "$SPINCAM" reconstruct "$tmp/f88.tif" --psf "$tmp/p88.tif" --exposure 11ms \
    --rpm 1333.333 --frames 8 -o "$tmp/no.tif"
expect_err "give --start-angle"
[ ! -e "$tmp/no.tif" ] || fail "video written despite the refusal"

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
