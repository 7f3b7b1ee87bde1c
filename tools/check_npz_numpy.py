#!/usr/bin/env python3
"""Manual check (not CI): numpy reads the npz files agrivln writes.

    cargo run -- depth run DATASET --estimator ... --out OUT
    python3 tools/check_npz_numpy.py OUT/farm_1/frame_0\\'0.npz [...]

Each file must load with np.load(f)["depth"] as float32 (360, 640).
"""
import sys

import numpy as np

bad = 0
for path in sys.argv[1:]:
    with np.load(path) as f:
        d = f["depth"]
        ok = d.dtype == np.float32 and d.shape == (360, 640) and list(f.keys()) == ["depth"]
        print(f"{'ok ' if ok else 'BAD'} {path}: keys {list(f.keys())}, {d.dtype} {d.shape}, "
              f"min {d.min():.4f} max {d.max():.4f}")
        bad += not ok
sys.exit(1 if bad else 0)
