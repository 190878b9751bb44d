# End to end: a sweep whose capture is `spincam simulate` of a point source blinking
# with the waveform the simulated firmware reports, analysed by `spincam flicker`;
# the report must recover each frequency within 0.5 %.
. "$top_srcdir/tests/prelude.sh"
. "$top_srcdir/tests/rig_simboard.sh"
# Both subcommands are part of every build: one that fails or crashes on --help is a
# failure of this test, never a skip.
for cmd in simulate flicker; do
    expect_status 0 "$SPINCAM" $cmd --help
    expect_no_crash
done
start_board
# The scene format belongs to `spincam simulate` (spincam-scene(5)); this scene holds
# one point source with a square wave of the achieved frequency and duty.
cat > "$tmp/capture" <<EOS
#!/bin/sh
cat > "\$3.json" <<EOJ
{"schema": "spincam-scene/1",
 "sensor": {"preset": "mv-2056x1542", "effects": ["all"]},
 "optics": {"psf": "grating", "lines_per_mm": 531, "focal_length": "9mm", "blur_sigma_px": 1.0},
 "rotation": {"rpm": 1425, "exposure": "10ms", "direction": "ccw", "start_angle": "-87deg"},
 "sources": [{"name": "rig-led", "position": [160, 150], "spectrum": "red", "photons": 1.2e10,
   "waveform": {"type": "pwm", "frequency": \$1, "duty": \$2, "low": 0, "high": 1}}],
 "calibration": {"frames_averaged": 16, "peak_fraction": 0.85}}
EOJ
"$SPINCAM" simulate "\$3.json" -o "\$3" --psf-out "$tmp/psf.tif" --seed 1
EOS
chmod +x "$tmp/capture"
expect_status 0 timeout 120 "$SPINCAM" rig sweep --port "$tmp/tty" --freqs 200,500,1kHz,2kHz \
    --capture "$tmp/capture {achieved} {duty} {out}" --psf "$tmp/psf.tif" --exposure 10ms --rpm 1425 --start-angle -87deg \
    --csv "$tmp/e2e.csv" --json "$tmp/e2e.json" --tolerance 0.5%
expect_out "highest frequency measured within 0.5 %: 2000.000000 Hz (every step up to 2000.000000 Hz)"
