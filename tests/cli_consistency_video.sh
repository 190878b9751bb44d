# spincam reconstruct refuses what does not add up with the library's checks (issue 13,
# sc_frame_check): a calibration image as the frame, --rpm contradicting the arcs, a sweep
# past the period, a calibration from a spinning frame; a consistent small scene passes.
. "$top_srcdir/tests/prelude.sh"

D="$fixtures/default"
recon() { # recon STATUS FRAME PSF-OPTION PSF [OPTIONS]: nothing written when refused
    want=$1 frame=$2 popt=$3 psf=$4
    shift 4
    expect_status "$want" "$SPINCAM" reconstruct "$frame" "$popt" "$psf" --frames 4 -o "$tmp/v.tif" \
        --log "$tmp/v.json" -q "$@"
    expect_no_crash
    if [ "$want" = 1 ]; then
        [ ! -e "$tmp/v.tif" ] && [ ! -e "$tmp/v.json" ] || fail "a refused input left a video or log"
    fi
    rm -f "$tmp/v.tif" "$tmp/v.json"
}

recon 1 "$D/psf.tif" --psf "$D/psf.tif" --exposure 0.95ms --rpm 15000
expect_err "source at (180.0, 160.0): the lobes in the frame are stationary"
expect_err "looks like a calibration image"
recon 1 "$D/psf.tif" --psf "$D/frame.tif" --exposure 0.95ms --rpm 15000
expect_err "$D/frame.tif looks like a frame taken while the grating spun"
recon 1 "$D/frame.tif" --psf "$D/psf.tif" --exposure 0.95ms --rpm 1500
expect_err "--rpm 1500 and --exposure 0.95 ms sweep 8.55 deg, but the arcs in the frame span 85."
recon 1 "$D/frame.tif" --psf "$D/psf.tif" --exposure 0.95ms --rpm 150000
expect_err "sweep 855 deg, past the PSF's 90 deg period"
expect_err "largest exposure that fits is 0.1 ms"
# a saved calibration whose kernel is a spinning frame
expect_status 0 "$SPINCAM" calibrate "$D/psf.tif" -o "$tmp/cal.json"
# (without the kernel's checksum, which would refuse the swapped kernel before the check)
sed -e 's/cal.kernel0/spin.kernel0/' -e '/kernel_checksum/d' "$tmp/cal.json" >"$tmp/spin.json"
cp "$D/frame.tif" "$tmp/spin.kernel0.tif"
recon 1 "$D/frame.tif" --calib "$tmp/spin.json" --exposure 0.95ms --rpm 15000
expect_err "$tmp/spin.json looks like a frame taken while the grating spun"

# Consistent: a small star scene (one lamp, 200x160) reconstructs.
cat >"$tmp/star.json" <<JSON
{"sensor": {"width": 200, "height": 160, "preset": "mv-2056x1542", "effects": ["all"]},
 "optics": {"psf": "star", "lobes": 4, "radius_px": 40, "width_px": 1.5},
 "rotation": {"rpm": 15000, "exposure": "0.95ms", "direction": "ccw", "start_angle": "-4deg"},
 "sources": [{"position": [90, 80], "photons": 3e6, "waveform": {"type": "square", "frequency": "5kHz", "duty": 0.5}}]}
JSON
"$SPINCAM" simulate "$tmp/star.json" -o "$tmp/star.tif" --psf-out "$tmp/star.psf.tif" --seed 3 2>"$tmp/sim.err" ||
    { cat "$tmp/sim.err" >&2; fail "simulate the star scene"; }
recon 0 "$tmp/star.tif" --psf "$tmp/star.psf.tif" --exposure 0.95ms --rpm 15000 --start-angle -4 --iterations 5
# and the same frame with the rpm ten times too high is refused there too
recon 1 "$tmp/star.tif" --psf "$tmp/star.psf.tif" --exposure 0.95ms --rpm 150000 --start-angle -4
expect_err "past the PSF's 90 deg period"

# A source that moved is no point at rest: the ball of bouncing-ball.json over an 88-deg
# sweep from 70 deg streaks its DC spot (its axes 6:1), and the lobe ring about a point of
# its path is lit over 17 deg only. That was refused as "the lobes in the frame are
# stationary" before the start search; the arcs of a streak are not read about one point.
cat >"$tmp/ball70.json" <<JSON
{"sensor": {"width": 256, "height": 192},
 "optics": {"psf": "star", "lobes": 4, "radius_px": 40, "width_px": 1.5, "dc_fraction": 0.4},
 "rotation": {"rpm": 15000, "exposure": "0.9778ms", "direction": "ccw", "start_angle": "70deg"},
 "video_frames": 16,
 "sources": [{"type": "disk", "name": "ball", "radius_px": 6, "photons": 2e6,
   "path": {"type": "bounce", "start": [90, 70], "velocity_px_s": [90000, 60000], "box": [70, 60, 186, 132]}}]}
JSON
cat >"$tmp/point.json" <<JSON
{"sensor": {"width": 256, "height": 192},
 "optics": {"psf": "star", "lobes": 4, "radius_px": 40, "width_px": 1.5, "dc_fraction": 0.4},
 "rotation": {"rpm": 15000, "exposure": "0.95ms", "direction": "ccw"},
 "sources": [{"position": [128, 96], "photons": 5e5}]}
JSON
"$SPINCAM" simulate "$tmp/ball70.json" -o "$tmp/ball70.tif" 2>"$tmp/sim.err" &&
    "$SPINCAM" simulate "$tmp/point.json" -o "$tmp/point.tif" --psf-out "$tmp/point.psf.tif" 2>"$tmp/sim.err" ||
    { cat "$tmp/sim.err" >&2; fail "simulate the moving ball"; }
recon 0 "$tmp/ball70.tif" --psf "$tmp/point.psf.tif" --exposure 0.9778ms --rpm 15000 --start-angle 70 --iterations 1
# and without it the search finds the start from the jump (69.5 deg, confidence 0.21)
expect_status 0 "$SPINCAM" reconstruct "$tmp/ball70.tif" --psf "$tmp/point.psf.tif" --exposure 0.9778ms \
    --rpm 15000 --frames 16 --iterations 1 -o "$tmp/b70.tif" -q
start=$(sed -n 's/.*"start_angle_deg":[[:space:]]*\([-0-9.e]*\).*/\1/p' "$tmp/b70.json")
awk -v s="$start" 'BEGIN { d = s - 70; if (d < 0) d = -d; exit !(d <= 7.5) }' ||
    fail "ball from 70 deg over 88: start angle $start, want 70 +- 7.5"
# while the point's own calibration image given as the frame is still refused
recon 1 "$tmp/point.psf.tif" --psf "$tmp/point.psf.tif" --exposure 0.95ms --rpm 15000
expect_err "the lobes in the frame are stationary"
