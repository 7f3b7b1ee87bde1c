#!/usr/bin/env python3
"""Times the reference evaluator (its sleeps removed) and `agrivln eval --write-evaluate`
on the same A2A-sized tree, in the same run, with each run's files on disk, and prints the
ratio the foundation issue asks for (at least 10x).

    cargo run --release --example a2a_scale -- /tmp/scale
    python3 tools/bench_reference_eval.py --reference PATH --tree /tmp/scale \\
        --agrivln target/release/agrivln [--rounds 3]

PATH is a folder holding the reference's `mde_agrivln` package (evaluate.py and what it
imports). It is imported from there and never copied into this project.
"""
import argparse
import contextlib
import io
import os
import shutil
import subprocess
import sys
import tempfile
import time


def fresh_copy(tree, work):
    """A fresh copy of the unevaluated run next to the dataset, flushed to disk."""
    if os.path.exists(work):
        shutil.rmtree(work)
    os.makedirs(os.path.join(work, "runs"))
    os.symlink(os.path.join(tree, "dataset"), os.path.join(work, "dataset"))
    shutil.copytree(os.path.join(tree, "runs", "scale-run"), os.path.join(work, "runs", "scale-run"))
    os.sync()
    time.sleep(2)


def time_reference(evaluate, work):
    episodes = sorted(os.listdir(os.path.join(work, "runs", "scale-run")))
    cwd = os.getcwd()
    os.chdir(work)
    try:
        start = time.perf_counter()
        with contextlib.redirect_stdout(io.StringIO()):
            for name in episodes:
                place, eid = name.rsplit("_", 1)
                evaluate("scale-run", place, eid)
        return time.perf_counter() - start
    finally:
        os.chdir(cwd)


def time_agrivln(binary, work):
    start = time.perf_counter()
    subprocess.run(
        [binary, "eval", "--dataset", os.path.join(work, "dataset"),
         "--run", os.path.join(work, "runs", "scale-run"), "--write-evaluate"],
        check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return time.perf_counter() - start


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--reference", required=True, help="folder holding the mde_agrivln package")
    ap.add_argument("--tree", required=True, help="tree written by the a2a_scale example")
    ap.add_argument("--agrivln", default="target/release/agrivln")
    ap.add_argument("--rounds", type=int, default=3)
    a = ap.parse_args()
    sys.path.insert(0, os.path.abspath(a.reference))
    import mde_agrivln.evaluate as ref  # noqa: E402

    ref.time.sleep = lambda _s: None  # "with its sleeps removed"
    tree = os.path.abspath(a.tree)
    with tempfile.TemporaryDirectory(dir=os.path.dirname(tree)) as tmp:
        work = os.path.join(tmp, "work")
        for r in range(a.rounds):
            fresh_copy(tree, work)
            t_ref = time_reference(ref.evaluate, work)
            fresh_copy(tree, work)
            t_ours = time_agrivln(os.path.abspath(a.agrivln), work)
            print(f"round {r + 1}: reference {t_ref:.2f} s, agrivln {t_ours:.3f} s, "
                  f"{t_ref / t_ours:.1f}x")


if __name__ == "__main__":
    main()
