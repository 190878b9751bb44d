# The caller's limits reach what the library reads and renders on its own (issue 16,
# item 3): a calibration's kernels, a scene's sprites, the render that sets a source's
# brightness (before it starts), and the truth video, written page by page so that
# --max-memory bounds one page, not the whole video.
. "$top_srcdir/tests/prelude.sh"

D="$fixtures/default"
# A calibration's kernel (1450x1430 float, 8 MiB to read) under --max-memory 4M: refused
# naming the kernel, before the frame is read.
expect_status 0 "$SPINCAM" calibrate "$D/psf.tif" -o "$tmp/cal.json"
expect_status 1 "$SPINCAM" flicker "$D/frame.tif" --calib "$tmp/cal.json" --exposure 0.95ms --rpm 15000 -q \
    --max-memory 4M
expect_no_crash
expect_err "$tmp/cal.kernel0.tif: reading this 1450x1430 image"
expect_err "over the memory limit of 4.0 MiB"
# the same under the default limit is read
expect_status 0 "$SPINCAM" flicker "$D/frame.tif" --calib "$tmp/cal.json" --exposure 0.95ms --rpm 15000 -q

# A 2000x2000 sprite (15.3 MiB as float) on a 64x64 sensor under --max-memory 8M.
cat >"$tmp/big.json" <<'JSON'
{"sensor": {"width": 2000, "height": 2000},
 "optics": {"psf": "star", "lobes": 4, "radius_px": 40, "width_px": 1.5},
 "rotation": {"rpm": 15000, "exposure": "0.95ms", "direction": "ccw"},
 "sources": [{"position": [1000, 1000], "photons": 1e6}]}
JSON
expect_status 0 "$SPINCAM" simulate "$tmp/big.json" -o "$tmp/big.tif"
cat >"$tmp/sprite.json" <<'JSON'
{"sensor": {"width": 64, "height": 64},
 "optics": {"psf": "star", "lobes": 4, "radius_px": 20, "width_px": 1.5},
 "rotation": {"rpm": 15000, "exposure": "0.95ms", "direction": "ccw"},
 "sources": [{"type": "sprite", "image": "big.tif", "position": [32, 32], "photons": 1e6}]}
JSON
expect_status 1 "$SPINCAM" simulate "$tmp/sprite.json" -o "$tmp/sp.tif" --max-memory 8M
expect_no_crash
expect_err "$tmp/big.tif: reading this 2000x2000 image"
expect_err "over the memory limit of 8.0 MiB"
[ ! -e "$tmp/sp.tif" ] || fail "a refused scene left a frame"
expect_status 0 "$SPINCAM" simulate "$tmp/sprite.json" -o "$tmp/sp.tif" --max-memory 64M

# peak_lobe_electrons on a 4000x3000 sensor (137 MiB to render) under --max-memory 32M:
# refused by the brightness render itself, before it allocates anything.
cat >"$tmp/peak.json" <<'JSON'
{"sensor": {"width": 4000, "height": 3000},
 "optics": {"psf": "star", "lobes": 4, "radius_px": 40, "width_px": 1.5},
 "rotation": {"rpm": 15000, "exposure": "0.95ms", "direction": "ccw"},
 "sources": [{"position": [1000, 1000], "peak_lobe_electrons": 3000}]}
JSON
expect_status 1 "$SPINCAM" simulate "$tmp/peak.json" -o "$tmp/pk.tif" --max-memory 32M
expect_err "sources[0].peak_lobe_electrons (a render sets its brightness)"
expect_err "rendering the 4000x3000 frame needs 137 MiB, over the memory limit of 32 MiB"

# The truth video of 300 pages of 256x192 (56 MiB as float) under --max-memory 16M: one
# page (0.56 MiB with its accumulator) at a time, every page written.
sed 's/"video_frames": 16/"video_frames": 300/' "$fixtures/scenes/bouncing-ball.json" >"$tmp/ball.json"
expect_status 0 "$SPINCAM" simulate "$tmp/ball.json" -o "$tmp/b.tif" --truth "$tmp/b.json" --max-memory 16M
expect_no_crash
grep -q '"frames":[[:space:]]*300' "$tmp/b.json" || fail "truth JSON: not 300 frames"
[ -s "$tmp/b.video.tif" ] || fail "no truth video"
# a limit under one page (and under the frame's own render) is refused, leaving nothing
expect_status 1 "$SPINCAM" simulate "$tmp/ball.json" -o "$tmp/b2.tif" --truth "$tmp/b2.json" --max-memory 500K
expect_no_crash
[ ! -e "$tmp/b2.json" ] && [ ! -e "$tmp/b2.video.tif" ] || fail "a refused truth left files"
