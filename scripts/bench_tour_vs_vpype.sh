#!/usr/bin/env bash
# Pen-up travel of penplot's tour against vpype's 2-opt sort, the best tour known and the Held–Karp
# lower bound (issue #22; not part of the tests). For each file: vpype `linemerge linesort --two-opt`
# (one run), penplot's default and `--effort 1000` (`penplot stats`, whole process, best of 3), and
# from `examples/tour_quality` a long run (`--effort $LONG`, default 20000: the best tour known
# here) and the lower bound. Random lines are written as SVG first (Python's random, seeded).
set -euo pipefail
cd "$(dirname "$0")/.."
. scripts/vpype_env.sh
cargo build --release -q --example tour_quality
corpus=../shared/corpus/svg
work=${TMPDIR:-/tmp}/penplot-tour-bench
mkdir -p "$work"
python3 - "$work" <<'PY'
import math, random, sys
for n in (1000, 3000, 10000):
    r = random.Random(n)
    with open(f"{sys.argv[1]}/random_{n}.svg", "w") as f:
        f.write('<svg xmlns="http://www.w3.org/2000/svg" width="210mm" height="297mm" viewBox="0 0 210 297">\n')
        for _ in range(n):
            x, y = r.random() * 210, r.random() * 297
            l, a = 1 + 9 * r.random(), r.random() * 2 * math.pi
            f.write(f'<path d="M {x:.3f} {y:.3f} L {x + l * math.cos(a):.3f} {y + l * math.sin(a):.3f}" stroke="black" fill="none"/>\n')
        f.write("</svg>\n")
PY
python3 - "$venv/bin/vpype" "$corpus" "$work" "${LONG:-20000}" <<'PY'
import json, re, subprocess, sys, time
vpype, corpus, work, long_effort = sys.argv[1:5]
PX = 25.4 / 96  # vpype's unit is the CSS pixel

def timed(cmd, runs):
    t, out = [], None
    for _ in range(runs):
        t0 = time.perf_counter()
        out = subprocess.run(cmd, capture_output=True, text=True, check=True)
        t.append(time.perf_counter() - t0)
    return min(t), out.stdout

def pp(path, *extra):
    s, out = timed(["target/release/penplot", "stats", path, "--json", *extra], 3)
    return json.loads(out)["pen_up_mm"], s

files = [f"{work}/random_{n}.svg" for n in (1000, 3000, 10000)] + [
    f"{corpus}/bench/random_lines_10k.svg",
] + [f"{corpus}/vpype/benchmark/{f}" for f in (
    "7k_lines.svg", "multi_skull.svg", "500_polylines.svg", "300_beziers.svg", "500_circles.svg",
    "900_quad_beziers.svg", "bar_nodef_path_polylines.svg")]
print("| file | strokes | vpype 2-opt mm | vpype s | penplot default mm | s | --effort 1000 mm | s | best known mm | lower bound mm | default / best | effort / best | best / bound |")
print("| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |")
for path in files:
    v_s, out = timed([vpype, "read", path, "linemerge", "linesort", "--two-opt", "stat"], 1)
    v = float(re.findall(r"Pen-up length: ([0-9.]+)", out)[-1]) * PX
    d, d_s = pp(path)
    e, e_s = pp(path, "--effort", "1000")
    q = subprocess.run(["target/release/examples/tour_quality", "--bound", "--effort", long_effort, path],
                       capture_output=True, text=True, check=True).stdout
    strokes = int(q.split(" | ")[1])
    best = float(re.search(r"e\d+: ([0-9.]+) mm", q).group(1))
    bound = float(re.search(r"bound ([0-9.]+)", q).group(1))
    best = min(best, d, e)
    name = path.split("/svg/")[-1] if "/svg/" in path else path.split("/")[-1]
    print(f"| {name} | {strokes} | {v:.1f} | {v_s:.2f} | {d:.1f} | {d_s:.3f} | {e:.1f} | {e_s:.2f} | {best:.1f} | {bound:.1f} | {d / best:.3f} | {e / best:.3f} | {best / bound:.3f} |", flush=True)
PY
