#!/usr/bin/env python3
"""What tools/slurm-local asks about jobs, locks and run folders (python3 standard library).

    runcheck.py tasks ARRAY_JOB_ID              one line per array task: task, job id, state,
                                                exit code, node, restarts, run time
    runcheck.py task-job ARRAY_JOB_ID TASK      the job id of one array task (empty: not yet)
    runcheck.py holder RUN JOB_ID               "PID EPISODE STEPS HOST" of a lock in RUN held by
                                                that Slurm job's process (nothing: none yet)
    runcheck.py lock-age RUN EPISODE            seconds since the episode's lock was refreshed
    runcheck.py snapshot RUN EPISODE            SHA-256 of the episode's files, one line
    runcheck.py compare RUN REF                 the per-episode files byte for byte
    runcheck.py requests DATASET RUN LOG... [--max-again N] [--vlm M] [--llm M]
                                                chat requests against the steps written: each
                                                step and subtask list asked for once, but for
                                                at most N steps abandoned mid-reply

Each check prints what it found and exits 1 when it does not hold, with one sentence saying
what differs.
"""

import glob
import hashlib
import json
import os
import subprocess
import sys
import time

COMPARED = ["predict.json", "log.json", "token.json", "STL.json"]
LOCK = ".agrivln.lock"


def fail(msg):
    print("runcheck: " + msg, file=sys.stderr)
    sys.exit(1)


def scontrol_jobs(job):
    """`scontrol show job -o` records of a job (an array: every task), as dicts."""
    p = subprocess.run(
        ["scontrol", "show", "job", "-o", str(job)], capture_output=True, text=True
    )
    if p.returncode != 0:
        return []
    out = []
    for line in p.stdout.splitlines():
        rec = {}
        for tok in line.split():
            if "=" in tok:
                k, v = tok.split("=", 1)
                rec.setdefault(k, v)
        if rec:
            out.append(rec)
    return out


def cmd_tasks(array):
    for r in sorted(scontrol_jobs(array), key=lambda r: r.get("ArrayTaskId", "")):
        print(
            "task %-6s job %-5s %-10s exit %-5s node %-6s restarts %s run %s"
            % (
                r.get("ArrayTaskId", "-"),
                r.get("JobId", "-"),
                r.get("JobState", "-"),
                r.get("ExitCode", "-"),
                r.get("NodeList", "-"),
                r.get("Restarts", "0"),
                r.get("RunTime", "-"),
            )
        )


def cmd_task_job(array, task):
    for r in scontrol_jobs(array):
        if r.get("ArrayTaskId") == task:
            print(r.get("JobId", ""))
            return


def read_json(path):
    try:
        with open(path, "rb") as f:
            return json.loads(f.read())
    except (OSError, ValueError):
        return None


def environ(pid):
    try:
        with open("/proc/%d/environ" % pid, "rb") as f:
            raw = f.read()
    except OSError:
        return {}
    env = {}
    for item in raw.split(b"\0"):
        if b"=" in item:
            k, v = item.split(b"=", 1)
            env[k.decode("utf-8", "replace")] = v.decode("utf-8", "replace")
    return env


def cmd_holder(run, job):
    for lock in sorted(glob.glob(os.path.join(run, "*", LOCK))):
        info = read_json(lock)
        if not isinstance(info, dict) or not isinstance(info.get("pid"), int):
            continue
        if environ(info["pid"]).get("SLURM_JOB_ID") != job:
            continue
        episode = os.path.basename(os.path.dirname(lock))
        steps = read_json(os.path.join(os.path.dirname(lock), "predict.json"))
        n = len(steps) if isinstance(steps, list) else 0
        print("%d %s %d %s" % (info["pid"], episode, n, info.get("host", "?")))
        return


def cmd_lock_age(run, episode):
    try:
        st = os.stat(os.path.join(run, episode, LOCK))
    except OSError:
        print("none")
        return
    print("%.1f" % (time.time() - st.st_mtime))


def digest(path):
    try:
        with open(path, "rb") as f:
            return hashlib.sha256(f.read()).hexdigest()[:16]
    except OSError:
        return "absent"


def cmd_snapshot(run, episode):
    d = os.path.join(run, episode)
    print(" ".join("%s=%s" % (f, digest(os.path.join(d, f))) for f in COMPARED + ["run_status.json"]))


def episodes(folder):
    return sorted(
        e
        for e in os.listdir(folder)
        if os.path.isdir(os.path.join(folder, e)) and "_" in e and not e.startswith(".")
    )


def cmd_compare(run, ref):
    a, b = episodes(run), episodes(ref)
    if a != b:
        fail("%s holds episodes %s, %s holds %s" % (run, a, ref, b))
    differ = []
    left = []
    for e in a:
        for f in COMPARED:
            with open(os.path.join(run, e, f), "rb") as x, open(os.path.join(ref, e, f), "rb") as y:
                if x.read() != y.read():
                    differ.append("%s/%s" % (e, f))
        extra = [n for n in os.listdir(os.path.join(run, e)) if n == LOCK or "tmp" in n]
        left.extend("%s/%s" % (e, n) for n in extra)
        status = read_json(os.path.join(run, e, "run_status.json")) or {}
        if status.get("status") != "finished":
            differ.append("%s/run_status.json says %r" % (e, status.get("status")))
    if left:
        fail("left behind in %s: %s" % (run, ", ".join(left)))
    if differ:
        fail("%s differs from the single-process run %s: %s" % (run, ref, ", ".join(differ)))
    print("identical: %d episodes × %s" % (len(a), ", ".join(COMPARED)))


def sha_file(path):
    with open(path, "rb") as f:
        return hashlib.sha256(f.read()).hexdigest()


def cmd_requests(dataset, run, logs, max_again, vlm, llm):
    # Each step sends its frame's file bytes as they are, so a request is matched with the
    # steps written by the frame's hash (frames that are the same picture share one count).
    by_hash = {}
    instructions = {}
    for e in episodes(run):
        steps = read_json(os.path.join(run, e, "predict.json")) or []
        for s in steps:
            frame = os.path.join(dataset, e, "frames", "frame_%s.jpg" % s["time"])
            h = sha_file(frame)
            by_hash[h] = by_hash.get(h, 0) + 1
        info = read_json(os.path.join(dataset, e, "info.json")) or {}
        h = hashlib.sha256(info.get("instruction", "").strip().encode("utf-8")).hexdigest()
        instructions[h] = instructions.get(h, 0) + 1
    seen_steps = {}
    seen_stl = {}
    wrong_model = 0
    shows = 0
    for path in logs:
        with open(path, encoding="utf-8") as f:
            for line in f:
                r = json.loads(line)
                if r["kind"] == "show":
                    shows += 1
                if r["kind"] not in ("step", "stl"):
                    continue
                if r["kind"] == "step":
                    seen_steps[r["frame"]] = seen_steps.get(r["frame"], 0) + 1
                    wrong_model += vlm is not None and r["model"] != vlm
                else:
                    seen_stl[r["instruction"]] = seen_stl.get(r["instruction"], 0) + 1
                    wrong_model += llm is not None and r["model"] != llm
    written = sum(by_hash.values())
    requested = sum(seen_steps.values())
    never = sum(max(0, n - seen_steps.get(h, 0)) for h, n in by_hash.items())
    again = sum(max(0, n - by_hash.get(h, 0)) for h, n in seen_steps.items())
    stl_written = sum(instructions.values())
    stl_requested = sum(seen_stl.values())
    stl_again = sum(max(0, n - instructions.get(h, 0)) for h, n in seen_stl.items())
    print(
        "steps written %d, step requests %d (asked again %d, never asked %d); "
        "subtask lists %d, requests %d (asked again %d); endpoint checks %d; wrong model %d"
        % (written, requested, again, never, stl_written, stl_requested, stl_again, shows, wrong_model)
    )
    if never:
        fail("%d written steps were never requested from these servers" % never)
    if wrong_model:
        fail("%d requests went to another model than the run's --vlm/--llm" % wrong_model)
    if stl_again or stl_requested != stl_written:
        fail("%d subtask lists written, %d asked for: each is asked for once" % (stl_written, stl_requested))
    if again > max_again:
        fail("%d steps were asked for again; at most %d may be (a step abandoned by a fault)" % (again, max_again))


def main(argv):
    if len(argv) < 2 or argv[1] in ("-h", "--help"):
        print(__doc__)
        return
    cmd, args = argv[1], argv[2:]
    if cmd == "tasks" and len(args) == 1:
        cmd_tasks(args[0])
    elif cmd == "task-job" and len(args) == 2:
        cmd_task_job(*args)
    elif cmd == "holder" and len(args) == 2:
        cmd_holder(*args)
    elif cmd == "lock-age" and len(args) == 2:
        cmd_lock_age(*args)
    elif cmd == "snapshot" and len(args) == 2:
        cmd_snapshot(*args)
    elif cmd == "compare" and len(args) == 2:
        cmd_compare(*args)
    elif cmd == "requests" and len(args) >= 2:
        max_again = 0
        vlm = llm = None
        rest = []
        it = iter(args)
        for a in it:
            if a == "--max-again":
                max_again = int(next(it, "0"))
            elif a == "--vlm":
                vlm = next(it, None)
            elif a == "--llm":
                llm = next(it, None)
            else:
                rest.append(a)
        if len(rest) < 2:
            fail("requests needs DATASET RUN and the servers' logs")
        cmd_requests(rest[0], rest[1], rest[2:], max_again, vlm, llm)
    else:
        fail("unknown command or wrong arguments: %s (see --help)" % " ".join(argv[1:]))


if __name__ == "__main__":
    main(sys.argv)
