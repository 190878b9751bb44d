#!/bin/sh
# bench-batch's frames: the default fixture's rig (fixtures/scenes/paper-96khz.json) with
# other waveforms, brightnesses, start angles and noise seeds, so every frame differs.
# Usage: bench_batch_frames.sh SPINCAM OUTDIR (writes sceneN.json and frameN.tif there)
set -eu
spincam=$1 out=$2
mkdir -p "$out"
i=0
while read -r start electrons waveform; do
    cat > "$out/scene$i.json" <<SCENE
{
  "schema": "spincam-scene/1",
  "sensor": {"preset": "mv-2056x1542",
             "effects": ["shot_noise", "read_noise", "dark_offset", "quantisation", "saturation"]},
  "optics": {"psf": "grating", "lines_per_mm": 531, "focal_length": "16mm",
             "order_efficiency": [0.25, 0.12, 0.03], "blur_sigma_px": 1.0},
  "rotation": {"rpm": "15000rpm", "exposure": "0.95ms", "direction": "ccw", "start_angle": "${start}deg"},
  "sources": [{"name": "led", "position": [180, 160], "spectrum": "blue",
               "peak_lobe_electrons": $electrons, "waveform": $waveform}],
  "calibration": {"frames_averaged": 16, "peak_fraction": 0.85}
}
SCENE
    "$spincam" simulate "$out/scene$i.json" -o "$out/frame$i.tif" --seed $((i + 1)) >/dev/null
    i=$((i + 1))
done <<LIST
-87 3000 {"type": "square", "frequency": "96kHz", "duty": 0.5}
-87 3000 {"type": "square", "frequency": "48kHz", "duty": 0.3}
-84 3000 {"type": "sine", "frequency": "20kHz", "depth": 0.6}
-90 2000 {"type": "square", "frequency": "5kHz", "duty": 0.7}
-87 4000 {"type": "sine", "frequency": "75kHz", "depth": 1}
-81 3000 {"type": "square", "frequency": "30kHz", "duty": 0.2}
-87 1500 {"type": "square", "frequency": "12kHz", "duty": 0.5}
-88 3000 {"type": "sine", "frequency": "1.2kHz", "depth": 0.3}
LIST
