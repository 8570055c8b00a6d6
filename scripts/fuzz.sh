#!/usr/bin/env bash
# Runs every fuzz target for SECONDS each (default 600), seeding the corpora from ../shared/corpus.
# Needs cargo-fuzz (`cargo install cargo-fuzz`); on a stable toolchain RUSTC_BOOTSTRAP=1 lets it use
# the sanitizer flags. Usage: scripts/fuzz.sh [SECONDS] [TARGET...]
set -uo pipefail
cd "$(dirname "$0")/../fuzz"
secs=${1:-600}
shift || true
targets=${*:-svg hpgl gcode scene profile text}
shared=../../shared/corpus
mkdir -p corpus/{svg,hpgl,gcode,scene,profile,text}
find "$shared/svg" -name '*.svg' | head -200 | xargs -r -I{} cp {} corpus/svg/ 2>/dev/null || true
cp "$shared"/hpgl/*/*.hp* "$shared"/hpgl/*/*.plt corpus/hpgl/ 2>/dev/null || true
cp ../examples/*.toml corpus/scene/
cp ../profiles/*.toml corpus/profile/
cp ../src/text/fonts/futural.jhf corpus/text/
printf '\x00\x90\x80\x80\x80\x01Hello\nw\xc3\xb6rld \xc3\x9f \xe2\x98\x83\t!' > corpus/text/seed.txt
printf 'G21\nG90\nG0 X10 Y10\nM3 S30\nG1 X20 Y10 F3000\nG2 X30 Y20 I0 J10\nG3 X10 Y20 R10\nM5\n' > corpus/gcode/seed.gcode
status=0
for t in $targets; do
  echo "== $t ($secs s)"
  if RUSTC_BOOTSTRAP=1 cargo fuzz run -O "$t" "corpus/$t" -- -max_total_time="$secs" -rss_limit_mb=4096 -timeout=20 > "fuzz-$t.log" 2>&1; then
    grep -E "^#[0-9]+ +DONE|Done [0-9]+ runs" "fuzz-$t.log" | tail -1
  else
    status=1
    echo "$t: FAILED, see fuzz/fuzz-$t.log and fuzz/artifacts/$t/"
    grep -E "panicked|ERROR|SUMMARY" "fuzz-$t.log" | head -3
  fi
done
exit $status
