# Reads the prompt texts of a local MDE-AgriVLN checkout by running its own functions.
# Run by `agrivln prompts import` as: python3 extract.py PACKAGE_PARENT WORK_DIR
# Imports the checkout's `mde_agrivln` package with `ollama` replaced by a recorder and any
# other missing module (numpy, matplotlib, ...) by an inert stand-in: building the strings
# needs none of them. Prints one JSON object on stdout.
import importlib
import json
import os
import sys
import types

parent, work = sys.argv[1], sys.argv[2]
sys.path.insert(0, parent)

# The JSON goes to a private copy of standard output; descriptor 1 becomes standard error,
# so whatever the checkout writes there (print, input()'s prompt, os.write(1, ...), a
# program it starts) cannot mix with it. The copy is not inherited by programs it starts.
sys.stdout.flush()
RESULT = os.fdopen(os.dup(1), "w", encoding="utf-8")
os.dup2(2, 1)

LIST = "@@AGRIVLN_SUBTASK_LIST@@"
ROW = "@@AGRIVLN_MATRIX_ROW@@"
INSTRUCTION = "@@AGRIVLN_INSTRUCTION@@"
EXAMPLE_LIST = [
    {"step": 1, "subtask": "Walk to the red box \u2713", "start_condition": "always",
     "end_condition": "the box is near", "state": "doing"},
    {"step": 2, "subtask": "Stop when at the box", "start_condition": "the box is near",
     "end_condition": "stopped", "state": "pending"},
]
EXAMPLE_MATRIX = [[0.44, 1.3, 80.0], [2.0, 12.25, 0.1]]
EXAMPLE_INSTRUCTION = "Walk along the path to the red box, then stop."

calls = []


class Reply(dict):
    """What ollama.chat returns: subscriptable and with attributes."""

    def __getattr__(self, name):
        try:
            return self[name]
        except KeyError:
            raise AttributeError(name)


def chat(model=None, messages=None, **options):
    calls.append({"model": model, "messages": messages, "options": options})
    return Reply(message=Reply(content="<thought>x</thought>\n<subtask_list>\n"
                               "[{\"step\": 1, \"subtask\": \"Stop when done\", "
                               "\"start_condition\": \"always\", \"end_condition\": \"done\"}]\n"
                               "</subtask_list>"),
                 prompt_eval_count=0, eval_count=0)


class Stub(types.ModuleType):
    __path__ = []

    def __getattr__(self, name):
        if name.startswith("__"):
            raise AttributeError(name)
        return Stub(self.__name__ + "." + name)

    def __call__(self, *args, **kwargs):
        return Stub(self.__name__ + "()")


ollama = types.ModuleType("ollama")
ollama.chat = chat
sys.modules["ollama"] = ollama
stubbed = []


def load(name):
    for _ in range(100):
        try:
            return importlib.import_module(name)
        except ModuleNotFoundError as e:
            missing = e.name
            if not missing or missing.split(".")[0] == "mde_agrivln":
                raise
            sys.modules[missing] = Stub(missing)
            stubbed.append(missing)
            for k in [k for k in sys.modules if k.split(".")[0] == "mde_agrivln"]:
                del sys.modules[k]
    raise ImportError("too many missing modules")


def emit(obj):
    RESULT.write(json.dumps(obj, ensure_ascii=False) + "\n")
    RESULT.flush()


def fail(msg):
    emit({"error": msg})
    # At once, past any handler of the checkout's (or ours) that would catch SystemExit.
    os._exit(0)


def why(e):
    if isinstance(e, SystemExit):
        return "the code exited (SystemExit %s)" % (e.code,)
    if isinstance(e, EOFError):
        return "%s: %s (the code reads its standard input, which agrivln leaves empty)" % (
            type(e).__name__, e)
    return "%s: %s" % (type(e).__name__, e)


try:
    decide = load("mde_agrivln.decide")
    stl = load("mde_agrivln.STL")
except BaseException as e:  # noqa: BLE001 - any failure is reported in one sentence
    fail("cannot import mde_agrivln.decide and mde_agrivln.STL: %s" % why(e))

for mod, fn in [(decide, "get_system_prompt"), (decide, "get_user_prompt"), (stl, "STL")]:
    if not callable(getattr(mod, fn, None)):
        fail("%s has no function %s" % (mod.__file__, fn))

out = {"system": {}, "user": {}, "user_example": {}, "stubbed": stubbed}
try:
    for cols, rows in [(16, 9), (32, 18), (64, 36)]:
        out["system"]["matrix_%dx%d" % (cols, rows)] = decide.get_system_prompt("matrix", [cols, rows])
    out["system"]["map"] = decide.get_system_prompt("map")
    out["system"]["hybrid"] = decide.get_system_prompt("hybrid")
    for rep in ["matrix", "map", "hybrid"]:
        matrix = None if rep == "map" else [[ROW]]
        example = None if rep == "map" else EXAMPLE_MATRIX
        out["user"][rep] = decide.get_user_prompt(LIST, matrix, rep)
        out["user_example"][rep] = decide.get_user_prompt(EXAMPLE_LIST, example, rep)
except BaseException as e:  # noqa: BLE001
    fail("building the decision prompts failed: %s" % why(e))

for group, fn in [("system", "get_system_prompt"), ("user", "get_user_prompt"),
                  ("user_example", "get_user_prompt")]:
    for key, value in out[group].items():
        if not isinstance(value, str):
            fail("%s returned %s for %s, not a string" % (fn, type(value).__name__, key))


def subtask_list_request(instruction):
    cwd = os.getcwd()
    os.makedirs(os.path.join(work, "dataset", "farm_1"), exist_ok=True)
    os.makedirs(os.path.join(work, "runs", "agrivln-import", "farm_1"), exist_ok=True)
    with open(os.path.join(work, "dataset", "farm_1", "info.json"), "w") as f:
        json.dump({"instruction": instruction}, f)
    del calls[:]
    os.chdir(work)
    try:
        stl.STL("agrivln-import-model", "agrivln-import", "farm", 1)
    finally:
        os.chdir(cwd)
    if not calls:
        fail("STL() sent no request to ollama.chat")
    return calls[0]


try:
    marked = subtask_list_request(INSTRUCTION)
    example = subtask_list_request(EXAMPLE_INSTRUCTION)
except BaseException as e:  # noqa: BLE001
    fail("building the subtask-list prompt failed: %s" % why(e))
for call in (marked, example):
    for m in call["messages"] or []:
        if not isinstance(m, dict) or not isinstance(m.get("content"), str):
            fail("STL() sent a message whose content is not a string")

out["stl"] = {
    "messages": marked["messages"],
    "options": marked["options"],
    "example_messages": example["messages"],
    "example_instruction": EXAMPLE_INSTRUCTION,
}
out["example_list"] = EXAMPLE_LIST
out["example_matrix"] = EXAMPLE_MATRIX
emit(out)
