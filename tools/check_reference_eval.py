#!/usr/bin/env python3
"""Checks `agrivln eval --protocol a2a` against the reference evaluator on random episodes:
writes N random A2A episodes with a run for each, lets the reference's `evaluate()` (from
your own checkout) and `agrivln eval --write-evaluate` each score a copy, and diffs every
evaluate.json (values and their JSON types, and the bytes) and every judged predict.json.

    git clone https://github.com/AlexTraveling/MDE-AgriVLN /tmp/ref   # or any checkout
    cargo build --release
    python3 tools/check_reference_eval.py --reference /tmp/ref --episodes 2000 [--seed 1]

PATH is the folder holding the reference's `mde_agrivln` package; it is imported from
there and never copied into this project. Needs only the Python standard library. Exits 1
when any file differs, printing the first differences.

The episodes cover what the protocol decides on (docs/commands.md, "Protocols"; docs/a2a-format.md,
"Evaluation protocol" and "Reference quirks"): labels with turns and [WAIT] segments and
times off the 0.2 s grid, predictions that stop early (before 2.0 s), on time, late or
never, that drift off the labels long enough to count as a deviation, runs cut short, logs
whose subtask states move at random, and lists of one to five subtasks.
"""
import argparse
import contextlib
import io
import json
import os
import random
import shutil
import subprocess
import sys
import tempfile

ACTIONS = ["[FORWARD]", "[LEFT ROTATE]", "[RIGHT ROTATE]", "[WAIT]"]
STEP_ACTIONS = ["[FORWARD]", "[LEFT ROTATE]", "[RIGHT ROTATE]", "[STOP]"]
PLACES = ["farm", "forest", "garden", "greenhouse", "mountain", "village"]


def key(step):
    """A2A time key of a step (0.2 s apart): seconds and tenths, `1'4` for 1.4 s."""
    tenths = step * 2
    return f"{tenths // 10}'{tenths % 10}"


def label_at(labels, t):
    for item in labels:
        start, end = item["time_range"]
        if start <= t < end:
            return item["action"]
    return None


def episode(rng):
    """Labels, info, STL, log and predictions of one random episode."""
    labels = []
    t = 0.0
    for i in range(rng.randint(1, 6)):
        action = "[FORWARD]" if i == 0 or rng.random() < 0.5 else rng.choice(ACTIONS)
        end = round(t + rng.uniform(0.2, 4.0), rng.choice([1, 3]))
        labels.append({"action": action, "time_range": [t, end]})
        t = end
    labels.append({"action": "[STOP]", "time_range": [t, round(t + rng.uniform(0.3, 1.5), 3)]})
    label_stop = t
    info = {"instruction": "Walk along the path and stop at the target.",
            "length": round(rng.uniform(0.5, 30.0), 3)}
    subtasks = rng.randint(1, 5)
    stl = [{"step": k, "subtask": f"Part {k}", "start_condition": "always",
            "end_condition": "reached"} for k in range(1, subtasks + 1)]
    # How the model behaves: how often it follows the labels, when (if ever) it stops.
    follow = rng.choice([0.2, 0.5, 0.8, 0.95, 1.0])
    last = int((label_stop + rng.uniform(-1.0, 2.5)) / 0.2)
    last = max(0, last)
    stop_step = rng.choice([None, rng.randint(0, last + 2), int(label_stop / 0.2), int(label_stop / 0.2) + 1])
    preds = []
    for s in range(last + 1):
        tt = s * 0.2
        if stop_step is not None and s == stop_step:
            action = "[STOP]"
        elif rng.random() < follow:
            action = label_at(labels, round(tt, 1)) or "[FORWARD]"
            if action == "[WAIT]":
                action = rng.choice(STEP_ACTIONS[:3])
        else:
            action = rng.choice(STEP_ACTIONS)
        preds.append({"time": key(s), "action": action, "thought": "...",
                      "state": "Subtask NO.1 keeps state of doing.", "judge": "null"})
        if action == "[STOP]" and rng.random() < 0.7:
            break
    states = ["pending"] * subtasks
    log = [{"time": key(0), "subtask_list": [{"step": k + 1, "state": st} for k, st in enumerate(states)]}]
    for s in range(len(preds)):
        if rng.random() < 0.3:
            k = rng.randrange(subtasks)
            states[k] = rng.choice(["pending", "doing", "done"])
        log.append({"time": key(s + 1),
                    "subtask_list": [{"step": k + 1, "state": st} for k, st in enumerate(states)]})
    return labels, info, stl, log, preds


def write(path, value):
    with open(path, "w") as f:
        json.dump(value, f, indent=3)


def make_tree(root, n, seed):
    rng = random.Random(seed)
    names = []
    for i in range(n):
        name = f"{PLACES[i % 6]}_{i // 6 + 1}"
        labels, info, stl, log, preds = episode(rng)
        ds = os.path.join(root, "dataset", name)
        run = os.path.join(root, "runs", "check", name)
        os.makedirs(ds)
        os.makedirs(run)
        write(os.path.join(ds, "label.json"), labels)
        write(os.path.join(ds, "info.json"), info)
        write(os.path.join(run, "STL.json"), stl)
        write(os.path.join(run, "log.json"), log)
        write(os.path.join(run, "predict.json"), preds)
        names.append(name)
    return names


def run_reference(evaluate, root, names):
    cwd = os.getcwd()
    os.chdir(root)
    failed = {}
    try:
        with contextlib.redirect_stdout(io.StringIO()):
            for name in names:
                place, eid = name.rsplit("_", 1)
                try:
                    evaluate("check", place, eid)
                except Exception as e:  # the reference crashing on an input is a finding
                    failed[name] = f"{type(e).__name__}: {e}"
    finally:
        os.chdir(cwd)
    return failed


def typed(v):
    """A JSON value with its Python types, so 0 and 0.0 (int and float) differ."""
    if isinstance(v, dict):
        return {k: typed(x) for k, x in v.items()}
    if isinstance(v, list):
        return [typed(x) for x in v]
    return (type(v).__name__, v)


def read(path):
    with open(path, "rb") as f:
        return f.read()


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--reference", required=True, help="folder holding the mde_agrivln package")
    ap.add_argument("--agrivln", default="target/release/agrivln")
    ap.add_argument("--episodes", type=int, default=2000)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--show", type=int, default=5, help="differences to print")
    a = ap.parse_args()
    sys.path.insert(0, os.path.abspath(a.reference))
    import mde_agrivln.evaluate as ref  # noqa: E402

    ref.time.sleep = lambda _s: None
    binary = os.path.abspath(a.agrivln)
    with tempfile.TemporaryDirectory() as tmp:
        theirs = os.path.join(tmp, "reference")
        ours = os.path.join(tmp, "agrivln")
        names = make_tree(theirs, a.episodes, a.seed)
        shutil.copytree(theirs, ours)
        crashed = run_reference(ref.evaluate, theirs, names)
        p = subprocess.run(
            [binary, "eval", "--dataset", os.path.join(ours, "dataset"), "--run",
             os.path.join(ours, "runs", "check"), "--write-evaluate", "--protocol", "a2a"],
            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        if p.returncode != 0:
            print(f"agrivln eval failed (exit {p.returncode}): {p.stderr.strip()}")
            return 2
        same_values = same_bytes = same_text = same_judges = same_predict = 0
        diffs = []
        kinds = {}
        for name in names:
            if name in crashed:
                continue
            r = os.path.join(theirs, "runs", "check", name)
            o = os.path.join(ours, "runs", "check", name)
            ev_r = read(os.path.join(r, "evaluate.json"))
            try:
                ev_o = read(os.path.join(o, "evaluate.json"))
            except FileNotFoundError:
                diffs.append(f"{name}: agrivln wrote no evaluate.json")
                continue
            vr, vo = json.loads(ev_r), json.loads(ev_o)
            kinds[vr["type"]] = kinds.get(vr["type"], 0) + 1
            if typed(vr) == typed(vo):
                same_values += 1
            else:
                diffs.append(f"{name}: evaluate.json reference {json.dumps(vr)} agrivln {json.dumps(vo)}")
            same_bytes += ev_r == ev_o
            # agrivln ends its files with a newline; json.dump does not.
            same_text += ev_r.rstrip(b"\n") == ev_o.rstrip(b"\n")
            pr, po = read(os.path.join(r, "predict.json")), read(os.path.join(o, "predict.json"))
            same_predict += pr.rstrip(b"\n") == po.rstrip(b"\n")
            jr = [x["judge"] for x in json.loads(pr)]
            jo = [x["judge"] for x in json.loads(po)]
            if jr == jo:
                same_judges += 1
            else:
                diffs.append(f"{name}: judges reference {jr} agrivln {jo}")
        scored = len(names) - len(crashed)
        print(f"{len(names)} random episodes (seed {a.seed}); the reference scored {scored} "
              f"({len(crashed)} raised an exception)")
        print("outcomes (reference): " + ", ".join(f"{k} {v}" for k, v in sorted(kinds.items())))
        print(f"evaluate.json identical in values and types: {same_values} of {scored}; "
              f"byte for byte but the final newline: {same_text} of {scored} "
              f"(with it: {same_bytes})")
        print(f"predict.json judges identical: {same_judges} of {scored}; the whole file byte "
              f"for byte but the final newline: {same_predict} of {scored}")
        for d in diffs[: a.show]:
            print("  " + d)
        for name, e in list(crashed.items())[: a.show]:
            print(f"  {name}: reference raised {e}")
        return 0 if not diffs and same_values == scored else 1


if __name__ == "__main__":
    sys.exit(main())
