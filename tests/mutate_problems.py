#!/usr/bin/env python3
"""Structure-aware mutation fuzz of `solve`, run by .ci/run against the release binary.

Every shipped problems/*.toml is parsed (tomllib), mutated by type and written back with
the small TOML writer below: numbers become 0, -0.0, -1, 1e308, 1e-300, huge integers,
nan/inf or NaN-producing expressions ("1/0", "sqrt(-1)", "0/0", "pi/0", ...), or stay
valid but extreme (scaled by 1e±6, zeroed, negated, nudged: these reach the solvers); strings
become the other values the same key takes in other files, unknown values, hostile
expressions, path-like robot names ("../../x", "a/b", duplicates) or very long strings;
arrays become empty, shorter, longer, ragged or nested; keys are deleted, misspelt or
added; sections are crossed over from other files, duplicated, swapped or emptied; and
line-level edits (delete, swap, duplicate, truncate, control characters, invalid UTF-8)
are applied to the text. Variant i is a pure function of (seed, i).

Each variant runs once, in one output mode taken in rotation: table, markdown, latex,
`--format json`, `--check` (table and json), `--plot DIR`, `--csv FILE`, both, and mutated
output paths (the input file itself as --csv or --plot, a folder that does not exist,
names with `..`, an existing folder, /dev/full, two inputs with the same stem), plus a
closed stdout (`| head -0`) and stdout on /dev/full. Each run must:
  - end with exit status 0, 1 or 2 within 10 s of CPU time (and 30 s on the clock, a
    second try with 120 s when a loaded machine was the cause), never "panicked"
    (memory is capped at 2 GiB, a written file at 256 MB);
  - print no NaN / inf / Infinity on stdout and write none into CSV or SVG files;
  - give valid JSON with no null except the schema's optional fields (unit, factor,
    check.rows[].note, a difference of a non-numeric check);
  - not report "0 checks" as a success under --check;
  - change no file outside the output it was given (sandbox snapshot before and after),
    never change its input file, and never write the same path twice in one run.

Failures are grouped by class (panics by their panic location) and the first few of each
group are written to target/fuzz-failures/<class>/<n>.{toml,sh,txt}: `sh <n>.sh` rebuilds
the sandbox and reruns the command; INDEX.md lists every group. Exit status 1 on any
failure, or when the time budget ran out before --min-runs variants.

Defaults (.ci/run): seed 1, up to 30 000 variants on 2 workers, no new run after 540 s,
at least 20 000 required. --quick: 2 000 runs. --variant I: print variant I and run it.

Usage: tests/mutate_problems.py [--quick] [--seed S] [--runs N] [--min-runs M]
                                [--budget SECONDS] [--jobs J] [--variant I]
"""
import argparse
import copy
import hashlib
import json
import multiprocessing
import os
import re
import random
import resource
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
import tomllib

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
TIMEOUT = 10.0  # seconds of CPU per run
WALL = 30.0  # seconds on the clock per run (then once more with 4 × WALL)
MEMORY = 2 << 30  # bytes of address space per run (and per worker)
FILE_SIZE = 256 << 20  # bytes per written file
RUN_ENV = dict(os.environ, RUST_BACKTRACE="1", LC_ALL="C")  # backtraces locate library panics

# ---------------------------------------------------------------- TOML writer


def toml_key(k):
    return k if re.fullmatch(r"[A-Za-z0-9_-]+", k) else toml_str(k)


def toml_str(s):
    return json.dumps(s, ensure_ascii=False).replace("\x7f", "\\u007f")


def toml_value(v, inline=False):
    """One TOML value; arrays of tables span lines unless inside an inline table."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if v != v:
            return "nan"
        if v in (float("inf"), float("-inf")):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return toml_str(v)
    if isinstance(v, list):
        if not inline and any(isinstance(x, dict) for x in v):
            return "[\n" + "".join(f"  {toml_value(x, True)},\n" for x in v) + "]"
        return "[" + ", ".join(toml_value(x, inline) for x in v) + "]"
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{toml_key(k)} = {toml_value(x, True)}" for k, x in v.items()) + " }"
    raise TypeError(type(v))


def toml_dump(doc):
    out = []

    def table(t, prefix):
        plain = [(k, v) for k, v in t.items() if not isinstance(v, dict)]
        subs = [(k, v) for k, v in t.items() if isinstance(v, dict)]
        if prefix and (plain or not subs):
            out.append("\n[" + ".".join(toml_key(k) for k in prefix) + "]")
        out.extend(f"{toml_key(k)} = {toml_value(v)}" for k, v in plain)
        for k, v in subs:
            table(v, prefix + [k])

    table(doc, [])
    return "\n".join(out).lstrip("\n") + "\n"


# ---------------------------------------------------------------- corpus


def nodes(v, path=()):
    """Every (path, value) below v; a path is a tuple of keys and indices."""
    if isinstance(v, dict):
        for k, x in v.items():
            yield path + (k,), x
            yield from nodes(x, path + (k,))
    elif isinstance(v, list):
        for i, x in enumerate(v):
            yield path + (i,), x
            yield from nodes(x, path + (i,))


def key_of(path):
    """The nearest string key of a path (`axes` for ('team', 'robots', 0, 'axes', 1))."""
    for p in reversed(path):
        if isinstance(p, str):
            return p
    return ""


class Corpus:
    def __init__(self, files):
        self.files = []
        self.values = {}  # key -> every value it has anywhere
        self.sections = {}  # top-level key -> every value it has in some file
        for f in files:
            raw = open(f, "rb").read()
            doc = tomllib.loads(raw.decode())
            if tomllib.loads(toml_dump(doc)) != doc:
                sys.exit(f"mutate_problems: the TOML writer does not round-trip {f}")
            self.files.append((os.path.basename(f), raw, doc))
            for path, v in nodes(doc):
                self.values.setdefault(key_of(path), []).append(v)
            for k, v in doc.items():
                self.sections.setdefault(k, []).append(v)
        self.keys = sorted(k for k in self.values if k)
        self.enums = {
            k: sorted({v for v in vs if isinstance(v, str) and re.fullmatch(r"-?[A-Za-z_][\w ]{0,23}", v)})
            for k, vs in self.values.items()
        }


# ---------------------------------------------------------------- mutations

LONG = [
    "x" * 100_000,
    "1+" * 20_000 + "1",
    "(" * 400 + "1" + ")" * 400,
    "sin(" * 300 + "1" + ")" * 300,
    "-" * 5000 + "1",
    "2^2^2^2^2^2^2^2",
    "l^1000",
    "(l + m)^33",
    "(a + b + c)^32",
]
EXPRS = ["1/0", "sqrt(-1)", "0/0", "x", "pi/0", "ln(0)", "ln(-1)", "acos(2)", "asin(-3)",
         "exp(1000)", "1e308*10", "-1e308*1e308", "tan(pi/2)", "atan2(0, 0)", "0^0", "0^-1",
         "(-8)^(1/3)", "1e999", "", " ", "pi/", "((1)", "q1", "t", "s", "e", "π/0", "1 − 1",
         "abs(-0)", "sqrt(0)/0", "1/(1-1)", "cos(pi/2)^-1"]
NUMBERS = [0, -0.0, -1, 1, 2, 1e308, -1e308, 1e-300, -1e-300, 5e-324, 100_000, 1_000_000,
           1e9, 1e15, 2**53 + 1, 2**63 - 1, -2**63, 2**64, 10**30, 0.5, 1e-12, -1e-12,
           float("nan"), float("inf"), float("-inf"), 3.999999999999, -7]
ANGLES = ["pi/3", "-5*pi/6", "5*pi/6", "pi/5", "2*pi/7", "1", "pi/12", "-3*pi/4", "pi", "2*pi",
          "pi/2 + 1e-9", "sqrt(2)/2"]  # constants whose cosines are irrational, near-singular
ANGLE_KEYS = {"alpha", "theta", "angle", "q", "start", "goal", "target", "q0", "qd", "d", "a"}
NAMES = ["../../x", "../../../escaped", "a/b", "", ".", "..", "x" * 300, "nul\u0000",
         "a\\b", "con", "two words", "é", "A", "B", "*", "\n"]
UNKNOWN_KEYS = ["unknown_key", "valu", "Value", "tolerence", "extra", "q ", "0", "mass_",
                "solver"]


def donor(rng, pool):
    """A copy of a value taken from the corpus (never a reference into it)."""
    return copy.deepcopy(rng.choice(pool))


def pick_number(rng, v, key=""):
    r = rng.random()
    if key in ANGLE_KEYS and r < 0.3:
        return rng.choice(ANGLES)
    if r < 0.55:
        return rng.choice(NUMBERS)
    if r < 0.8:
        return rng.choice(EXPRS)
    if r < 0.9 and isinstance(v, (int, float)) and v == v:
        return rng.choice([-v, v * 1e6, v * 1e-9, v + 1e-12, float(v) * 1e300])
    return rng.choice([[], [0], [[1, 2], [3]], True, "0", rng.choice(LONG)])


def number_in_string(rng, s):
    hits = list(re.finditer(r"\d+(\.\d+)?", s))
    if not hits:
        return None
    m = rng.choice(hits)
    return s[:m.start()] + rng.choice(["0", "1e308", "1e-300", "0.0", "99999999999"]) + s[m.end():]


def pick_string(rng, c, key, s):
    r = rng.random()
    others = [e for e in c.enums.get(key, []) if e != s]
    if key in ANGLE_KEYS and r < 0.2:
        return rng.choice(ANGLES)
    if r < 0.3 and others:
        return rng.choice(others)
    if r < 0.4:
        return donor(rng, c.values.get(key, [s]))
    if r < 0.5:
        return rng.choice(["no_such_value", s.upper(), s + "x", s[:-1], " " + s])
    if r < 0.65:
        return rng.choice(NAMES if key == "name" else EXPRS)
    if r < 0.8:
        t = number_in_string(rng, s)
        return t if t is not None else rng.choice(EXPRS)
    if r < 0.9:
        return rng.choice(LONG)
    return rng.choice(NUMBERS[:8] + [[], [s], True])


def pick_array(rng, c, key, a):
    ops = ["empty", "drop", "dup", "append", "nest", "scalar", "element", "long", "donor"]
    if any(isinstance(x, list) for x in a):
        ops += ["ragged", "flatten", "ragged"]
    op = rng.choice(ops)
    a = list(a)
    if op == "empty" or not a:
        return []
    if op == "drop":
        del a[rng.randrange(len(a))]
    elif op == "dup":
        a.insert(rng.randrange(len(a) + 1), donor(rng, a))
    elif op == "append":
        a.append(rng.choice([0, 1, "x", [], float("nan")]))
    elif op == "nest":
        return [a]
    elif op == "scalar":
        return rng.choice([0, 1, "x", a[0]])
    elif op == "element":
        a[rng.randrange(len(a))] = rng.choice(NUMBERS + EXPRS)
    elif op == "long":
        return copy.deepcopy((a * (2000 // len(a) + 1))[:rng.choice([100, 2000])])
    elif op == "donor":
        return donor(rng, c.values.get(key, [a]))
    elif op == "ragged":
        rows = [i for i, x in enumerate(a) if isinstance(x, list) and x]
        if rows:
            i = rng.choice(rows)
            a[i] = a[i][:-1]
    elif op == "flatten":
        return [y for x in a for y in (x if isinstance(x, list) else [x])]
    return a


def pick_node(rng, doc):
    """A random node; three in four outside [expect], which holds most of a file's leaves."""
    every = list(nodes(doc))
    inputs = [n for n in every if n[0][0] != "expect"]
    return rng.choice(inputs if inputs and rng.random() < 0.75 else every)


def mutate_value(rng, c, doc):
    path, v = pick_node(rng, doc)
    key = key_of(path)
    if isinstance(v, bool):
        new = rng.choice([not v, 0, 1, "yes", []])
    elif isinstance(v, (int, float)):
        new = pick_number(rng, v, key)
    elif isinstance(v, str):
        new = pick_string(rng, c, key, v)
    elif isinstance(v, list):
        new = pick_array(rng, c, key, v)
    else:
        new = rng.choice([{}, 0, "x", donor(rng, c.values.get(key, [{}]))])
    put(doc, path, new)
    return f"set {show_path(path)} = {short(new)}"


def mutate_delete(rng, c, doc):
    path, _ = pick_node(rng, doc)
    parent = get(doc, path[:-1])
    del parent[path[-1]]
    return f"delete {show_path(path)}"


def mutate_add_key(rng, c, doc):
    tables = [p for p, v in nodes(doc) if isinstance(v, dict)] + [()]
    path = rng.choice(tables)
    t = get(doc, path)
    r = rng.random()
    if r < 0.4 and t:
        k = rng.choice(list(t))
        i = rng.randrange(len(k))
        name = rng.choice([k[:i] + k[i + 1:], k[:i] + k[i] + k[i:], k + "s", k.upper()])
    elif r < 0.7:
        name = rng.choice(c.keys)
    else:
        name = rng.choice(UNKNOWN_KEYS)
    if not name or name in t:
        name = "unknown_key"
    t[name] = donor(rng, c.values.get(name, []) or [1, "x", [1.0], {"value": 1}])
    return f"add {show_path(path + (name,))} = {short(t[name])}"


def mutate_section(rng, c, doc):
    names = list(doc)
    op = rng.choice(["crossover", "import", "copy_as", "swap", "empty", "crossover"])
    if op in ("crossover", "import"):
        pool = [k for k in c.sections if (k in doc) == (op == "crossover")] or list(c.sections)
        k = rng.choice(pool)
        doc[k] = donor(rng, c.sections[k])
        return f"{op} section [{k}] from another file"
    if op == "copy_as" and names:
        k, other = rng.choice(names), rng.choice(list(c.sections))
        doc[other] = copy.deepcopy(doc[k])
        return f"copy [{k}] as [{other}]"
    if op == "swap" and len(names) > 1:
        a, b = rng.sample(names, 2)
        doc[a], doc[b] = doc[b], doc[a]
        return f"swap [{a}] and [{b}]"
    if names:
        k = rng.choice(names)
        doc[k] = {} if isinstance(doc[k], dict) else []
        return f"empty [{k}]"
    return "none"


def mutate_swap(rng, c, doc):
    pool = [(p, v) for p, v in nodes(doc) if isinstance(v, (dict, list)) and len(v) > 1]
    if not pool:
        return "none"
    path, v = rng.choice(pool)
    if isinstance(v, list):
        i, j = rng.sample(range(len(v)), 2)
        v[i], v[j] = v[j], v[i]
        return f"swap {show_path(path)}[{i}] and [{j}]"
    a, b = rng.sample(list(v), 2)
    v[a], v[b] = v[b], v[a]
    return f"swap the values of {show_path(path + (a,))} and {b}"


def mutate_names(rng, c, doc):
    team = doc.get("team")
    robots = team.get("robots") if isinstance(team, dict) else None
    if not isinstance(robots, list) or not robots or not all(isinstance(r, dict) for r in robots):
        return mutate_value(rng, c, doc)
    op = rng.choice(["hostile", "duplicate", "both", "delete"])
    if op == "duplicate" and len(robots) > 1:
        robots[1]["name"] = robots[0].get("name", "A")
    elif op == "delete":
        robots[rng.randrange(len(robots))].pop("name", None)
    else:
        for r in robots if op == "both" else [rng.choice(robots)]:
            r["name"] = rng.choice(NAMES[:4])
    return f"robot names {op}: {[r.get('name') for r in robots]}"


def mutate_numbers(rng, c, doc):
    """Valid but extreme data: one to four numbers outside [expect] scaled, zeroed,
    negated or nudged, so that the variant passes validation and reaches the solver."""
    pool = [(p, v) for p, v in nodes(doc) if p[0] != "expect" and isinstance(v, (int, float))
            and not isinstance(v, bool)]
    done = []
    for path, v in rng.sample(pool, min(len(pool), rng.choice([1, 1, 2, 4]))):
        new = rng.choice([0, 0.0, -v, v * 1e3, v * 1e-3, v * 1e6, v * 1e-6, 1e-9, 1e9, v + 1e-9,
                          round(rng.uniform(-10, 10), 3), v * 2, v / 2 if v else 1])
        put(doc, path, new)
        done.append(f"{show_path(path)} = {short(new)}")
    return "numbers: " + (", ".join(done) or "none")


STRUCT_OPS = [(mutate_value, 45), (mutate_numbers, 20), (mutate_delete, 10), (mutate_add_key, 7),
              (mutate_section, 8), (mutate_swap, 6), (mutate_names, 4)]


def mutate_lines(rng, text):
    """Line-level edits of the file's own text (comments and layout included)."""
    lines = text.split(b"\n")
    i, j = rng.randrange(len(lines)), rng.randrange(len(lines))
    op = rng.choice(["delete", "delete", "swap", "dup", "number", "number", "truncate",
                     "control", "utf8", "equals"])
    if op == "delete":
        del lines[i]
    elif op == "swap":
        lines[i], lines[j] = lines[j], lines[i]
    elif op == "dup":
        lines.insert(j, lines[i])
    elif op == "number":
        hits = list(re.finditer(rb"(?<![A-Za-z_])-?\d+(\.\d+)?(e-?\d+)?", lines[i]))
        if hits:
            m = rng.choice(hits)
            sub = toml_value(rng.choice(NUMBERS + EXPRS + [[], [0]])).encode()
            lines[i] = lines[i][:m.start()] + sub + lines[i][m.end():]
    elif op == "truncate":
        return f"line: truncate at byte {i * 7}", text[: i * 7 % max(len(text), 1)]
    elif op == "control":
        k = rng.randrange(len(lines[i]) + 1)
        lines[i] = lines[i][:k] + bytes([rng.choice([1, 7, 8, 27, 127])]) + lines[i][k:]
    elif op == "utf8":
        k = rng.randrange(len(lines[i]) + 1)
        lines[i] = lines[i][:k] + b"\xff\xfe" + lines[i][k:]
    else:
        lines[i] = lines[i].replace(b"=", b"==", 1)
    return f"line {i + 1}: {op}" + (f" with line {j + 1}" if op in ("swap", "dup") else ""), b"\n".join(lines)


def make_variant(c, seed, i):
    """Variant i: (origin file, text bytes, list of mutations). Pure in (seed, i)."""
    rng = random.Random(f"{seed}:{i}")
    name, raw, doc = c.files[i % len(c.files)]
    r = rng.random()
    if r < 0.03:
        return name, raw, ["none (the shipped file)"]
    doc = copy.deepcopy(doc)
    ops = []
    if isinstance(doc.get("team"), dict) and "robots" in doc["team"] and r < 0.35:
        ops.append(mutate_names(rng, c, doc))  # names reach plot file names
        count = rng.choice([0, 1])
    elif r < 0.25:
        what, text = mutate_lines(rng, raw)
        return name, text, [what]
    else:
        count = rng.choices([1, 2, 3], [55, 30, 15])[0]
    for _ in range(count):
        f = rng.choices([o for o, _ in STRUCT_OPS], [w for _, w in STRUCT_OPS])[0]
        try:
            ops.append(f(rng, c, doc))
        except (AttributeError, IndexError, KeyError, TypeError, ValueError):
            ops.append(f"{f.__name__}: nothing to do")
    text = toml_dump(doc).encode("utf-8", "surrogatepass")
    if rng.random() < 0.1:
        what, text = mutate_lines(rng, text)
        ops.append(what)
    return name, text, ops


def get(doc, path):
    for p in path:
        doc = doc[p]
    return doc


def put(doc, path, v):
    get(doc, path[:-1])[path[-1]] = v


def show_path(path):
    s = ""
    for p in path:
        s += f"[{p}]" if isinstance(p, int) else (f".{p}" if s else p)
    return s or "(root)"


def short(v):
    s = toml_value(v) if not isinstance(v, dict) or len(str(v)) < 200 else "{...}"
    return s if len(s) <= 80 else s[:60] + f"... ({len(s)} chars)"


# ---------------------------------------------------------------- output modes
# Paths are relative to the sandbox W (the run's working directory). `in/` holds the input.
# `allowed`: output files the run may create or change; `dirs`: folders it may write into.

PLOT = "o/a/b/c/d/plots"
MODES = [
    ("table", [], [], []),
    ("json", ["--format", "json"], [], []),
    ("check", ["--check"], [], []),
    ("plot", ["--plot", PLOT], [], [PLOT]),
    ("csv", ["--csv", "o/run.csv"], ["o/run.csv"], []),
    ("check_json", ["--check", "--format", "json"], [], []),
    ("csv_is_input", ["--csv", "@IN"], ["@IN"], []),
    ("plot_json", ["--format", "json", "--plot", PLOT], [], [PLOT]),
    ("csv_missing_dir", ["--csv", "nope/deeper/run.csv"], ["nope/deeper/run.csv"], []),
    ("json", ["--format", "json"], [], []),
    ("plot_dotdot", ["--plot", "o/a/b/../b/c/d/../plots2"], [], ["o/a/b/c/plots2"]),
    ("csv_dotdot", ["--csv", "o/a/../run..csv"], ["o/run..csv"], []),
    ("check", ["--check"], [], []),
    ("csv_plot", ["--csv", "o/run.csv", "--plot", PLOT], ["o/run.csv"], [PLOT]),
    ("markdown", ["--format", "markdown"], [], []),
    ("plot_is_input", ["--plot", "@IN"], [], ["@IN"]),
    ("plot_input_dir", ["--plot", "in"], [], ["in"]),
    ("csv_input_dotdot", ["--csv", "o/../in/@STEM.toml"], ["@IN"], []),
    ("table", ["--digits", "15"], [], []),
    ("plot_missing_dir", ["--plot", "nope/deeper/plots"], [], ["nope/deeper/plots"]),
    ("csv_is_dir", ["--csv", "o"], [], []),
    ("csv_existing", ["--csv", "keep.txt"], ["keep.txt"], []),
    ("plot_same_stem", ["--plot", PLOT, "@IN2"], [], [PLOT]),
    ("latex", ["--format", "latex", "--digits", "0"], [], []),
    ("csv_dev_full", ["--csv", "/dev/full"], [], []),
    ("check_json", ["--check", "--format", "json"], [], []),
    ("stdout_closed", [], [], []),
    ("stdout_dev_full", ["--format", "json"], [], []),
]


def mode_of(c, i):
    """Modes rotate over the variants and shift by one each round over the files, so every
    file meets every mode and a short run still meets them all."""
    return MODES[(i + i // len(c.files)) % len(MODES)]


# ---------------------------------------------------------------- running and checking

NONFINITE = re.compile(r"(?<![A-Za-z0-9_])[-+]?(NaN|nan|inf|Inf|INF|infinity|Infinity)(?![A-Za-z0-9_])")
PANIC = re.compile(r"panicked at ([^\n]*?):(\d+):(\d+):\n?(.*)")
ALLOWED_NULL = re.compile(r"(\.unit|\.factor(\.\w+)?|\.check\.rows\[\]\.note)$")


def head(path, limit=16 << 20):
    with open(path, "rb") as h:
        return h.read(limit)


def snapshot(top):
    """path -> size, mtime and hash of the first 16 MB of every file below top."""
    snap = {}
    for d, _, fs in os.walk(top):
        for f in fs:
            p = os.path.join(d, f)
            try:
                st = os.stat(p)
                snap[p] = (st.st_size, st.st_mtime_ns, hashlib.sha1(head(p)).hexdigest())
            except OSError:
                snap[p] = "unreadable"
    return snap


def limit_resources():
    """Caps inherited by every run: address space, the size of any file written, and no
    core file (a run killed at its CPU limit would otherwise leave one in the sandbox)."""
    resource.setrlimit(resource.RLIMIT_AS, (MEMORY, MEMORY))
    resource.setrlimit(resource.RLIMIT_CORE, (0, 0))
    resource.setrlimit(resource.RLIMIT_FSIZE, (FILE_SIZE, FILE_SIZE))


def execute(binary, argv, mode, cwd, wall):
    """Runs the binary; returns (status, or None past the time limits, stdout, stderr,
    (seconds on the clock, seconds of CPU)).
    The run gets TIMEOUT seconds of CPU (RLIMIT_CPU, so a loaded machine makes no false
    hangs) and `wall` seconds on the clock (a timer: subprocess's own timeout polls)."""
    stdout, close = subprocess.PIPE, None
    if mode == "stdout_closed":  # `| head -0`: the reader is gone before the first write
        r, stdout = os.pipe()
        os.close(r)
        close = lambda: os.close(stdout)  # noqa: E731
    elif mode == "stdout_dev_full":
        stdout = open("/dev/full", "wb")
        close = stdout.close
    t0, used = time.monotonic(), children_cpu()
    try:
        p = subprocess.Popen([binary] + argv, cwd=cwd, stdout=stdout, stderr=subprocess.PIPE, env=RUN_ENV)
    finally:
        if close:
            close()
    try:
        resource.prlimit(p.pid, resource.RLIMIT_CPU, (int(TIMEOUT), int(TIMEOUT) + 1))
    except (ProcessLookupError, PermissionError):
        pass  # already gone
    fired = threading.Event()
    timer = threading.Timer(wall, lambda: (fired.set(), p.kill()))
    timer.start()
    out, err = p.communicate()
    timer.cancel()
    cpu = p.returncode in (-signal.SIGXCPU, -signal.SIGKILL) and not fired.is_set()
    status = None if fired.is_set() or cpu else p.returncode
    secs = (time.monotonic() - t0, children_cpu() - used)
    return status, (out or b"").decode("utf-8", "replace"), err.decode("utf-8", "replace"), secs


def children_cpu():
    """CPU seconds of every child waited for so far (the worker runs one at a time)."""
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def json_nulls(v, path="", norm=""):
    """(path, normalized path) of every null outside the schema's optional fields."""
    if v is None:
        if not ALLOWED_NULL.search(norm):
            yield path, norm
    elif isinstance(v, dict):
        for k, x in v.items():
            if k == "difference" and x is None and not numeric_row(v):
                continue
            yield from json_nulls(x, f"{path}.{k}", f"{norm}.{k}")
    elif isinstance(v, list):
        for i, x in enumerate(v):
            yield from json_nulls(x, f"{path}[{i}]", f"{norm}[]")


def numeric_row(row):
    """A check row whose expected and computed values are numbers (then a difference is due)."""
    return not any(isinstance(x, (str, bool)) for x in flat([row.get("expected"), row.get("computed")]))


def flat(v):
    if isinstance(v, list):
        for x in v:
            yield from flat(x)
    elif isinstance(v, dict):
        for x in v.values():
            yield from flat(x)
    else:
        yield v


def item_at(doc, path):
    """The report path (`section.key`) of the innermost item or check row around a JSON
    path, for the triage."""
    node, item = doc, ""
    for key, index in re.findall(r"\.(\w+)|\[(\d+)\]", path):
        if isinstance(node, dict) and isinstance(node.get("path"), str):
            item = node["path"]
        node = node[key] if key else node[int(index)]
    return item


def check_json(out, solver):
    """Invalid JSON, NaN/Infinity tokens, and nulls outside the schema's optional fields
    (one failure per run, grouped by the first report item that holds a null)."""
    bad = []
    try:
        doc = json.loads(out, parse_constant=lambda s: bad.append(s) or 0.0)
    except ValueError as e:
        return [("json_invalid", solver, f"stdout is not JSON: {e}")]
    fails = [("nonfinite_stdout", f"{solver} json", f"JSON holds {bad[0]}")] if bad else []
    nulls = [(path, re.sub(r"^\.runs\[\]", "", norm), item_at(doc, path)) for path, norm in json_nulls(doc)]
    if nulls:
        path, norm, item = nulls[0]
        items = sorted({i or n for _, n, i in nulls})
        fails.append(("json_null", f"{solver} {item or norm}",
                      f"null at {path} (item {item or '-'}); {len(nulls)} nulls in items {', '.join(items[:12])}"))
    return fails


def label_of(lines, k, check):
    """The name of the table line k: a check row's path, else the nearest line above
    that is not inside a grid, with its numbers blanked."""
    line = lines[k].strip()
    if check and line.startswith("│") and "┆" in line:
        return "check row " + line.strip("│ ").split("┆")[0].strip()
    while k > 0 and (not lines[k].strip() or "\u2500" <= lines[k].lstrip()[0] <= "\u257f"):
        k -= 1  # up out of a box-drawn grid
    return signature(lines[k])


def signature(line):
    """A line with its numbers blanked, to group the same item across runs."""
    line = re.sub(r"[-+]?\d+(\.\d+)?(e[-+]?\d+)?", "#", line.strip())
    line = NONFINITE.sub("NaN", line)
    return re.sub(r"(#|NaN)([,; ]+(#|NaN))+", "#..", line)[:70]


def output_format(argv):
    if "--format" in argv:
        return argv[argv.index("--format") + 1]
    return "check" if "--check" in argv else "table"


def panic_site(err, m):
    """`file:line` of a panic; for one inside the standard library, also the first frame
    of `solve` on the backtrace (the caller to fix)."""
    where = re.sub(r"^/rustc/[0-9a-f]+/", "", f"{m.group(1)}:{m.group(2)}")
    if not where.startswith("src/"):
        frames = re.findall(r"^\s*\d+: (solve::\S+)", err, re.M)
        if frames:
            where += " via " + frames[0]
    return where


def check_exit(v, status, err):
    m = PANIC.search(err)
    if m:
        where = panic_site(err, m)
        return [("panic", where, f"panicked at {where} (col {m.group(3)}): {m.group(4)[:200]}")]
    if status is None:
        return [("timeout", f"{v['solver']} {v['origin']}",
                 f"no answer within {TIMEOUT:.0f} s of CPU (killed; rusage {v['cpu']:.1f} s of CPU, "
                 f"{v['secs']:.1f} s on the clock)")]
    if status == -signal.SIGPIPE and v["mode"] == "stdout_closed":
        return []  # killed by SIGPIPE, as `cat` is in `cat | head -0`: allowed
    if status not in (0, 1, 2):
        return [("exit_status", f"status {status}", f"exit status {status}: {err[-300:]}")]
    return []


def input_strings(text):
    """The string values of the mutated input (titles, descriptions), which `solve` echoes
    verbatim: a word `inf` that the user wrote inside one is not a computed value."""
    try:
        doc = tomllib.loads(text.decode("utf-8"))
    except (UnicodeDecodeError, tomllib.TOMLDecodeError):
        return []
    found, stack = [], [doc]
    while stack:
        x = stack.pop()
        if isinstance(x, dict):
            stack.extend(x.values())
        elif isinstance(x, list):
            stack.extend(x)
        elif isinstance(x, str) and NONFINITE.search(x):
            found.append(x)
    return found


def nonfinite_line(line, echoed):
    for s in echoed:
        line = line.replace(s, "")
    return NONFINITE.search(line)


def check_stdout(v, out, json_mode):
    if json_mode and out.strip():
        return check_json(out, v["solver"])
    lines = out.split("\n")
    echoed = input_strings(v.get("text", b""))
    hits = [k for k, ln in enumerate(lines) if nonfinite_line(ln, echoed)]
    if not hits:
        return []
    check = "--check" in v["argv"]
    labels = sorted({label_of(lines, k, check) for k in hits})
    return [("nonfinite_stdout", f"{v['solver']} {output_format(v['argv'])}: {label_of(lines, hits[0], check)}",
             f"{len(hits)} lines, first: {lines[hits[0]].strip()[:160]}; items: {' | '.join(labels[:8])[:400]}")]


def nonfinite_cells(path, text):
    """Where a written file holds NaN/inf: CSV column names, or the SVG's first such line."""
    lines = text.split("\n")
    if path.endswith(".csv") and lines:
        head = lines[0].split(",")
        cols = {head[j] if j < len(head) else f"column {j + 1}"
                for ln in lines[1:] for j, cell in enumerate(ln.split(",")) if NONFINITE.fullmatch(cell.strip())}
        return f"columns {', '.join(sorted(cols))}" if cols else ""
    hits = [ln.strip() for ln in lines if NONFINITE.search(ln)]
    return hits[0][:160] if hits else ""


def check_files(v, wrote_files):
    bad = [(p, w) for p, w in ((p, nonfinite_cells(p, t)) for p, t in wrote_files) if w]
    if not bad:
        return []
    names = [os.path.basename(p).removeprefix(v["stem"] + "_") for p, _ in bad]
    kinds = "/".join(sorted({os.path.splitext(n)[1] for n in names}))
    return [("nonfinite_file", f"{v['solver']} {kinds}",
             f"{len(bad)} files ({', '.join(names[:8])}); {bad[0][0]}: {bad[0][1]}")]


def vacuous(out, json_mode):
    """A --check that compared nothing: "0 checks" in text, a check with no rows in JSON."""
    if not json_mode:
        return re.search(r"(^|\n)0 checks", out) is not None
    try:
        doc = json.loads(out)
    except ValueError:
        return False
    runs = doc.get("runs", [doc]) if isinstance(doc, dict) else []
    return any(isinstance(r, dict) and isinstance(r.get("check"), dict) and r["check"].get("rows") == []
               for r in runs)


def check_run(v, status, out, err, wrote_files, json_mode):
    fails = check_exit(v, status, err)
    if status is None:
        return fails
    fails += check_stdout(v, out, json_mode) + check_files(v, wrote_files)
    if status == 0 and "--check" in v["argv"] and vacuous(out, json_mode):
        fails.append(("vacuous_check", v["solver"], "--check passed with 0 checks"))
    seen = [re.sub(r" \(.*\)$", "", ln[6:].strip()) for ln in err.split("\n") if ln.startswith("wrote ")]
    twice = sorted({p for p in seen if seen.count(p) > 1})
    if twice:
        plot = os.path.basename(twice[0]).removeprefix(v["stem"] + "_")
        fails.append(("overwrite_in_run", f"{v['solver']} {plot}", f"wrote {twice[0]} more than once"))
    return fails


class Sandbox:
    def __init__(self, top, n):
        self.top = top
        self.w = os.path.join(top, f"w{n}")

    def reset(self, stem, text, second):
        shutil.rmtree(self.w, ignore_errors=True)
        for d in ("in", "in2", "o/a/b/c/d"):
            os.makedirs(os.path.join(self.w, d))
        for f in ("keep.txt", "in/keep.txt", "o/a/keep.txt"):
            open(os.path.join(self.w, f), "w").write("a file nobody named\n")
        self.input = os.path.join(self.w, "in", stem + ".toml")
        open(self.input, "wb").write(text)
        open(os.path.join(self.w, "in2", stem + ".toml"), "wb").write(second)

    def outside(self, before, after, allowed, dirs):
        """Files created, changed or removed, each with whether it is a named output: a
        --csv FILE or its documented sibling `<FILE stem>_<plot>.<ext>`, or a file inside
        a --plot folder."""
        ok_files = [os.path.splitext(os.path.realpath(os.path.join(self.w, a))) for a in allowed]
        ok_dirs = [os.path.realpath(os.path.join(self.w, d)) + os.sep for d in dirs]

        def named(p):
            r = os.path.realpath(p)
            sibling = [r.startswith(stem + "_") and r.endswith(ext) and os.sep not in r[len(stem):]
                       for stem, ext in ok_files]
            return r in {stem + ext for stem, ext in ok_files} or any(sibling) or any(
                r.startswith(d) for d in ok_dirs)

        changed = []
        for p in sorted(set(before) | set(after)):
            if before.get(p) != after.get(p):
                what = "created" if p not in before else "removed" if p not in after else "changed"
                changed.append((p, what, named(p)))
        return changed


def top_level(top):
    return {f for f in os.listdir(top) if not re.fullmatch(r"w\d+", f)}


WORKER = {}


def worker_init(seed, binary, top, counter):
    # The parent's SIGTERM handler (sys.exit, so that it removes the sandbox) must not be
    # inherited: Pool.terminate sends SIGTERM, and a worker blocked on the task queue's
    # lock never runs a Python handler, so terminate waited for it for ever (seen once in
    # CI). The parent removes every worker's sandbox itself.
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    with counter.get_lock():
        counter.value += 1
        n = counter.value
    WORKER.update(corpus=Corpus(problem_files()), seed=seed, binary=binary, top=top,
                  box=Sandbox(top, n))
    limit_resources()


def build(c, seed, i):
    origin, text, ops = make_variant(c, seed, i)
    name, args, allowed, dirs = mode_of(c, i)
    stem = origin[:-5]
    doc = dict(c.files[i % len(c.files)][2])
    subst = {"@IN": f"in/{stem}.toml", "@STEM": stem, "@IN2": f"in2/{stem}.toml"}

    def fill(a):
        for k, val in subst.items():
            a = a.replace(k, val)
        return a

    argv = [fill(a) for a in args]
    if "@IN2" not in args:
        argv.append(subst["@IN"])
    else:
        argv.insert(len(argv) - 1, subst["@IN"])
    return dict(i=i, origin=origin, stem=stem, text=text, ops=ops, mode=name, argv=argv,
                allowed=[fill(a) for a in allowed], dirs=[fill(d) for d in dirs],
                solver=doc.get("solver", "?"), second=c.files[i % len(c.files)][1])


def run_one(i):
    """One variant, never raising: a harness error is reported as a failure of its own."""
    try:
        return run_variant(i)
    except Exception:  # noqa: BLE001 (a dead task would stall the pool)
        import traceback
        origin = WORKER["corpus"].files[i % len(WORKER["corpus"].files)][0]
        return dict(i=i, origin=origin, mode="?", status=None, secs=0.0, cpu=0.0, text=b"", ops=[], argv=[],
                    stem="x", stderr=traceback.format_exc(), stdout="",
                    fails=[("harness_error", traceback.format_exc().strip().split("\n")[-1], "see stderr")])


def run_variant(i):
    c, box = WORKER["corpus"], WORKER["box"]
    v = build(c, WORKER["seed"], i)
    for wall in (WALL, 4 * WALL):  # a run stopped by the clock, not its CPU, gets a second try
        box.reset(v["stem"], v["text"], v["second"])
        before, top_before = snapshot(box.w), top_level(box.top)
        status, out, err, (v["secs"], v["cpu"]) = execute(WORKER["binary"], v["argv"], v["mode"], box.w, wall)
        if status is not None or v["secs"] < wall:
            break
    fails, wrote = check_sandbox(box, v, before, top_before)
    fails += check_run(v, status, out, err, wrote, "json" in v["argv"])
    fails = list({(cls, group): (cls, group, d) for cls, group, d in reversed(fails)}.values())[::-1]
    result = dict(i=i, origin=v["origin"], mode=v["mode"], status=status, secs=v["secs"], cpu=v["cpu"],
                  fails=fails)
    if fails:
        result.update(text=v["text"], ops=v["ops"], argv=v["argv"], stem=v["stem"],
                      stderr=err[-2000:], stdout=out[:3000])
    return result


def check_sandbox(box, v, before, top_before):
    """Failures for files changed outside the named outputs or of the inputs, and the
    (path, text) of every file the run wrote, to scan."""
    fails, wrote = [], []
    for p, what, named in box.outside(before, snapshot(box.w), v["allowed"], v["dirs"]):
        rel = os.path.relpath(p, box.w)
        if p == box.input or (os.path.dirname(rel) == "in2" and rel.endswith(".toml")):
            fails.append(("input_changed", f"{v['mode']}", f"the input {rel} was {what}"))
        elif not named:
            fails.append(("write_outside", f"{v['mode']} {what}",
                          f"{what} {rel}, outside the named outputs {v['allowed'] + v['dirs']}"))
        if what != "removed" and p.endswith((".csv", ".svg", ".toml", ".txt")):
            wrote.append((rel, head(p).decode("utf-8", "replace")))
    for f in top_level(box.top) - top_before:
        fails.append(("write_outside", f"{v['mode']} escaped", f"created {f} above the sandbox"))
        shutil.rmtree(os.path.join(box.top, f), ignore_errors=True)
    return fails, wrote


# ---------------------------------------------------------------- reporting

KEEP = 3  # reproducers per group
GROUPS = 40  # groups per class with reproducers


def slug(s):
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", s).strip("_")[:80]


def save(out_dir, cls, n, r, group, detail, binary):
    d = os.path.join(out_dir, cls)
    os.makedirs(d, exist_ok=True)
    base = os.path.join(d, str(n))
    open(base + ".toml", "wb").write(r["text"])
    if r["mode"] == "plot_same_stem":
        shutil.copy(os.path.join(ROOT, "problems", r["origin"]), base + ".in2.toml")
    args = " ".join(shell_quote(a) for a in r["argv"])
    stdout = {"stdout_closed": " | head -0", "stdout_dev_full": " > /dev/full"}.get(r["mode"], "")
    in2 = f'cp "$here/{n}.in2.toml" "$d/in2/{r["stem"]}.toml"\n' if r["mode"] == "plot_same_stem" else ""
    open(base + ".sh", "w").write(
        f"#!/bin/sh\n# {cls}: {group}\n# {detail[:300]}\n"
        f"# from problems/{r['origin']}, mode {r['mode']}, variant {r['i']}: {'; '.join(r['ops'])[:500]}\n"
        "# Rebuilds the fuzz sandbox in a temporary folder and reruns the command there\n"
        "# (SOLVE=path/to/solve to try another binary).\n"
        'here=$(cd "$(dirname "$0")" && pwd)\n'
        f'bin=${{SOLVE:-$here/{os.path.relpath(binary, d)}}}\n'
        'bin=$(cd "$(dirname "$bin")" && pwd)/$(basename "$bin")\n'
        'd=$(mktemp -d)\nmkdir -p "$d/in" "$d/in2" "$d/o/a/b/c/d"\n'
        f'cp "$here/{n}.toml" "$d/in/{r["stem"]}.toml"\n{in2}'
        'for f in keep.txt in/keep.txt o/a/keep.txt; do echo "a file nobody named" > "$d/$f"; done\n'
        f'cd "$d" && echo "sandbox: $d" >&2 && timeout 60 "$bin" {args}{stdout}\n'
        'echo "exit status $?" >&2\n')
    open(base + ".txt", "w").write(
        f"class: {cls}\ngroup: {group}\nsymptom: {detail}\norigin: problems/{r['origin']}\n"
        f"variant: {r['i']}\nmode: {r['mode']}\nmutations:\n" + "".join(f"  - {o}\n" for o in r["ops"])
        + f"command (in the sandbox): solve {args}{stdout}\nexit status: {r['status']}\n"
        f"seconds: {r['secs']:.2f} on the clock, {r['cpu']:.2f} of CPU\n--- stderr (end)\n{r['stderr']}\n--- stdout (start)\n{r['stdout']}\n")
    return base + ".sh"


def shell_quote(a):
    return a if re.fullmatch(r"[\w./@:=-]+", a) else "'" + a.replace("'", "'\\''") + "'"


def problem_files():
    return sorted(os.path.join(ROOT, "problems", f) for f in os.listdir(os.path.join(ROOT, "problems"))
                  if f.endswith(".toml"))


def feed(todo, deadline, window, stop):
    """Indices for the pool, at most `window` ahead of the results, none after the deadline
    or once `stop` is set (the pool's feeder thread would otherwise queue every index at
    once, and a feeder blocked for ever would hang Pool.terminate)."""
    for i in todo:
        while not window.acquire(timeout=0.2):
            if stop.is_set():
                return
        if stop.is_set() or time.monotonic() > deadline:
            return
        yield i


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--runs", type=int, default=30_000, help="variants to run at most")
    ap.add_argument("--min-runs", type=int, default=20_000, help="fail if the budget ends before")
    ap.add_argument("--budget", type=float, default=540, help="seconds after which no new run starts")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--quick", action="store_true", help="2 000 runs (for developers)")
    ap.add_argument("--variant", type=int, help="print variant I (text, mode) and run it alone")
    ap.add_argument("--binary", default=os.path.join(ROOT, "target", "release", "solve"))
    ap.add_argument("--out", default=os.path.join(ROOT, "target", "fuzz-failures"))
    a = ap.parse_args()
    if a.quick:
        a.runs, a.min_runs, a.budget = 2_000, 2_000, 120
    if not os.access(a.binary, os.X_OK):
        sys.exit(f"mutate_problems: no binary at {a.binary} (cargo build --release)")
    corpus = Corpus(problem_files())
    if a.variant is not None:
        v = build(corpus, a.seed, a.variant)
        sys.stdout.buffer.write(v["text"])
        print(f"\n# origin {v['origin']}, mode {v['mode']}, argv {v['argv']}\n# {v['ops']}")
        a.min_runs = 0
    shutil.rmtree(a.out, ignore_errors=True)
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(143))  # so the sandbox is removed
    shm = "/dev/shm" if os.access("/dev/shm", os.W_OK) else None  # rmdir on disk costs ms
    top = tempfile.mkdtemp(prefix="solve-fuzz-", dir=shm)
    t0 = time.monotonic()
    results = []
    counter = multiprocessing.Value("i", 0)
    window, stop = threading.Semaphore(8 * a.jobs), threading.Event()
    todo = [a.variant] if a.variant is not None else range(a.runs)
    try:
        with multiprocessing.Pool(a.jobs, worker_init, (a.seed, a.binary, top, counter)) as pool:
            tasks = feed(todo, t0 + a.budget, window, stop)
            try:
                for n, r in enumerate(pool.imap_unordered(run_one, tasks, chunksize=2), 1):
                    window.release()
                    results.append(r)
                    if n % 2000 == 0:
                        print(f"  {n} runs, {time.monotonic() - t0:.0f} s", file=sys.stderr, flush=True)
            finally:
                stop.set()
    finally:
        shutil.rmtree(top, ignore_errors=True)
    elapsed = time.monotonic() - t0
    return report(a, corpus, results, elapsed)


def report(a, corpus, results, elapsed):
    results.sort(key=lambda r: r["i"])
    groups = {}
    for r in results:
        for cls, group, detail in r["fails"]:
            groups.setdefault(cls, {}).setdefault(group, []).append((r, detail))
    index = [f"# fuzz failures: seed {a.seed}, {len(results)} runs, {elapsed:.0f} s\n"]
    saved = 0
    for cls in sorted(groups):
        runs = sum(len(x) for x in groups[cls].values())
        index.append(f"\n## {cls}: {runs} runs, {len(groups[cls])} groups\n")
        ranked = sorted(groups[cls].items(), key=lambda g: (-len(g[1]), g[0]))
        for rank, (group, hits) in enumerate(ranked):
            files = sorted({r["origin"] for r, _ in hits})
            paths = []
            for r, detail in hits[:KEEP if rank < GROUPS else 0]:
                saved += 1
                paths.append(os.path.relpath(save(a.out, cls, saved, r, group, detail, a.binary), ROOT))
            index.append(f"- **{group}** ({len(hits)} runs; {len(files)} files: {', '.join(files[:6])}"
                         f"{' ...' if len(files) > 6 else ''})\n  {hits[0][1][:300]}\n"
                         + (f"  reproducers: {' '.join(paths)}\n" if paths else ""))
    slow = [r for r in sorted(results, key=lambda r: -r["cpu"]) if r["cpu"] > 1 and not r["fails"]]
    if slow:
        index.append("\n## slow runs that passed (over 1 s of CPU; rerun with --variant I)\n")
        index.extend(f"- variant {r['i']}: {r['origin']} {r['mode']}, {r['cpu']:.1f} s of CPU\n" for r in slow[:15])
    if groups or slow:
        os.makedirs(a.out, exist_ok=True)
        open(os.path.join(a.out, "INDEX.md"), "w").write("".join(index))
    if a.variant is not None:
        for r in results:
            print(f"exit status {r['status']}, {r['secs']:.2f} s; failures: {r['fails'] or 'none'}")
    slow = sorted(results, key=lambda r: -r["cpu"])[:3]
    per = ", ".join(f"{cls} {sum(len(x) for x in g.values())}" for cls, g in sorted(groups.items()))
    failed = sum(1 for r in results if r["fails"])
    print(f"mutated problem files: {len(results)} runs of {len(corpus.files)} files in {elapsed:.0f} s "
          f"({a.jobs} jobs, seed {a.seed}); {failed} failed" + (f": {per}" if per else ""))
    statuses = {}
    for r in results:
        statuses[r["status"]] = statuses.get(r["status"], 0) + 1
    print("exit status: " + ", ".join(f"{'none (timeout)' if k is None else k} ×{n}"
                                      for k, n in sorted(statuses.items(), key=lambda x: str(x[0]))))
    print("slowest (CPU): " + ", ".join(f"{r['origin']} {r['mode']} {r['cpu']:.1f} s" for r in slow)
          + f"; {sum(r['cpu'] > 1 for r in results)} runs over 1 s of CPU")
    if groups:
        print(f"reproducers: {os.path.relpath(a.out, ROOT)}/INDEX.md")
    short_run = len(results) < a.min_runs
    if short_run:
        print(f"only {len(results)} runs within the {a.budget:.0f} s budget; {a.min_runs} required")
    return 1 if failed or short_run else 0


if __name__ == "__main__":
    sys.exit(main())
