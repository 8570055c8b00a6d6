#!/usr/bin/env bash
# Pen-up travel and wall time against vpype (not part of the tests): penplot's default optimisation
# (merge, greedy + 2-opt/Or-opt sort, reloop) versus `vpype read … [linemerge] linesort`.
# Installs vpype into its own virtual environment on first use (VPYPE_VENV overrides the place).
set -euo pipefail
cd "$(dirname "$0")/.."
. scripts/vpype_env.sh
corpus=../shared/corpus/svg
python3 - "$venv/bin/vpype" "$corpus" <<'PY'
import json, re, subprocess, sys, time
vpype, corpus = sys.argv[1], sys.argv[2]
PX = 25.4 / 96  # vpype's unit is the CSS pixel

def best(cmd, runs=3):
    t = []
    out = None
    for _ in range(runs):
        t0 = time.perf_counter()
        out = subprocess.run(cmd, capture_output=True, text=True, check=True)
        t.append(time.perf_counter() - t0)
    return min(t), out.stdout

def vp(path, ops):
    s, out = best([vpype, "read", path, *ops, "stat"])
    up = float(re.findall(r"Pen-up length: ([0-9.]+)", out)[-1]) * PX
    return up / 1000, s

def pp(path):
    s, out = best(["target/release/penplot", "stats", path, "--json"])
    return json.loads(out)["pen_up_mm"] / 1000, s

rows = [
    ("bench/random_lines_10k.svg", ["linesort"], "vpype linesort (greedy)"),
    ("bench/random_lines_10k.svg", ["linesort", "--two-opt"], "vpype linesort --two-opt"),
    ("vpype/benchmark/multi_skull.svg", ["linemerge", "linesort"], "vpype linemerge linesort"),
    ("vpype/benchmark/7k_lines.svg", ["linemerge", "linesort"], "vpype linemerge linesort"),
]
print("| file | peer | peer pen-up m | peer s | penplot pen-up m | penplot s (read + optimise) |")
print("| --- | --- | ---: | ---: | ---: | ---: |")
for f, ops, name in rows:
    path = f"{corpus}/{f}"
    u1, t1 = vp(path, ops)
    u2, t2 = pp(path)
    print(f"| {f} | {name} | {u1:.2f} | {t1:.2f} | {u2:.2f} | {t2:.3f} |")
PY
