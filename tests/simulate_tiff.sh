# The simulator's TIFFs open in readers without extra codecs: the frame, the calibration
# image (--psf-out) and the truth video of a video scene, read back with python3-tifffile
# (Debian's, which has no floating-point predictor codec), for each --compression that
# reader decodes; the values of the compressed and uncompressed files are identical.
. "$top_srcdir/tests/prelude.sh"

scene="$fixtures/scenes/bouncing-ball.json"
for c in deflate none; do
    expect_status 0 "$SPINCAM" simulate "$scene" -o "$tmp/f-$c.tif" --psf-out "$tmp/p-$c.tif" \
        --truth "$tmp/t-$c.json" --compression "$c"
    [ -s "$tmp/t-$c.video.tif" ] || fail "no truth video for --compression $c"
done
# uncompressed: 16 pages of 256x192 float32 = 3145728 bytes of pixels at least
[ "$(wc -c < "$tmp/t-none.video.tif")" -ge 3145728 ] || fail "--compression none wrote a compressed truth video"
[ "$(wc -c < "$tmp/t-deflate.video.tif")" -lt 3145728 ] || fail "--compression deflate did not compress"
expect_status 2 "$SPINCAM" simulate "$scene" -o "$tmp/no.tif" --compression zstd
expect_err "must be none, deflate or lzw"
[ ! -e "$tmp/no.tif" ] || fail "a refused --compression left an output"

py=
for p in python3 /usr/bin/python3; do
    if "$p" -c 'import tifffile' 2>/dev/null; then py=$p; break; fi
done
[ -n "$py" ] || { echo "SKIP: no python3-tifffile (Debian: apt install python3-tifffile)"; exit 77; }
"$py" - "$tmp" <<'PY' || fail "python3-tifffile cannot read the simulator's outputs"
import sys, tifffile
d = sys.argv[1]
for name, shape in (("f", (192, 256)), ("p", (192, 256)), ("t", (16, 192, 256))):
    arrays = []
    for c in ("deflate", "none"):
        path = "%s/%s-%s%s.tif" % (d, name, c, ".video" if name == "t" else "")
        t = tifffile.TiffFile(path)
        a = t.asarray()
        assert a.shape == shape and str(a.dtype) == "float32", (path, a.shape, a.dtype)
        assert t.pages[0].predictor == 1, (path, t.pages[0].predictor)
        assert a.max() > 0, (path, "no light")
        arrays.append(a)
    assert (arrays[0] == arrays[1]).all(), (name, "deflate and none differ")
PY
