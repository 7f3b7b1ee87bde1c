#!/usr/bin/env python3
"""Writes the numpy-made npz fixtures under tests/fixtures/depth/ (a few hundred bytes each).

    pip install numpy
    python3 tools/make_npz_fixtures.py

depth[y, x] = y + x / 8 as float32, shape (3, 8) — the same values the Rust test expects.
"""
import pathlib

import numpy as np

out = pathlib.Path(__file__).resolve().parent.parent / "tests" / "fixtures" / "depth"
out.mkdir(parents=True, exist_ok=True)
y, x = np.mgrid[0:3, 0:8]
depth = (y + x / 8).astype(np.float32)
np.savez(out / "numpy_savez.npz", depth=depth)
np.savez_compressed(out / "numpy_savez_compressed.npz", depth=depth)
print(f"numpy {np.__version__}: wrote {out}/numpy_savez*.npz")
