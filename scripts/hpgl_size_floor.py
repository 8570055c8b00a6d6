#!/usr/bin/env python3
"""Lower bound on relative HP-GL bytes for an SVG of <line> elements (issue #7, BENCHMARKS.md).

Every line is its own stroke: `PU dx,dy` then `PD dx,dy`. The bound counts, per line, the pen-down
part in whichever direction needs fewer sign bytes, and a pen-up part no shorter than `PU0,0`
(5 bytes), which no tour achieves. Plotter units of about 0.025 mm (40 a mm), from CSS px.
Usage: scripts/hpgl_size_floor.py ../shared/corpus/svg/vpype/benchmark/7k_lines.svg
"""
import re
import sys

text = open(sys.argv[1]).read()
lines = re.findall(r'<line x1="([-\d.]+)" x2="([-\d.]+)" y1="([-\d.]+)" y2="([-\d.]+)"', text)
scale = 25.4 / 96 * 40  # CSS px → mm → plotter units
total = 0
for x1, x2, y1, y2 in lines:
    a = (round(float(x1) * scale), round(float(y1) * scale))
    b = (round(float(x2) * scale), round(float(y2) * scale))
    dx, dy = b[0] - a[0], b[1] - a[1]
    signs = 1 if dx * dy < 0 else 0  # drawn the cheaper way round, at most one minus sign
    pen_down = 2 + len(str(abs(dx))) + 1 + len(str(abs(dy))) + signs
    total += pen_down + 5
points = 2 * len(lines)
print(f"{len(lines)} lines, {points} points: at least {total} bytes, {total / points:.2f} a point")
