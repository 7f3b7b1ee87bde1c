#!/usr/bin/env bash
# Times tract against ONNX Runtime (CPU) on the random-weight ViT-S/14 DPT through
# `agrivln depth run` (decode + resize + normalise overlapped; inference + resize to 360×640
# timed into meta.json's mean_ms_per_frame). Manual, not CI:
#
#   pip install onnx numpy pillow onnxruntime
#   cargo build --release
#   tools/bench_backends.sh [FRAMES] [PRESET]
#
# AGRIVLN names the binary (target/release/agrivln by default).
set -euo pipefail
frames=${1:-3}
preset=${2:-depth-anything-v2}
py=${PYTHON:-python3}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
"$py" tools/make_vits_dpt.py "$work/vits_dpt.onnx"
"$py" - "$work/data" "$frames" <<'PY'
import json, os, sys
import numpy as np
from PIL import Image
root, n = sys.argv[1], int(sys.argv[2])
ep = os.path.join(root, "farm_1")
os.makedirs(os.path.join(ep, "frames"))
json.dump({"instruction": "bench", "length": 1.0}, open(os.path.join(ep, "info.json"), "w"))
json.dump([{"action": "[STOP]", "time_range": [0.0, 1.0]}], open(os.path.join(ep, "label.json"), "w"))
rng = np.random.default_rng(0)
for i in range(n):
    img = rng.integers(0, 255, (720, 1280, 3), dtype=np.uint8)
    Image.fromarray(img).save(os.path.join(ep, "frames", f"frame_{(2 * i) // 10}'{(2 * i) % 10}.jpg"))
PY
lib=$("$py" -c 'import onnxruntime, os, glob; print(sorted(glob.glob(os.path.join(os.path.dirname(onnxruntime.__file__), "capi", "libonnxruntime.so*")))[-1])')
for backend in tract onnxruntime; do
  "${AGRIVLN:-target/release/agrivln}" depth run "$work/data" --estimator "$preset" --model "$work/vits_dpt.onnx" \
    --backend "$backend" --ort-lib "$lib" --out "$work/$backend" -q >/dev/null
  ms=$("$py" -c 'import json,sys; print(round(json.load(open(sys.argv[1]))["mean_ms_per_frame"]))' "$work/$backend/meta.json")
  echo "$backend: $ms ms/frame (ViT-S/14 DPT, random weights, $preset input, $frames frames)"
done
"$py" - "$work" <<'PY'
import glob, os, sys
import numpy as np
w = sys.argv[1]
diffs = []
for f in sorted(glob.glob(os.path.join(w, "tract", "farm_1", "*.npz"))):
    a = np.load(f)["depth"]
    b = np.load(f.replace(os.sep + "tract" + os.sep, os.sep + "onnxruntime" + os.sep))["depth"]
    # Relative to the output's range (max - min), as docs/performance.md states the figure:
    # a depth map's offset says nothing about how far apart two maps are.
    diffs.append(float(np.abs(a - b).max() / max(float(b.max() - b.min()), 1e-12)))
print(f"largest |tract - onnxruntime| / (max - min of onnxruntime) over frames: {max(diffs):.2e}")
PY
