#!/usr/bin/env python3
"""Checks `agrivln eval --protocol a2a` against the reference evaluator on random episodes:
writes N random A2A episodes with a run for each, lets the reference's `evaluate()` (from
your own checkout) and `agrivln eval --write-evaluate` each score a copy, and diffs every
evaluate.json (values and their JSON types, and the bytes) and every judged predict.json.

    git clone https://github.com/AlexTraveling/MDE-AgriVLN /tmp/ref   # or any checkout
    cargo build --release
    python3 tools/check_reference_eval.py --reference /tmp/ref --episodes 2000 [--seed 1]
    python3 tools/check_reference_eval.py --reference /tmp/ref --edges

PATH is the folder holding the reference's `mde_agrivln` package; it is imported from
there and never copied into this project. Needs only the Python standard library. Exits 1
when any evaluate.json or predict.json differs, in its values, their JSON types or its bytes,
printing the first differences; the one newline agrivln ends each file with (json.dump writes
none) is the only byte allowed to differ. Exits 2 when agrivln eval itself fails.

The episodes cover what the protocol decides on (docs/commands.md, "Protocols"; docs/a2a-format.md,
"Evaluation protocol" and "Reference quirks"): labels with turns and [WAIT] segments and
times off the 0.2 s grid, predictions that stop early (before 2.0 s), on time, late or
never, that drift off the labels long enough to count as a deviation, runs cut short, logs
whose subtask states move at random, and lists of one to five subtasks.

`--edges` writes instead a fixed set of run folders, each on an edge where the two evaluators
once parted (docs/a2a-format.md, "Reference quirks", says what agrivln does on each): null
actions inside a leading or trailing [WAIT] segment, an empty STL.json on a no-stop, label
times written as integers or as 1e-09, time keys in Unicode digits, spaces and underscores
that Python's int() reads, one info.json with a length agrivln refuses (that episode must be
named and left out, every other one scored, and the exit status 1), and folders without
log.json or predict.json, on which the reference raises (agrivln must score them and say so
in `--format json`'s `reference_fails`). Every evaluate.json the reference writes is compared
with agrivln's, value by value with its JSON type, and the judges of every predict.json.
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
import unicodedata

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


def preds_of(actions, keys=None):
    """Predictions with the given actions (None for a null action), one per step."""
    keys = keys or [key(s) for s in range(len(actions))]
    return [{"time": k, "action": a, "thought": "...", "state": None, "judge": "null"}
            for k, a in zip(keys, actions)]


def log_of(n, subtasks, done_from=None, keys=None):
    """n + 1 log entries; subtasks turn done from entry `done_from` on."""
    keys = keys or [key(s) for s in range(n + 1)]
    out = []
    for i in range(n + 1):
        state = "done" if done_from is not None and i >= done_from else "doing"
        out.append({"time": keys[i], "subtask_list": [{"step": k + 1, "state": state}
                                                       for k in range(subtasks)]})
    return out


def stl_of(n):
    return [{"step": k, "subtask": f"Part {k}", "start_condition": "always",
             "end_condition": "reached"} for k in range(1, n + 1)]


def seg(action, start, end):
    return {"action": action, "time_range": [start, end]}


INFO = "Walk along the path and stop at the target."


def edge_cases():
    """name -> (files, expectation): the files of a dataset episode and of its run folder
    (a missing name is a missing file), and what agrivln must do where the reference is
    not followed: "skip" (left out, named on stderr) or "ref-fails" (the reference raises;
    agrivln scores it and names a reason)."""
    F, L, R, S, W = "[FORWARD]", "[LEFT ROTATE]", "[RIGHT ROTATE]", "[STOP]", "[WAIT]"
    cases = {}

    def case(name, labels, preds, length=6.5, stl=2, log=True, expect=None, info=None,
             log_keys=None, done_from=None):
        files = {"label.json": labels,
                 "info.json": info or {"instruction": INFO, "length": length}}
        if preds is not None:
            files["predict.json"] = preds
        if stl is not None:
            files["STL.json"] = stl_of(stl)
        if log:
            n = len(preds) if preds is not None else 20
            files["log.json"] = log_of(n, stl or 0, done_from, log_keys)
        cases[name] = (files, expect)

    # 1. Null actions in a leading [WAIT]: the reference compares None with the missing
    # neighbour's None, so they are right and no deviation is found early.
    wait_first = [seg(W, 0, 3.0), seg(F, 3.0, 8.0), seg(S, 8.0, 9.0)]
    case("farm_1", wait_first, preds_of([None] * 15 + [F] * 25 + [S]), done_from=30)
    case("farm_2", wait_first, preds_of([None, F] * 7 + [None] + [F] * 25 + [S]))
    case("farm_3", wait_first, preds_of([None] * 15 + [F] * 15 + [L] * 5 + [F] * 5 + [S]))
    case("farm_4", [seg(W, 0, 2.4), seg(L, 2.4, 4.0), seg(F, 4.0, 7.0), seg(S, 7.0, 8.0)],
         preds_of([None] * 12 + [L] * 8 + [F] * 15 + [S]))
    case("farm_5", wait_first, preds_of([None] * 10 + [R] * 30 + [S]))
    # A trailing [WAIT] after the [STOP] (judged only), and a middle one (both neighbours:
    # null is wrong for both evaluators).
    case("farm_6", [seg(F, 0, 4.0), seg(S, 4.0, 4.4), seg(W, 4.4, 6.0)],
         preds_of([F] * 20 + [None] * 10))
    case("farm_7", [seg(F, 0, 2.0), seg(W, 2.0, 4.0), seg(F, 4.0, 6.0), seg(S, 6.0, 7.0)],
         preds_of([F] * 10 + [None] * 10 + [F] * 10 + [S]))
    # 2. An empty STL.json: a no-stop writes [-1, 0]; a stop and a deviation [done, 0].
    plain = [seg(F, 0, 5.0), seg(S, 5.0, 6.0)]
    case("forest_1", plain, preds_of([F] * 30), stl=0)
    case("forest_2", plain, preds_of([F] * 25 + [S]), stl=0)
    case("forest_3", plain, preds_of([L] * 30), stl=0)
    case("forest_4", plain, [], stl=0)
    # 3. Label times written as integers stay integers (label_stop_time, and stop_t of a
    # no-stop); floats print as Python prints them (1e-09, 1e-05).
    ints = [seg(F, 0, 5), seg(L, 5, 6), seg(F, 6, 9), seg(S, 9, 10)]
    case("garden_1", ints, preds_of([F] * 50))
    case("garden_2", ints, preds_of([F] * 25 + [L] * 5 + [F] * 15 + [S]))
    case("garden_3", ints, preds_of([R] * 50), info={"instruction": INFO, "length": 7})
    case("garden_4", [seg(F, 0, 1e-09), seg(S, 1e-09, 5.0)], preds_of([F] * 10), length=1e-09)
    case("garden_5", [seg(F, 0, 4.5), seg(S, 4.5, 5.5)], preds_of([F] * 22 + [S]), length=1e-05)
    case("garden_6", [seg(F, 0.0, 3.0), seg(S, 3.0, 4.0)], preds_of([F] * 20), length=5)
    # 4. Time keys in Unicode digits, with spaces and underscores: int() reads them.
    def keys(conv):
        return [conv(key(s)) for s in range(40)]

    def digits(zero):
        return lambda k: "".join(chr(zero + int(c)) if c.isdigit() else c for c in k)
    arabic, fullwidth, devanagari = digits(0x660), digits(0xFF10), digits(0x966)
    spaced = lambda k: "\u3000" + k.replace("'", "\u00a0'") + " "  # noqa: E731
    under = lambda k: k.replace("'", "'0_") if k[0] != "0" else "0_" + k  # noqa: E731
    uni = [seg(F, 0, 3.0), seg(L, 3.0, 4.0), seg(F, 4.0, 6.0), seg(S, 6.0, 7.0)]
    follow = [F] * 15 + [L] * 5 + [F] * 10 + [S]
    for i, conv in enumerate([arabic, fullwidth, devanagari, spaced, under]):
        k = keys(conv)
        case(f"greenhouse_{i + 1}", uni, preds_of(follow, k[:len(follow)]),
             log_keys=k[:len(follow) + 1], done_from=20)
    # Mixed: some keys readable only by int(), the stop among them.
    mixed = [key(s) for s in range(31)]
    mixed[30] = arabic(mixed[30])
    mixed[3] = fullwidth(mixed[3])
    case("greenhouse_6", uni, preds_of(follow, mixed))
    # 5. One info.json agrivln refuses: named, left out, the rest scored.
    case("mountain_1", plain, preds_of([F] * 25 + [S]), length=12000.0, expect="skip")
    # Folders the reference raises on: agrivln scores them and says why.
    case("mountain_2", plain, preds_of([F] * 25 + [S]), log=False, expect="ref-fails")
    case("mountain_3", plain, None, expect="ref-fails")
    case("mountain_4", plain, preds_of([F] * 25 + [S]), stl=None, expect="ref-fails")
    case("mountain_5", plain, preds_of([F] * 25 + [S]))
    return cases


def make_edges(root):
    names = []
    for name, (files, _) in edge_cases().items():
        ds = os.path.join(root, "dataset", name)
        run = os.path.join(root, "runs", "check", name)
        os.makedirs(ds)
        os.makedirs(run)
        for f, v in files.items():
            where = ds if f in ("label.json", "info.json") else run
            write(os.path.join(where, f), v)
        names.append(name)
    return names


def check_edges(ref, binary, show):
    expect = {n: e for n, (_, e) in edge_cases().items()}
    with tempfile.TemporaryDirectory() as tmp:
        theirs = os.path.join(tmp, "reference")
        ours = os.path.join(tmp, "agrivln")
        names = make_edges(theirs)
        shutil.copytree(theirs, ours)
        crashed = run_reference(ref.evaluate, theirs, names)
        p = subprocess.run(
            [binary, "eval", "--dataset", os.path.join(ours, "dataset"), "--run",
             os.path.join(ours, "runs", "check"), "--write-evaluate", "--format", "json",
             "--ci", "none"], capture_output=True, text=True)
        diffs = []
        try:
            report = json.loads(p.stdout)
            scored = {e["episode_id"]: e for e in report["runs"][0]["episodes"]}
        except (ValueError, KeyError, IndexError):
            print(f"agrivln eval printed no report (exit {p.returncode}): {p.stderr.strip()}")
            return 2
        skipped = [n for n in names if expect[n] == "skip"]
        if p.returncode != (1 if skipped else 0):
            diffs.append(f"agrivln eval exited {p.returncode}, expected {1 if skipped else 0}")
        same = 0
        for name in names:
            r = os.path.join(theirs, "runs", "check", name)
            o = os.path.join(ours, "runs", "check", name)
            ev_o = os.path.join(o, "evaluate.json")
            if expect[name] == "skip":
                info = os.path.join(ours, "dataset", name, "info.json")
                if name in scored or os.path.exists(ev_o):
                    diffs.append(f"{name}: agrivln scored an episode it should leave out")
                elif info not in p.stderr:
                    diffs.append(f"{name}: agrivln's stderr does not name {info}")
                else:
                    same += 1
                continue
            why = scored.get(name, {}).get("reference_fails")
            if name in crashed:
                # The reference raised: agrivln must score it and say why.
                if expect[name] != "ref-fails" or not why or not os.path.exists(ev_o):
                    diffs.append(f"{name}: the reference raised {crashed[name]}; agrivln "
                                 f"gave reference_fails {why!r}")
                else:
                    same += 1
                continue
            if why is not None or expect[name] == "ref-fails":
                diffs.append(f"{name}: the reference scored it; agrivln says it fails ({why!r})")
                continue
            try:
                vr, vo = (json.loads(read(os.path.join(d, "evaluate.json"))) for d in (r, o))
            except FileNotFoundError:
                diffs.append(f"{name}: agrivln wrote no evaluate.json")
                continue
            jr, jo = ([x["judge"] for x in json.loads(read(os.path.join(d, "predict.json")))]
                      for d in (r, o))
            text_r = read(os.path.join(r, "evaluate.json"))
            text_o = read(ev_o)
            if typed(vr) != typed(vo):
                diffs.append(f"{name}: evaluate.json reference {json.dumps(vr)} agrivln {json.dumps(vo)}")
            elif not same_bytes(text_r, text_o):
                diffs.append(f"{name}: evaluate.json text reference {text_r!r} agrivln {text_o!r}")
            elif jr != jo:
                diffs.append(f"{name}: judges reference {jr} agrivln {jo}")
            else:
                same += 1
        print(f"{len(names)} edge episodes: {same} as expected (reference raised on "
              f"{len(crashed)}, {len(skipped)} left out by agrivln); "
              f"Unicode {unicodedata.unidata_version} (Python {sys.version.split()[0]})")
        for d in diffs[:show]:
            print("  " + d)
        return 1 if diffs else 0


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


def same_bytes(theirs, ours):
    """Whether agrivln's file is the reference's byte for byte, or that and the one newline
    agrivln ends its files with (json.dump writes none). Anything else, a second newline
    included, is a difference."""
    return ours == theirs or ours == theirs + b"\n"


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
    ap.add_argument("--edges", action="store_true",
                    help="check the fixed edge cases instead of random episodes")
    a = ap.parse_args()
    sys.path.insert(0, os.path.abspath(a.reference))
    import mde_agrivln.evaluate as ref  # noqa: E402

    ref.time.sleep = lambda _s: None
    binary = os.path.abspath(a.agrivln)
    if a.edges:
        return check_edges(ref, binary, a.show)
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
        same_values = identical = same_text = same_judges = same_predict = 0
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
            identical += ev_r == ev_o
            if same_bytes(ev_r, ev_o):
                same_text += 1
            else:
                diffs.append(f"{name}: evaluate.json bytes differ: reference {ev_r!r} agrivln {ev_o!r}")
            pr, po = read(os.path.join(r, "predict.json")), read(os.path.join(o, "predict.json"))
            if same_bytes(pr, po):
                same_predict += 1
            else:
                diffs.append(f"{name}: predict.json bytes differ")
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
              f"(with it: {identical})")
        print(f"predict.json judges identical: {same_judges} of {scored}; the whole file byte "
              f"for byte but the final newline: {same_predict} of {scored}")
        for d in diffs[: a.show]:
            print("  " + d)
        for name, e in list(crashed.items())[: a.show]:
            print(f"  {name}: reference raised {e}")
        # Any difference, in values or in bytes (the final newline aside), is exit status 1.
        return 0 if not diffs and same_values == same_text == same_predict == scored else 1


if __name__ == "__main__":
    sys.exit(main())
