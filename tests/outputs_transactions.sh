# Multi-file outputs are one transaction: every file is written to its temporary, and
# only when all succeeded are they renamed into place, the JSON that refers to the others
# last. A failing output replaces nothing and leaves no temporary; a directory or an
# unwritable place is refused before any work. Failures after the first checks come from
# device nodes made here (a "full" device like /dev/full) or from a second output the
# first check does not see (the truth video).
. "$top_srcdir/tests/prelude.sh"

cd "$tmp"
cat >scene.json <<'JSON'
{"sensor": {"width": 160, "height": 120},
 "optics": {"psf": "star", "lobes": 4, "radius_px": 30, "width_px": 1},
 "rotation": {"rpm": 15000, "exposure": "0.95ms", "direction": "cw", "start_angle": "-4deg"},
 "sources": [{"position": [80, 60], "photons": 1e6,
              "waveform": {"type": "square", "frequency": "20kHz", "duty": 0.3}}]}
JSON
no_temporaries() {
    if find "$tmp" -name '*.tmp*' | grep -q .; then find "$tmp" -name '*.tmp*' >&2; fail "temporary left: $1"; fi
}
have_full=0
if mknod full c 1 7 2>/dev/null; then have_full=1; else echo "mknod not permitted: full-device cases skipped"; fi

# simulate: frame + calibration image + truth.
expect_status 0 "$SPINCAM" simulate scene.json -o frame.tif --psf-out psf.tif --truth truth.json
cp frame.tif frame.orig
# The truth of a video scene is a JSON and a video beside it; a directory where the video
# goes fails the truth after the frame is rendered: the frame must not be written either.
mkdir ball.video.tif
expect_status 1 "$SPINCAM" simulate "$fixtures/scenes/bouncing-ball.json" -o frame.tif --truth ball.json
expect_err "ball.video.tif: is a directory"
cmp -s frame.tif frame.orig || fail "simulate replaced the frame although its truth failed"
[ ! -e ball.json ] || fail "simulate wrote the truth JSON although its video failed"
rmdir ball.video.tif
if [ $have_full = 1 ]; then
    expect_status 1 "$SPINCAM" simulate scene.json -o frame.tif --psf-out full --truth new-truth.json
    expect_err "full: cannot write output file"
    cmp -s frame.tif frame.orig || fail "simulate replaced the frame although --psf-out failed"
    [ ! -e new-truth.json ] || fail "simulate wrote the truth although --psf-out failed"
fi
mkdir truthdir
expect_status 1 "$SPINCAM" simulate scene.json -o new-frame.tif --truth truthdir
expect_err "truthdir: is a directory"
[ ! -e new-frame.tif ] || fail "simulate wrote the frame although --truth is a directory"
no_temporaries "simulate"

# calibrate: calib.json + calib.kernel0.tif.
expect_status 0 "$SPINCAM" calibrate psf.tif -o calib.json -q
[ -s calib.json ] && [ -s calib.kernel0.tif ] || fail "calibrate wrote no calibration"
cp calib.json calib.json.orig
# An output path that is a directory: refused before any kernel is written.
mkdir d
expect_status 1 "$SPINCAM" calibrate psf.tif -o d -q
expect_err "d: is a directory"
[ ! -e d.kernel0.tif ] || fail "calibrate -o DIR left d.kernel0.tif"
expect_status 2 "$SPINCAM" calibrate psf.tif -o - -q
expect_err "kernel TIFFs are written beside"
if [ $have_full = 1 ]; then
    # The JSON fails (a full device) after the kernel is written: no kernel is left.
    expect_status 1 "$SPINCAM" calibrate psf.tif -o full -q
    expect_err "full: cannot write output file"
    [ ! -e full.kernel0.tif ] || fail "calibrate left an orphan kernel when its JSON failed"
fi
# A kernel that cannot be written (its link points into a missing directory, which the
# first check of the JSON path does not see): the old JSON and kernel stay as they were.
cp calib.kernel0.tif kernel.orig
mv calib.kernel0.tif kept.tif
ln -s "$tmp/nowhere/k.tif" calib.kernel0.tif
expect_status 1 "$SPINCAM" calibrate psf.tif -o calib.json -q
expect_err "calib.kernel0.tif: cannot create output file"
cmp -s calib.json calib.json.orig || fail "calibrate replaced its JSON although its kernel failed"
no_temporaries "calibrate"

# reconstruct: video + time image + log.
"$top_builddir/tests/video_mkscene" vframe.tif vpsf.tif vtruth.tif 8 80 30 || fail "video_mkscene failed"
recon() {
    "$SPINCAM" reconstruct vframe.tif --psf vpsf.tif --exposure 10ms --rpm 1333.333 --frames 8 \
        --start-angle 30 --quiet "$@"
}
if [ $have_full = 1 ]; then
    expect_status 1 recon -o video.tif --log full
    expect_err "full: cannot write output file"
    [ ! -e video.tif ] || fail "reconstruct wrote the video although its log failed"
fi
mkdir logdir
expect_status 1 recon -o video.tif --log logdir
expect_err "logdir: is a directory"
[ ! -e video.tif ] || fail "reconstruct wrote the video although its log is a directory"
expect_status 0 recon -o video.tif --log log.json
[ -s video.tif ] && [ -s log.json ] || fail "reconstruct wrote no video or no log"
no_temporaries "reconstruct"
exit 0
