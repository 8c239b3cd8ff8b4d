#!/usr/bin/env python3
"""Robustness check run by .ci/run: mutates every shipped problem file (deletes or swaps a
line, replaces a number by 0, -1, 1e308, "1/0", "sqrt(-1)", [] ...) and runs the release
binary on each variant. `solve` must answer every one with exit status 0, 1 or 2, never a
panic (status 101) and never a hang (20 s limit per run).

Usage: tests/mutate_problems.py [SEED] [VARIANTS_PER_FILE]   (defaults: 1, 25)
"""
import glob
import os
import random
import re
import subprocess
import sys
import tempfile

seed = int(sys.argv[1]) if len(sys.argv) > 1 else 1
per_file = int(sys.argv[2]) if len(sys.argv) > 2 else 25
random.seed(seed)
root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
binary = os.path.join(root, "target", "release", "solve")
subs = ['0', '-1', '1e308', '"x"', '"1/0"', '[]', '[0]', '[[1,2],[3]]', 'true',
        '"pi/0"', '-0.0', '1e-300', '"sqrt(-1)"', '100000']
number = re.compile(r'(?<![A-Za-z_])-?\d+(\.\d+)?(e-?\d+)?')
bad = []
runs = 0
with tempfile.TemporaryDirectory() as tmp:
    case = os.path.join(tmp, "case.toml")
    for f in sorted(glob.glob(os.path.join(root, "problems", "*.toml"))):
        lines = open(f).read().split("\n")
        for _ in range(per_file):
            t = list(lines)
            op = random.random()
            i = random.randrange(len(t))
            if op < 0.3:
                del t[i]
            elif op < 0.8:
                hits = list(number.finditer(t[i]))
                if hits:
                    m = random.choice(hits)
                    t[i] = t[i][:m.start()] + random.choice(subs) + t[i][m.end():]
            else:
                j = random.randrange(len(t))
                t[i], t[j] = t[j], t[i]
            text = "\n".join(t)
            open(case, "w").write(text)
            runs += 1
            try:
                r = subprocess.run([binary, "--check", case], capture_output=True, text=True, timeout=20)
            except subprocess.TimeoutExpired:
                bad.append((f, "timeout", text))
                continue
            if r.returncode not in (0, 1, 2) or "panicked" in r.stderr:
                bad.append((f, f"exit {r.returncode}: {r.stderr[-300:]}", text))
for f, what, text in bad[:5]:
    print(f"--- {os.path.basename(f)}: {what}\n{text}\n")
print(f"mutated problem files: {runs} runs, {len(bad)} failed")
sys.exit(1 if bad else 0)
