#!/usr/bin/env bash
# Side-by-side timings against vpype (not part of the tests). Installs vpype from PyPI into its own
# virtual environment under target/vpype-venv on first use. Usage: scripts/bench_vs_vpype.sh
set -euo pipefail
cd "$(dirname "$0")/.."
. scripts/vpype_env.sh
bin=target/release/penplot
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

best() { # best wall time of 3 runs, in seconds
  python3 - "$@" <<'PY'
import subprocess, sys, time
best = min((lambda t0: (subprocess.run(sys.argv[1:], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, check=True), time.perf_counter() - t0)[1])(time.perf_counter()) for _ in range(3))
print(f"{best:.3f}")
PY
}

echo "## Hilbert curve of order 10 (1,048,575 segments)"
printf '[[fractal]]\ntype = "hilbert"\ndepth = 10\nat = [105, 148.5]\nsize = 190\n' > "$work/hilbert10.toml"
t_render=$(best "$bin" render "$work/hilbert10.toml" -o "$work/hilbert10.svg")
t_read=$(best "$venv/bin/vpype" read "$work/hilbert10.svg")
echo "penplot render (generate + write SVG): ${t_render} s"
echo "vpype read of that SVG:                ${t_read} s"

echo
echo "## SVG → HP-GL for the HP 7475A (A4, fit), per file: penplot convert vs vpype read linemerge linesort write"
printf '| file | penplot s | vpype s | speed-up |\n| --- | ---: | ---: | ---: |\n'
for f in ../shared/corpus/svg/vpype/benchmark/*.svg; do
  name=$(basename "$f")
  t_pp=$(best "$bin" convert "$f" -o "$work/$name.hpgl" --device hp7475a --paper a4 --fit)
  t_vp=$(best "$venv/bin/vpype" read "$f" linemerge linesort write --device hp7475a --page-size a4 --center "$work/$name.vp.hpgl")
  python3 -c "import sys; a, b = float(sys.argv[1]), float(sys.argv[2]); print(f'| $name | {a:.3f} | {b:.3f} | {b / max(a, 1e-9):.0f}× |')" "$t_pp" "$t_vp"
done
