#!/usr/bin/env python3
"""Times the reference depth-map render (npz load, numpy percentiles, matplotlib imshow with
turbo_r, savefig PNG) at 360×640, for comparison with `cargo bench --bench depth`.

    pip install numpy matplotlib
    python3 tools/bench_matplotlib.py
"""
import pathlib
import statistics
import tempfile
import time

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def render(npz, png):
    render_array(np.load(npz)["depth"], png)


def render_array(depth, png):
    vis = np.clip(depth, np.percentile(depth, 1), np.percentile(depth, 99))
    vis = (vis - vis.min()) / (vis.max() - vis.min())
    h, w = vis.shape
    plt.figure(figsize=(w / 100, h / 100), dpi=100)
    plt.imshow(vis, cmap="turbo_r")
    plt.axis("off")
    plt.subplots_adjust(left=0, right=1, top=1, bottom=0)
    plt.savefig(png, bbox_inches="tight", pad_inches=0)
    plt.close()


with tempfile.TemporaryDirectory() as tmp:
    tmp = pathlib.Path(tmp)
    rng = np.random.default_rng(0)
    np.savez_compressed(tmp / "d.npz", depth=rng.lognormal(1.5, 0.8, (360, 640)).astype(np.float32))
    render(tmp / "d.npz", tmp / "d.png")  # warm-up (font cache, imports)
    times = []
    for _ in range(20):
        t0 = time.perf_counter()
        render(tmp / "d.npz", tmp / "d.png")
        times.append((time.perf_counter() - t0) * 1000)
    depth = np.load(tmp / "d.npz")["depth"]
    only = []
    for _ in range(20):
        t0 = time.perf_counter()
        render_array(depth, tmp / "d.png")
        only.append((time.perf_counter() - t0) * 1000)
    print(f"matplotlib render from an array (percentiles, normalise, imshow, savefig PNG): "
          f"median {statistics.median(only):.1f} ms, min {min(only):.1f} ms")
    print(f"matplotlib render incl. np.load of the npz: median {statistics.median(times):.1f} ms, "
          f"min {min(times):.1f} ms over {len(times)} runs")
