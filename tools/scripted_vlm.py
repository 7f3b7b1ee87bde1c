#!/usr/bin/env python3
"""A scripted model server speaking the Ollama protocol that `agrivln run` uses, for
checking runs without a GPU (tools/slurm-local drives it).

    tools/scripted_vlm.py [--host 127.0.0.1] [--port 0] [--port-file FILE]
                          [--delay-ms 250] [--log FILE] [--model NAME ...]
                          [--step-reply FILE] [--stl-reply FILE]

What it answers (python3 standard library only):

- `GET /`, `GET /api/version`, `GET /api/tags`: that it runs, for a job script waiting for
  its server (`curl -sf http://HOST:PORT/api/version`).
- `POST /api/show`: the check agrivln makes of each endpoint before the first episode.
  404 for a model not named by `--model` (any model when none is given), as Ollama answers
  a model that is not pulled.
- `POST /api/chat`: after `--delay-ms` (the model's time), a streamed NDJSON reply with
  fixed token counts. A request whose messages hold `<instruction>` (the subtask-list
  prompt, prompts/stl_user.txt) gets a two-subtask list; every other one a `[FORWARD]` step
  in the format prompts/system.txt asks for. The replies are those of
  tests/suite/support/vlm_server.rs, so every episode runs to its last step and two runs of
  the same command write the same files.

`--log FILE` gets one JSON line per request as it arrives (a chat request before its delay,
so a step abandoned mid-reply by a run stopped with a signal, or a server killed with its
job, is still counted): time, path, kind (`step`, `stl`, `show`, `info`, `unknown`), model,
`frame` (SHA-256 of the first image's bytes, so a step can be matched with the dataset's
frame file), `instruction` (SHA-256 of the subtask prompt's instruction), the HTTP status
about to be sent, and the server's pid.

`--port 0` takes a free port; `--port-file` receives the port once the server listens
(written to a temporary name and renamed, so a reader never sees half of it).
"""

import argparse
import base64
import hashlib
import json
import os
import signal
import socket
import sys
import threading
import time
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

# A frame is a few hundred KiB of base64; a request larger than this is not agrivln's.
MAX_BODY = 64 << 20

STEP_REPLY = (
    "<thought> The path ahead is clear. </thought>\n"
    "<action> [FORWARD] </action>\n"
    "<state> Subtask NO.1 changes from pending to doing. </state>"
)
STL_REPLY = (
    "<thought> Two parts. </thought>\n<subtask_list>\n"
    '[{"step": 1, "subtask": "Walk to the gate", "start_condition": "always", '
    '"end_condition": "at the gate"}, {"step": 2, "subtask": "Stop when at the gate", '
    '"start_condition": "at the gate", "end_condition": "stopped"}]\n</subtask_list>'
)
PROMPT_TOKENS = 1234
COMPLETION_TOKENS = 56
PIECE = 16


def sha(data):
    return hashlib.sha256(data).hexdigest()


class Log:
    """One JSON line per request, appended whole under a lock."""

    def __init__(self, path):
        self.lock = threading.Lock()
        self.file = open(path, "a", encoding="utf-8") if path else None

    def write(self, entry):
        if self.file is None:
            return
        line = json.dumps(entry, sort_keys=True) + "\n"
        with self.lock:
            self.file.write(line)
            self.file.flush()


def classify(body):
    """(kind, frame hash, instruction hash) of a chat request body."""
    frame = None
    instruction = None
    for m in body.get("messages") or []:
        if not isinstance(m, dict):
            continue
        text = m.get("content") or ""
        if isinstance(text, str) and "<instruction>" in text:
            inner = text.split("<instruction>", 1)[1].split("</instruction>", 1)[0]
            instruction = sha(inner.strip().encode("utf-8"))
        for img in m.get("images") or []:
            if frame is None and isinstance(img, str):
                try:
                    frame = sha(base64.b64decode(img, validate=False))
                except ValueError:
                    frame = "undecodable"
    return ("stl" if instruction else "step"), frame, instruction


def make_handler(opts, log):
    class Handler(BaseHTTPRequestHandler):
        protocol_version = "HTTP/1.1"
        server_version = "scripted-vlm"

        def log_message(self, fmt, *args):
            pass

        def setup(self):
            super().setup()
            # As Ollama does: each streamed piece leaves at once.
            self.connection.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)

        def record(self, kind, status, model=None, frame=None, instruction=None):
            log.write(
                {
                    "time": round(time.time(), 3),
                    "path": self.path,
                    "kind": kind,
                    "model": model,
                    "frame": frame,
                    "instruction": instruction,
                    "status": status,
                    "pid": os.getpid(),
                }
            )

        def send_json(self, status, value):
            data = json.dumps(value).encode("utf-8")
            self.send_response(status)
            self.send_header("Content-Type", "application/json")
            self.send_header("Content-Length", str(len(data)))
            self.end_headers()
            self.wfile.write(data)

        def read_body(self):
            try:
                n = int(self.headers.get("Content-Length") or "0")
            except ValueError:
                n = -1
            if n < 0 or n > MAX_BODY:
                self.send_json(413, {"error": "request body missing a length or over 64 MiB"})
                return None
            raw = self.rfile.read(n)
            try:
                body = json.loads(raw or b"{}")
            except ValueError:
                self.send_json(400, {"error": "the request body is not JSON"})
                return None
            return body if isinstance(body, dict) else {}

        def do_GET(self):
            if self.path in ("/", "/api/version", "/api/tags"):
                if self.path == "/":
                    data = b"Ollama is running"
                    self.send_response(200)
                    self.send_header("Content-Type", "text/plain")
                    self.send_header("Content-Length", str(len(data)))
                    self.end_headers()
                    self.wfile.write(data)
                elif self.path == "/api/version":
                    self.send_json(200, {"version": "0.0.0-scripted"})
                else:
                    names = opts.model or ["scripted"]
                    self.send_json(200, {"models": [{"name": m, "model": m} for m in names]})
                self.record("info", 200)
                return
            self.send_json(404, {"error": "not found"})
            self.record("unknown", 404)

        def do_POST(self):
            body = self.read_body()
            if body is None:
                self.record("unknown", 400)
                return
            model = body.get("model") or body.get("name")
            known = not opts.model or model in opts.model
            if self.path == "/api/show":
                self.record("show", 200 if known else 404, model)
                if known:
                    self.send_json(200, {"modelfile": "", "details": {"family": "scripted"}})
                else:
                    self.send_json(404, {"error": "model '%s' not found" % model})
                return
            if self.path != "/api/chat":
                self.record("unknown", 404, model)
                self.send_json(404, {"error": "not found"})
                return
            kind, frame, instruction = classify(body)
            self.record(kind, 200 if known else 404, model, frame, instruction)
            if not known:
                self.send_json(404, {"error": 'model "%s" not found, try pulling it first' % model})
                return
            time.sleep(opts.delay_ms / 1000.0)
            self.stream(model, opts.stl_text if kind == "stl" else opts.step_text)

        def chunk(self, data):
            self.wfile.write(b"%x\r\n%s\r\n" % (len(data), data))
            self.wfile.flush()

        def stream(self, model, reply):
            """Sends the reply in small pieces; False when the client hung up."""
            try:
                self.send_response(200)
                self.send_header("Content-Type", "application/x-ndjson")
                self.send_header("Transfer-Encoding", "chunked")
                self.end_headers()
                for i in range(0, len(reply), PIECE):
                    line = {
                        "model": model,
                        "message": {"role": "assistant", "content": reply[i : i + PIECE]},
                        "done": False,
                    }
                    self.chunk((json.dumps(line) + "\n").encode("utf-8"))
                done = {
                    "model": model,
                    "message": {"role": "assistant", "content": ""},
                    "done": True,
                    "done_reason": "stop",
                    "prompt_eval_count": PROMPT_TOKENS,
                    "eval_count": COMPLETION_TOKENS,
                }
                self.chunk((json.dumps(done) + "\n").encode("utf-8"))
                self.chunk(b"")
                return True
            except (BrokenPipeError, ConnectionResetError):
                self.close_connection = True
                return False

    return Handler


def read_text(path, default):
    if path is None:
        return default
    with open(path, encoding="utf-8") as f:
        return f.read()


def main():
    p = argparse.ArgumentParser(
        description="A scripted Ollama server for checking agrivln runs (see the top of this file)."
    )
    p.add_argument("--host", default="127.0.0.1", help="address to listen on (default 127.0.0.1)")
    p.add_argument("--port", type=int, default=0, help="port (default 0: a free one)")
    p.add_argument("--port-file", help="write the port here once listening")
    p.add_argument("--delay-ms", type=float, default=250.0, help="wait before each chat reply (default 250)")
    p.add_argument("--log", help="append one JSON line per request to this file")
    p.add_argument("--model", action="append", help="the models served (repeatable; default any)")
    p.add_argument("--step-reply", help="a file holding the reply to every step request")
    p.add_argument("--stl-reply", help="a file holding the reply to every subtask-list request")
    opts = p.parse_args()
    if opts.delay_ms < 0 or opts.delay_ms > 600000:
        p.error("--delay-ms must be 0 to 600000")
    try:
        opts.step_text = read_text(opts.step_reply, STEP_REPLY)
        opts.stl_text = read_text(opts.stl_reply, STL_REPLY)
        log = Log(opts.log)
        server = ThreadingHTTPServer((opts.host, opts.port), make_handler(opts, log))
    except OSError as e:
        sys.exit("scripted_vlm: %s" % e)
    server.daemon_threads = True
    port = server.server_address[1]
    if opts.port_file:
        tmp = "%s.tmp%d" % (opts.port_file, os.getpid())
        with open(tmp, "w", encoding="utf-8") as f:
            f.write("%d\n" % port)
        os.replace(tmp, opts.port_file)
    # SIGTERM (a job's end, `kill`) stops it as Ctrl-C does.
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(0))
    try:
        server.serve_forever(poll_interval=0.2)
    except (KeyboardInterrupt, SystemExit):
        pass


if __name__ == "__main__":
    main()
