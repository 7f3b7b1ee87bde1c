#!/usr/bin/env python3
"""Times the reference depth-map render on given npz files: per frame np.load of the npz,
numpy percentiles and min-max normalise, matplotlib imshow with turbo_r, savefig of the PNG
to a file. `cargo bench --bench depth` runs it on the same frames it times agrivln on, in the
same run (this script is the matplotlib side, in its own process); it can also be run alone:

    python3 -m venv target/mpl-venv && target/mpl-venv/bin/pip install numpy matplotlib
    target/mpl-venv/bin/python3 tools/bench_matplotlib.py --frames DIR --out DIR [--rounds 10]

DIR holds `*.npz` files with a 2-D array under `depth` (what `agrivln depth run` and the
reference's cache hold). Prints one JSON object: per-frame times (median and minimum over all
rounds and frames, milliseconds), the PNG sizes, and the versions used.
"""
import argparse
import json
import pathlib
import statistics
import time

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def render(npz, png):
    """The reference's depth-map drawing (MDE-AgriVLN's visualisation), from file to file."""
    depth = np.load(npz)["depth"]
    vis = np.clip(depth, np.percentile(depth, 1), np.percentile(depth, 99))
    vis = (vis - vis.min()) / (vis.max() - vis.min())
    h, w = vis.shape
    plt.figure(figsize=(w / 100, h / 100), dpi=100)
    plt.imshow(vis, cmap="turbo_r")
    plt.axis("off")
    plt.subplots_adjust(left=0, right=1, top=1, bottom=0)
    plt.savefig(png, bbox_inches="tight", pad_inches=0)
    plt.close()


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", required=True, help="folder of *.npz depth frames")
    ap.add_argument("--out", required=True, help="folder the PNG maps are written to")
    ap.add_argument("--rounds", type=int, default=10)
    a = ap.parse_args()
    frames = sorted(pathlib.Path(a.frames).glob("*.npz"))
    if not frames:
        raise SystemExit(f"{a.frames}: no .npz files here")
    out = pathlib.Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    pngs = [out / (f.stem + ".png") for f in frames]
    for f, p in zip(frames, pngs):  # warm-up: imports, font cache, first figure
        render(f, p)
    times = []
    for _ in range(a.rounds):
        for f, p in zip(frames, pngs):
            t0 = time.perf_counter()
            render(f, p)
            times.append((time.perf_counter() - t0) * 1000)
    sizes = [p.stat().st_size for p in pngs]
    print(json.dumps({
        "frames": len(frames),
        "rounds": a.rounds,
        "median_ms": statistics.median(times),
        "min_ms": min(times),
        "png_bytes": sizes,
        "numpy": np.__version__,
        "matplotlib": matplotlib.__version__,
    }))


if __name__ == "__main__":
    main()
