#!/usr/bin/env python3
"""Manual check (not CI): `agrivln depth render` against matplotlib, pixel for pixel.

Renders several depth distributions the way the MDE-AgriVLN reference does (numpy
percentile clip, min-max normalise, plt.imshow with turbo_r on a 6.4×3.6 in figure at 100 dpi,
savefig tight with no padding) and with our binary, and compares the RGB bytes.

    pip install numpy matplotlib
    cargo build --release
    python3 tools/compare_render.py [path/to/agrivln]
"""
import pathlib
import subprocess
import sys
import tempfile

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from PIL import Image  # noqa: E402  (installed with matplotlib)


def reference_png(depth, path):
    lo, hi = np.percentile(depth, 1), np.percentile(depth, 99)
    vis = np.clip(depth, lo, hi)
    with np.errstate(invalid="ignore", divide="ignore"):
        vis = (vis - vis.min()) / (vis.max() - vis.min())
    h, w = vis.shape
    plt.figure(figsize=(w / 100, h / 100), dpi=100)
    plt.imshow(vis, cmap="turbo_r")
    plt.axis("off")
    plt.subplots_adjust(left=0, right=1, top=1, bottom=0)
    plt.savefig(path, bbox_inches="tight", pad_inches=0)
    plt.close()


def distributions():
    rng = np.random.default_rng(7)
    y, x = np.mgrid[0:360, 0:640].astype(np.float32)
    yield "uniform", rng.uniform(0.3, 80, (360, 640))
    yield "lognormal", rng.lognormal(1.5, 0.8, (360, 640))
    yield "ground+sky", np.where(y < 140, 80.0, 330.0 / np.maximum(y - 139, 1) + 0.3 * rng.random((360, 640)))
    yield "ramp", x / 7 + y / 13
    yield "relative disparity", rng.gamma(2.0, 0.1, (360, 640)) * 1e3
    yield "few levels", rng.integers(0, 5, (360, 640)).astype(np.float32) * 2.5
    yield "constant", np.full((360, 640), 3.25)
    yield "tiny range", 10 + rng.random((360, 640)) * 1e-4


def main():
    exe = sys.argv[1] if len(sys.argv) > 1 else "target/release/agrivln"
    failed = 0
    with tempfile.TemporaryDirectory() as tmp:
        tmp = pathlib.Path(tmp)
        for i, (name, d) in enumerate(distributions()):
            d = np.asarray(d, dtype=np.float32)
            npz, ref, ours = tmp / f"{i}.npz", tmp / f"{i}_ref.png", tmp / f"{i}_ours.png"
            np.savez_compressed(npz, depth=d)
            reference_png(d, ref)
            subprocess.run([exe, "depth", "render", str(npz), str(ours)], check=True)
            a = np.asarray(Image.open(ref).convert("RGB"))
            b = np.asarray(Image.open(ours).convert("RGB"))
            if a.shape != b.shape:
                print(f"FAIL {name}: shape {a.shape} vs {b.shape}")
                failed += 1
                continue
            diff = np.any(a != b, axis=2)
            status = "ok  " if not diff.any() else "FAIL"
            failed += bool(diff.any())
            print(f"{status} {name:<20} {a.shape[1]}x{a.shape[0]}  differing pixels: {int(diff.sum())}"
                  f"  max channel diff: {int(np.abs(a.astype(int) - b.astype(int)).max())}")
    sys.exit(1 if failed else 0)


if __name__ == "__main__":
    main()
